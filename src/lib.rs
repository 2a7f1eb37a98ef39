//! `lunar_cat`: the glue between the physics/task crate (`lunar-sim`) and the
//! learner (`cat-rl`, `policy`), and the user-facing binaries (`train`, `stand`,
//! benches). Neither side knows the other: this crate adapts the env pool to
//! `cat_rl::VecEnv` and logs training metrics.

pub mod eval;
pub mod lunar_env;
pub mod metrics;
pub mod play;
pub mod plots;
pub mod policy_file;
pub mod presets;
pub mod training;
