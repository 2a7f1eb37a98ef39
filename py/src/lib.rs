//! `lunar_cat._lunar_cat`: the Python extension of lunar_cat (PyO3 + numpy).
//!
//! A thin layer over the Rust crates, with Gymnasium's vector-env conventions:
//! * [`VecEnv`]: the lunar reach `EnvPool` (`reset`, `step` on numpy arrays);
//! * [`Policy`]: deterministic inference of a trained policy file or checkpoint;
//! * [`train`] and [`evaluate`]: `lunar_cat::training` and `lunar_cat::eval`;
//! * [`rust_rollout`]: a plain Rust stepping loop, the reference the tests compare
//!   `VecEnv.step` against.
//!
//! Every bad argument raises `ValueError` (missing files `FileNotFoundError`);
//! nothing panics across the boundary. Long calls release the GIL; their inputs
//! are copied into Rust buffers first, so other Python threads may touch the
//! caller's arrays meanwhile without racing the computation.

use std::path::{Path, PathBuf};

use lunar_cat::eval::{run_eval, ActionNoise, EvalOptions};
use lunar_cat::policy_file::{load_lunar_policy, mirror_averaged};
use lunar_cat::training::{
    iteration_message, plan_message, run_training, TrainOptions, TrainPlan, TrainProgress,
};
use lunar_sim::env::EnvPool;
use lunar_sim::task::constraint::{CONSTRAINT_NAMES, HARD, NUM_CONSTRAINTS};
use lunar_sim::task::reward::REWARD_TERMS;
use lunar_sim::task::{EpisodeInfo, TaskConfig, ACTION_DIM, OBS_DIM, OBS_LAYOUT};
use numpy::{
    dtype, PyArray1, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyFileNotFoundError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};

