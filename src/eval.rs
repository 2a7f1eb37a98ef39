//! The paper's evaluation protocol (SPEC §7) for a trained policy.
//!
//! N environments run one episode each (10 s unless the policy's task config
//! says otherwise) with the deterministic policy (its mean; `action_noise` samples
//! it, as a diagnostic), targets sampled as in
//! training, and domain randomisation and observation noise on. The EE errors
//! are read at the last policy step of each episode. The report gives the error
//! statistics, the time each constraint was violated, success rates and joint
//! power, with the paper's figures beside ours (`report.md`, `report.json`, PNGs).

use std::path::{Path, PathBuf};
use std::time::Instant;

use lunar_sim::config::{Gravity, NUM_LEG_JOINTS};
use lunar_sim::env::EnvPool;
use lunar_sim::task::constraint::{CONSTRAINT_NAMES, HARD, NUM_CONSTRAINTS, SPEC_CONSTRAINTS};
use lunar_sim::task::{EpisodeInfo, TaskConfig};
use lunar_sim::terrain::{TerrainConfig, TerrainPreset};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Serialize;

use crate::plots;
use crate::policy_file::load_lunar_policy;
use crate::write_atomic;

/// What to evaluate and how.
#[derive(Clone, Debug)]
pub struct EvalOptions {
    /// A policy file or checkpoint written by `train`.
    pub checkpoint: PathBuf,
    /// Number of episodes (one per environment; the paper uses 4096).
    pub num_envs: usize,
    /// Seed of the environments (targets, spawn, randomisation, noise).
    pub seed: u64,
    /// Terrain preset name (`flat`, `rough`, `craters`, `hills`, `curriculum`);
    /// `None` keeps the policy's training terrain.
    pub terrain: Option<String>,
    /// Gravity: `moon`, `mars`, `earth` or a magnitude in m/s²; `None` keeps the
    /// policy's training gravity.
    pub gravity: Option<String>,
    /// Which actions to sample from the policy's Gaussian, μ + σ·z as in training, instead
    /// of taking its mean. Not the paper's protocol: a diagnostic, to tell a change in what
    /// training optimises (the noisy policy) from one in the mean alone, and which part's
    /// noise costs what (TRAINING_LOG §33–34).
    pub action_noise: ActionNoise,
}

/// The actions that `eval` samples instead of taking the policy's mean.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ActionNoise {
    /// None: the paper's protocol.
    #[default]
    Off,
    /// All 18, as in training.
    All,
    /// The 12 leg actions only; the arm's take the mean.
    Legs,
    /// The 6 arm actions only; the legs' take the mean.
    Arm,
}

impl ActionNoise {
    /// Every choice, in the order the command line lists them.
    pub const CHOICES: [ActionNoise; 4] = [
        ActionNoise::Off,
        ActionNoise::All,
        ActionNoise::Legs,
        ActionNoise::Arm,
    ];

    /// Whether any action is sampled (every choice but `Off`, the paper's protocol).
    pub fn samples(self) -> bool {
        self != ActionNoise::Off
    }

    /// Its name on the command line and in `report.json`.
    pub fn name(self) -> &'static str {
        match self {
            ActionNoise::Off => "off",
            ActionNoise::All => "all",
            ActionNoise::Legs => "legs",
            ActionNoise::Arm => "arm",
        }
    }

    /// σ of each action for this choice: `sigma` where sampled, 0 where the mean is taken.
    /// Why zeros and not fewer draws: every action still draws its z, so a leg-only run's
    /// leg noise is the all-action run's, and the three reports pair.
    pub fn sigma_mask(self, sigma: &[f32]) -> Vec<f32> {
        sigma
            .iter()
            .enumerate()
            .map(|(j, &s)| {
                let leg = j < NUM_LEG_JOINTS;
                let on = match self {
                    ActionNoise::Off => false,
                    ActionNoise::All => true,
                    ActionNoise::Legs => leg,
                    ActionNoise::Arm => !leg,
                };
                if on {
                    s
                } else {
                    0.0
                }
            })
            .collect()
    }
}

