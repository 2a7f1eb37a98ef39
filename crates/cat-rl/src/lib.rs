//! `cat-rl`: Constraints-as-Terminations PPO over a vectorised environment interface.
//!
//! Split like rsl_rl: [`ppo`] (the algorithm), [`storage`] (rollout buffers and GAE),
//! [`runner`] (the training loop), plus [`cat`] (the constraint manager) and [`env`](mod@env) (the
//! [`VecEnv`] trait an env pool implements). It knows nothing of physics or Rapier.
//! [`toy`] holds small envs used by the tests and examples.

// Index loops mirror the maths (row/column/step indices) in the numeric kernels.
#![allow(clippy::needless_range_loop)]
#![warn(missing_docs)]

pub mod cat;
pub mod env;
pub mod ppo;
pub mod runner;
pub mod storage;
pub mod toy;

pub use cat::{curriculum_p, CatConfig, ConstraintManager, ConstraintStats};
pub use env::{ConstraintSpec, EnvMirror, SignedPermutation, StepView, VecEnv};
pub use ppo::{
    ppo_loss_and_grad, symmetry_loss_and_grad, LossStats, LrSchedule, MiniBatch, Ppo, PpoConfig,
    PpoWorkspace, UpdateStats,
};
pub use runner::{
    widen_checkpoint_inputs, IterationMetrics, Runner, RunnerError, Timing, TrainConfig,
};
pub use storage::{compute_gae, RolloutStorage};