fn value_error(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

fn missing_file(what: &str, path: &Path) -> PyErr {
    PyFileNotFoundError::new_err(format!("no {what} at {}", path.display()))
}

/// A float32 numpy array argument, copied into a Vec (row-major), with its shape.
/// Anything else (another dtype, a list, a non-finite value) is a `ValueError`.
fn f32_array(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<(Vec<usize>, Vec<f32>)> {
    let py = obj.py();
    let Ok(untyped) = obj.cast::<PyUntypedArray>() else {
        return Err(value_error(format!(
            "{what} must be a numpy.ndarray of dtype float32, got {}; \
             use np.asarray(x, dtype=np.float32)",
            obj.get_type().name()?
        )));
    };
    let found = untyped.dtype();
    if !found.is_equiv_to(&dtype::<f32>(py)) {
        return Err(value_error(format!(
            "{what} must have dtype float32, got {}; use x.astype(np.float32)",
            found.str()?
        )));
    }
    let typed = obj
        .cast::<PyArrayDyn<f32>>()
        .map_err(|e| value_error(format!("{what}: {e}")))?;
    let ro = typed
        .try_readonly()
        .map_err(|e| value_error(format!("{what}: {e}")))?;
    let view = ro.as_array();
    let shape = view.shape().to_vec();
    let data = match view.as_slice() {
        Some(s) => s.to_vec(),
        None => view.iter().copied().collect(),
    };
    if let Some(i) = data.iter().position(|v| !v.is_finite()) {
        let last = shape.last().copied().unwrap_or(1).max(1);
        return Err(value_error(format!(
            "{what} holds a non-finite value ({}) at flat index {i} (row {}, column {})",
            data[i],
            i / last,
            i % last
        )));
    }
    Ok((shape, data))
}

fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A non-negative integer argument (counts), `ValueError` otherwise.
fn count_arg(name: &str, v: i64, min: i64) -> PyResult<usize> {
    if v < min {
        return Err(value_error(format!("{name} must be >= {min}, got {v}")));
    }
    usize::try_from(v).map_err(|_| value_error(format!("{name} is too large: {v}")))
}

/// A seed: any Python int in [0, 2**64).
fn seed_arg(obj: &Bound<'_, PyAny>) -> PyResult<u64> {
    obj.extract::<u64>().map_err(|_| {
        value_error(format!(
            "seed must be an integer in [0, 2**64), got {}",
            obj.repr().map_or_else(|_| "?".into(), |r| r.to_string())
        ))
    })
}

/// Reads a text file, `FileNotFoundError` if it is missing.
fn read_text(what: &str, path: &Path) -> PyResult<String> {
    if !path.exists() {
        return Err(missing_file(what, path));
    }
    std::fs::read_to_string(path)
        .map_err(|e| value_error(format!("cannot read {}: {e}", path.display())))
}

/// The task config of a `config=`/`preset=` pair. `config` is TOML text or the
/// path of a TOML file: a `str` holding a newline, `=` or `[` (or nothing but
/// blanks) is TOML text, any other `str` or an `os.PathLike` is a path.
fn task_config_arg(
    config: Option<&Bound<'_, PyAny>>,
    preset: Option<&str>,
) -> PyResult<TaskConfig> {
    match (config, preset) {
        (Some(_), Some(_)) => Err(value_error(
            "give either config (a task TOML) or preset (a train preset's [task]), not both",
        )),
        (None, Some(name)) => lunar_cat::presets::preset(name)
            .map(|p| p.task)
            .map_err(value_error),
        (None, None) => Ok(TaskConfig::default()),
        (Some(obj), None) => {
            let text = if obj.is_instance_of::<PyString>() {
                let s: String = obj.extract()?;
                let is_text = s.contains(['\n', '=', '[']) || s.trim().is_empty();
                if is_text {
                    return TaskConfig::from_toml(&s).map_err(value_error);
                }
                PathBuf::from(s)
            } else {
                obj.extract::<PathBuf>().map_err(|_| {
                    value_error("config must be TOML text, a path (str or os.PathLike) or None")
                })?
            };
            let toml = read_text("task config file", &text)?;
            TaskConfig::from_toml(&toml)
                .map_err(|e| value_error(format!("{}: {e}", text.display())))
        }
    }
}

/// An f32 as the f64 with the same shortest decimal form (0.02f32 -> 0.02, not
/// 0.019999999552965164), for the seconds shown to Python.
fn decimal_f64(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(x as f64)
}

/// Policy step of a task, s (physics dt × decimation).
fn policy_dt(task: &TaskConfig) -> f64 {
    decimal_f64(task.policy_dt())
}

/// The observation's named slices as a dict: name -> (start, end).
fn obs_layout_dict<'py>(
    py: Python<'py>,
    layout: &[(&str, std::ops::Range<usize>)],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, r) in layout {
        d.set_item(*name, (r.start, r.end))?;
    }
    Ok(d)
}

/// What one pool step hands back to Python, copied out of the pool's buffers
/// while the GIL is released.
struct StepOut {
    obs: Vec<f32>,
    rewards: Vec<f32>,
    violations: Vec<f32>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    finished: Vec<Option<EpisodeInfo>>,
}

impl StepOut {
    fn of(pool: &EnvPool) -> Self {
        Self {
            obs: pool.observations().to_vec(),
            rewards: pool.rewards().to_vec(),
            violations: pool.violations().to_vec(),
            terminated: pool.terminated().to_vec(),
            truncated: pool.truncated().to_vec(),
            finished: pool.finished().to_vec(),
        }
    }
}