impl std::str::FromStr for ActionNoise {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let wanted = s.to_ascii_lowercase();
        ActionNoise::CHOICES
            .into_iter()
            .find(|n| n.name() == wanted)
            .ok_or_else(|| format!("action noise `{wanted}`: expected off, all, legs or arm"))
    }
}

impl Default for EvalOptions {
    fn default() -> Self {
        Self {
            checkpoint: PathBuf::from("policy.safetensors"),
            num_envs: 4096,
            seed: 0,
            terrain: None,
            gravity: None,
            action_noise: ActionNoise::Off,
        }
    }
}

/// Parses a gravity preset name or a magnitude in m/s².
pub fn parse_gravity(s: &str) -> Result<Gravity, String> {
    match s.to_ascii_lowercase().as_str() {
        "moon" => Ok(Gravity::Moon),
        "mars" => Ok(Gravity::Mars),
        "earth" => Ok(Gravity::Earth),
        other => match other.parse::<f32>() {
            Ok(g) if g.is_finite() && g >= 0.0 => Ok(Gravity::Custom(g)),
            _ => Err(format!(
                "unknown gravity '{s}': use moon, mars, earth or a magnitude in m/s^2"
            )),
        },
    }
}

/// Replaces the terrain preset (keeping the terrain seed) and the gravity of `task`
/// where given, as the `--terrain` and `--gravity` options of `eval` and `play` do.
pub fn override_world(
    task: &mut TaskConfig,
    terrain: Option<&str>,
    gravity: Option<&str>,
) -> Result<(), String> {
    if let Some(name) = terrain {
        let preset: TerrainPreset = name.parse()?;
        task.world.terrain = TerrainConfig::preset(preset, task.world.terrain.seed);
    }
    if let Some(g) = gravity {
        task.world.gravity = parse_gravity(g)?;
    }
    Ok(())
}

/// The episodes in each bin of target distance: for each pair of neighbouring `edges`
/// (m, rising), its label ("0.3–0.6") and the indices of the `distances` in [lo, hi),
/// then "all" with every index. Why: the probes report errors by how far the target is,
/// where walking and reaching part ways.
pub fn distance_bins(distances: &[f32], edges: &[f32]) -> Vec<(String, Vec<usize>)> {
    let select = |lo: f32, hi: f32| -> Vec<usize> {
        (0..distances.len())
            .filter(|&i| distances[i] >= lo && distances[i] < hi)
            .collect()
    };
    let mut bins: Vec<(String, Vec<usize>)> = edges
        .windows(2)
        .map(|w| (format!("{:.1}–{:.1}", w[0], w[1]), select(w[0], w[1])))
        .collect();
    bins.push(("all".into(), (0..distances.len()).collect()));
    bins
}

/// A probe's table cell for the episodes `selected` of `infos`: their mean final position
/// error (cm) / orientation error (deg); the share that ended early (%).
pub fn error_cell(infos: &[EpisodeInfo], selected: &[usize], ended_decimals: usize) -> String {
    let n = selected.len().max(1) as f32;
    let mean =
        |f: &dyn Fn(&EpisodeInfo) -> f32| selected.iter().map(|&i| f(&infos[i])).sum::<f32>() / n;
    format!(
        "{:.1} / {:.1}; {:.*} %",
        100.0 * mean(&|e| e.final_position_error),
        mean(&|e| e.final_orientation_error).to_degrees(),
        ended_decimals,
        100.0 * mean(&|e| e.terminated as u8 as f32)
    )
}

