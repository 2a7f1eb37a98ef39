//! `lunar_cat`: the glue between the physics/task crate (`lunar-sim`) and the
//! learner (`cat-rl`, `policy`), and the user-facing binaries (`train`, `stand`,
//! benches). Neither side knows the other: this crate adapts the env pool to
//! `cat_rl::VecEnv` and logs training metrics.

pub mod lunar_env;
pub mod metrics;
pub mod presets;