/// Gymnasium-style per-episode statistics: a dict of length-N arrays, zero
/// where no episode ended, and the mask of the envs whose episode did.
fn episode_info<'py>(
    py: Python<'py>,
    finished: &[Option<EpisodeInfo>],
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyArray1<bool>>)> {
    let n = finished.len();
    let col = |f: &dyn Fn(&EpisodeInfo) -> f32| -> Vec<f32> {
        finished.iter().map(|e| e.as_ref().map_or(0.0, f)).collect()
    };
    let d = PyDict::new(py);
    d.set_item(
        "r",
        PyArray1::from_vec(py, col(&|e| e.reward_sums.iter().sum())),
    )?;
    let lengths: Vec<i64> = finished
        .iter()
        .map(|e| e.as_ref().map_or(0, |e| e.length as i64))
        .collect();
    d.set_item("l", PyArray1::from_vec(py, lengths))?;
    d.set_item(
        "final_position_error",
        PyArray1::from_vec(py, col(&|e| e.final_position_error)),
    )?;
    d.set_item(
        "final_orientation_error",
        PyArray1::from_vec(py, col(&|e| e.final_orientation_error)),
    )?;
    d.set_item(
        "target_distance",
        PyArray1::from_vec(py, col(&|e| e.target_distance)),
    )?;
    let flag = |f: &dyn Fn(&EpisodeInfo) -> bool| -> Vec<bool> {
        finished.iter().map(|e| e.as_ref().is_some_and(f)).collect()
    };
    d.set_item(
        "terminated",
        PyArray1::from_vec(py, flag(&|e| e.terminated)),
    )?;
    d.set_item("truncated", PyArray1::from_vec(py, flag(&|e| e.truncated)))?;
    for (k, name) in REWARD_TERMS.iter().enumerate() {
        d.set_item(
            format!("reward_{name}"),
            PyArray1::from_vec(py, col(&|e| e.reward_sums[k])),
        )?;
    }
    let mean_power = |k: usize| col(&|e| e.power_sums[k] / e.length.max(1) as f32);
    d.set_item("mean_power_legs", PyArray1::from_vec(py, mean_power(0)))?;
    d.set_item("mean_power_arm", PyArray1::from_vec(py, mean_power(1)))?;
    let steps: Vec<u32> = finished
        .iter()
        .flat_map(|e| e.map_or([0; NUM_CONSTRAINTS], |e| e.violation_steps))
        .collect();
    d.set_item(
        "violation_steps",
        PyArray1::from_vec(py, steps).reshape([n, NUM_CONSTRAINTS])?,
    )?;
    let mask = PyArray1::from_vec(py, finished.iter().map(Option::is_some).collect());
    Ok((d, mask))
}

/// N environments of the lunar reach task, stepped in parallel in Rust.
///
/// `config`: a `lunar_sim` task config as TOML text or a TOML file path;
/// `preset`: instead, the `[task]` of an embedded train preset (cpu, paper,
/// smoke); neither: the default task. Environment i uses RNG stream `seed + i`.
#[pyclass(module = "lunar_cat._lunar_cat", name = "VecEnv")]
struct VecEnv {
    config: TaskConfig,
    pool: EnvPool,
    /// The pool was just built and not stepped: the first `reset()` without a
    /// seed returns its observations, so `VecEnv(seed=s).reset()` equals
    /// `reset(seed=s)`.
    fresh: bool,
}

