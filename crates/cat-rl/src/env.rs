//! The environment-pool interface the trainer drives. It knows nothing of Rapier: an env pool
//! is N environments stepped together, exposing flat, preallocated `f32` buffers.

use serde::{Deserialize, Serialize};

/// One constraint of the task (one column of the violation matrix).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConstraintSpec {
    /// Name used in logs (e.g. `c_torque`).
    pub name: String,
    /// Termination probability at the start of the curriculum (soft constraints).
    pub p_min: f32,
    /// Termination probability reached at 60% of training (soft constraints).
    pub p_max: f32,
    /// Hard constraints terminate with δ = 1 on any violation (and the env ends the episode).
    pub hard: bool,
}

impl ConstraintSpec {
    /// A soft constraint whose p rises from `p_min` to `p_max`.
    pub fn soft(name: &str, p_min: f32, p_max: f32) -> Self {
        ConstraintSpec {
            name: name.into(),
            p_min,
            p_max,
            hard: false,
        }
    }
    /// A hard constraint (p = 1).
    pub fn hard(name: &str) -> Self {
        ConstraintSpec {
            name: name.into(),
            p_min: 1.0,
            p_max: 1.0,
            hard: true,
        }
    }
}

pub use policy::SignedPermutation;

/// An env's left–right mirror: the reflection of its observations and of its actions, for
/// the symmetry loss ([`crate::PpoConfig::symmetry_coef`]).
#[derive(Clone, Debug, PartialEq)]
pub struct EnvMirror {
    /// Of one observation row (raw, before normalisation).
    pub observation: SignedPermutation,
    /// Of one action row.
    pub action: SignedPermutation,
}

/// What one step of the pool returns, borrowed from the pool's own buffers.
///
/// Environments that finished this step (`terminated` or `truncated`) have **already been
/// reset**: their rows of `obs` hold the first observation of the next episode, while
/// `rewards` and `violations` belong to the transition that just ended.
#[derive(Clone, Copy, Debug)]
pub struct StepView<'a> {
    /// Observations after the step, `N×obs_dim` row-major.
    pub obs: &'a [f32],
    /// Rewards of the step, `N` (the task's rewards should be ≥ 0: see CaT).
    pub rewards: &'a [f32],
    /// Raw violations `c ≥ 0` (0 = satisfied), `N×K` row-major, K = `constraints().len()`.
    pub violations: &'a [f32],
    /// True where the episode ended by a termination (fall, hard constraint …): no bootstrap.
    pub terminated: &'a [bool],
    /// True where the episode hit its time limit: the trainer bootstraps with V(s).
    pub truncated: &'a [bool],
}

/// A vectorised environment pool (N envs stepped in lockstep, auto-reset).
///
/// For the lunar robot: `action_dim() == 18` joint offsets, `constraints().len() == 12`,
/// SPEC §5's 11 in its order, then one of the project's own (off unless configured).
pub trait VecEnv {
    /// Number of environments N.
    fn num_envs(&self) -> usize;
    /// Observation width D.
    fn obs_dim(&self) -> usize;
    /// Action width A.
    fn action_dim(&self) -> usize;
    /// The K constraints, in the column order of [`StepView::violations`].
    fn constraints(&self) -> &[ConstraintSpec];
    /// Resets every environment deterministically from `seed`.
    fn reset(&mut self, seed: u64);
    /// Moves each env's clock on to a random point of its current episode, drawn from
    /// `seed`, so that episodes started together end apart (rsl_rl's
    /// `init_at_random_ep_len`); the runner calls it when
    /// [`crate::TrainConfig::stagger_episodes`] asks. Errors by default: an env that
    /// cannot.
    fn stagger_episodes(&mut self, _seed: u64) -> Result<(), String> {
        Err("this environment cannot stagger its episodes".into())
    }
    /// Current observations, `N×D` (after `reset` or the last `step`).
    fn observations(&self) -> &[f32];
    /// Applies `actions` (`N×A`, unclipped policy samples) and advances every env one policy step.
    fn step(&mut self, actions: &[f32]) -> StepView<'_>;
    /// Task-specific episode statistics (e.g. `ee_pos_error_m` at episode end) accumulated since
    /// the last call, as `(name, mean)`; the runner drains it once per iteration into its metrics.
    fn episode_info(&mut self) -> Vec<(String, f64)> {
        Vec::new()
    }
    /// The full simulator state, if the env can serialise it; checkpoints store it so that a
    /// resumed run continues bit-for-bit. `None` means resume re-seeds the envs instead.
    fn save_state(&self) -> Option<Vec<u8>> {
        None
    }
    /// Restores a state from [`VecEnv::save_state`].
    fn load_state(&mut self, _state: &[u8]) -> Result<(), String> {
        Err("this environment cannot restore a saved state".into())
    }
    /// Where the env's own training schedules stand (reward kernels, command range…),
    /// as plain numbers; empty if it has none. Checkpoints store it even when the
    /// full state cannot be saved, so that a resumed run continues its schedules
    /// instead of starting them again.
    fn curriculum_state(&self) -> Vec<f32> {
        Vec::new()
    }
    /// The env's left–right mirror, if it has one ([`EnvMirror`]); `None` by default. The
    /// symmetry loss needs it.
    fn mirror(&self) -> Option<EnvMirror> {
        None
    }
    /// Restores [`VecEnv::curriculum_state`]; called on resume after the envs were
    /// reset or restored.
    fn set_curriculum_state(&mut self, _state: &[f32]) -> Result<(), String> {
        Err("this environment has no curriculum state to restore".into())
    }
}
