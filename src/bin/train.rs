//! Train a CaT-PPO policy on the lunar reach task.
//!
//! ```sh
//! cargo run --release --bin train                          # the `cpu` preset
//! cargo run --release --bin train -- --preset paper
//! cargo run --release --bin train -- --iterations 50 --envs 64 --seed 3 --out runs/try
//! cargo run --release --bin train -- --out runs/try --resume
//! ```
//!
//! Writes to `--out` (default `runs/<preset>-seed<seed>`): `checkpoint.safetensors`
//! (exact resume; atomic, every `checkpoint_every` iterations and at the end),
//! `policy.safetensors` (deployable), `metrics.csv`, `metrics-<first iteration>.mcap`
//! (Foxglove) and `run.toml` (the resolved configuration). The work is done by
//! [`lunar_cat::training`]; this binary adds the command line, the progress bar and
//! the stop on Ctrl-C or SIGTERM: the iteration under way finishes, the checkpoint is
//! written, and the binary exits with status 130, so `--resume` loses nothing. A second
//! Ctrl-C exits at once (the last periodic checkpoint stays intact: writes are atomic).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use cat_rl::runner::IterationMetrics;
use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use lunar_cat::training::{
    iteration_message, plan_message, run_training, TrainOptions, TrainPlan, TrainProgress,
};

#[derive(Parser)]
#[command(about = "Train a CaT-PPO policy for the Go2 + WX250s lunar reach task")]
struct Args {
    /// Embedded preset: cpu (laptop, ~1 h), paper (SPEC §6), smoke (a minute).
    #[arg(long, default_value = "cpu")]
    preset: String,
    /// A TOML presets file to read the preset from instead of the embedded one.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override the number of iterations.
    #[arg(long)]
    iterations: Option<usize>,
    /// Override the number of environments.
    #[arg(long)]
    envs: Option<usize>,
    /// Override the seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Output folder.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Continue from `<out>/checkpoint.safetensors`.
    #[arg(long)]
    resume: bool,
    /// No progress bar (logs one line per iteration instead).
    #[arg(long)]
    quiet: bool,
}

/// Set by the first Ctrl-C or SIGTERM; read once per iteration.
static STOP: AtomicBool = AtomicBool::new(false);

/// Exit status after a stop by signal (128 + SIGINT, the shell's convention).
const STOPPED: i32 = 130;

/// The terminal display: a progress bar with ETA, or one line per iteration.
struct Display<'a> {
    opts: &'a TrainOptions,
    quiet: bool,
    bar: ProgressBar,
}

impl TrainProgress for Display<'_> {
    fn start(&mut self, plan: &TrainPlan) -> Result<(), String> {
        println!("{}", plan_message(self.opts, plan));
        if !self.quiet {
            let bar = ProgressBar::new(plan.total_iterations as u64);
            bar.set_style(
                ProgressStyle::with_template("{bar:30} {pos}/{len} it  {msg}  [{elapsed} < {eta}]")
                    .map_err(|e| e.to_string())?,
            );
            bar.set_position(plan.start_iteration as u64);
            self.bar = bar;
        }
        Ok(())
    }

    fn iteration(&mut self, m: &IterationMetrics) -> bool {
        let msg = iteration_message(m);
        if self.quiet {
            println!("it {} {msg}", m.iteration);
        }
        self.bar.set_message(msg);
        self.bar.inc(1);
        if STOP.load(Ordering::SeqCst) {
            self.bar.suspend(|| {
                println!(
                    "stopped by signal after iteration {}; writing the checkpoint \
                     (resume with --resume)",
                    m.iteration
                )
            });
            return false;
        }
        true
    }
}

fn main() {
    let args = Args::parse();
    let opts = TrainOptions {
        preset: args.preset,
        config: args.config,
        iterations: args.iterations,
        envs: args.envs,
        seed: args.seed,
        out: args.out,
        resume: args.resume,
    };
    let mut display = Display {
        opts: &opts,
        quiet: args.quiet,
        bar: ProgressBar::hidden(),
    };
    let handler = ctrlc::set_handler(|| {
        if STOP.swap(true, Ordering::SeqCst) {
            std::process::exit(STOPPED);
        }
    });
    if let Err(e) = handler {
        lunar_cat::exit_on_error(Err(format!("cannot install the Ctrl-C handler: {e}")));
    }
    let result = run_training(&opts, &mut display);
    display.bar.finish();
    lunar_cat::exit_on_error(result.map(|summary| print!("{}", summary.report())));
    if STOP.load(Ordering::SeqCst) {
        std::process::exit(STOPPED);
    }
}
