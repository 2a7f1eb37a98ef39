//! The training loop (rsl_rl's `OnPolicyRunner`): rollout → returns → PPO update, per
//! iteration, generic over any [`VecEnv`]; deterministic seeding, metrics, checkpoints with
//! exact resume, and a NaN guard.

use crate::cat::{CatConfig, ConstraintManager, ConstraintStats};
use crate::env::{SignedPermutation, VecEnv};
use crate::ppo::{Ppo, PpoConfig};
use crate::storage::RolloutStorage;
use policy::io::{policy_from_safetensors, policy_to_safetensors, FileError, SafeTensors, Tensor};
use policy::{
    average_with_mirror, gaussian_log_prob_except, ActorCritic, ActorCriticConfig,
    ActorCriticWorkspace, PolicyMirror, RunningNorm,
};
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Everything the runner needs; the defaults are the paper's (SPEC §6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    /// Seed of the ChaCha8 stream that initialises the networks, samples actions and shuffles
    /// minibatches, and of the env reset.
    pub seed: u64,
    /// Policy steps per env per iteration (T).
    pub num_steps_per_env: usize,
    /// Planned iterations; sets the CaT curriculum's time axis.
    pub max_iterations: usize,
    /// Actor hidden widths.
    pub actor_hidden: Vec<usize>,
    /// Critic hidden widths.
    pub critic_hidden: Vec<usize>,
    /// Initial action std σ₀.
    pub init_std: f64,
    /// Upper bounds on the action std σ: empty for none, one value for every action, or one
    /// per action. Applied before each rollout and after each update, so that a resumed run
    /// takes a new bound at once. Why: a penalty run's arm noise alone breaks the arm's
    /// torque limit (σ 0.8 × 0.5 rad × kp 20 ≫ 1.2 N·m), whatever its mean does. Bounding it
    /// did not clean the arm on its own, as the mean chatters too (models/TRAINING_LOG.md,
    /// section 15).
    pub max_std: Vec<f64>,
    /// Where `max_std` goes over `max_std_ramp`: empty for no schedule, or as many values as
    /// `max_std`. The bound moves geometrically (by the same factor each iteration) from
    /// `max_std` at the ramp's first iteration to these at its last, and stays there. Why: a
    /// policy is evaluated by its mean, and PPO optimises the noisy policy; with the legs' σ at
    /// 0.26–0.40 the noisy policy ended three times as many episodes as its mean, and a bound
    /// lowered at once jolts the update. Measured: the legs' σ brought from there to 0.2 over
    /// 100 iterations took the noisy policy to within 2 cm of its mean, and the mean did not
    /// move beyond what the unchanged run did (models/TRAINING_LOG.md, sections 33–34).
    pub max_std_final: Vec<f64>,
    /// The iterations `[first, last]` over which the bound goes from `max_std` to
    /// `max_std_final` (absolute, so a resumed run keeps its schedule).
    pub max_std_ramp: [usize; 2],
    /// Factor on the reward that PPO sees (after CaT's penalties and 1 − δ), 1 by default.
    /// Why: Isaac Lab multiplies every reward by the policy step (0.02 s at decimation 4),
    /// and rsl_rl's defaults assume returns of that size: the value clip (±`clip_param`) is
    /// absolute, and the critic shares the learning rate that the actor's KL sets. The
    /// advantages are normalised per batch, so the actor's gradient does not depend on it;
    /// the logged rewards and returns stay unscaled. Measured at 0.02: the critic fits
    /// better, the reach is no faster (models/TRAINING_LOG.md, section 16).
    pub reward_scale: f64,
    /// Normalise observations with running statistics.
    pub obs_normalization: bool,
    /// Clip of the normalised observations.
    pub obs_clip: f32,
    /// PPO hyper-parameters.
    pub ppo: PpoConfig,
    /// CaT settings.
    pub cat: CatConfig,
    /// Whether the env's episodes start staggered ([`VecEnv::stagger_episodes`]) whenever the
    /// runner resets the env: at the start, and on a resume that cannot restore the env's
    /// state. Off by default, so that the committed runs reproduce. Why: the envs reset
    /// together end their episodes together, and go on in waves for hundreds of iterations;
    /// meanwhile each update sees one part of the episode (the walk, or the stand at the
    /// target). Measured on the lunar task: 123 of 128 episodes ended in one iteration five
    /// iterations into a resume (models/TRAINING_LOG.md, section 40). The cut first
    /// episodes count in the runner's episode return and length.
    pub stagger_episodes: bool,
    /// Write a checkpoint every this many iterations in [`Runner::train`] (0 = only at the end).
    pub checkpoint_every: usize,
    /// Where [`Runner::train`] writes its checkpoint (`None` = never).
    pub checkpoint_path: Option<PathBuf>,
}

