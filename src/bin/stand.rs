//! Stand the robot in its default pose on generated lunar terrain and report
//! how steady it is: the smallest end-to-end job the physics world can do.
//!
//! `cargo run --release --bin stand -- --preset rough --seconds 10`

use clap::Parser;
use lunar_sim::config::{Gravity, WorldConfig};
use lunar_sim::terrain::{TerrainConfig, TerrainPreset};
use lunar_sim::world::{World, WorldTemplate};

#[derive(Parser)]
#[command(
    about = "Stand the Go2 + WX250s on lunar terrain and report base height, foot slip and load"
)]
struct Args {
    /// Terrain preset: flat, rough, craters, hills or curriculum.
    #[arg(long, default_value = "rough")]
    preset: String,
    /// Gravity: moon, mars or earth.
    #[arg(long, default_value = "moon")]
    gravity: String,
    /// Terrain seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Simulated seconds.
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
}

fn parse<T: serde::de::DeserializeOwned>(what: &str, value: &str) -> Result<T, String> {
    serde_json::from_value(serde_json::Value::String(value.to_string()))
        .map_err(|_| format!("unknown {what} '{value}'"))
}

fn run(args: &Args) -> Result<(), String> {
    let preset: TerrainPreset = parse("terrain preset", &args.preset)?;
    let gravity: Gravity = parse("gravity", &args.gravity)?;
    let config = WorldConfig {
        gravity,
        terrain: TerrainConfig::preset(preset, args.seed),
        ..WorldConfig::default()
    };
    let template = WorldTemplate::new(config)?;
    let mut world = World::new(template);
    let steps = (args.seconds / world.dt() as f64).round() as usize;
    let weight = world.template().model.total_mass * world.gravity().length();
    let (mut zmin, mut zmax, mut load) = (f32::INFINITY, f32::NEG_INFINITY, 0.0f64);
    let settle = steps / 10;
    let start = std::time::Instant::now();
    for k in 0..steps {
        world.step();
        if k >= settle {
            let h = world.base_height();
            zmin = zmin.min(h);
            zmax = zmax.max(h);
            load += world.foot_forces().iter().sum::<f32>() as f64;
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let measured = (steps - settle).max(1) as f64;
    println!(
        "stood {:.1} s on '{}' at {:.2} m/s^2: base height {:.4}..{:.4} m, foot load / weight {:.4}, {:.1} us/step",
        args.seconds,
        args.preset,
        world.gravity().length(),
        zmin,
        zmax,
        load / measured / weight as f64,
        wall / steps as f64 * 1e6
    );
    Ok(())
}

fn main() {
    lunar_cat::exit_on_error(run(&Args::parse()));
}
