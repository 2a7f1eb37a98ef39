//! [`LunarVecEnv`]: the lunar reach [`EnvPool`] behind `cat_rl::VecEnv`.

use cat_rl::env::{ConstraintSpec, EnvMirror, StepView, VecEnv};
use lunar_sim::env::{CurriculumState, EnvPool};
use lunar_sim::task::constraint::{CONSTRAINT_NAMES, HARD, P_RANGE};
use lunar_sim::task::reward::REWARD_TERMS;
use lunar_sim::task::{EpisodeInfo, TaskConfig, ACTION_DIM};

use crate::policy_file::task_mirror;

/// The env pool as the trainer sees it.
pub struct LunarVecEnv {
    config: TaskConfig,
    pool: EnvPool,
    constraints: Vec<ConstraintSpec>,
    /// Episodes finished since the last [`VecEnv::episode_info`] call.
    finished: Vec<EpisodeInfo>,
}

impl LunarVecEnv {
    /// `num_envs` environments of `config`, seeded with `seed` (re-seeded by `reset`).
    pub fn new(config: TaskConfig, num_envs: usize, seed: u64) -> Result<Self, String> {
        let pool = EnvPool::new(config.clone(), num_envs, seed)?;
        let constraints = CONSTRAINT_NAMES
            .iter()
            .zip(HARD)
            .zip(P_RANGE)
            .map(|((name, hard), (lo, hi))| {
                if hard {
                    ConstraintSpec::hard(name)
                } else {
                    ConstraintSpec::soft(name, lo, hi)
                }
            })
            .collect();
        Ok(Self {
            config,
            pool,
            constraints,
            finished: Vec::with_capacity(num_envs),
        })
    }

    /// The underlying pool.
    pub fn pool(&self) -> &EnvPool {
        &self.pool
    }
}

impl VecEnv for LunarVecEnv {
    fn num_envs(&self) -> usize {
        self.pool.num_envs()
    }

    fn obs_dim(&self) -> usize {
        self.pool.obs_dim()
    }

    fn action_dim(&self) -> usize {
        ACTION_DIM
    }

    fn constraints(&self) -> &[ConstraintSpec] {
        &self.constraints
    }

    /// The task's left–right mirror (`lunar_sim::task::mirror`), for the symmetry loss.
    fn mirror(&self) -> Option<EnvMirror> {
        let mirror = task_mirror(&self.config);
        Some(EnvMirror {
            observation: mirror.observation,
            action: mirror.action,
        })
    }

    fn reset(&mut self, seed: u64) {
        let n = self.pool.num_envs();
        self.pool = EnvPool::new(self.config.clone(), n, seed)
            .expect("the config was validated at construction");
        self.finished.clear();
    }

    /// [`EnvPool::stagger_episodes`]; the metrics of [`VecEnv::episode_info`] leave the
    /// cut episodes out.
    fn stagger_episodes(&mut self, seed: u64) -> Result<(), String> {
        self.pool.stagger_episodes(seed);
        Ok(())
    }

    /// `[σ_pos, σ_rot, radius, average e_pos², average e_rot, episodes averaged]`,
    /// the averages NaN before the first episode.
    fn curriculum_state(&self) -> Vec<f32> {
        let c = self.pool.curriculum_state();
        let [pos2, rot] = c.error_average.unwrap_or([f32::NAN; 2]);
        vec![
            c.sigma_pos,
            c.sigma_rot,
            c.radius,
            pos2,
            rot,
            c.error_count as f32,
        ]
    }

    fn set_curriculum_state(&mut self, state: &[f32]) -> Result<(), String> {
        let &[sigma_pos, sigma_rot, radius, pos2, rot, count] = state else {
            return Err(format!(
                "curriculum state has {} values, expected 6",
                state.len()
            ));
        };
        self.pool.set_curriculum_state(&CurriculumState {
            sigma_pos,
            sigma_rot,
            radius,
            error_average: (!pos2.is_nan()).then_some([pos2, rot]),
            error_count: count as usize,
        })
    }

    fn observations(&self) -> &[f32] {
        self.pool.observations()
    }

    fn step(&mut self, actions: &[f32]) -> StepView<'_> {
        // The runner guards against non-finite actions; a shape error is a bug.
        if let Err(e) = self.pool.step(actions) {
            panic!("lunar env pool: {e}");
        }
        // Fragments of staggered episodes would bias the means towards early endings.
        self.finished.extend(
            self.pool
                .finished()
                .iter()
                .flatten()
                .filter(|e| e.is_whole()),
        );
        StepView {
            obs: self.pool.observations(),
            rewards: self.pool.rewards(),
            violations: self.pool.violations(),
            terminated: self.pool.terminated(),
            truncated: self.pool.truncated(),
        }
    }

    /// Means over the episodes finished since the last call: final EE errors,
    /// reward-term sums, and how episodes ended.
    fn episode_info(&mut self) -> Vec<(String, f64)> {
        let n = self.finished.len();
        if n == 0 {
            return Vec::new();
        }
        let mean =
            |f: &dyn Fn(&EpisodeInfo) -> f64| self.finished.iter().map(f).sum::<f64>() / n as f64;
        let mut out = vec![
            (
                "final_position_error_m".to_string(),
                mean(&|e| e.final_position_error as f64),
            ),
            (
                "final_orientation_error_deg".to_string(),
                mean(&|e| (e.final_orientation_error as f64).to_degrees()),
            ),
            (
                "terminated_fraction".to_string(),
                mean(&|e| e.terminated as u8 as f64),
            ),
            (
                "episode_length_steps".to_string(),
                mean(&|e| e.length as f64),
            ),
        ];
        for (k, name) in REWARD_TERMS.iter().enumerate() {
            out.push((format!("reward_{name}"), mean(&|e| e.reward_sums[k] as f64)));
        }
        let (sigma_pos, sigma_rot) = self.pool.reward_sigmas();
        out.push(("sigma_pos".into(), sigma_pos as f64));
        out.push(("sigma_rot".into(), sigma_rot as f64));
        out.push(("target_radius_m".into(), self.pool.target_radius() as f64));
        self.finished.clear();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lunar_sim::task::mirror::Mirror;

    #[test]
    fn the_trainer_gets_the_tasks_mirror() {
        let task = TaskConfig {
            observe_ee_error: true,
            arm_twist_scale: [0.25, 0.5],
            ..TaskConfig::default()
        };
        let env = LunarVecEnv::new(task.clone(), 2, 0).expect("pool builds");
        let mirror = env.mirror().expect("the lunar task has a mirror");
        let (d, a) = (env.obs_dim(), env.action_dim());
        mirror.observation.validate(d, "observation").unwrap();
        mirror.action.validate(a, "action").unwrap();
        let obs = &env.observations()[..d];
        let (mut theirs, mut ours) = (vec![0.0; d], vec![0.0; d]);
        Mirror::new(&task).observation(obs, &mut theirs);
        mirror.observation.apply(obs, &mut ours);
        assert_eq!(theirs, ours);
        let action: Vec<f32> = (0..a).map(|i| i as f32 - 7.5).collect();
        let (mut theirs, mut ours) = (vec![0.0; a], vec![0.0; a]);
        Mirror::new(&task).action(&action, &mut theirs);
        mirror.action.apply(&action, &mut ours);
        assert_eq!(theirs, ours);
        assert_ne!(ours, action);
    }
}