#[pymethods]
impl VecEnv {
    #[new]
    #[pyo3(
        signature = (config=None, num_envs=16, seed=None, preset=None),
        text_signature = "(config=None, num_envs=16, seed=0, preset=None)"
    )]
    fn new(
        py: Python<'_>,
        config: Option<&Bound<'_, PyAny>>,
        num_envs: i64,
        seed: Option<&Bound<'_, PyAny>>,
        preset: Option<&str>,
    ) -> PyResult<Self> {
        let config = task_config_arg(config, preset)?;
        let n = count_arg("num_envs", num_envs, 1)?;
        let seed = seed.map(seed_arg).transpose()?.unwrap_or(0);
        let cfg = config.clone();
        let pool = py
            .detach(move || EnvPool::new(cfg, n, seed))
            .map_err(value_error)?;
        Ok(Self {
            config,
            pool,
            fresh: true,
        })
    }

    /// Number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.pool.num_envs()
    }

    /// Observation width (261, or 267 with the task's `observe_ee_error`).
    #[getter]
    fn obs_dim(&self) -> usize {
        self.pool.obs_dim()
    }

    /// Action width (18 joint position offsets, legs then arm).
    #[getter]
    fn action_dim(&self) -> usize {
        ACTION_DIM
    }

    /// Policy step, s (physics dt × decimation).
    #[getter]
    fn dt(&self) -> f64 {
        policy_dt(&self.config)
    }

    /// Policy steps of a full episode (the time limit).
    #[getter]
    fn episode_steps(&self) -> usize {
        self.config.episode_steps()
    }

    /// The 13 constraint names (SPEC §5's 11, then `calf_clearance` and
    /// `stance_foot_force_std`, ours), in the column order
    /// of `info["violations"]`.
    #[getter]
    fn constraint_names(&self) -> Vec<&'static str> {
        CONSTRAINT_NAMES.to_vec()
    }

    /// Which constraints are hard (a violation ends the episode: `terminated`).
    #[getter]
    fn hard_constraints(&self) -> Vec<bool> {
        HARD.to_vec()
    }

    /// The reward terms, in the order of the `reward_<term>` episode sums.
    #[getter]
    fn reward_terms(&self) -> Vec<&'static str> {
        REWARD_TERMS.to_vec()
    }

    /// Observation slices: name -> (start, end), end exclusive.
    #[getter]
    fn obs_layout<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        obs_layout_dict(py, &self.config.obs_layout())
    }

    /// The resolved task config, as TOML (feed it back as `config=`).
    #[getter]
    fn task_config(&self) -> PyResult<String> {
        toml::to_string(&self.config).map_err(|e| value_error(e.to_string()))
    }

    /// Starts a new episode everywhere. `seed=None` continues the RNG streams
    /// (the first such reset after construction returns the constructor's
    /// episodes, so `VecEnv(seed=s).reset()` equals `reset(seed=s)`); a seed
    /// rebuilds the pool as `VecEnv(..., seed=seed)` would.
    /// Returns `(obs, info)`: obs float32 (N, 261), info an empty dict.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        let seed = seed.map(seed_arg).transpose()?;
        let n = self.pool.num_envs();
        let fresh = std::mem::replace(&mut self.fresh, false);
        let config = &self.config;
        let pool = &mut self.pool;
        let obs = py.detach(move || -> Result<Vec<f32>, String> {
            match seed {
                Some(s) => *pool = EnvPool::new(config.clone(), n, s)?,
                None if fresh => {}
                None => pool.reset(),
            }
            Ok(pool.observations().to_vec())
        });
        let obs = obs.map_err(value_error)?;
        let obs = PyArray1::from_vec(py, obs).reshape([n, self.pool.obs_dim()])?;
        Ok((obs.into_any(), PyDict::new(py)))
    }

    /// One policy step of every environment with `actions`, a float32 array of
    /// shape (N, 18). Finished environments reset at once (their obs row is the
    /// new episode's first). Returns `(obs, reward, terminated, truncated, info)`:
    /// float32 (N, 261), float32 (N,), bool (N,), bool (N,), and
    /// `info["violations"]` float32 (N, 13) (raw c >= 0 per constraint), plus
    /// `info["episode"]` (dict of (N,) arrays) and `info["_episode"]` (bool mask)
    /// when an episode ended. The GIL is released while the pool steps.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let (n, d) = (self.pool.num_envs(), self.pool.obs_dim());
        let (shape, actions) = f32_array(actions, "actions")?;
        if shape != [n, ACTION_DIM] {
            return Err(value_error(format!(
                "actions must have shape ({n}, {ACTION_DIM}), got {}",
                shape_text(&shape)
            )));
        }
        self.fresh = false;
        let pool = &mut self.pool;
        let out = py
            .detach(move || pool.step(&actions).map(|()| StepOut::of(pool)))
            .map_err(value_error)?;
        let info = PyDict::new(py);
        info.set_item(
            "violations",
            PyArray1::from_vec(py, out.violations).reshape([n, NUM_CONSTRAINTS])?,
        )?;
        if out.finished.iter().any(Option::is_some) {
            let (episode, mask) = episode_info(py, &out.finished)?;
            info.set_item("episode", episode)?;
            info.set_item("_episode", mask)?;
        }
        let items: [Bound<'py, PyAny>; 5] = [
            PyArray1::from_vec(py, out.obs).reshape([n, d])?.into_any(),
            PyArray1::from_vec(py, out.rewards).into_any(),
            PyArray1::from_vec(py, out.terminated).into_any(),
            PyArray1::from_vec(py, out.truncated).into_any(),
            info.into_any(),
        ];
        PyTuple::new(py, items)
    }

    /// Nothing to release early (Gymnasium compatibility); memory goes with the object.
    fn close(&self) {}

    fn __repr__(&self) -> String {
        format!(
            "VecEnv(num_envs={}, obs_dim={}, action_dim={ACTION_DIM}, dt={})",
            self.pool.num_envs(),
            self.pool.obs_dim(),
            self.dt()
        )
    }
}

