//! Evaluate a trained policy under the paper's protocol (SPEC §7).
//!
//! ```sh
//! cargo run --release --bin eval -- --checkpoint runs/cpu-seed1/policy.safetensors
//! cargo run --release --bin eval -- --checkpoint models/lunar/policy.safetensors \
//!     --envs 256 --gravity earth --terrain flat --out eval-earth
//! ```
//!
//! Writes `report.md`, `report.json` and four PNG figures into `--out`
//! (default: `eval` beside the checkpoint).

use std::path::PathBuf;

use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use lunar_cat::eval::{run_eval, ActionNoise, EvalOptions};

#[derive(Parser)]
#[command(about = "Evaluate a lunar_cat policy: EE errors, constraint violation time, figures")]
struct Args {
    /// Policy file or checkpoint written by `train`.
    #[arg(long)]
    checkpoint: PathBuf,
    /// Number of episodes, one per environment.
    #[arg(long, default_value_t = 4096)]
    envs: usize,
    /// Seed of targets, spawns, randomisation and noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Terrain preset (flat, rough, craters, hills, curriculum); default: the training terrain.
    #[arg(long)]
    terrain: Option<String>,
    /// Gravity: moon, mars, earth or m/s^2; default: the training gravity.
    #[arg(long)]
    gravity: Option<String>,
    /// Report folder.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Sample actions from the policy's Gaussian, as in training (a diagnostic; the paper's
    /// protocol takes the mean): all of them (`--stochastic` alone), or only the legs' or
    /// the arm's (`--stochastic legs`, `--stochastic arm`).
    #[arg(long, num_args = 0..=1, default_missing_value = "all", value_name = "all|legs|arm")]
    stochastic: Option<ActionNoise>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

fn main() {
    lunar_cat::exit_on_error(run(&Args::parse()));
}

fn run(args: &Args) -> Result<(), String> {
    let opts = EvalOptions {
        checkpoint: args.checkpoint.clone(),
        num_envs: args.envs,
        seed: args.seed,
        terrain: args.terrain.clone(),
        gravity: args.gravity.clone(),
        action_noise: args.stochastic.unwrap_or_default(),
    };
    let out = args.out.clone().unwrap_or_else(|| {
        args.checkpoint
            .parent()
            .unwrap_or(std::path::Path::new("."))
            .join("eval")
    });
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        let bar = ProgressBar::new(0);
        bar.set_style(
            ProgressStyle::with_template("{bar:30} {pos}/{len} policy steps  [{elapsed} < {eta}]")
                .map_err(|e| e.to_string())?,
        );
        bar
    };
    let report = run_eval(&opts, &mut |step, total| {
        bar.set_length(total as u64);
        bar.set_position(step as u64);
    })?;
    bar.finish_and_clear();
    report.write(&out)?;
    let s = report.summary();
    println!(
        "{} episodes in {:.0} s: position error mean {:.2} cm (p90 {:.2}), orientation error \
         mean {:.2} deg (p90 {:.2}); success 5 cm/10 deg {:.1} %; terminated {:.1} %",
        s.episodes,
        report.wall_s,
        100.0 * s.position_error_m.mean,
        100.0 * s.position_error_m.p90,
        s.orientation_error_deg.mean,
        s.orientation_error_deg.p90,
        s.success_5cm_10deg_percent,
        s.terminated_percent
    );
    for v in &s.violation_time {
        println!(
            "  {:16} {} {:.3} % of the time",
            v.name,
            if v.hard { "hard" } else { "soft" },
            v.percent
        );
    }
    println!("report in {}", out.display());
    Ok(())
}
