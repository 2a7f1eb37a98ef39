//! Training as a library call: resolve a preset, create or resume a run folder,
//! train with CaT-PPO and write the policy. The `train` binary (progress bar,
//! command line) and the Python package (`lunar_cat.train`) are thin callers.
//!
//! A run folder holds `checkpoint.safetensors` (exact resume; atomic, every
//! `checkpoint_every` iterations and at the end), `policy.safetensors`
//! (deployable), `metrics.csv`, `metrics-<first iteration>.mcap` (Foxglove) and
//! `run.toml` (the resolved configuration).

use std::path::PathBuf;
use std::time::Instant;

use cat_rl::runner::{IterationMetrics, Runner};

use crate::lunar_env::LunarVecEnv;
use crate::metrics::{flatten, MetricsLog};
use crate::policy_file::policy_metadata;
use crate::presets::{parse_presets, preset, Preset};

/// What to train: a preset and the overrides the command line offers.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainOptions {
    /// Preset name: an embedded one (cpu, paper, smoke) or one of `config`.
    pub preset: String,
    /// A TOML presets file to read the preset from instead of the embedded ones.
    pub config: Option<PathBuf>,
    /// Override the number of iterations (the total, counting resumed ones).
    pub iterations: Option<usize>,
    /// Override the number of environments.
    pub envs: Option<usize>,
    /// Override the seed.
    pub seed: Option<u64>,
    /// Output folder (default `runs/<preset>-seed<seed>`, relative to the working directory).
    pub out: Option<PathBuf>,
    /// Continue from `<out>/checkpoint.safetensors`.
    pub resume: bool,
}

impl Default for TrainOptions {
    /// The `cpu` preset, no overrides, a fresh run.
    fn default() -> Self {
        Self {
            preset: "cpu".into(),
            config: None,
            iterations: None,
            envs: None,
            seed: None,
            out: None,
            resume: false,
        }
    }
}

/// The run about to start, as the caller's progress display needs it.
#[derive(Clone, Debug)]
pub struct TrainPlan {
    /// The resolved preset (overrides applied).
    pub preset: Preset,
    /// The run folder.
    pub out: PathBuf,
    /// First iteration to run (0, or the checkpoint's count on resume).
    pub start_iteration: usize,
    /// Iteration count at which training stops.
    pub total_iterations: usize,
}

/// How a finished run went.
#[derive(Clone, Debug)]
pub struct TrainSummary {
    /// The run folder.
    pub out: PathBuf,
    /// The deployable policy written at the end.
    pub policy: PathBuf,
    /// The exact-resume checkpoint.
    pub checkpoint: PathBuf,
    /// Metrics of the last iteration run (None if the callback stopped before any).
    pub last: Option<IterationMetrics>,
    /// Wall-clock time of the training loop, s.
    pub seconds: f64,
}

/// Receives the run's progress. `iteration` returning `false` stops training
/// early; the checkpoint and policy are still written.
pub trait TrainProgress {
    /// Called once the run folder, env pool and metrics log are ready.
    fn start(&mut self, _plan: &TrainPlan) -> Result<(), String> {
        Ok(())
    }
    /// Called after every iteration (after its metrics were logged).
    fn iteration(&mut self, m: &IterationMetrics) -> bool;
}

/// The preset named by `opts`, with its overrides applied, validated.
pub fn load_preset(opts: &TrainOptions) -> Result<Preset, String> {
    let mut p = match &opts.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            let mut all = parse_presets(&text)?;
            all.remove(&opts.preset)
                .ok_or_else(|| format!("{} has no preset '{}'", path.display(), opts.preset))?
        }
        None => preset(&opts.preset)?,
    };
    if let Some(n) = opts.iterations {
        p.train.max_iterations = n;
    }
    if let Some(n) = opts.envs {
        p.num_envs = n;
    }
    if let Some(s) = opts.seed {
        p.train.seed = s;
    }
    p.task.validate()?;
    Ok(p)
}

