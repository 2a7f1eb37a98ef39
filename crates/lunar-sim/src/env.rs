//! The vectorised lunar reach environment: N [`Env`]s behind flat,
//! preallocated f32 buffers, stepped in parallel with rayon, with auto-reset.
//!
//! A trainer drives it through [`EnvPool::reset`] and [`EnvPool::step`] and
//! reads the buffers; `cat-rl`'s `VecEnv` trait and the Python bindings are
//! thin adapters over this type. Environment i always uses RNG stream
//! `seed + i`, so parallel stepping gives the same buffers as stepping one by one.

use std::sync::Arc;

use rapier3d::prelude::*;
use rayon::prelude::*;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::{arm_part, NUM_JOINTS};
use crate::task::constraint::{JointLimits, NUM_CONSTRAINTS};
use crate::task::reward::SigmaSchedule;
use crate::task::stance::StanceTable;
use crate::task::{
    arm_search_bounds, Env, EpisodeInfo, TaskConfig, TaskShared, ACTION_DIM, ARM_GOAL_STARTS,
};
use crate::world::{World, WorldTemplate};

/// Where the σ schedule and the range curriculum stand ([`EnvPool::curriculum_state`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CurriculumState {
    /// Current σ_pos, m².
    pub sigma_pos: f32,
    /// Current σ_rot, rad.
    pub sigma_rot: f32,
    /// Current target radius, m.
    pub radius: f32,
    /// Moving average of the squared final position error (m²) and final
    /// orientation error (rad), once an episode has been folded in.
    pub error_average: Option<[f32; 2]>,
    /// Episodes folded into the average since it (re)started.
    pub error_count: usize,
}

/// N environments of the lunar reach task.
pub struct EnvPool {
    shared: Arc<TaskShared>,
    envs: Vec<Env>,
    obs: Vec<f32>,
    rewards: Vec<f32>,
    violations: Vec<f32>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    finished: Vec<Option<EpisodeInfo>>,
    /// Moving average of the finished episodes' squared final position error (m²)
    /// and final orientation error (rad), for the σ schedule.
    error_average: Option<[f32; 2]>,
    /// Episodes folded into `error_average` since it (re)started.
    error_count: usize,
    /// The configured (final) target radius of the range curriculum, m.
    full_radius: f32,
}

impl EnvPool {
    /// Builds the world template (robot, terrain) once and `num_envs` environments on it.
    pub fn new(mut config: TaskConfig, num_envs: usize, seed: u64) -> Result<Self, String> {
        config.validate()?;
        let full_radius = config.command.radius;
        let curriculum = &config.command.range_curriculum;
        if curriculum.enabled {
            config.command.radius = curriculum.start_radius.min(full_radius);
        }
        if num_envs == 0 {
            return Err("num_envs must be at least 1".into());
        }
        let template = WorldTemplate::new(config.world.clone())?;
        let shared = Arc::new(task_shared(config, &template));
        let obs_dim = shared.config.obs_dim();
        let envs: Vec<Env> = (0..num_envs)
            .into_par_iter()
            .map(|i| {
                Env::new(
                    World::new(template.clone()),
                    &shared,
                    seed.wrapping_add(i as u64),
                )
            })
            .collect();
        let mut pool = Self {
            shared,
            envs,
            obs: vec![0.0; num_envs * obs_dim],
            rewards: vec![0.0; num_envs],
            violations: vec![0.0; num_envs * NUM_CONSTRAINTS],
            terminated: vec![false; num_envs],
            truncated: vec![false; num_envs],
            finished: vec![None; num_envs],
            error_average: None,
            error_count: 0,
            full_radius,
        };
        pool.reset();
        Ok(pool)
    }

    /// Starts a new episode in every environment and refreshes the observations.
    pub fn reset(&mut self) {
        let shared = &*self.shared;
        self.envs
            .par_iter_mut()
            .zip(self.obs.par_chunks_mut(shared.config.obs_dim()))
            .for_each(|(env, obs)| {
                env.reset(shared);
                env.observe(shared, obs);
            });
        self.rewards.fill(0.0);
        self.violations.fill(0.0);
        self.terminated.fill(false);
        self.truncated.fill(false);
        self.finished.fill(None);
    }

