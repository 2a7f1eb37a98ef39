//! Can the arm reach the targets without walking, and does a policy use it? For
//! 256 episodes of the `cpu` task (seed 0, DR and noise on), it prints the final
//! EE position error binned by the target's distance from the spawn point, for:
//!
//! - the default pose, read at spawn;
//! - zero actions held for the whole 10 s episode (the robot stands);
//! - optionally, a trained policy run deterministically for its episode (the
//!   same targets: the policy's own task config draws them from the same seed);
//! - the arm's inverse kinematics for the EE position with the base where it
//!   spawned (coordinate descent over the six arm joints within their soft
//!   ranges, forward kinematics through `World::reset`), read kinematically, and
//!   after holding it for 2 s under PD control with the legs at the default pose,
//!   with the share of episodes in which a non-foot body touched something while
//!   held.
//!
//! `cargo run --release --example reach_probe -- [POLICY_FILE]`
//!
//! The held IK error is what a policy that stands still and moves only its arm
//! could reach (TRAINING_LOG.md, section 10).

use std::path::Path;

use lunar_cat::eval::distance_bins;
use lunar_cat::policy_file::load_lunar_policy;
use lunar_cat::presets::preset;
use lunar_sim::config::{JOINT_NAMES, NUM_JOINTS, NUM_LEG_JOINTS};
use lunar_sim::env::EnvPool;
use lunar_sim::task::{TaskConfig, ACTION_DIM, OBS_LAYOUT};
use rapier3d::prelude::Pose;

const ENVS: usize = 256;
const SEED: u64 = 0;
const HOLD_STEPS: usize = 400;
const BINS: [f32; 5] = [0.0, 0.3, 0.6, 0.9, 1.21];
/// Policy step at which the spread of the arm joints is read (5 s at 50 Hz).
const SPREAD_STEP: usize = 250;
/// Start of the arm joints' offsets from the default pose in the observation.
const ARM_OFFSETS: usize = OBS_LAYOUT[3].1.start + NUM_LEG_JOINTS;

/// The final position error of each env's first episode, m, with `act` mapping
/// the pool's observations to its actions.
fn episode_errors(task: TaskConfig, act: impl FnMut(&[f32]) -> Vec<f32>) -> Vec<f32> {
    let steps = task.episode_steps() + 1;
    let mut pool = EnvPool::new(task, ENVS, SEED).unwrap_or_else(|e| panic!("{e}"));
    pool.reset();
    let infos = pool.first_episodes(steps, act, |_| {});
    infos
        .unwrap_or_else(|e| panic!("{e}"))
        .iter()
        .map(|info| info.final_position_error)
        .collect()
}

/// Per episode: target distance from spawn, default-pose error, IK error
/// (kinematic), IK error held, 1 if a non-foot body touched while held.
fn arm_ik(task: TaskConfig) -> Vec<[f32; 5]> {
    let mut pool = EnvPool::new(task, ENVS, SEED).unwrap_or_else(|e| panic!("{e}"));
    pool.reset();
    let limits = pool.shared().limits.soft_range;
    let mut rows = Vec::new();
    for env in pool.envs_mut() {
        let target = env.target().translation;
        let spawn = env.world().robot_state();
        let world = env.world_mut();
        let error = |ee: Pose| (ee.translation - target).length();
        world.reset(&spawn);
        let default_error = error(world.ee_pose());
        let (q, best) = world.arm_search(&spawn, &limits, error);
        world.reset(&spawn);
        world.set_targets(&q);
        let mut contact = false;
        for _ in 0..HOLD_STEPS {
            world.step();
            contact |= world.body_contact();
        }
        let held = (world.ee_pose().translation - target).length();
        let d = (target.x - spawn.base_position.x).hypot(target.y - spawn.base_position.y);
        rows.push([d, default_error, best, held, contact as u8 as f32]);
    }
    rows
}

fn main() {
    let task = preset("cpu").unwrap_or_else(|e| panic!("{e}")).task;
    let ik = arm_ik(task.clone());
    let zero = episode_errors(task, |_| vec![0.0; ENVS * ACTION_DIM]);
    // With a policy: also the spread of its arm joints across the 256 episodes
    // at 5 s, rad. Targets all around the robot need a spread of the waist.
    let mut arm_spread = [0.0f32; NUM_JOINTS - NUM_LEG_JOINTS];
    let policy = std::env::args().nth(1).map(|path| {
        let (mut policy, mut task) =
            load_lunar_policy(Path::new(&path), ENVS).unwrap_or_else(|e| panic!("{e}"));
        task.command.use_paper_protocol();
        let obs_dim = task.obs_dim();
        let mut calls = 0;
        episode_errors(task, |obs| {
            calls += 1;
            if calls == SPREAD_STEP {
                for (k, spread) in arm_spread.iter_mut().enumerate() {
                    let col = |i: usize| obs[i * obs_dim + ARM_OFFSETS + k];
                    let mean = (0..ENVS).map(col).sum::<f32>() / ENVS as f32;
                    let var = (0..ENVS).map(|i| (col(i) - mean).powi(2)).sum::<f32>();
                    *spread = (var / ENVS as f32).sqrt();
                }
            }
            policy.act(obs).to_vec()
        })
    });
    println!("{ENVS} targets of the cpu task (seed {SEED}); final position error, cm (bin means)");
    println!(
        "target distance (m) | n | default pose | zero action, 10 s | policy, 10 s | arm IK | arm IK held 2 s | body contact while held"
    );
    let distances: Vec<f32> = ik.iter().map(|row| row[0]).collect();
    for (label, sel) in distance_bins(&distances, &BINS) {
        let mean = |f: &dyn Fn(usize) -> f32| {
            100.0 * sel.iter().map(|&i| f(i)).sum::<f32>() / sel.len().max(1) as f32
        };
        let policy_cell = policy
            .as_ref()
            .map_or("–".into(), |p| format!("{:.1}", mean(&|i| p[i])));
        println!(
            "{label} | {} | {:.1} | {:.1} | {policy_cell} | {:.1} | {:.1} | {:.0} %",
            sel.len(),
            mean(&|i| ik[i][1]),
            mean(&|i| zero[i]),
            mean(&|i| ik[i][2]),
            mean(&|i| ik[i][3]),
            mean(&|i| ik[i][4]),
        );
    }
    if policy.is_some() {
        let spread: Vec<String> = JOINT_NAMES[NUM_LEG_JOINTS..]
            .iter()
            .zip(arm_spread)
            .map(|(n, s)| format!("{n} {s:.2}"))
            .collect();
        println!(
            "policy's arm joints at 5 s, std across the episodes (rad): {}",
            spread.join(", ")
        );
    }
}
