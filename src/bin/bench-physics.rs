//! Physics throughput, printed as JSON for `benches/compare_mujoco.py`, which
//! times MuJoCo on the same URDF in the same run and reports the ratio.
//!
//! `cargo run --release --bin bench-physics -- --worlds 256 --steps 400`
//!
//! Measures, on the default lunar world (rough terrain, robot standing under PD):
//! one world's µs per physics step; a pool's physics steps per second on the
//! rayon threads available; and heap allocations per world step (counted by a
//! wrapping global allocator: all of them are Rapier's, the world and pool add none).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use clap::Parser;
use lunar_sim::config::{WorldConfig, NUM_JOINTS};
use lunar_sim::pool::WorldPool;
use lunar_sim::terrain::{TerrainConfig, TerrainPreset};
use lunar_sim::world::{World, WorldTemplate};

struct Counting;
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

// SAFETY: defers to the system allocator; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[derive(Parser)]
#[command(about = "Time lunar-sim's physics step (single world and pool); prints JSON")]
struct Args {
    /// Worlds in the pool.
    #[arg(long, default_value_t = 256)]
    worlds: usize,
    /// Physics steps per world in the pool measurement.
    #[arg(long, default_value_t = 400)]
    steps: usize,
    /// Steps for the single-world measurement.
    #[arg(long, default_value_t = 3000)]
    single_steps: usize,
    /// Print the robot's PD gains, limits and default pose as JSON, and exit.
    #[arg(long)]
    print_robot: bool,
    /// Terrain preset (flat, rough, craters, hills, curriculum).
    #[arg(long, default_value = "rough")]
    preset: TerrainPreset,
}

fn main() {
    let args = Args::parse();
    if args.print_robot {
        let r = WorldConfig::default().robot;
        let json = serde_json::json!({
            "kp": r.per_joint(|g| g.kp), "kd": r.per_joint(|g| g.kd),
            "armature": r.per_joint(|g| g.armature), "effort": r.effort_limit,
            "default_q": r.default_q, "spawn_height": r.spawn_height,
        });
        println!("{json}");
        return;
    }
    let config = WorldConfig {
        terrain: TerrainConfig::preset(args.preset, 0),
        ..WorldConfig::default()
    };
    let template = WorldTemplate::new(config).unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(2)
    });

    let mut world = World::new(template.clone());
    for _ in 0..200 {
        world.step();
    }
    let a0 = ALLOCATIONS.load(Ordering::Relaxed);
    let start = Instant::now();
    for _ in 0..args.single_steps {
        world.step();
    }
    let single_us = start.elapsed().as_secs_f64() / args.single_steps as f64 * 1e6;
    let allocs = (ALLOCATIONS.load(Ordering::Relaxed) - a0) as f64 / args.single_steps as f64;

    let mut pool = WorldPool::new(&template, args.worlds);
    let targets: Vec<f32> = pool
        .worlds()
        .iter()
        .flat_map(|w| w.template().config.robot.default_q)
        .collect();
    assert_eq!(targets.len(), args.worlds * NUM_JOINTS);
    // Warm-up: settle onto the ground. Then two physics steps per call, as at
    // the policy's decimation of 2.
    pool.step(&targets, 50);
    let calls = args.steps / 2;
    let start = Instant::now();
    for _ in 0..calls {
        pool.step(&targets, 2);
    }
    let pool_secs = start.elapsed().as_secs_f64();
    let pool_steps_per_s = (calls * 2 * args.worlds) as f64 / pool_secs;
    println!(
        "{}",
        serde_json::json!({
            "single_world_us_per_step": single_us,
            "allocations_per_step": allocs,
            "pool_worlds": args.worlds,
            "pool_threads": rayon::current_num_threads(),
            "pool_steps_per_s": pool_steps_per_s,
            "preset": args.preset.name(),
        })
    );
}
