//! `lunar-sim`: the physics half of lunar_cat.
//!
//! A Unitree Go2 carrying an Interbotix WX250s arm, loaded from a URDF into a
//! Rapier multibody, standing on a seeded lunar heightfield under 1.62 m/s²
//! gravity, stepped at 200 Hz with explicit PD torques; and a rayon pool of
//! such worlds. This crate knows nothing of learning.
//!
//! Data flows one way: [`config::WorldConfig`] → [`world::WorldTemplate`]
//! (robot + terrain, built once) → [`world::World`] (one per environment) →
//! [`pool::WorldPool`]; and the task on top: [`task::TaskConfig`] →
//! [`task::Env`] (observations, rewards, constraint violations, domain
//! randomisation) → [`env::EnvPool`] (flat buffers, auto-reset, rayon).

pub mod arm_kinematics;
pub mod config;
pub mod env;
pub mod ground;
pub mod pool;
pub mod robot;
pub mod task;
pub mod terrain;
pub mod world;