/// One evaluated episode.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct EpisodeRecord {
    /// EE position error at the last step, m.
    pub position_error_m: f32,
    /// EE orientation error at the last step, degrees.
    pub orientation_error_deg: f32,
    /// Horizontal distance of the target from the spawn point, m.
    pub target_distance_m: f32,
    /// Direction of the target from the spawn point against the spawn heading, degrees
    /// (0 ahead, 90 to the left, ±180 behind).
    pub target_bearing_deg: f32,
    /// How far the base turned over the episode, degrees in [−180, 180]: the target
    /// orientation is set at the spawn heading, so a turn the arm does not make up shows
    /// in the orientation error.
    pub heading_change_deg: f32,
    /// Policy steps of the episode.
    pub length: usize,
    /// Ended by a hard constraint before the time limit.
    pub terminated: bool,
    /// Mean mechanical power of all joints over the episode, W.
    pub mean_joint_power_w: f32,
    /// Steps with each constraint violated, in `CONSTRAINT_NAMES` order.
    pub violation_steps: [u32; NUM_CONSTRAINTS],
}

impl From<&EpisodeInfo> for EpisodeRecord {
    fn from(e: &EpisodeInfo) -> Self {
        let steps = e.length.max(1) as f32;
        Self {
            position_error_m: e.final_position_error,
            orientation_error_deg: e.final_orientation_error.to_degrees(),
            target_distance_m: e.target_distance,
            target_bearing_deg: e.target_bearing.to_degrees(),
            heading_change_deg: e.final_heading_change.to_degrees(),
            length: e.length,
            terminated: e.terminated,
            mean_joint_power_w: (e.power_sums[0] + e.power_sums[1]) / steps,
            violation_steps: e.violation_steps,
        }
    }
}

/// Mean, median, 90th percentile and maximum of a sample.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Stats {
    /// Arithmetic mean.
    pub mean: f64,
    /// Median (linear interpolation).
    pub median: f64,
    /// 90th percentile (linear interpolation).
    pub p90: f64,
    /// Largest value.
    pub max: f64,
}

