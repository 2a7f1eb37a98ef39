//! Env-pool throughput and memory, printed as JSON.
//!
//! `cargo run --release --bin bench-env -- --envs 256 --decimation 2`
//! `cargo run --release --bin bench-env -- --memory-envs 4096`
//!
//! Throughput: policy steps/s × envs of the full task (actions → delayed PD
//! targets → physics → observations, rewards, violations, auto-reset), and the
//! same worlds stepped bare (physics only, same threads and chunks), interleaved
//! in the same run; `overhead` is env time / physics time − 1.

use std::time::Instant;

use clap::Parser;
use lunar_sim::env::EnvPool;
use lunar_sim::task::{TaskConfig, ACTION_DIM};
use rayon::prelude::*;

#[derive(Parser)]
#[command(about = "Time the lunar env pool against raw physics; or measure its memory")]
struct Args {
    /// Environments.
    #[arg(long, default_value_t = 256)]
    envs: usize,
    /// Physics steps per policy step.
    #[arg(long, default_value_t = 2)]
    decimation: usize,
    /// Policy steps to time.
    #[arg(long, default_value_t = 100)]
    steps: usize,
    /// Instead of timing, build this many envs and report the resident memory.
    #[arg(long)]
    memory_envs: Option<usize>,
}

/// Resident set size of this process, bytes (Linux).
fn rss_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
        })
        .map_or(0, |kb| kb * 1024)
}

fn main() {
    let args = Args::parse();
    let cfg = TaskConfig {
        decimation: args.decimation,
        ..TaskConfig::default()
    };
    if let Some(n) = args.memory_envs {
        let before = rss_bytes();
        let pool = EnvPool::new(cfg, n, 0).unwrap_or_else(|e| fail(&e));
        let after = rss_bytes();
        println!(
            "{}",
            serde_json::json!({
                "envs": pool.num_envs(),
                "rss_before_bytes": before,
                "rss_after_bytes": after,
                "bytes_per_env": (after - before) as f64 / n as f64,
                "total_gib": after as f64 / (1u64 << 30) as f64,
            })
        );
        return;
    }
    let mut pool = EnvPool::new(cfg.clone(), args.envs, 0).unwrap_or_else(|e| fail(&e));
    let actions = vec![0.0f32; args.envs * ACTION_DIM];
    for _ in 0..10 {
        pool.step(&actions).unwrap_or_else(|e| fail(&e));
    }
    // Interleave the two in 5 rounds so that machine load hits both alike.
    let (mut env_secs, mut physics_secs, mut resets) = (0.0, 0.0, 0usize);
    let per_round = args.steps.div_ceil(5);
    for _ in 0..5 {
        let start = Instant::now();
        for _ in 0..per_round {
            pool.step(&actions).unwrap_or_else(|e| fail(&e));
            resets += pool.finished().iter().filter(|f| f.is_some()).count();
        }
        env_secs += start.elapsed().as_secs_f64();
        // The same worlds, in the same states, stepped bare.
        let chunk = args.envs.div_ceil(rayon::current_num_threads());
        let start = Instant::now();
        for _ in 0..per_round {
            pool.envs_mut().par_chunks_mut(chunk).for_each(|envs| {
                for env in envs {
                    for _ in 0..args.decimation {
                        env.world_mut().step();
                    }
                }
            });
        }
        physics_secs += start.elapsed().as_secs_f64();
    }
    let samples = (args.envs * per_round * 5) as f64;
    println!(
        "{}",
        serde_json::json!({
            "envs": args.envs,
            "decimation": args.decimation,
            "threads": rayon::current_num_threads(),
            "env_steps_per_s": samples / env_secs,
            "physics_steps_per_s": samples * args.decimation as f64 / env_secs,
            "raw_physics_steps_per_s": samples * args.decimation as f64 / physics_secs,
            "overhead": env_secs / physics_secs - 1.0,
            "resets_per_env_step": resets as f64 / samples,
        })
    );
}

fn fail(msg: &str) -> ! {
    eprintln!("error: {msg}");
    std::process::exit(2)
}
