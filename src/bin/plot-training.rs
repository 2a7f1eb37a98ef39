//! Learning curves of a training run from its `metrics.csv`: episode return,
//! episode length, final EE position error and the hard-constraint violation
//! rates, one panel each, as trailing means over 25 iterations.
//!
//! `cargo run --release --bin plot-training -- --run runs/cpu-seed1 --out curves.png`

use std::collections::HashMap;
use std::path::PathBuf;

use clap::Parser;
use plotters::prelude::*;

#[derive(Parser)]
#[command(about = "Plot a training run's metrics.csv to a PNG")]
struct Args {
    /// The run folder (holds metrics.csv).
    #[arg(long)]
    run: PathBuf,
    /// Output PNG (default: <run>/curves.png).
    #[arg(long)]
    out: Option<PathBuf>,
}

fn main() {
    lunar_cat::exit_on_error(run(&Args::parse()));
}

fn read_columns(path: &std::path::Path) -> Result<HashMap<String, Vec<f64>>, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .ok_or("metrics.csv is empty")?
        .split(',')
        .collect();
    let mut cols: HashMap<String, Vec<f64>> =
        header.iter().map(|h| (h.to_string(), Vec::new())).collect();
    for line in lines {
        for (h, v) in header.iter().zip(line.split(',')) {
            cols.get_mut(*h)
                .expect("header column")
                .push(v.parse().unwrap_or(f64::NAN));
        }
    }
    Ok(cols)
}

/// Iterations in the trailing window of the plotted means: with few episodes ending
/// per iteration, single iterations are too noisy to read.
const SMOOTHING: usize = 25;

/// The mean of the finite values among the last `window` entries (NaN if there are none).
fn rolling_mean(v: &[f64], window: usize) -> Vec<f64> {
    (0..v.len())
        .map(|i| {
            let w: Vec<f64> = v[i.saturating_sub(window - 1)..=i]
                .iter()
                .copied()
                .filter(|x| x.is_finite())
                .collect();
            if w.is_empty() {
                f64::NAN
            } else {
                w.iter().sum::<f64>() / w.len() as f64
            }
        })
        .collect()
}

fn run(args: &Args) -> Result<(), String> {
    let cols = read_columns(&args.run.join("metrics.csv"))?;
    let x = cols
        .get("iteration")
        .ok_or("metrics.csv has no iteration column")?;
    let panels: [(&str, Vec<&str>); 4] = [
        ("mean episode return", vec!["mean_episode_return"]),
        (
            "mean episode length (policy steps)",
            vec!["mean_episode_length"],
        ),
        (
            "final EE position error (m)",
            vec!["final_position_error_m"],
        ),
        (
            "violation rate per step",
            vec![
                "violation_rate_body_contact",
                "violation_rate_fall",
                "violation_rate_min_height",
                "violation_rate_max_height",
                "violation_rate_foot_impact",
                "violation_rate_joint_velocity",
            ],
        ),
    ];
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.run.join("curves.png"));
    lunar_cat::plots::draw_png(&out, (1200, 800), |root| {
        let areas = root.split_evenly((2, 2));
        // From the run's first row: a resumed run's rows begin where it resumed.
        let x_min = x.iter().cloned().fold(f64::INFINITY, f64::min);
        let x_min = if x_min.is_finite() { x_min } else { 0.0 };
        let x_max = x.iter().cloned().fold(x_min + 1.0, f64::max);
        for (area, (title, keys)) in areas.iter().zip(panels.iter()) {
            let series: Vec<(&str, Vec<f64>)> = keys
                .iter()
                .filter_map(|k| cols.get(*k).map(|v| (*k, rolling_mean(v, SMOOTHING))))
                .collect();
            let finite = series
                .iter()
                .flat_map(|(_, v)| v.iter())
                .filter(|v| v.is_finite());
            let y_max = finite.clone().cloned().fold(f64::MIN, f64::max).max(1e-6) * 1.05;
            let y_min = finite.cloned().fold(f64::MAX, f64::min).min(0.0);
            let mut chart = ChartBuilder::on(area)
                .caption(*title, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(55)
                .build_cartesian_2d(x_min..x_max, y_min..y_max)
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .x_desc("iteration")
                .draw()
                .map_err(|e| e.to_string())?;
            for (k, (name, values)) in series.iter().enumerate() {
                let color = Palette99::pick(k).to_rgba();
                let label = name.trim_start_matches("violation_rate_").to_string();
                chart
                    .draw_series(LineSeries::new(
                        x.iter()
                            .zip(values.iter())
                            .filter(|(_, v)| v.is_finite())
                            .map(|(a, b)| (*a, *b)),
                        color.stroke_width(2),
                    ))
                    .map_err(|e| e.to_string())?
                    .label(label)
                    .legend(move |(x, y)| {
                        PathElement::new([(x, y), (x + 15, y)], color.stroke_width(2))
                    });
            }
            if series.len() > 1 {
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 12))
                    .draw()
                    .map_err(|e| e.to_string())?;
            }
        }
        Ok(())
    })?;
    println!("wrote {}", out.display());
    Ok(())
}