impl TrainConfig {
    /// The bound on σ of `max_std`'s entry `k` at iteration `iteration`, with the schedule
    /// (`max_std_final`, `max_std_ramp`) applied: `max_std[k]` up to the ramp's first
    /// iteration, `max_std_final[k]` from its last, and geometric in between. Panics if
    /// `k` is not an entry of `max_std`.
    pub fn std_bound(&self, k: usize, iteration: usize) -> f64 {
        let from = self.max_std[k];
        let Some(&to) = self.max_std_final.get(k) else {
            return from;
        };
        let [first, last] = self.max_std_ramp;
        let t = if last > first {
            (iteration.saturating_sub(first) as f64 / (last - first) as f64).min(1.0)
        } else if iteration >= last {
            1.0
        } else {
            0.0
        };
        (from.ln() * (1.0 - t) + to.ln() * t).exp()
    }
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            seed: 1,
            num_steps_per_env: 24,
            max_iterations: 10_000,
            actor_hidden: vec![512, 256, 128],
            critic_hidden: vec![512, 256, 128],
            init_std: 1.0,
            max_std: Vec::new(),
            max_std_final: Vec::new(),
            max_std_ramp: [0, 0],
            reward_scale: 1.0,
            obs_normalization: true,
            obs_clip: 5.0,
            ppo: PpoConfig::default(),
            cat: CatConfig::default(),
            stagger_episodes: false,
            checkpoint_every: 100,
            checkpoint_path: None,
        }
    }
}

/// Wall-clock split of one iteration (excluded from determinism comparisons).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Time in `VecEnv::step` (physics), s.
    pub env_s: f64,
    /// Time in normalisation, networks and sampling during the rollout, s.
    pub policy_s: f64,
    /// Time in returns + PPO update, s.
    pub update_s: f64,
    /// Env transitions per second of the whole iteration.
    pub samples_per_s: f64,
}

/// What one iteration did.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct IterationMetrics {
    /// Index of the iteration just finished (0-based).
    pub iteration: usize,
    /// Env transitions collected since the start of training.
    pub total_env_steps: u64,
    /// Learning rate after the update.
    pub learning_rate: f64,
    /// Mean action std σ after the update.
    pub action_std: f64,
    /// Mean clipped surrogate loss.
    pub surrogate_loss: f64,
    /// Mean value loss.
    pub value_loss: f64,
    /// Mean policy entropy.
    pub entropy: f64,
    /// Mean approximate KL per minibatch.
    pub kl: f64,
    /// Mean fraction of clipped ratios.
    pub clip_fraction: f64,
    /// Mean weighted symmetry loss (0 without it, [`PpoConfig::symmetry_coef`]).
    #[serde(default)]
    pub symmetry_loss: f64,
    /// Mean gradient norm before clipping.
    pub grad_norm: f64,
    /// Mean raw env reward per step.
    pub mean_reward: f64,
    /// Mean reward after CaT scaling (what PPO optimises, before time-out bootstrap).
    pub mean_cat_reward: f64,
    /// Mean δ per step.
    pub mean_delta: f64,
    /// Episodes that ended during the rollout.
    pub episodes: usize,
    /// Mean undiscounted raw return of those episodes.
    pub mean_episode_return: Option<f64>,
    /// Mean length (policy steps) of those episodes.
    pub mean_episode_length: Option<f64>,
    /// Per-constraint violation rate, mean p, c_max and curriculum p_max.
    pub constraints: Vec<ConstraintStats>,
    /// Env-specific episode statistics ([`VecEnv::episode_info`]).
    pub env_info: Vec<(String, f64)>,
    /// Timing split.
    pub timing: Timing,
}

/// Why training stopped or a checkpoint could not be used.
#[derive(Debug)]
pub enum RunnerError {
    /// Inconsistent configuration or env.
    Config(String),
    /// NaN/∞ in losses, gradients, parameters or rewards; training stopped before applying it.
    NonFinite {
        /// Iteration during which it happened.
        iteration: usize,
        /// What was non-finite.
        what: String,
    },
    /// Checkpoint file problem.
    File(FileError),
    /// Valid checkpoint that does not fit this run (other network, env or config).
    Mismatch(String),
}

impl fmt::Display for RunnerError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RunnerError::Config(s) => write!(f, "bad training config: {s}"),
            RunnerError::NonFinite { iteration, what } => write!(
                f,
                "non-finite value at iteration {iteration} ({what}); stopped, the last checkpoint is kept"
            ),
            RunnerError::File(e) => write!(f, "checkpoint: {e}"),
            RunnerError::Mismatch(s) => write!(f, "checkpoint does not match this run: {s}"),
        }
    }
}

impl std::error::Error for RunnerError {}

impl From<FileError> for RunnerError {
    fn from(e: FileError) -> Self {
        RunnerError::File(e)
    }
}