/// A trained policy (policy file or checkpoint) for deterministic inference:
/// the network's mean action for raw observations (normalised inside).
#[pyclass(module = "lunar_cat._lunar_cat", name = "Policy")]
struct Policy {
    inner: policy::InferencePolicy,
    task: TaskConfig,
    path: PathBuf,
    max_batch: usize,
}

#[pymethods]
impl Policy {
    /// Loads `path` (a `policy.safetensors` or `checkpoint.safetensors` written
    /// by `train`). Batches of up to `max_batch` rows run in one pass; larger
    /// ones are split into chunks.
    #[staticmethod]
    #[pyo3(signature = (path, max_batch=1024))]
    fn load(py: Python<'_>, path: PathBuf, max_batch: i64) -> PyResult<Self> {
        let max_batch = count_arg("max_batch", max_batch, 1)?;
        if !path.exists() {
            return Err(missing_file("policy file", &path));
        }
        let p = path.clone();
        let (inner, task) = py
            .detach(move || load_lunar_policy(&p, max_batch))
            .map_err(value_error)?;
        Ok(Self {
            inner,
            task,
            path,
            max_batch,
        })
    }

    /// Deterministic actions for `obs`: float32 (D,) -> (18,), or (N, D) -> (N, 18),
    /// D = `obs_dim` (261, or 267 with the task's `observe_ee_error`).
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (shape, obs) = f32_array(obs, "obs")?;
        let dim = self.inner.obs_dim();
        let rows = match shape.as_slice() {
            [d] if *d == dim => 1,
            [n, d] if *d == dim => *n,
            _ => {
                return Err(value_error(format!(
                    "obs must have shape ({dim},) or (N, {dim}), got {}",
                    shape_text(&shape)
                )))
            }
        };
        let (inner, chunk) = (&mut self.inner, self.max_batch);
        let actions = py.detach(move || {
            let mut out = Vec::with_capacity(rows * ACTION_DIM);
            for batch in obs.chunks(chunk * dim) {
                out.extend_from_slice(inner.act(batch));
            }
            out
        });
        let actions = PyArray1::from_vec(py, actions);
        Ok(if shape.len() == 1 {
            actions.into_any()
        } else {
            actions.reshape([rows, ACTION_DIM])?.into_any()
        })
    }

    /// The task config the policy was trained on, as TOML (use it as `VecEnv(config=...)`).
    #[getter]
    fn task_config(&self) -> PyResult<String> {
        toml::to_string(&self.task).map_err(|e| value_error(e.to_string()))
    }

    /// Observation width (261, or 267 with the task's `observe_ee_error`).
    #[getter]
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }

    /// Action width (18).
    #[getter]
    fn action_dim(&self) -> usize {
        self.inner.action_dim()
    }

    /// Policy step of the task it was trained on, s.
    #[getter]
    fn dt(&self) -> f64 {
        policy_dt(&self.task)
    }

    /// Whether it runs averaged with its left-right mirror image, ½ (π(o) + M_a π(M_o o))
    /// (a file written by `mirror-average`).
    #[getter]
    fn mirror_averaged(&self) -> bool {
        self.inner.mirror().is_some()
    }

    /// The file it was loaded from.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    fn __repr__(&self) -> String {
        format!("Policy.load({:?})", self.path.display().to_string())
    }
}