    /// One policy step of every environment. `actions` is N × 18, row per env.
    /// Finished environments are reset; their observation row is then the new
    /// episode's first observation, and [`EnvPool::finished`] holds the old
    /// episode's statistics.
    pub fn step(&mut self, actions: &[f32]) -> Result<(), String> {
        let n = self.envs.len();
        if actions.len() != n * ACTION_DIM {
            return Err(format!(
                "actions must hold {n} x {ACTION_DIM} = {} values, got {}",
                n * ACTION_DIM,
                actions.len()
            ));
        }
        if let Some(i) = actions.iter().position(|a| !a.is_finite()) {
            return Err(format!(
                "action {} of env {} is not finite",
                i % ACTION_DIM,
                i / ACTION_DIM
            ));
        }
        let shared = &*self.shared;
        let chunk = n.div_ceil(rayon::current_num_threads()).max(1);
        (
            self.envs.par_iter_mut(),
            self.obs.par_chunks_mut(shared.config.obs_dim()),
            self.rewards.par_iter_mut(),
            self.violations.par_chunks_mut(NUM_CONSTRAINTS),
            self.terminated.par_iter_mut(),
            self.truncated.par_iter_mut(),
            self.finished.par_iter_mut(),
            actions.par_chunks(ACTION_DIM),
        )
            .into_par_iter()
            .with_min_len(chunk)
            .for_each(|(env, obs, reward, viol, term, trunc, finished, action)| {
                let (r, info) = env.step_autoreset(action, shared);
                *reward = r.reward;
                viol.copy_from_slice(&r.violations);
                *term = r.terminated;
                *trunc = r.truncated;
                *finished = info;
                env.observe(shared, obs);
            });
        self.update_curricula();
        Ok(())
    }

    /// Folds the episodes that just ended into the error average, then widens the
    /// target range or tightens σ_pos and σ_rot where the curricula say so. Every env
    /// sees the change from its next reset (range) or step (σ).
    ///
    /// The σ schedule waits for the full range: a σ tightened on near targets would
    /// leave far ones with almost no reward. Neither curriculum acts before the
    /// average holds 1/smoothing episodes (50 at the default 0.02): the first
    /// episodes to end are the ones that fail within a second, and a single one of
    /// them once tightened σ for good (TRAINING_LOG.md, section 12).
    fn update_curricula(&mut self) {
        let cfg = &self.shared.config;
        let (schedule, range) = (&cfg.reward.sigma_schedule, &cfg.command.range_curriculum);
        if !schedule.enabled && !range.enabled {
            return;
        }
        let a = schedule.smoothing;
        for info in self.finished.iter().flatten().filter(|e| e.is_whole()) {
            let e = [
                info.final_position_error * info.final_position_error,
                info.final_orientation_error,
            ];
            self.error_average = Some(match self.error_average {
                None => e,
                Some(m) => [m[0] + a * (e[0] - m[0]), m[1] + a * (e[1] - m[1])],
            });
            self.error_count += 1;
        }
        let warm = self.error_count as f32 * a >= 1.0;
        let (Some([pos2, rot]), true) = (self.error_average, warm) else {
            return;
        };
        let radius = cfg.command.radius;
        if range.enabled && radius < self.full_radius {
            if pos2 < range.advance_below * range.advance_below {
                let wider = (radius + range.step).min(self.full_radius);
                Arc::get_mut(&mut self.shared)
                    .expect("the pool is the only owner of its shared task facts")
                    .config
                    .command
                    .radius = wider;
                // Measure the new range afresh.
                self.error_average = None;
                self.error_count = 0;
            }
            return;
        }
        if !schedule.enabled {
            return;
        }
        let reward = &self.shared.config.reward;
        let sigma_pos = SigmaSchedule::tighten(&schedule.pos, pos2, reward.sigma_pos);
        let sigma_rot = SigmaSchedule::tighten(&schedule.rot, rot, reward.sigma_rot);
        if (sigma_pos, sigma_rot) != (reward.sigma_pos, reward.sigma_rot) {
            let shared = Arc::get_mut(&mut self.shared)
                .expect("the pool is the only owner of its shared task facts");
            shared.config.reward.sigma_pos = sigma_pos;
            shared.config.reward.sigma_rot = sigma_rot;
        }
    }

