//! How much of a servo policy's final error is the arm servo's, and how much its
//! learned parts add or take away? For 256 episodes of a policy's own task (seed
//! 0, the paper's protocol, DR and noise on), it prints the final EE position and
//! orientation errors, binned by the target's distance from the spawn point, for:
//!
//! - the policy, run deterministically;
//! - the policy with its arm actions set to zero (the learned base, and the
//!   arm servo alone, without the learned correction);
//! - every action at zero (the legs hold the default pose: the servo alone, from
//!   where the robot spawned).
//!
//! For each case it then counts the episodes that ended early by the first link
//! to touch the terrain (TRAINING_LOG.md, section 22).
//!
//! `cargo run --release --example servo_probe -- POLICY_FILE [OVERRIDE...]`
//!
//! Each OVERRIDE is a TOML line that replaces a key of the policy's task, e.g.
//! `'arm_twist_position_first = true'` or `'arm_target_margin = 0.0'`: what that
//! change alone does to the same policy and the same episodes. `--standing` (first)
//! runs the last case only, for the task's servo alone; `--policy` the first only.
//!
//! Meant for policies trained with `task.arm_servo_gain > 0` (docs/TASK.md);
//! for others the last two rows are a policy without its arm and a robot that
//! stands (TRAINING_LOG.md, section 21).

use std::collections::BTreeMap;
use std::path::Path;

use lunar_cat::eval::{distance_bins, error_cell};
use lunar_cat::policy_file::load_lunar_policy;
use lunar_cat::presets::merge;
use lunar_sim::config::NUM_LEG_JOINTS;
use lunar_sim::env::EnvPool;
use lunar_sim::task::{EpisodeInfo, TaskConfig, ACTION_DIM};
use toml::Table;

const ENVS: usize = 256;
const SEED: u64 = 0;
const BINS: [f32; 5] = [0.0, 0.3, 0.6, 0.9, 1.21];

/// Per env, its first episode, with `act` mapping the pool's observations to its
/// actions.
fn episodes(task: TaskConfig, act: impl FnMut(&[f32]) -> Vec<f32>) -> Vec<EpisodeInfo> {
    let steps = task.episode_steps() + 1;
    let mut pool = EnvPool::new(task, ENVS, SEED).unwrap_or_else(|e| panic!("{e}"));
    pool.reset();
    pool.first_episodes(steps, act, |_| {})
        .unwrap_or_else(|e| panic!("{e}"))
}

/// `task` with each TOML line of `overrides` merged over it (tables key by key).
fn with_overrides(task: &TaskConfig, overrides: &[String]) -> Result<TaskConfig, String> {
    let mut table = Table::try_from(task).map_err(|e| e.to_string())?;
    for line in overrides {
        let top: Table = toml::from_str(line).map_err(|e| format!("bad override {line:?}: {e}"))?;
        merge(&mut table, top);
    }
    let task: TaskConfig = table.try_into().map_err(|e| format!("bad override: {e}"))?;
    task.validate()?;
    Ok(task)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let only = args
        .first()
        .filter(|a| *a == "--standing" || *a == "--policy")
        .cloned();
    let Some((path, overrides)) = args[only.is_some() as usize..].split_first() else {
        panic!("usage: servo_probe [--standing | --policy] POLICY_FILE [OVERRIDE...]");
    };
    let standing = only.as_deref() == Some("--standing");
    let policy_only = only.as_deref() == Some("--policy");
    let (mut policy, mut task) =
        load_lunar_policy(Path::new(path), ENVS).unwrap_or_else(|e| panic!("{e}"));
    task.command.use_paper_protocol();
    let task = with_overrides(&task, overrides).unwrap_or_else(|e| panic!("{e}"));
    // One seed and one task: every case draws the same targets, in env order.
    let mut cases = Vec::new();
    if !standing {
        cases.push((
            "policy",
            episodes(task.clone(), |obs| policy.act(obs).to_vec()),
        ));
        if !policy_only {
            let legs_only = episodes(task.clone(), |obs| {
                let mut a = policy.act(obs).to_vec();
                for env in a.chunks_mut(ACTION_DIM) {
                    env[NUM_LEG_JOINTS..].fill(0.0);
                }
                a
            });
            cases.push(("policy, arm actions 0", legs_only));
        }
    }
    if !policy_only {
        cases.push((
            "all actions 0",
            episodes(task.clone(), |_| vec![0.0; ENVS * ACTION_DIM]),
        ));
    }
    println!("{ENVS} episodes (seed {SEED}), final error: position cm / orientation deg (bin means); ended early");
    let names: Vec<&str> = cases.iter().map(|(name, _)| *name).collect();
    println!("target distance (m) | n | {}", names.join(" | "));
    let distances: Vec<f32> = cases[0].1.iter().map(|e| e.target_distance).collect();
    for (label, sel) in distance_bins(&distances, &BINS) {
        let cells: Vec<String> = cases
            .iter()
            .map(|(_, infos)| error_cell(infos, &sel, 0))
            .collect();
        println!("{label} | {} | {}", sel.len(), cells.join(" | "));
    }
    println!("\nepisodes ended early, by the first link to touch the terrain (none: another hard constraint)");
    // The robot's link names, in `RobotModel::links` order, from a one-env pool.
    let pool = EnvPool::new(task, 1, SEED).unwrap_or_else(|e| panic!("{e}"));
    let links = pool.envs()[0].world().template().model.link_names();
    for (name, infos) in &cases {
        let mut tally: BTreeMap<&str, usize> = BTreeMap::new();
        for e in infos.iter().filter(|e| e.terminated) {
            let link = e.first_body_contact_link.map_or("none", |l| links[l]);
            *tally.entry(link).or_default() += 1;
        }
        let counts: Vec<String> = tally.iter().map(|(l, n)| format!("{l} {n}")).collect();
        println!("{name}: {}", counts.join(", "));
    }
}