/// Python-side training progress: optional lines on `sys.stdout`, and Ctrl-C
/// (checked once per iteration) stops the run after writing its checkpoint.
struct PyProgress<'a> {
    opts: &'a TrainOptions,
    quiet: bool,
    error: Option<PyErr>,
}

fn py_print(py: Python<'_>, line: &str) -> PyResult<()> {
    py.import("builtins")?
        .getattr("print")?
        .call1((line,))
        .map(|_| ())
}

impl TrainProgress for PyProgress<'_> {
    fn start(&mut self, plan: &TrainPlan) -> Result<(), String> {
        if self.quiet {
            return Ok(());
        }
        Python::attach(|py| py_print(py, &plan_message(self.opts, plan))).map_err(|e| e.to_string())
    }

    fn iteration(&mut self, m: &cat_rl::runner::IterationMetrics) -> bool {
        Python::attach(|py| {
            let printed = if self.quiet {
                Ok(())
            } else {
                py_print(py, &format!("it {} {}", m.iteration, iteration_message(m)))
            };
            match printed.and_then(|()| py.check_signals()) {
                Ok(()) => true,
                Err(e) => {
                    self.error = Some(e);
                    false
                }
            }
        })
    }
}

/// Trains a CaT-PPO policy exactly as `cargo run --release --bin train` does
/// (same presets, overrides, run folder and files) and returns the last
/// iteration's metrics with `out`, `policy`, `checkpoint` (paths) and `seconds`.
/// `config` is a presets TOML file (like `--config`), `iterations` the total.
/// Ctrl-C stops after the current iteration, writes the checkpoint, then raises
/// `KeyboardInterrupt`. The GIL is released while training.
#[pyfunction]
#[pyo3(signature = (preset="cpu", config=None, iterations=None, envs=None, seed=None, out=None, resume=false, quiet=true))]
#[allow(clippy::too_many_arguments)]
fn train<'py>(
    py: Python<'py>,
    preset: &str,
    config: Option<PathBuf>,
    iterations: Option<i64>,
    envs: Option<i64>,
    seed: Option<&Bound<'py, PyAny>>,
    out: Option<PathBuf>,
    resume: bool,
    quiet: bool,
) -> PyResult<Bound<'py, PyDict>> {
    if let Some(c) = &config {
        if !c.exists() {
            return Err(missing_file("presets file", c));
        }
    }
    let opts = TrainOptions {
        preset: preset.to_string(),
        config,
        iterations: iterations
            .map(|n| count_arg("iterations", n, 1))
            .transpose()?,
        envs: envs.map(|n| count_arg("envs", n, 1)).transpose()?,
        seed: seed.map(seed_arg).transpose()?,
        out,
        resume,
    };
    let mut progress = PyProgress {
        opts: &opts,
        quiet,
        error: None,
    };
    let result = py.detach(|| run_training(&opts, &mut progress));
    let interrupted = progress.error.take();
    let summary = result.map_err(value_error)?;
    if let Some(e) = interrupted {
        return Err(e);
    }
    if !quiet {
        py_print(py, summary.report().trim_end())?;
    }
    let d = PyDict::new(py);
    if let Some(m) = &summary.last {
        for (k, v) in lunar_cat::metrics::flatten(m) {
            d.set_item(&k, v)?;
        }
        // Counts as Python ints rather than the log's floats.
        d.set_item("iteration", m.iteration)?;
        d.set_item("total_env_steps", m.total_env_steps)?;
        d.set_item("episodes", m.episodes)?;
    }
    d.set_item("out", summary.out)?;
    d.set_item("policy", summary.policy)?;
    d.set_item("checkpoint", summary.checkpoint)?;
    d.set_item("seconds", summary.seconds)?;
    Ok(d)
}