    /// Moves each env's clock on to a random policy step of its current episode, uniform
    /// below the time limit and drawn from `seed` (the envs' own streams are untouched),
    /// so that episodes started together end apart; the observations do not change. Why:
    /// a pool reset starts every episode at once, and they then end in waves, so that each
    /// update sees one part of the episode (models/TRAINING_LOG.md, section 40). The cut
    /// episodes are marked ([`EpisodeInfo::clock_start`]) and the σ schedule skips them.
    pub fn stagger_episodes(&mut self, seed: u64) {
        let shared = &*self.shared;
        let limit = shared.config.episode_steps();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for env in &mut self.envs {
            env.start_clock_at(rng.random_range(0..limit), shared)
                .expect("drawn below the time limit");
        }
    }

    /// Where the curricula stand: σ_pos, σ_rot, the target radius and the error
    /// average. A checkpoint stores it, so that a resumed run continues its
    /// schedules instead of starting them again.
    pub fn curriculum_state(&self) -> CurriculumState {
        let r = &self.shared.config.reward;
        CurriculumState {
            sigma_pos: r.sigma_pos,
            sigma_rot: r.sigma_rot,
            radius: self.shared.config.command.radius,
            error_average: self.error_average,
            error_count: self.error_count,
        }
    }

    /// Restores [`EnvPool::curriculum_state`], then starts new episodes so that
    /// their targets come from the restored range.
    pub fn set_curriculum_state(&mut self, state: &CurriculumState) -> Result<(), String> {
        let ok = state.sigma_pos > 0.0
            && state.sigma_rot > 0.0
            && state.radius >= 0.0
            && state.radius <= self.full_radius;
        if !ok {
            return Err(format!(
                "curriculum state out of range for this task: {state:?} (radius at most {} m)",
                self.full_radius
            ));
        }
        let shared = Arc::get_mut(&mut self.shared)
            .expect("the pool is the only owner of its shared task facts");
        shared.config.reward.sigma_pos = state.sigma_pos;
        shared.config.reward.sigma_rot = state.sigma_rot;
        shared.config.command.radius = state.radius;
        self.error_average = state.error_average;
        self.error_count = state.error_count;
        self.reset();
        Ok(())
    }

    /// The reward kernels' current widths (σ_pos m², σ_rot rad); they change only
    /// with the σ schedule.
    pub fn reward_sigmas(&self) -> (f32, f32) {
        let r = &self.shared.config.reward;
        (r.sigma_pos, r.sigma_rot)
    }

    /// The current target radius, m (it grows with the range curriculum).
    pub fn target_radius(&self) -> f32 {
        self.shared.config.command.radius
    }

    /// The moving average of the finished episodes' squared final position error
    /// (m²) and final orientation error (rad), once an episode has ended (a curriculum on).
    pub fn error_average(&self) -> Option<[f32; 2]> {
        self.error_average
    }

    /// Number of environments.
    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// Observations, N × [`EnvPool::obs_dim`].
    pub fn observations(&self) -> &[f32] {
        &self.obs
    }

    /// Length of one observation row ([`TaskConfig::obs_dim`]).
    pub fn obs_dim(&self) -> usize {
        self.shared.config.obs_dim()
    }

    /// Rewards of the last step, N.
    pub fn rewards(&self) -> &[f32] {
        &self.rewards
    }

    /// Raw constraint violations of the last step, N × `NUM_CONSTRAINTS` (see `CONSTRAINT_NAMES`).
    pub fn violations(&self) -> &[f32] {
        &self.violations
    }

    /// Episodes ended by a hard constraint at the last step, N.
    pub fn terminated(&self) -> &[bool] {
        &self.terminated
    }

    /// Episodes ended by the time limit at the last step, N.
    pub fn truncated(&self) -> &[bool] {
        &self.truncated
    }

    /// Statistics of the episodes that ended at the last step (None elsewhere).
    pub fn finished(&self) -> &[Option<EpisodeInfo>] {
        &self.finished
    }