/// Value of the `checkpoint_format` metadata key.
pub const CHECKPOINT_FORMAT: &str = "lunar_cat.checkpoint";
/// Version of the checkpoint extension of the policy file.
pub const CHECKPOINT_VERSION: u32 = 1;

/// CaT-PPO trainer over an env pool.
pub struct Runner<E: VecEnv> {
    /// The env pool.
    pub env: E,
    cfg: TrainConfig,
    /// Actor-critic being trained.
    pub ac: ActorCritic<f32>,
    /// Observation normaliser.
    pub norm: RunningNorm,
    /// PPO state (Adam, learning rate).
    pub ppo: Ppo,
    /// CaT manager.
    pub cat: ConstraintManager,
    storage: RolloutStorage,
    rng: ChaCha8Rng,
    iteration: usize,
    total_env_steps: u64,
    ws: ActorCriticWorkspace<f32>,
    obs_n: Vec<f32>,
    /// With the symmetry loss or the mirror-averaged actor: M_o, and a buffer for the
    /// mirrored raw observations.
    obs_mirror: Option<(SignedPermutation, Vec<f32>)>,
    /// With the mirror-averaged actor: the maps it acts with, stored in every file written.
    actor_mirror: Option<PolicyMirror>,
    actions: Vec<f32>,
    delta: Vec<f32>,
    ep_return: Vec<f64>,
    ep_len: Vec<f64>,
    file_metadata: BTreeMap<String, String>,
}

/// Staggers the env's episodes ([`TrainConfig::stagger_episodes`]) with a seed drawn from
/// the runner's stream; an env that cannot is a config error.
fn stagger<E: VecEnv>(env: &mut E, rng: &mut ChaCha8Rng) -> Result<(), RunnerError> {
    env.stagger_episodes(rng.next_u64())
        .map_err(|e| RunnerError::Config(format!("stagger_episodes: {e}")))
}