/// Evaluates a policy file or checkpoint with the paper's protocol (SPEC §7):
/// `num_envs` episodes, one per env. `terrain` (flat, rough, craters, hills,
/// curriculum) and `gravity` (moon, mars, earth or m/s²) override the training
/// ones. Returns the JSON report as a dict; with `out`, also writes
/// `report.json`, `report.md` and the figures there. The GIL is released.
#[pyfunction]
#[pyo3(
    signature = (checkpoint, num_envs=4096, seed=None, terrain=None, gravity=None, out=None),
    text_signature = "(checkpoint, num_envs=4096, seed=0, terrain=None, gravity=None, out=None)"
)]
fn evaluate<'py>(
    py: Python<'py>,
    checkpoint: PathBuf,
    num_envs: i64,
    seed: Option<&Bound<'py, PyAny>>,
    terrain: Option<String>,
    gravity: Option<String>,
    out: Option<PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    if !checkpoint.exists() {
        return Err(missing_file("policy file", &checkpoint));
    }
    let opts = EvalOptions {
        checkpoint,
        num_envs: count_arg("num_envs", num_envs, 1)?,
        seed: seed.map(seed_arg).transpose()?.unwrap_or(0),
        terrain,
        gravity,
        action_noise: ActionNoise::Off,
    };
    let json = py
        .detach(|| -> Result<String, String> {
            let report = run_eval(&opts, &mut |_, _| {})?;
            if let Some(dir) = &out {
                report.write(dir)?;
            }
            serde_json::to_string(&report.to_json()).map_err(|e| e.to_string())
        })
        .map_err(value_error)?;
    py.import("json")?.call_method1("loads", (json,))
}

/// Writes to `out` the policy file or checkpoint `policy` averaged with its left-right
/// mirror image, ½ (π(o) + M_a π(M_o o)) under its task's mirror: a policy symmetric by
/// construction, as the `mirror-average` binary does. Written atomically; returns `out`.
#[pyfunction]
fn mirror_average(py: Python<'_>, policy: PathBuf, out: PathBuf) -> PyResult<PathBuf> {
    if !policy.exists() {
        return Err(missing_file("policy file", &policy));
    }
    let (input, output) = (policy.clone(), out.clone());
    py.detach(move || mirror_averaged(&input, &output))
        .map_err(value_error)?;
    Ok(out)
}