    /// Steps the pool with `act` (the pool's observations to its actions) until every env
    /// has ended an episode, and returns each env's first episode, in env order;
    /// `on_step` is told the number of policy steps taken after each. Errors if one has
    /// not ended within `max_steps`. Why: evaluations and probes read one episode per
    /// env from the same starting states, and an env's later episodes would bias them
    /// towards the short ones.
    pub fn first_episodes(
        &mut self,
        max_steps: usize,
        mut act: impl FnMut(&[f32]) -> Vec<f32>,
        mut on_step: impl FnMut(usize),
    ) -> Result<Vec<EpisodeInfo>, String> {
        let mut episodes: Vec<Option<EpisodeInfo>> = vec![None; self.envs.len()];
        let mut remaining = episodes.len();
        let mut step = 0;
        while remaining > 0 {
            if step >= max_steps {
                return Err(format!(
                    "{remaining} episodes did not end within {max_steps} steps"
                ));
            }
            let actions = act(&self.obs);
            self.step(&actions)?;
            for (episode, info) in episodes.iter_mut().zip(&self.finished) {
                if let (None, Some(info)) = (&episode, info) {
                    *episode = Some(*info);
                    remaining -= 1;
                }
            }
            step += 1;
            on_step(step);
        }
        Ok(episodes.into_iter().flatten().collect())
    }

    /// The environments.
    pub fn envs(&self) -> &[Env] {
        &self.envs
    }

    /// The environments, mutable (tests, scripted set-ups).
    pub fn envs_mut(&mut self) -> &mut [Env] {
        &mut self.envs
    }

    /// The shared task facts and configuration.
    pub fn shared(&self) -> &TaskShared {
        &self.shared
    }

    /// The shared facts with the environments, mutable: for calls such as
    /// [`Env::update_stances`] that edit an env against the shared facts.
    pub fn shared_and_envs_mut(&mut self) -> (&TaskShared, &mut [Env]) {
        (&self.shared, &mut self.envs)
    }

    /// Starts a new episode in environment `i` only.
    pub fn reset_env(&mut self, i: usize) {
        let shared = &*self.shared;
        let d = shared.config.obs_dim();
        self.envs[i].reset(shared);
        self.envs[i].observe(shared, &mut self.obs[i * d..(i + 1) * d]);
    }

    /// Re-writes every observation from the current states (after editing envs by hand).
    pub fn refresh_observations(&mut self) {
        let shared = &*self.shared;
        self.envs
            .par_iter_mut()
            .zip(self.obs.par_chunks_mut(shared.config.obs_dim()))
            .for_each(|(env, obs)| env.observe(shared, obs));
    }
}

/// The facts every environment needs, derived once from the template.
pub fn task_shared(config: TaskConfig, template: &Arc<WorldTemplate>) -> TaskShared {
    let model = &template.model;
    let robot = &config.world.robot;
    let ranges: [[f32; 2]; NUM_JOINTS] = std::array::from_fn(|j| model.joints[j].limits);
    let limits = JointLimits::new(
        &ranges,
        &robot.velocity_limit,
        &robot.effort_limit,
        &config.constraints,
    );
    let weight = model.total_mass * config.world.gravity.magnitude();
    // EE orientation in the base frame at the default pose (heading 0).
    let mut world = World::new(template.clone());
    let s = world.default_state(0.0, 0.0, 0.0);
    world.reset(&s);
    let ee_default = world.base_pose().rotation.inverse() * world.ee_pose().rotation;
    let arm_links: Vec<usize> = model.joints[12..]
        .iter()
        .filter_map(|j| model.links.iter().position(|l| l.body == j.child))
        .collect();
    let quadruped_links = (0..model.links.len())
        .filter(|i| !arm_links.contains(i))
        .collect();
    let mut shared = TaskShared {
        config,
        limits,
        weight,
        ee_default: ee_default.normalize(),
        quadruped_links,
        stance_table: None,
        arm_goal_starts: Vec::new(),
    };
    let r = &shared.config.reward;
    if shared.config.uses_stance_table() {
        let bounds = arm_search_bounds(&shared);
        // A fixed seed: the table is a fact about the robot, the same for every run.
        let table = StanceTable::build(&mut world, &s, &bounds, r.stance_samples, 0);
        shared.stance_table = Some(table);
    }
    if shared.config.arm_servo_goal_steps > 0 {
        let bounds = arm_part(&arm_search_bounds(&shared));
        // A fixed seed, as for the stance table: the same starts for every run.
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        shared.arm_goal_starts = (0..ARM_GOAL_STARTS)
            .map(|_| bounds.map(|[lo, hi]| rng.random_range(lo..=hi)))
            .collect();
    }
    shared
}