impl<E: VecEnv> Runner<E> {
    /// Builds networks and buffers for `env`, seeds everything from `cfg.seed` and resets the env.
    pub fn new(mut env: E, cfg: TrainConfig) -> Result<Self, RunnerError> {
        let (n, d, a) = (env.num_envs(), env.obs_dim(), env.action_dim());
        let bad = |s: String| Err(RunnerError::Config(s));
        if n == 0 || d == 0 || a == 0 {
            return bad(format!(
                "env has num_envs {n}, obs_dim {d}, action_dim {a}; all must be > 0"
            ));
        }
        if cfg.num_steps_per_env == 0 || cfg.max_iterations == 0 {
            return bad("num_steps_per_env and max_iterations must be > 0".into());
        }
        let b = n * cfg.num_steps_per_env;
        let nmb = cfg.ppo.num_mini_batches;
        if nmb == 0 || !b.is_multiple_of(nmb) || b / nmb < 2 {
            return bad(format!(
                "{b} transitions per iteration cannot be split into {nmb} equal minibatches"
            ));
        }
        if cfg.ppo.num_learning_epochs == 0 {
            return bad("num_learning_epochs must be > 0".into());
        }
        let positive = |x: f64| x > 0.0; // false for NaN too
        if !positive(cfg.init_std)
            || !positive(cfg.ppo.learning_rate)
            || !positive(cfg.obs_clip as f64)
        {
            return bad("init_std, learning_rate and obs_clip must be > 0".into());
        }
        if !(cfg.max_std.len() <= 1 || cfg.max_std.len() == a) {
            return bad(format!(
                "max_std has {} values; give none, one, or one per action ({a})",
                cfg.max_std.len()
            ));
        }
        if !cfg.max_std.iter().all(|&m| positive(m)) {
            return bad("max_std values must be > 0".into());
        }
        if let Some(&d) = cfg.ppo.frozen_actions.iter().find(|&&d| d >= a) {
            return bad(format!(
                "ppo.frozen_actions lists action {d}; the env has {a} (0 to {})",
                a - 1
            ));
        }
        if !cfg.max_std_final.is_empty() {
            if cfg.max_std_final.len() != cfg.max_std.len() {
                return bad(format!(
                    "max_std_final has {} values and max_std {}: give as many",
                    cfg.max_std_final.len(),
                    cfg.max_std.len()
                ));
            }
            if !cfg.max_std_final.iter().all(|&m| positive(m)) {
                return bad("max_std_final values must be > 0".into());
            }
            let [first, last] = cfg.max_std_ramp;
            if first >= last {
                return bad(format!(
                    "max_std_ramp [{first}, {last}]: the first iteration must come before the last"
                ));
            }
        }
        if !positive(cfg.reward_scale) || !cfg.reward_scale.is_finite() {
            return bad(format!(
                "reward_scale {} must be finite and > 0",
                cfg.reward_scale
            ));
        }
        if !(0.0..=1.0).contains(&cfg.ppo.gamma) || !(0.0..=1.0).contains(&cfg.ppo.lam) {
            return bad("gamma and lam must be in [0, 1]".into());
        }
        if !(0.0..1.0).contains(&cfg.cat.tau) {
            return bad(format!("cat.tau {} must be in [0, 1)", cfg.cat.tau));
        }
        for s in env.constraints() {
            if !(0.0..=1.0).contains(&s.p_min) || !(0.0..=1.0).contains(&s.p_max) {
                return bad(format!(
                    "constraint {}: p_min/p_max must be in [0, 1]",
                    s.name
                ));
            }
        }
        cfg.cat
            .validate(env.constraints())
            .map_err(RunnerError::Config)?;
        let specs = cfg.cat.apply_p_max(env.constraints().to_vec());
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        let net = ActorCriticConfig {
            obs_dim: d,
            action_dim: a,
            actor_hidden: cfg.actor_hidden.clone(),
            critic_hidden: cfg.critic_hidden.clone(),
            init_std: cfg.init_std,
        };
        if net.actor_hidden.contains(&0) || net.critic_hidden.contains(&0) {
            return bad("hidden widths must be > 0".into());
        }
        let ac = ActorCritic::<f32>::new(net, &mut rng);
        let env_seed = rng.next_u64();
        env.reset(env_seed);
        if cfg.stagger_episodes {
            stagger(&mut env, &mut rng)?;
        }
        let mut ppo = Ppo::new(cfg.ppo.clone(), &ac, b);
        let mut storage = RolloutStorage::new(cfg.num_steps_per_env, n, d, a);
        let symmetry = cfg.ppo.symmetry_coef;
        if !(symmetry.is_finite() && symmetry >= 0.0) {
            return bad(format!("symmetry_coef {symmetry} must be finite and ≥ 0"));
        }
        let averaged = cfg.ppo.mirror_averaged_actor;
        let (obs_mirror, actor_mirror) = if symmetry > 0.0 || averaged {
            let what = if averaged {
                "mirror_averaged_actor"
            } else {
                "symmetry_coef > 0"
            };
            let Some(mirror) = env.mirror() else {
                return bad(format!("{what} needs an env with a mirror"));
            };
            let maps = PolicyMirror {
                observation: mirror.observation,
                action: mirror.action,
            };
            maps.validate(d, a).map_err(RunnerError::Config)?;
            ppo.set_action_mirror(maps.action.clone());
            storage.obs_mirrored = vec![0.0; b * d];
            let buffer = (maps.observation.clone(), vec![0.0; n * d]);
            (Some(buffer), averaged.then_some(maps))
        } else {
            (None, None)
        };
        let mut cat = ConstraintManager::new(specs, cfg.cat.clone());
        cat.set_progress(0, cfg.max_iterations);
        Ok(Runner {
            ws: ac.workspace(n),
            storage,
            norm: RunningNorm::new(d, cfg.obs_clip, 1e-2),
            obs_n: vec![0.0; n * d],
            obs_mirror,
            actor_mirror,
            actions: vec![0.0; n * a],
            delta: vec![0.0; n],
            ep_return: vec![0.0; n],
            ep_len: vec![0.0; n],
            file_metadata: BTreeMap::new(),
            iteration: 0,
            total_env_steps: 0,
            env,
            ac,
            ppo,
            cat,
            rng,
            cfg,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &TrainConfig {
        &self.cfg
    }
    /// Iterations completed so far (the next iteration's index).
    pub fn iteration(&self) -> usize {
        self.iteration
    }
    /// The last rollout (for inspection and tests).
    pub fn storage(&self) -> &RolloutStorage {
        &self.storage
    }

    /// Clamps the log-std to ln of the bound at this iteration (per action, or one for all).
    fn bound_std(&mut self) {
        let bounds = &self.cfg.max_std;
        if bounds.is_empty() {
            return;
        }
        let start = self.ac.log_std_offset();
        let a = self.env.action_dim();
        for (d, l) in self.ac.params[start..start + a].iter_mut().enumerate() {
            let cap = self.cfg.std_bound(d.min(bounds.len() - 1), self.iteration);
            *l = l.min(cap.ln() as f32);
        }
    }

    fn normalize_obs(&mut self, update: bool) {
        let obs = self.env.observations();
        if self.cfg.obs_normalization {
            if update {
                self.norm.update(obs);
            }
            self.norm.normalize(obs, &mut self.obs_n);
        } else {
            self.obs_n.copy_from_slice(obs);
        }
    }

    /// The mirror images of the current observations, normalised with the statistics the
    /// observations were (the normaliser is not updated with them), into the rollout's
    /// rows `rows` (symmetry loss or mirror-averaged actor only).
    fn store_mirrored_obs(&mut self, rows: std::ops::Range<usize>) {
        let Some((mirror, raw)) = &mut self.obs_mirror else {
            return;
        };
        let d = self.env.obs_dim();
        for (m, o) in raw.chunks_mut(d).zip(self.env.observations().chunks(d)) {
            mirror.apply(o, m);
        }
        let out = &mut self.storage.obs_mirrored[rows.start * d..rows.end * d];
        if self.cfg.obs_normalization {
            self.norm.normalize(raw, out);
        } else {
            out.copy_from_slice(raw);
        }
    }

    /// Runs one iteration: `num_steps_per_env` env steps, returns, PPO update.
    pub fn step_iteration(&mut self) -> Result<IterationMetrics, RunnerError> {
        let it = self.iteration;
        let nonfinite = |what: String| RunnerError::NonFinite {
            iteration: it,
            what,
        };
        let t_start = Instant::now();
        let (n, d, a) = (
            self.env.num_envs(),
            self.env.obs_dim(),
            self.env.action_dim(),
        );
        let k = self.cat.specs().len();
        let gamma = self.cfg.ppo.gamma as f32;
        let reward_scale = self.cfg.reward_scale as f32;
        self.cat.set_progress(it, self.cfg.max_iterations);
        self.bound_std();
        self.storage.log_std.copy_from_slice(self.ac.log_std());
        let sigma: Vec<f32> = self.ac.log_std().iter().map(|l| l.exp()).collect();
        let (mut env_s, mut policy_s) = (0.0, 0.0);
        let (mut rew_sum, mut cat_rew_sum, mut delta_sum) = (0.0f64, 0.0f64, 0.0f64);
        let (mut ep_count, mut ep_ret_sum, mut ep_len_sum) = (0usize, 0.0f64, 0.0f64);
        for t in 0..self.cfg.num_steps_per_env {
            let tp = Instant::now();
            self.normalize_obs(true);
            let rows = t * n..(t + 1) * n;
            self.storage.obs[rows.start * d..rows.end * d].copy_from_slice(&self.obs_n);
            self.store_mirrored_obs(rows.clone());
            let mu = self.ac.actor_forward(&self.obs_n, n, &mut self.ws);
            self.storage.mu[rows.start * a..rows.end * a].copy_from_slice(mu);
            if let Some(maps) = &self.actor_mirror {
                let mirrored = &self.storage.obs_mirrored[rows.start * d..rows.end * d];
                let reflected = self.ac.actor_forward(mirrored, n, &mut self.ws);
                let mu = &mut self.storage.mu[rows.start * a..rows.end * a];
                average_with_mirror(mu, reflected, &maps.action);
            }
            let v = self.ac.critic_forward(&self.obs_n, n, &mut self.ws);
            self.storage.values[rows.clone()].copy_from_slice(v);
            let log_std = self.ac.log_std();
            for e in 0..n {
                let mu = &self.storage.mu[(rows.start + e) * a..(rows.start + e + 1) * a];
                let act = &mut self.actions[e * a..(e + 1) * a];
                for j in 0..a {
                    let z: f32 = StandardNormal.sample(&mut self.rng);
                    act[j] = mu[j] + sigma[j] * z;
                }
                self.storage.log_probs[rows.start + e] =
                    gaussian_log_prob_except(act, mu, log_std, &self.cfg.ppo.frozen_actions);
            }
            self.storage.actions[rows.start * a..rows.end * a].copy_from_slice(&self.actions);
            policy_s += tp.elapsed().as_secs_f64();
            let te = Instant::now();
            let view = self.env.step(&self.actions);
            env_s += te.elapsed().as_secs_f64();
            if view.rewards.len() != n || view.violations.len() != n * k || view.obs.len() != n * d
            {
                return Err(RunnerError::Config(
                    "env returned buffers of the wrong size".into(),
                ));
            }
            self.cat.compute(view.violations, &mut self.delta);
            for e in 0..n {
                let i = rows.start + e;
                let r = view.rewards[e];
                if !r.is_finite() {
                    return Err(nonfinite(format!("reward of env {e} at step {t} is {r}")));
                }
                let dl = self.delta[e];
                let mut rc = reward_scale * (r - self.cat.penalties()[e]) * (1.0 - dl);
                let (term, trunc) = (view.terminated[e], view.truncated[e]);
                if trunc && !term {
                    // rsl_rl's time-out bootstrap, weighted by the survival probability 1 − δ.
                    rc += gamma * (1.0 - dl) * self.storage.values[i];
                }
                self.storage.rewards[i] = rc;
                self.storage.dones[i] = if term || trunc { 1.0 } else { dl };
                rew_sum += r as f64;
                cat_rew_sum += (r * (1.0 - dl)).max(0.0) as f64;
                delta_sum += dl as f64;
                self.ep_return[e] += r as f64;
                self.ep_len[e] += 1.0;
                if term || trunc {
                    ep_count += 1;
                    ep_ret_sum += self.ep_return[e];
                    ep_len_sum += self.ep_len[e];
                    self.ep_return[e] = 0.0;
                    self.ep_len[e] = 0.0;
                }
            }
        }
        let tu = Instant::now();
        self.normalize_obs(false);
        let last = self.ac.critic_forward(&self.obs_n, n, &mut self.ws);
        self.storage
            .compute_returns(last, gamma, self.cfg.ppo.lam as f32);
        self.storage.normalize_advantages();
        let up = self
            .ppo
            .update(&mut self.ac, &self.storage, &mut self.rng)
            .map_err(|e| nonfinite(e.0))?;
        self.bound_std();
        let update_s = tu.elapsed().as_secs_f64();
        self.total_env_steps += (n * self.cfg.num_steps_per_env) as u64;
        self.iteration += 1;
        let samples = (n * self.cfg.num_steps_per_env) as f64;
        let total_s = t_start.elapsed().as_secs_f64();
        let std_mean = self
            .ac
            .log_std()
            .iter()
            .map(|l| (l.exp()) as f64)
            .sum::<f64>()
            / a as f64;
        Ok(IterationMetrics {
            iteration: it,
            total_env_steps: self.total_env_steps,
            learning_rate: up.learning_rate,
            action_std: std_mean,
            surrogate_loss: up.mean.surrogate,
            value_loss: up.mean.value,
            entropy: up.mean.entropy,
            kl: up.mean.kl,
            clip_fraction: up.mean.clip_fraction,
            symmetry_loss: up.mean.symmetry,
            grad_norm: up.grad_norm,
            mean_reward: rew_sum / samples,
            mean_cat_reward: cat_rew_sum / samples,
            mean_delta: delta_sum / samples,
            episodes: ep_count,
            mean_episode_return: (ep_count > 0).then(|| ep_ret_sum / ep_count as f64),
            mean_episode_length: (ep_count > 0).then(|| ep_len_sum / ep_count as f64),
            constraints: self.cat.take_stats(),
            env_info: self.env.episode_info(),
            timing: Timing {
                env_s,
                policy_s,
                update_s,
                samples_per_s: samples / total_s.max(1e-12),
            },
        })
    }

    /// Runs up to `iterations` iterations, calling `on_iteration` after each (return `false` to
    /// stop early) and writing `cfg.checkpoint_path` every `checkpoint_every` iterations and at
    /// the end. On a non-finite value it stops and returns the error; the checkpoint on disk is
    /// the last good one.
    pub fn train<F: FnMut(&IterationMetrics) -> bool>(
        &mut self,
        iterations: usize,
        mut on_iteration: F,
    ) -> Result<(), RunnerError> {
        for _ in 0..iterations {
            let m = self.step_iteration()?;
            let go_on = on_iteration(&m);
            if let Some(p) = self.cfg.checkpoint_path.clone() {
                let every = self.cfg.checkpoint_every;
                if every > 0 && self.iteration.is_multiple_of(every) {
                    self.save_checkpoint(&p)?;
                }
            }
            if !go_on {
                break;
            }
        }
        if let Some(p) = self.cfg.checkpoint_path.clone() {
            self.save_checkpoint(&p)?;
        }
        Ok(())
    }

    /// Adds a metadata entry to every policy file and checkpoint this runner writes. The
    /// trainer knows nothing of the task; its caller stores what a deployment needs (for the
    /// lunar task: the task config) so that a policy file is self-contained.
    pub fn set_file_metadata(&mut self, key: &str, value: String) {
        self.file_metadata.insert(key.into(), value);
    }

    fn policy_file(&self) -> SafeTensors {
        let mut st = policy_to_safetensors(&self.ac, &self.norm);
        st.metadata.extend(self.file_metadata.clone());
        if let Some(maps) = &self.actor_mirror {
            maps.insert_into(&mut st);
        }
        st
    }

    /// Saves the deployable policy file (weights + normaliser + config).
    pub fn save_policy(&self, path: &Path) -> Result<(), FileError> {
        self.policy_file().write_atomic(path)
    }

    /// Saves everything needed for exact resume: the policy file's contents plus Adam moments,
    /// learning rate, RNG state, CaT running maxima, iteration counter, per-env episode
    /// accumulators, the training config and, if the env supports it, the env state.
    pub fn save_checkpoint(&self, path: &Path) -> Result<(), FileError> {
        let mut st = self.policy_file();
        let p = self.ac.num_params();
        st.insert(
            "optim.adam_m",
            Tensor::from_f32(&[p], &self.ppo.optimizer.m),
        );
        st.insert(
            "optim.adam_v",
            Tensor::from_f32(&[p], &self.ppo.optimizer.v),
        );
        st.insert(
            "optim.learning_rate",
            Tensor::from_f64(&[1], &[self.ppo.learning_rate]),
        );
        let k = self.cat.specs().len();
        st.insert(
            "cat.running_max",
            Tensor::from_f32(&[k], self.cat.running_max()),
        );
        let n = self.env.num_envs();
        st.insert(
            "runner.episode_return",
            Tensor::from_f64(&[n], &self.ep_return),
        );
        st.insert(
            "runner.episode_length",
            Tensor::from_f64(&[n], &self.ep_len),
        );
        let mut seed = self.rng.get_seed().to_vec();
        seed.extend_from_slice(&self.rng.get_stream().to_le_bytes());
        seed.extend_from_slice(&self.rng.get_word_pos().to_le_bytes());
        st.insert("runner.rng_chacha8", Tensor::from_u8(&seed));
        if let Some(s) = self.env.save_state() {
            st.insert("env.state", Tensor::from_u8(&s));
        }
        let curriculum = self.env.curriculum_state();
        if !curriculum.is_empty() {
            st.insert(
                "env.curriculum",
                Tensor::from_f32(&[curriculum.len()], &curriculum),
            );
        }
        let info = serde_json::json!({
            "iteration": self.iteration,
            "total_env_steps": self.total_env_steps,
            "adam_step": self.ppo.optimizer.step,
            "cat_initialized": self.cat.is_initialized(),
            "num_envs": n,
            "constraints": self.cat.specs(),
        });
        st.metadata
            .insert("checkpoint_format".into(), CHECKPOINT_FORMAT.into());
        st.metadata
            .insert("checkpoint_version".into(), CHECKPOINT_VERSION.to_string());
        st.metadata.insert("checkpoint".into(), info.to_string());
        st.metadata.insert(
            "train_config".into(),
            serde_json::to_string(&self.cfg).unwrap(),
        );
        st.write_atomic(path)
    }

    /// Restores a checkpoint written by [`Runner::save_checkpoint`] for exact resume. The
    /// network shapes, observation and action sizes and constraint list must match this
    /// runner. With another number of envs it resumes too, but not exactly: the envs are
    /// reset and their episodes start over.
    pub fn load_checkpoint(&mut self, path: &Path) -> Result<(), RunnerError> {
        let st = SafeTensors::read(path)?;
        let ctx = |e: FileError| match e {
            FileError::Mismatch(s) => RunnerError::Mismatch(format!("{}: {s}", path.display())),
            other => RunnerError::File(other),
        };
        let fmt = st.meta("checkpoint_format").map_err(|_| {
            RunnerError::Mismatch(format!(
                "{} is not a training checkpoint (a policy file?)",
                path.display()
            ))
        })?;
        if fmt != CHECKPOINT_FORMAT
            || st.meta("checkpoint_version").map_err(ctx)? != CHECKPOINT_VERSION.to_string()
        {
            return Err(RunnerError::Mismatch(format!(
                "{}: unsupported checkpoint format/version",
                path.display()
            )));
        }
        let (ac, norm) = policy_from_safetensors(&st, Some(self.ac.config())).map_err(ctx)?;
        let info: serde_json::Value = serde_json::from_str(st.meta("checkpoint").map_err(ctx)?)
            .map_err(|e| {
                RunnerError::File(FileError::Corrupt(format!("checkpoint metadata: {e}")))
            })?;
        let n = self.env.num_envs();
        let saved_envs = info["num_envs"].as_u64().ok_or_else(|| {
            RunnerError::File(FileError::Corrupt(
                "checkpoint metadata: bad num_envs".into(),
            ))
        })? as usize;
        // A resume may change the number of envs, to fine-tune on a larger batch (TRAINING_LOG
        // §38): the policy, optimiser, CaT and curriculum state carry over, the episodes start
        // over and so do their running sums.
        let same_envs = saved_envs == n;
        let specs: Vec<crate::env::ConstraintSpec> =
            serde_json::from_value(info["constraints"].clone())
                .map_err(|e| RunnerError::File(FileError::Corrupt(format!("constraints: {e}"))))?;
        // The probabilities may change on a resume (`cat.p_max`), and constraints may be
        // added after the saved ones (they start unseeded, `ConstraintManager::set_running_max`);
        // what the saved ones constrain may not change.
        let kind = |c: &crate::env::ConstraintSpec| (c.name.clone(), c.hard);
        let ours = self.cat.specs();
        // A saved list longer than ours fails too: `take` then yields fewer.
        if !specs
            .iter()
            .map(kind)
            .eq(ours.iter().take(specs.len()).map(kind))
        {
            return Err(RunnerError::Mismatch(format!(
                "constraint list differs from the env's: the checkpoint's {:?} must be the first \
                 of the env's {:?}",
                specs.iter().map(|c| &c.name).collect::<Vec<_>>(),
                ours.iter().map(|c| &c.name).collect::<Vec<_>>(),
            )));
        }
        let p = ac.num_params();
        let m = st.get_f32("optim.adam_m", Some(&[p])).map_err(ctx)?;
        let v = st.get_f32("optim.adam_v", Some(&[p])).map_err(ctx)?;
        let lr = st.get_f64("optim.learning_rate", Some(&[1])).map_err(ctx)?[0];
        let k = specs.len();
        let cmax = st.get_f32("cat.running_max", Some(&[k])).map_err(ctx)?;
        let restored = same_envs && st.get_u8("env.state").is_ok();
        // The running sums belong to the episodes that the saved env state continues.
        let (er, el) = if restored {
            (
                st.get_f64("runner.episode_return", Some(&[n]))
                    .map_err(ctx)?,
                st.get_f64("runner.episode_length", Some(&[n]))
                    .map_err(ctx)?,
            )
        } else {
            (vec![0.0; n], vec![0.0; n])
        };
        let rng_bytes = st.get_u8("runner.rng_chacha8").map_err(ctx)?;
        if rng_bytes.len() != 32 + 8 + 16 {
            return Err(RunnerError::File(FileError::Corrupt(
                "rng state has the wrong length".into(),
            )));
        }
        let corrupt = |w: &str| {
            RunnerError::File(FileError::Corrupt(format!("checkpoint metadata: bad {w}")))
        };
        let iteration = info["iteration"]
            .as_u64()
            .ok_or_else(|| corrupt("iteration"))? as usize;
        let total = info["total_env_steps"]
            .as_u64()
            .ok_or_else(|| corrupt("total_env_steps"))?;
        let adam_step = info["adam_step"]
            .as_u64()
            .ok_or_else(|| corrupt("adam_step"))?;
        let cat_init = info["cat_initialized"]
            .as_bool()
            .ok_or_else(|| corrupt("cat_initialized"))?;
        let mut rng = ChaCha8Rng::from_seed(rng_bytes[..32].try_into().unwrap());
        rng.set_stream(u64::from_le_bytes(rng_bytes[32..40].try_into().unwrap()));
        rng.set_word_pos(u128::from_le_bytes(rng_bytes[40..56].try_into().unwrap()));
        match st.get_u8("env.state") {
            Ok(s) if restored => self.env.load_state(s).map_err(RunnerError::Mismatch)?,
            _ => self.env.reset(rng.next_u64()),
        }
        // Checkpoints written before the curricula were stored start them again.
        if let Ok(c) = st.get_f32("env.curriculum", None) {
            self.env
                .set_curriculum_state(&c)
                .map_err(RunnerError::Mismatch)?;
        }
        // After the curriculum, whose restore may start the episodes again.
        if !restored && self.cfg.stagger_episodes {
            stagger(&mut self.env, &mut rng)?;
        }
        self.ac = ac;
        self.norm = norm;
        self.ppo.optimizer.m = m;
        self.ppo.optimizer.v = v;
        self.ppo.optimizer.step = adam_step;
        self.ppo.learning_rate = lr;
        self.cat.set_running_max(&cmax, cat_init);
        self.ep_return = er;
        self.ep_len = el;
        self.rng = rng;
        self.iteration = iteration;
        self.total_env_steps = total;
        Ok(())
    }
}

/// A training checkpoint (or policy file) whose networks take `mean.len()` more inputs at
/// input index `at`, everything else as it was: the new first-layer weights and their Adam
/// moments are zero, so the policy acts as before, and the normaliser's new dimensions start
/// at `mean` and `var` (measured on the policy being widened, since its count is kept).
///
/// Why: it lets a run resume with new observations instead of starting over.
pub fn widen_checkpoint_inputs(
    st: &SafeTensors,
    at: usize,
    mean: &[f64],
    var: &[f64],
) -> Result<SafeTensors, RunnerError> {
    let (ac, norm) = policy_from_safetensors(st, None)?;
    let d = ac.config().obs_dim;
    if at > d || mean.len() != var.len() || mean.is_empty() {
        return Err(RunnerError::Mismatch(format!(
            "cannot insert {} inputs (with {} variances) at {at} into {d}",
            mean.len(),
            var.len()
        )));
    }
    let n = mean.len();
    let wide = ac.with_inputs_inserted(at, n);
    let mut out = st.clone();
    let policy = policy_to_safetensors(&wide, &norm.with_dims_inserted(at, mean, var));
    out.metadata.extend(policy.metadata);
    out.tensors.extend(policy.tensors);
    if st.meta("checkpoint_format").is_ok() {
        let p = ac.num_params();
        for name in ["optim.adam_m", "optim.adam_v"] {
            let moment = st.get_f32(name, Some(&[p]))?;
            let widened = ac.widen_flat(&moment, at, n);
            out.insert(name, Tensor::from_f32(&[widened.len()], &widened));
        }
    }
    Ok(out)
}
