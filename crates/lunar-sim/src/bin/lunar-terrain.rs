//! `lunar-terrain`: generate a seeded lunar terrain and render it to PNG.
//!
//! ```text
//! cargo run -p lunar-sim --release --bin lunar-terrain -- --preset curriculum --seed 1 --out terrain.png
//! ```
//! Prints a one-line summary (grid size, height range, crater and rock counts, timing). Bad input
//! exits with code 2 and a message; I/O failures exit with code 1.

use clap::Parser;
use lunar_sim::terrain::{
    generate_with_features, render_png, render_size, RenderOptions, TerrainConfig, TerrainPreset,
};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// Generate a seeded lunar terrain (docs/TERRAIN.md) and render it as a PNG
/// (height colour map × hillshade, north up).
#[derive(Parser, Debug)]
#[command(name = "lunar-terrain", version)]
struct Args {
    /// Preset: flat, rough, craters, hills or curriculum.
    #[arg(long, default_value = "rough", value_parser = parse_preset)]
    preset: TerrainPreset,
    /// Seed of the generator.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Grid spacing, m (preset default 0.05).
    #[arg(long, allow_negative_numbers = true)]
    cell: Option<f32>,
    /// Tile edge, m (preset default 8).
    #[arg(long, allow_negative_numbers = true)]
    tile_size: Option<f32>,
    /// Number of tile rows along x (curriculum: difficulty levels).
    #[arg(long)]
    rows: Option<usize>,
    /// Number of tile columns along y (curriculum: terrain kinds).
    #[arg(long)]
    cols: Option<usize>,
    /// Feature scale in [0, 1] (curriculum: difficulty of the last row).
    #[arg(long, allow_negative_numbers = true)]
    difficulty: Option<f32>,
    /// Output PNG path.
    #[arg(long, default_value = "terrain.png")]
    out: PathBuf,
    /// Longest image side, pixels (the grid is box-downsampled to fit; 0 = full resolution).
    #[arg(long, default_value_t = 1024)]
    max_px: usize,
    /// Draw tile borders (default: only for the curriculum preset).
    #[arg(long)]
    borders: Option<bool>,
}

fn parse_preset(s: &str) -> Result<TerrainPreset, String> {
    s.parse()
}

fn main() -> ExitCode {
    let args = Args::parse();
    let mut cfg = TerrainConfig::preset(args.preset, args.seed);
    if let Some(v) = args.cell {
        cfg.cell = v;
    }
    if let Some(v) = args.tile_size {
        cfg.tile_size = v;
    }
    if let Some(v) = args.rows {
        cfg.rows = v;
    }
    if let Some(v) = args.cols {
        cfg.cols = v;
    }
    if let Some(v) = args.difficulty {
        cfg.difficulty = v;
    }
    let t0 = Instant::now();
    let (terrain, features) = match generate_with_features(&cfg) {
        Ok(v) => v,
        Err(e) => {
            eprintln!("lunar-terrain: invalid terrain configuration: {e}");
            return ExitCode::from(2);
        }
    };
    let gen_s = t0.elapsed().as_secs_f64();
    let opts = RenderOptions {
        max_px: args.max_px,
        tile_borders: args
            .borders
            .unwrap_or(cfg.preset == TerrainPreset::Curriculum),
        ..RenderOptions::default()
    };
    let t1 = Instant::now();
    if let Err(e) = render_png(&terrain, &args.out, &opts) {
        eprintln!("lunar-terrain: cannot write {}: {e}", args.out.display());
        return ExitCode::from(1);
    }
    let render_s = t1.elapsed().as_secs_f64();
    let g = &terrain.grid;
    let (lo, hi) = g.min_max();
    let (min, max) = g.extent();
    let (w, h) = render_size(&terrain, args.max_px);
    println!(
        "{} seed {}: {} x {} samples of {} m ({:.1} m x {:.1} m, {} tiles), height {:.3} .. {:.3} m, \
         {} craters, {} rocks; generated in {:.3} s, rendered {}x{} px in {:.3} s -> {}",
        cfg.preset,
        cfg.seed,
        g.nx,
        g.ny,
        g.cell,
        max[0] - min[0],
        max[1] - min[1],
        terrain.tiles.len(),
        lo,
        hi,
        features.craters.len(),
        features.rocks.len(),
        gen_s,
        w,
        h,
        render_s,
        args.out.display()
    );
    ExitCode::SUCCESS
}