impl Stats {
    /// Statistics of `values` (all zero for an empty sample).
    pub fn of(values: &[f64]) -> Self {
        if values.is_empty() {
            return Stats {
                mean: 0.0,
                median: 0.0,
                p90: 0.0,
                max: 0.0,
            };
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        Stats {
            mean: v.iter().sum::<f64>() / v.len() as f64,
            median: quantile(&v, 0.5),
            p90: quantile(&v, 0.9),
            max: v[v.len() - 1],
        }
    }
}

/// The q-quantile of sorted values, interpolating linearly between ranks.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let pos = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

/// Time in violation of one constraint.
#[derive(Clone, Debug, Serialize)]
pub struct ViolationTime {
    /// Constraint name.
    pub name: String,
    /// Hard constraints end the episode.
    pub hard: bool,
    /// Violated steps over all episode steps, %.
    pub percent: f64,
    /// Episodes with at least one violated step, %.
    pub episodes_percent: f64,
}

/// The numbers of the report.
#[derive(Clone, Debug, Serialize)]
pub struct EvalSummary {
    /// Episodes evaluated.
    pub episodes: usize,
    /// Final EE position error, m.
    pub position_error_m: Stats,
    /// Final EE orientation error, degrees.
    pub orientation_error_deg: Stats,
    /// Episodes within 5 cm and 10°, %.
    pub success_5cm_10deg_percent: f64,
    /// Episodes within 2.5 cm and 5°, %.
    pub success_2p5cm_5deg_percent: f64,
    /// Episodes ended by a hard constraint, %.
    pub terminated_percent: f64,
    /// Mean joint power over all episode steps, W.
    pub mean_joint_power_w: f64,
    /// Mean episode length, s.
    pub mean_episode_length_s: f64,
    /// Per constraint, in `CONSTRAINT_NAMES` order.
    pub violation_time: Vec<ViolationTime>,
}

/// A finished evaluation: its set-up and every episode.
#[derive(Clone, Debug)]
pub struct EvalReport {
    /// The options it ran with.
    pub options: EvalOptions,
    /// The task it ran (the policy's, with the terrain and gravity overrides).
    pub task: TaskConfig,
    /// One record per environment.
    pub episodes: Vec<EpisodeRecord>,
    /// Wall-clock time of the rollout, s.
    pub wall_s: f64,
    /// Whether the policy ran averaged with its mirror image (`mirror-average`).
    pub mirror_averaged: bool,
}

/// The paper's figures (SPEC §7), printed beside ours.
pub const PAPER_POSITION_ERROR_M: f64 = 0.04;
/// The paper's mean orientation error, degrees.
pub const PAPER_ORIENTATION_ERROR_DEG: f64 = 8.1;
/// The paper's bound on soft-constraint violation time, %.
pub const PAPER_SOFT_VIOLATION_PERCENT: f64 = 0.08;

/// Runs the protocol. `progress(step, total)` is called after every policy step.
pub fn run_eval(
    opts: &EvalOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<EvalReport, String> {
    if opts.num_envs == 0 {
        return Err("num_envs must be at least 1".into());
    }
    let (mut policy, task) = load_lunar_policy(&opts.checkpoint, opts.num_envs)?;
    let mirror_averaged = policy.mirror().is_some();
    let sigma: Vec<f32> = policy
        .network()
        .0
        .log_std()
        .iter()
        .map(|l| l.exp())
        .collect();
    let sigma = opts.action_noise.sigma_mask(&sigma);
    // Its own stream, so that the envs' draws (targets, spawns, noise) stay those of the
    // deterministic evaluation with the same seed and the reports pair episode by episode.
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed ^ STOCHASTIC_ACTION_STREAM);
    let stochastic = opts.action_noise.samples();
    let mut act = |obs: &[f32]| {
        let mut actions = policy.act(obs).to_vec();
        if stochastic {
            add_action_noise(&mut actions, &sigma, &mut rng);
        }
        actions
    };
    rollout_report(opts, task, &mut act, mirror_averaged, progress)
}

/// The report's sentence on sampled actions, empty under the paper's protocol.
fn stochastic_note(noise: ActionNoise) -> String {
    let which = match noise {
        ActionNoise::Off => return String::new(),
        ActionNoise::All => "Actions",
        ActionNoise::Legs => "The leg actions (the arm's take the mean)",
        ActionNoise::Arm => "The arm actions (the legs' take the mean)",
    };
    format!(
        " **{which} sampled from the policy's Gaussian, as in training \
         (`--stochastic {}`): not the paper's protocol, which takes its mean.**",
        noise.name()
    )
}

/// Mixed into the seed of `--stochastic`'s action noise.
const STOCHASTIC_ACTION_STREAM: u64 = 0x5EED_AC71_0000_0001;

/// Adds σ_j·z, z ~ N(0, 1), to action j of every row of `actions` (`rows × σ.len()`).
pub fn add_action_noise(actions: &mut [f32], sigma: &[f32], rng: &mut impl Rng) {
    for row in actions.chunks_exact_mut(sigma.len()) {
        for (a, s) in row.iter_mut().zip(sigma) {
            let z: f32 = StandardNormal.sample(rng);
            *a += s * z;
        }
    }
}

/// Runs the protocol with any actor (`act`: `num_envs × obs_dim` observations in, actions
/// out) on `task`, the task of the policy behind it: the episodes are [`run_eval`]'s for the
/// same options, so that a probe's controller (an ensemble, say) pairs with eval's reports.
/// `opts.checkpoint` only labels the report.
pub fn run_eval_actor(
    opts: &EvalOptions,
    task: TaskConfig,
    act: &mut dyn FnMut(&[f32]) -> Vec<f32>,
    mirror_averaged: bool,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<EvalReport, String> {
    if opts.num_envs == 0 {
        return Err("num_envs must be at least 1".into());
    }
    if opts.action_noise.samples() {
        // The noise is run_eval's, drawn with the policy's σ; another actor brings its own.
        return Err("stochastic actions need a policy file (run_eval), not an actor".into());
    }
    rollout_report(opts, task, act, mirror_averaged, progress)
}

/// The episodes of `act` on `task` under `opts`, as a report.
fn rollout_report(
    opts: &EvalOptions,
    mut task: TaskConfig,
    act: &mut dyn FnMut(&[f32]) -> Vec<f32>,
    mirror_averaged: bool,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<EvalReport, String> {
    override_world(&mut task, opts.terrain.as_deref(), opts.gravity.as_deref())?;
    // The protocol samples the full target range, one target per episode, whatever
    // curriculum or resampling trained the policy.
    task.command.use_paper_protocol();
    task.validate()?;
    let started = Instant::now();
    let mut pool = EnvPool::new(task.clone(), opts.num_envs, opts.seed)?;
    let total = task.episode_steps();
    let episodes = pool.first_episodes(total + 1, act, |step| progress(step.min(total), total))?;
    Ok(EvalReport {
        options: opts.clone(),
        task,
        episodes: episodes.iter().map(EpisodeRecord::from).collect(),
        wall_s: started.elapsed().as_secs_f64(),
        mirror_averaged,
    })
}

impl EvalReport {
    /// The report's numbers.
    pub fn summary(&self) -> EvalSummary {
        let eps = &self.episodes;
        let n = eps.len().max(1) as f64;
        let pos: Vec<f64> = eps.iter().map(|e| e.position_error_m as f64).collect();
        let rot: Vec<f64> = eps.iter().map(|e| e.orientation_error_deg as f64).collect();
        let percent = |f: &dyn Fn(&EpisodeRecord) -> bool| {
            100.0 * eps.iter().filter(|e| f(e)).count() as f64 / n
        };
        let steps: f64 = eps.iter().map(|e| e.length as f64).sum::<f64>().max(1.0);
        let violation_time = (0..NUM_CONSTRAINTS)
            .map(|k| ViolationTime {
                name: CONSTRAINT_NAMES[k].to_string(),
                hard: HARD[k],
                percent: 100.0 * eps.iter().map(|e| e.violation_steps[k] as f64).sum::<f64>()
                    / steps,
                episodes_percent: percent(&|e| e.violation_steps[k] > 0),
            })
            .collect();
        let policy_dt = self.task.world.dt as f64 * self.task.decimation as f64;
        EvalSummary {
            episodes: eps.len(),
            position_error_m: Stats::of(&pos),
            orientation_error_deg: Stats::of(&rot),
            success_5cm_10deg_percent: percent(&|e| {
                e.position_error_m <= 0.05 && e.orientation_error_deg <= 10.0
            }),
            success_2p5cm_5deg_percent: percent(&|e| {
                e.position_error_m <= 0.025 && e.orientation_error_deg <= 5.0
            }),
            terminated_percent: percent(&|e| e.terminated),
            mean_joint_power_w: eps
                .iter()
                .map(|e| e.mean_joint_power_w as f64 * e.length as f64)
                .sum::<f64>()
                / steps,
            mean_episode_length_s: steps / n * policy_dt,
            violation_time,
        }
    }

    /// The report as JSON: set-up, summary and the per-episode records.
    pub fn to_json(&self) -> serde_json::Value {
        let t = &self.task;
        serde_json::json!({
            "checkpoint": self.options.checkpoint.display().to_string(),
            "mirror_averaged": self.mirror_averaged,
            "stochastic_actions": self.options.action_noise.samples(),
            "action_noise": self.options.action_noise.name(),
            "num_envs": self.options.num_envs,
            "seed": self.options.seed,
            "terrain": t.world.terrain.preset.name(),
            "gravity_m_s2": t.world.gravity.magnitude(),
            "policy_dt_s": t.policy_dt(),
            "episode_length_s": t.episode_length,
            "noise": t.noise.enabled,
            "randomization": t.randomization.enabled,
            "wall_s": self.wall_s,
            "summary": self.summary(),
            "paper": {
                "position_error_m": PAPER_POSITION_ERROR_M,
                "orientation_error_deg": PAPER_ORIENTATION_ERROR_DEG,
                "soft_violation_percent_max": PAPER_SOFT_VIOLATION_PERCENT,
                "hard_violation_percent": 0.0,
            },
            "episodes": self.episodes,
        })
    }

    /// The Markdown summary, the paper's figures beside ours.
    pub fn markdown(&self) -> String {
        let s = self.summary();
        let t = &self.task;
        let (p, r) = (&s.position_error_m, &s.orientation_error_deg);
        let mut md = String::new();
        md += "# Evaluation report\n\n";
        md += &format!(
            "Policy `{}`{}; {} episodes of {} s (seed {}) on the `{}` terrain at {} m/s²; \
             policy step {} s; observation noise {}, domain randomisation {}. \
             Errors are read at the last policy step of each episode. \
             The rollout took {:.0} s.{}\n\n",
            self.options.checkpoint.display(),
            if self.mirror_averaged {
                " (averaged with its mirror image)"
            } else {
                ""
            },
            s.episodes,
            t.episode_length,
            self.options.seed,
            t.world.terrain.preset.name(),
            t.world.gravity.magnitude(),
            t.policy_dt(),
            on_off(t.noise.enabled),
            on_off(t.randomization.enabled),
            self.wall_s,
            stochastic_note(self.options.action_noise),
        );
        md += "| | ours | paper |\n|---|---|---|\n";
        md += &format!(
            "| mean EE position error | {:.2} cm | {:.1} cm |\n",
            100.0 * p.mean,
            100.0 * PAPER_POSITION_ERROR_M
        );
        md += &format!(
            "| mean EE orientation error | {:.2}° | {:.1}° |\n",
            r.mean, PAPER_ORIENTATION_ERROR_DEG
        );
        // The paper's figures are of SPEC §5's constraints, which come first; ours after them.
        let spec = &s.violation_time[..SPEC_CONSTRAINTS];
        let soft_max = spec
            .iter()
            .filter(|v| !v.hard)
            .map(|v| v.percent)
            .fold(0.0, f64::max);
        let hard_max = spec
            .iter()
            .filter(|v| v.hard)
            .map(|v| v.percent)
            .fold(0.0, f64::max);
        md += &format!(
            "| worst soft constraint, time in violation | {soft_max:.3} % | ≤ {PAPER_SOFT_VIOLATION_PERCENT} % |\n"
        );
        md +=
            &format!("| worst hard constraint, time in violation | {hard_max:.3} % | 0.0 % |\n\n");
        md += "## Errors\n\n| | mean | median | p90 | max |\n|---|---|---|---|---|\n";
        md += &format!(
            "| position (cm) | {:.2} | {:.2} | {:.2} | {:.2} |\n",
            100.0 * p.mean,
            100.0 * p.median,
            100.0 * p.p90,
            100.0 * p.max
        );
        md += &format!(
            "| orientation (°) | {:.2} | {:.2} | {:.2} | {:.2} |\n\n",
            r.mean, r.median, r.p90, r.max
        );
        md += &format!(
            "- Success within 5 cm and 10°: {:.1} % of episodes; within 2.5 cm and 5°: {:.1} %.\n",
            s.success_5cm_10deg_percent, s.success_2p5cm_5deg_percent
        );
        md += &format!(
            "- Ended early by a hard constraint: {:.1} % of episodes; mean episode length {:.2} s.\n",
            s.terminated_percent, s.mean_episode_length_s
        );
        md += &format!(
            "- Mean joint power Σ|q̇·τ|: {:.1} W.\n\n",
            s.mean_joint_power_w
        );
        md += "## Constraints\n\n| constraint | kind | time in violation | episodes with a violation |\n|---|---|---|---|\n";
        for (k, v) in s.violation_time.iter().enumerate() {
            md += &format!(
                "| {} | {}{} | {:.3} % | {:.1} % |\n",
                v.name,
                if v.hard { "hard" } else { "soft" },
                if k >= SPEC_CONSTRAINTS {
                    " (ours, not SPEC's)"
                } else {
                    ""
                },
                v.percent,
                v.episodes_percent
            );
        }
        md += "\n## Figures\n\n";
        for (file, what) in FIGURES {
            md += &format!("![{what}]({file})\n\n");
        }
        md
    }

    /// Writes `report.md`, `report.json` and the figures into `dir` (created if
    /// needed). Each file is written to a temporary name and renamed.
    pub fn write(&self, dir: &Path) -> Result<(), String> {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        let json = serde_json::to_string_pretty(&self.to_json()).map_err(|e| e.to_string())?;
        write_atomic(&dir.join("report.json"), json.as_bytes())?;
        self.write_figures(dir, &self.summary())?;
        write_atomic(&dir.join("report.md"), self.markdown().as_bytes())
    }

    fn write_figures(&self, dir: &Path, s: &EvalSummary) -> Result<(), String> {
        let eps = &self.episodes;
        let pos_cm: Vec<f64> = eps
            .iter()
            .map(|e| 100.0 * e.position_error_m as f64)
            .collect();
        let rot: Vec<f64> = eps.iter().map(|e| e.orientation_error_deg as f64).collect();
        plots::histogram(
            &dir.join(FIGURES[0].0),
            "final EE position error",
            "position error (cm)",
            &pos_cm,
            Some(100.0 * PAPER_POSITION_ERROR_M),
        )?;
        plots::histogram(
            &dir.join(FIGURES[1].0),
            "final EE orientation error",
            "orientation error (deg)",
            &rot,
            Some(PAPER_ORIENTATION_ERROR_DEG),
        )?;
        let dist: Vec<f64> = eps.iter().map(|e| e.target_distance_m as f64).collect();
        plots::scatter(
            &dir.join(FIGURES[2].0),
            "position error against the target's distance from the start",
            "target distance from spawn (m)",
            "position error (cm)",
            &dist,
            &pos_cm,
        )?;
        let turn: Vec<f64> = eps
            .iter()
            .map(|e| e.heading_change_deg.abs() as f64)
            .collect();
        plots::scatter(
            &dir.join(FIGURES[4].0),
            "orientation error against how far the base turned",
            "|heading change| over the episode (deg)",
            "orientation error (deg)",
            &turn,
            &rot,
        )?;
        let bars: Vec<(String, f64, bool)> = s
            .violation_time
            .iter()
            .map(|v| (v.name.clone(), v.percent, v.hard))
            .collect();
        plots::bars(
            &dir.join(FIGURES[3].0),
            "time in violation per constraint (red: hard)",
            "% of episode time",
            &bars,
        )
    }
}

/// The report's figures: file name and what it shows.
pub const FIGURES: [(&str, &str); 5] = [
    ("position_error_hist.png", "position error histogram"),
    ("orientation_error_hist.png", "orientation error histogram"),
    (
        "error_vs_distance.png",
        "position error against target distance",
    ),
    ("violation_time.png", "time in violation per constraint"),
    (
        "orientation_vs_turn.png",
        "orientation error against the base's turn",
    ),
];

fn on_off(b: bool) -> &'static str {
    if b {
        "on"
    } else {
        "off"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_bins_split_by_target_distance_then_all() {
        let bins = distance_bins(&[0.1, 0.5, 0.35, 0.3, 0.7], &[0.0, 0.3, 0.6]);
        let want = [
            ("0.0–0.3", vec![0]),
            ("0.3–0.6", vec![1, 2, 3]),
            ("all", vec![0, 1, 2, 3, 4]),
        ];
        assert_eq!(bins.len(), want.len());
        for ((label, sel), (want_label, want_sel)) in bins.iter().zip(want) {
            assert_eq!((label.as_str(), sel), (want_label, &want_sel));
        }
    }

    #[test]
    fn error_cell_by_hand() {
        let episode = |position: f32, orientation: f32, terminated: bool| EpisodeInfo {
            final_position_error: position,
            final_orientation_error: orientation,
            terminated,
            ..EpisodeInfo::default()
        };
        let infos = [
            episode(0.02, 0.1, true),
            episode(9.0, 3.0, false),
            episode(0.04, 0.3, false),
        ];
        // Episodes 0 and 2: 3 cm, 0.2 rad = 11.46°, one of two ended.
        assert_eq!(error_cell(&infos, &[0, 2], 1), "3.0 / 11.5; 50.0 %");
        assert_eq!(error_cell(&infos, &[1], 0), "900.0 / 171.9; 0 %");
    }

    #[test]
    fn stats_by_hand() {
        let s = Stats::of(&[4.0, 1.0, 3.0, 2.0, 10.0]);
        assert_eq!(s.mean, 4.0);
        assert_eq!(s.median, 3.0);
        // sorted 1 2 3 4 10: p90 at rank 3.6 → 4 + 0.6·6.
        assert!((s.p90 - 7.6).abs() < 1e-12);
        assert_eq!(s.max, 10.0);
        assert_eq!(Stats::of(&[]).max, 0.0);
    }

    #[test]
    fn gravity_names() {
        assert_eq!(parse_gravity("Earth").unwrap(), Gravity::Earth);
        assert_eq!(parse_gravity("3.5").unwrap(), Gravity::Custom(3.5));
        assert!(parse_gravity("jupiter").unwrap_err().contains("moon"));
        assert!(parse_gravity("-1").is_err());
    }

    fn record(pos: f32, rot: f32, len: usize, viol: [u32; NUM_CONSTRAINTS]) -> EpisodeRecord {
        EpisodeRecord {
            position_error_m: pos,
            orientation_error_deg: rot,
            target_distance_m: 1.0,
            target_bearing_deg: 0.0,
            heading_change_deg: 0.0,
            length: len,
            terminated: viol[8] > 0,
            mean_joint_power_w: 10.0,
            violation_steps: viol,
        }
    }

    #[test]
    fn summary_by_hand() {
        let mut v = [0; NUM_CONSTRAINTS];
        v[0] = 30; // joint_position: 30 of the 400 steps below
        v[11] = 200; // calf_clearance, ours: half of them, left out of the paper's rows
        let mut hard = [0; NUM_CONSTRAINTS];
        hard[8] = 1; // min_height once, ending the episode
        let report = EvalReport {
            options: EvalOptions::default(),
            task: TaskConfig::default(),
            episodes: vec![
                record(0.02, 4.0, 250, v),
                record(0.04, 9.0, 100, [0; NUM_CONSTRAINTS]),
                record(0.30, 40.0, 50, hard),
            ],
            wall_s: 1.0,
            mirror_averaged: false,
        };
        let s = report.summary();
        assert_eq!(s.episodes, 3);
        assert!((s.position_error_m.mean - 0.12).abs() < 1e-7);
        assert!((s.success_5cm_10deg_percent - 200.0 / 3.0).abs() < 1e-9);
        assert!((s.success_2p5cm_5deg_percent - 100.0 / 3.0).abs() < 1e-9);
        assert!((s.terminated_percent - 100.0 / 3.0).abs() < 1e-9);
        assert!((s.violation_time[0].percent - 100.0 * 30.0 / 400.0).abs() < 1e-9);
        assert!((s.violation_time[8].percent - 100.0 / 400.0).abs() < 1e-9);
        assert!(s.violation_time[8].hard && !s.violation_time[0].hard);
        assert!((s.mean_joint_power_w - 10.0).abs() < 1e-6);
        // 400 steps over 3 episodes at 10 ms per step.
        assert!((s.mean_episode_length_s - 400.0 / 3.0 * 0.01).abs() < 1e-6);
        let md = report.markdown();
        assert!(md.contains("| mean EE position error | 12.00 cm | 4.0 cm |"));
        assert!(md.contains("| min_height | hard | 0.250 % | 33.3 % |"));
        assert!(md.contains("| worst soft constraint, time in violation | 7.500 % |"));
        assert!(md.contains("| calf_clearance | soft (ours, not SPEC's) | 50.000 % | 33.3 % |"));
        assert!(!md.contains("mirror image") && report.to_json()["mirror_averaged"] == false);
        let mirrored = EvalReport {
            mirror_averaged: true,
            ..report
        };
        assert!(mirrored
            .markdown()
            .contains("`policy.safetensors` (averaged with its mirror image);"));
        assert_eq!(mirrored.to_json()["mirror_averaged"], true);
    }
}
