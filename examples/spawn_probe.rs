//! How close to the terrain does the spawn set the robot's links other than its feet?
//! For the first episode of each of `N` envs of a policy's task (the protocol's episodes,
//! one per env, for `eval --envs N --seed SEED`), it prints a CSV row per env: the
//! least distance from a body collider to the terrain at the spawn, m (negative in the
//! terrain), and that collider's link (TRAINING_LOG.md, section 45). `SPAWN_CLEARANCE`
//! (m) replaces the task's `robot.spawn_clearance`: 0 gives the drawn points, the spawn
//! before section 45.
//!
//! `cargo run --release --example spawn_probe -- POLICY_FILE [N] [SEED] [SPAWN_CLEARANCE]`
//! (4096, 0 and the task's own by default)

use std::path::Path;

use lunar_cat::policy_file::load_lunar_policy;
use lunar_sim::env::EnvPool;

/// Distances beyond this, m, print as `inf`.
const RANGE: f32 = 0.5;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args
        .get(1)
        .expect("usage: spawn_probe POLICY_FILE [N] [SEED] [SPAWN_CLEARANCE]");
    let envs: usize = args
        .get(2)
        .map_or(4096, |s| s.parse().expect("N is a count"));
    let seed: u64 = args
        .get(3)
        .map_or(0, |s| s.parse().expect("SEED is an integer"));
    let (_, mut task) = load_lunar_policy(Path::new(path), envs).unwrap_or_else(|e| panic!("{e}"));
    if let Some(s) = args.get(4) {
        task.world.robot.spawn_clearance = s.parse().expect("SPAWN_CLEARANCE is in m");
    }
    // As `eval` runs it; the spawn is drawn before the target, so its spawns are the
    // same either way.
    task.command.use_paper_protocol();
    let pool = EnvPool::new(task, envs, seed).unwrap_or_else(|e| panic!("{e}"));
    let links = pool.envs()[0].world().template().model.link_names();
    println!("env,clearance_m,link");
    for (i, env) in pool.envs().iter().enumerate() {
        let (clearance, link) = env.world().body_clearance(RANGE);
        println!("{i},{clearance:.5},{}", links[link]);
    }
}
