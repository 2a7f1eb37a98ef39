//! Where the commanded end-effector targets fall: 10 000 draws of the task's
//! command sampler, plotted in the robot's spawn frame (top view, and height
//! above the local ground against horizontal distance).
//!
//! `cargo run --release --bin plot-targets -- --out docs/img/targets.png`

use std::path::PathBuf;

use clap::Parser;
use lunar_sim::env::EnvPool;
use lunar_sim::task::TaskConfig;
use lunar_sim::world::heading;
use plotters::prelude::*;
use rapier3d::prelude::*;

#[derive(Parser)]
#[command(about = "Plot 10k samples of the target sampler to a PNG")]
struct Args {
    /// Output PNG.
    #[arg(long, default_value = "targets.png")]
    out: PathBuf,
    /// Number of targets.
    #[arg(long, default_value_t = 10_000)]
    samples: usize,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

fn main() {
    lunar_cat::exit_on_error(run(&Args::parse()));
}

fn run(args: &Args) -> Result<(), String> {
    let mut pool = EnvPool::new(TaskConfig::default(), 1, args.seed)?;
    let cfg = pool.shared().config.command.clone();
    let mut top = Vec::with_capacity(args.samples);
    let mut side = Vec::with_capacity(args.samples);
    for _ in 0..args.samples {
        pool.reset_env(0);
        let env = &pool.envs()[0];
        let base = env.world().base_pose();
        let t = env.target().translation;
        // Into the spawn frame: origin under the base, x along its heading.
        let d = Rotation::from_rotation_z(-heading(base.rotation)) * (t - base.translation);
        let ground = env.world().ground().height_at(t.x, t.y);
        top.push((d.x, d.y));
        side.push(((d.x * d.x + d.y * d.y).sqrt(), t.z - ground));
    }
    lunar_cat::plots::draw_png(&args.out, (1100, 520), |root| {
        let (left, right) = root.split_horizontally(520);
        let r = cfg.radius as f64;
        let mut chart = ChartBuilder::on(&left)
            .caption(
                format!("{} targets, top view (robot frame)", args.samples),
                ("sans-serif", 20),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(-r * 1.1..r * 1.1, -r * 1.1..r * 1.1)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("x along heading (m)")
            .y_desc("y (m)")
            .draw()
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(
                top.iter()
                    .map(|(x, y)| Circle::new((*x as f64, *y as f64), 1, BLUE.mix(0.3).filled())),
            )
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(LineSeries::new(
                (0..=100).map(|k| {
                    let a = k as f64 / 100.0 * std::f64::consts::TAU;
                    (r * a.cos(), r * a.sin())
                }),
                RED.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?;
        let (h0, h1) = (
            cfg.min_height as f64,
            (cfg.min_height + cfg.height_span) as f64,
        );
        let mut chart = ChartBuilder::on(&right)
            .caption("height above the local ground", ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..r * 1.1, 0.0..h1 * 1.15)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("horizontal distance from the robot (m)")
            .y_desc("height (m)")
            .draw()
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(
                side.iter()
                    .map(|(d, h)| Circle::new((*d as f64, *h as f64), 1, BLUE.mix(0.3).filled())),
            )
            .map_err(|e| e.to_string())?;
        for h in [h0, h1] {
            chart
                .draw_series(LineSeries::new([(0.0, h), (r, h)], RED.stroke_width(2)))
                .map_err(|e| e.to_string())?;
        }
        Ok(())
    })?;
    println!("wrote {} ({} targets)", args.out.display(), args.samples);
    Ok(())
}