/// The independent stepping reference for the tests: builds
/// `EnvPool::new(config, N, seed)` and steps it with `actions[t]` for every t
/// in a plain Rust loop (no Python in between). `actions` is float32 (T, N, 18).
/// Returns `(obs0, obs, rewards, terminated, truncated, violations)` with shapes
/// (N, 261), (T, N, 261), (T, N), (T, N), (T, N), (T, N, 12).
#[pyfunction]
#[pyo3(signature = (actions, config=None, seed=None, preset=None))]
fn rust_rollout<'py>(
    py: Python<'py>,
    actions: &Bound<'py, PyAny>,
    config: Option<&Bound<'py, PyAny>>,
    seed: Option<&Bound<'py, PyAny>>,
    preset: Option<&str>,
) -> PyResult<Bound<'py, PyTuple>> {
    let config = task_config_arg(config, preset)?;
    let d = config.obs_dim();
    let seed = seed.map(seed_arg).transpose()?.unwrap_or(0);
    let (shape, actions) = f32_array(actions, "actions")?;
    let (t, n) = match shape.as_slice() {
        [t, n, a] if *a == ACTION_DIM && *n >= 1 => (*t, *n),
        _ => {
            return Err(value_error(format!(
                "actions must have shape (T, N, {ACTION_DIM}) with N >= 1, got {}",
                shape_text(&shape)
            )))
        }
    };
    let mut out = py
        .detach(move || -> Result<Vec<StepOut>, String> {
            let mut pool = EnvPool::new(config, n, seed)?;
            let mut outs = vec![StepOut::of(&pool)];
            for a in actions.chunks(n * ACTION_DIM) {
                pool.step(a)?;
                outs.push(StepOut::of(&pool));
            }
            Ok(outs)
        })
        .map_err(value_error)?;
    let first = out.remove(0);
    let cat = |f: &dyn Fn(&StepOut) -> &[f32]| -> Vec<f32> {
        out.iter().flat_map(|o| f(o).iter().copied()).collect()
    };
    let flags = |f: &dyn Fn(&StepOut) -> &[bool]| -> Vec<bool> {
        out.iter().flat_map(|o| f(o).iter().copied()).collect()
    };
    let items: [Bound<'py, PyAny>; 6] = [
        PyArray1::from_vec(py, first.obs)
            .reshape([n, d])?
            .into_any(),
        PyArray1::from_vec(py, cat(&|o| &o.obs))
            .reshape([t, n, d])?
            .into_any(),
        PyArray1::from_vec(py, cat(&|o| &o.rewards))
            .reshape([t, n])?
            .into_any(),
        PyArray1::from_vec(py, flags(&|o| &o.terminated))
            .reshape([t, n])?
            .into_any(),
        PyArray1::from_vec(py, flags(&|o| &o.truncated))
            .reshape([t, n])?
            .into_any(),
        PyArray1::from_vec(py, cat(&|o| &o.violations))
            .reshape([t, n, NUM_CONSTRAINTS])?
            .into_any(),
    ];
    PyTuple::new(py, items)
}

/// Names of the embedded train presets (for `train(preset=...)` and `VecEnv(preset=...)`).
#[pyfunction]
fn preset_names() -> PyResult<Vec<String>> {
    lunar_cat::presets::parse_presets(lunar_cat::presets::PRESETS_TOML)
        .map(|all| all.into_keys().collect())
        .map_err(value_error)
}

#[pymodule]
fn _lunar_cat(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<VecEnv>()?;
    m.add_class::<Policy>()?;
    m.add_function(wrap_pyfunction!(train, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(mirror_average, m)?)?;
    m.add_function(wrap_pyfunction!(rust_rollout, m)?)?;
    m.add_function(wrap_pyfunction!(preset_names, m)?)?;
    m.add("OBS_DIM", OBS_DIM)?;
    m.add("ACTION_DIM", ACTION_DIM)?;
    m.add("CONSTRAINT_NAMES", PyList::new(py, CONSTRAINT_NAMES)?)?;
    m.add("HARD_CONSTRAINTS", PyList::new(py, HARD)?)?;
    m.add("REWARD_TERMS", PyList::new(py, REWARD_TERMS)?)?;
    m.add("OBS_LAYOUT", obs_layout_dict(py, &OBS_LAYOUT)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seconds_keep_their_short_decimal_form() {
        assert_eq!(decimal_f64(0.02), 0.02);
        assert_eq!(decimal_f64(0.005), 0.005);
        let smoke = lunar_cat::presets::preset("smoke").expect("smoke").task;
        assert_eq!(policy_dt(&smoke), 0.02);
        assert_eq!(policy_dt(&TaskConfig::default()), 0.01);
    }

    #[test]
    fn shapes_print_like_numpy() {
        assert_eq!(shape_text(&[3]), "(3,)");
        assert_eq!(shape_text(&[16, 18]), "(16, 18)");
        assert_eq!(shape_text(&[]), "()");
    }
}
