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
//! (Foxglove) and `run.toml` (the resolved configuration).

use std::path::{Path, PathBuf};
use std::time::Instant;

use cat_rl::runner::{IterationMetrics, Runner};
use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use lunar_cat::lunar_env::LunarVecEnv;
use lunar_cat::metrics::{flatten, MetricsLog};
use lunar_cat::presets::{parse_presets, preset, Preset};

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

fn main() {
    let args = Args::parse();
    if let Err(e) = run(&args) {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

fn load_preset(args: &Args) -> Result<Preset, String> {
    let mut p = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            let mut all = parse_presets(&text)?;
            all.remove(&args.preset)
                .ok_or_else(|| format!("{} has no preset '{}'", path.display(), args.preset))?
        }
        None => preset(&args.preset)?,
    };
    if let Some(n) = args.iterations {
        p.train.max_iterations = n;
    }
    if let Some(n) = args.envs {
        p.num_envs = n;
    }
    if let Some(s) = args.seed {
        p.train.seed = s;
    }
    p.task.validate()?;
    Ok(p)
}

fn run(args: &Args) -> Result<(), String> {
    let mut p = load_preset(args)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("runs/{}-seed{}", args.preset, p.train.seed)));
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let checkpoint = out.join("checkpoint.safetensors");
    if !args.resume && checkpoint.exists() {
        return Err(format!(
            "{} already holds a run; pass --resume to continue it, or choose another --out",
            out.display()
        ));
    }
    if args.resume && !checkpoint.exists() {
        return Err(format!(
            "--resume: no checkpoint at {}",
            checkpoint.display()
        ));
    }
    p.train.checkpoint_path = Some(checkpoint.clone());
    write_atomic(
        &out.join("run.toml"),
        &toml::to_string(&p).map_err(|e| e.to_string())?,
    )?;

    let env = LunarVecEnv::new(p.task.clone(), p.num_envs, p.train.seed)?;
    let mut runner = Runner::new(env, p.train.clone()).map_err(|e| e.to_string())?;
    if args.resume {
        runner
            .load_checkpoint(&checkpoint)
            .map_err(|e| e.to_string())?;
    }
    let start_iteration = runner.iteration();
    let total = p.train.max_iterations;
    if start_iteration >= total {
        return Err(format!(
            "the run already has {start_iteration} of {total} iterations; raise --iterations"
        ));
    }
    let mut log = MetricsLog::open(
        &out.join("metrics.csv"),
        &out.join(format!("metrics-{start_iteration}.mcap")),
    )?;
    println!(
        "training '{}' on {} envs ({} steps each per iteration), iterations {}..{}, into {}",
        args.preset,
        p.num_envs,
        p.train.num_steps_per_env,
        start_iteration,
        total,
        out.display()
    );
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        let bar = ProgressBar::new(total as u64);
        bar.set_style(
            ProgressStyle::with_template("{bar:30} {pos}/{len} it  {msg}  [{elapsed} < {eta}]")
                .map_err(|e| e.to_string())?,
        );
        bar.set_position(start_iteration as u64);
        bar
    };
    let started = Instant::now();
    let mut last: Option<IterationMetrics> = None;
    let mut log_error = None;
    let result = runner.train(total - start_iteration, |m| {
        let record = flatten(m);
        if let Err(e) = log.write(&record) {
            log_error = Some(e);
            return false;
        }
        let info = |k: &str| m.env_info.iter().find(|(n, _)| n == k).map(|(_, v)| *v);
        let msg = format!(
            "{:.0} samples/s  reward {:.3}  EE err {}  std {:.2}",
            m.timing.samples_per_s,
            m.mean_reward,
            info("final_position_error_m").map_or("-".into(), |v| format!("{:.3} m", v)),
            m.action_std
        );
        if args.quiet {
            println!("it {} {msg}", m.iteration);
        }
        bar.set_message(msg);
        bar.inc(1);
        last = Some(m.clone());
        true
    });
    bar.finish();
    log.finish()?;
    if let Some(e) = log_error {
        return Err(format!("metrics log: {e}"));
    }
    result.map_err(|e| e.to_string())?;
    runner
        .save_policy(&out.join("policy.safetensors"))
        .map_err(|e| e.to_string())?;
    summary(&out, last.as_ref(), started.elapsed().as_secs_f64());
    Ok(())
}

fn summary(out: &Path, m: Option<&IterationMetrics>, secs: f64) {
    println!("done in {:.1} min; files in {}", secs / 60.0, out.display());
    if let Some(m) = m {
        println!(
            "  iteration {}: {} env steps, mean reward {:.3}, episode return {}, action std {:.3}",
            m.iteration,
            m.total_env_steps,
            m.mean_reward,
            m.mean_episode_return
                .map_or("-".into(), |v| format!("{v:.1}")),
            m.action_std
        );
        for (k, v) in &m.env_info {
            println!("  {k}: {v:.4}");
        }
        for c in &m.constraints {
            println!(
                "  {:16} violation rate {:.4}  mean p {:.4}",
                c.name, c.violation_rate, c.mean_p
            );
        }
    }
}

fn write_atomic(path: &Path, text: &str) -> Result<(), String> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).map_err(|e| format!("cannot write {}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("cannot write {}: {e}", path.display()))
}