/// Trains the run described by `opts`, reporting to `progress`. Errors are
/// messages for the user (bad preset, existing run without `resume`, file
/// problems, a non-finite value during training).
pub fn run_training(
    opts: &TrainOptions,
    progress: &mut dyn TrainProgress,
) -> Result<TrainSummary, String> {
    let mut p = load_preset(opts)?;
    let out = opts
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("runs/{}-seed{}", opts.preset, p.train.seed)));
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let checkpoint = out.join("checkpoint.safetensors");
    if !opts.resume && checkpoint.exists() {
        return Err(format!(
            "{} already holds a run; pass --resume to continue it, or choose another --out",
            out.display()
        ));
    }
    if opts.resume && !checkpoint.exists() {
        return Err(format!(
            "--resume: no checkpoint at {}",
            checkpoint.display()
        ));
    }
    p.train.checkpoint_path = Some(checkpoint.clone());
    crate::write_atomic(
        &out.join("run.toml"),
        toml::to_string(&p).map_err(|e| e.to_string())?.as_bytes(),
    )?;

    let env = LunarVecEnv::new(p.task.clone(), p.num_envs, p.train.seed)?;
    let mut runner = Runner::new(env, p.train.clone()).map_err(|e| e.to_string())?;
    for (key, value) in policy_metadata(&p.task)? {
        runner.set_file_metadata(key, value);
    }
    if opts.resume {
        runner
            .load_checkpoint(&checkpoint)
            .map_err(|e| e.to_string())?;
    }
    let start_iteration = runner.iteration();
    let total = p.train.max_iterations;
    if start_iteration >= total {
        return Err(format!(
            "the run already has {start_iteration} of {total} iterations; raise --iterations"
        ));
    }
    let mut log = MetricsLog::open(
        &out.join("metrics.csv"),
        &out.join(format!("metrics-{start_iteration}.mcap")),
        start_iteration,
    )?;
    progress.start(&TrainPlan {
        preset: p.clone(),
        out: out.clone(),
        start_iteration,
        total_iterations: total,
    })?;
    let started = Instant::now();
    let mut last: Option<IterationMetrics> = None;
    let mut log_error = None;
    let result = runner.train(total - start_iteration, |m| {
        if let Err(e) = log.write(&flatten(m)) {
            log_error = Some(e);
            return false;
        }
        last = Some(m.clone());
        progress.iteration(m)
    });
    log.finish()?;
    if let Some(e) = log_error {
        return Err(format!("metrics log: {e}"));
    }
    result.map_err(|e| e.to_string())?;
    let policy = out.join("policy.safetensors");
    runner.save_policy(&policy).map_err(|e| e.to_string())?;
    Ok(TrainSummary {
        out,
        policy,
        checkpoint,
        last,
        seconds: started.elapsed().as_secs_f64(),
    })
}

impl TrainSummary {
    /// The closing report the `train` binary prints: duration, folder, the last
    /// iteration's headline numbers, env statistics and constraint rates.
    pub fn report(&self) -> String {
        let mut s = format!(
            "done in {:.1} min; files in {}\n",
            self.seconds / 60.0,
            self.out.display()
        );
        if let Some(m) = &self.last {
            s += &format!(
                "  iteration {}: {} env steps, mean reward {:.3}, episode return {}, action std {:.3}\n",
                m.iteration,
                m.total_env_steps,
                m.mean_reward,
                m.mean_episode_return
                    .map_or("-".into(), |v| format!("{v:.1}")),
                m.action_std
            );
            for (k, v) in &m.env_info {
                s += &format!("  {k}: {v:.4}\n");
            }
            for c in &m.constraints {
                s += &format!(
                    "  {:16} violation rate {:.4}  mean p {:.4}\n",
                    c.name, c.violation_rate, c.mean_p
                );
            }
        }
        s
    }
}

/// The one-line progress message of an iteration: throughput, reward, the
/// final EE position error of the episodes that ended, action std.
pub fn iteration_message(m: &IterationMetrics) -> String {
    let info = |k: &str| m.env_info.iter().find(|(n, _)| n == k).map(|(_, v)| *v);
    format!(
        "{:.0} samples/s  reward {:.3}  EE err {}  std {:.2}",
        m.timing.samples_per_s,
        m.mean_reward,
        info("final_position_error_m").map_or("-".into(), |v| format!("{:.3} m", v)),
        m.action_std
    )
}

/// The line announcing a run (printed before the first iteration).
pub fn plan_message(opts: &TrainOptions, plan: &TrainPlan) -> String {
    format!(
        "training '{}' on {} envs ({} steps each per iteration), iterations {}..{}, into {}",
        opts.preset,
        plan.preset.num_envs,
        plan.preset.train.num_steps_per_env,
        plan.start_iteration,
        plan.total_iterations,
        plan.out.display()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_apply_to_the_embedded_preset() {
        let opts = TrainOptions {
            preset: "smoke".into(),
            iterations: Some(7),
            envs: Some(5),
            seed: Some(42),
            ..TrainOptions::default()
        };
        let p = load_preset(&opts).expect("smoke preset");
        assert_eq!(p.train.max_iterations, 7);
        assert_eq!(p.num_envs, 5);
        assert_eq!(p.train.seed, 42);
        let err = load_preset(&TrainOptions {
            preset: "moonwalk".into(),
            ..TrainOptions::default()
        })
        .expect_err("unknown preset");
        assert!(err.contains("unknown preset 'moonwalk'"), "{err}");
    }
}
