//! The same policy and episode on the Moon and on Earth: base height above the
//! ground and joint power over time, to look for the low-gravity hops the paper
//! describes. Writes a PNG with both traces and a CSV of the numbers.
//!
//! ```sh
//! cargo run --release --bin gravity-traces -- --checkpoint models/lunar-cpu/policy.safetensors \
//!     --out models/lunar-cpu/gravity_traces.png
//! ```

use std::path::PathBuf;

use clap::Parser;
use lunar_cat::eval::parse_gravity;
use lunar_cat::policy_file::load_lunar_policy;
use lunar_cat::write_atomic;
use lunar_sim::env::task_shared;
use lunar_sim::task::reward::joint_power;
use lunar_sim::task::Env;
use lunar_sim::world::{World, WorldTemplate};
use plotters::prelude::*;

#[derive(Parser)]
#[command(about = "Base height and joint power over one episode, Moon against Earth")]
struct Args {
    /// Policy file or checkpoint written by `train`.
    #[arg(long)]
    checkpoint: PathBuf,
    /// Output PNG (a CSV with the same name is written beside it).
    #[arg(long, default_value = "gravity_traces.png")]
    out: PathBuf,
    /// Seed of the episode (the same target and spawn under both gravities).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Gravities to compare.
    #[arg(long, default_values_t = ["moon".to_string(), "earth".to_string()])]
    gravity: Vec<String>,
}

/// (time s, base height m, joint power W) per policy step.
type Trace = Vec<(f64, f64, f64)>;

fn main() {
    lunar_cat::exit_on_error(run(&Args::parse()));
}

fn trace(args: &Args, gravity: &str) -> Result<Trace, String> {
    let (mut policy, mut task) = load_lunar_policy(&args.checkpoint, 1)?;
    task.world.gravity = parse_gravity(gravity)?;
    task.command.use_paper_protocol();
    task.validate()?;
    let template = WorldTemplate::new(task.world.clone())?;
    let shared = task_shared(task.clone(), &template);
    let mut env = Env::new(World::new(template), &shared, args.seed);
    env.reset(&shared);
    let mut obs = vec![0.0f32; task.obs_dim()];
    let dt = task.policy_dt() as f64;
    let mut out = Vec::new();
    loop {
        env.observe(&shared, &mut obs);
        let action = policy.act(&obs).to_vec();
        let r = env.step(&action, &shared);
        let w = env.world();
        let power = joint_power(w.qd(), w.tau());
        out.push((
            out.len() as f64 * dt + dt,
            w.base_height() as f64,
            power as f64,
        ));
        if r.terminated || r.truncated {
            return Ok(out);
        }
    }
}

fn run(args: &Args) -> Result<(), String> {
    let traces: Vec<(String, Trace)> = args
        .gravity
        .iter()
        .map(|g| trace(args, g).map(|t| (g.clone(), t)))
        .collect::<Result<_, _>>()?;
    let mut csv = String::from("gravity,time_s,base_height_m,joint_power_w\n");
    for (g, t) in &traces {
        for (time, h, p) in t {
            csv += &format!("{g},{time:.3},{h:.5},{p:.3}\n");
        }
    }
    write_atomic(&args.out.with_extension("csv"), csv.as_bytes())?;
    let t_max = traces
        .iter()
        .flat_map(|(_, t)| t.last().map(|x| x.0))
        .fold(0.1, f64::max);
    let max_of = |k: usize| {
        traces
            .iter()
            .flat_map(|(_, t)| t.iter().map(move |x| if k == 1 { x.1 } else { x.2 }))
            .fold(1e-3, f64::max)
            * 1.1
    };
    let (h_max, p_max) = (max_of(1), max_of(2));
    lunar_cat::plots::draw_png(&args.out, (1000, 700), |root| {
        let panels = root.split_evenly((2, 1));
        for (k, area) in panels.iter().enumerate() {
            let (title, y_max) = if k == 0 {
                ("base height above the ground (m)", h_max)
            } else {
                ("joint power Σ|q̇·τ| (W)", p_max)
            };
            let mut chart = ChartBuilder::on(area)
                .caption(title, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(55)
                .build_cartesian_2d(0.0..t_max, 0.0..y_max)
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .x_desc("time (s)")
                .draw()
                .map_err(|e| e.to_string())?;
            for (i, (g, t)) in traces.iter().enumerate() {
                let color = Palette99::pick(i).to_rgba();
                chart
                    .draw_series(LineSeries::new(
                        t.iter().map(|x| (x.0, if k == 0 { x.1 } else { x.2 })),
                        color.stroke_width(2),
                    ))
                    .map_err(|e| e.to_string())?
                    .label(g.clone())
                    .legend(move |(x, y)| {
                        PathElement::new([(x, y), (x + 15, y)], color.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(|e| e.to_string())?;
        }
        Ok(())
    })?;
    for (g, t) in &traces {
        let n = t.len() as f64;
        let mean_h = t.iter().map(|x| x.1).sum::<f64>() / n;
        let range_h = t.iter().map(|x| x.1).fold(f64::MIN, f64::max)
            - t.iter().map(|x| x.1).fold(f64::MAX, f64::min);
        let mean_p = t.iter().map(|x| x.2).sum::<f64>() / n;
        println!(
            "{g}: {} steps, base height mean {mean_h:.3} m (range {range_h:.3} m), joint power mean {mean_p:.1} W",
            t.len()
        );
    }
    println!("wrote {}", args.out.display());
    Ok(())
}
