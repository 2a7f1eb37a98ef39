//! Gives a trained checkpoint the observations a preset appends (such as
//! `task.observe_stance`'s), so that the run resumes with them instead of starting over.
//!
//! The preset's observation must be the checkpoint's with values appended at the end.
//! The new inputs' first-layer weights and their Adam moments are zero, so the widened
//! policy acts exactly as before. The normaliser's new dimensions start from their mean
//! and variance over one episode of `ENVS` envs (seed 0) run by the checkpoint's own
//! policy, deterministically. Why: the normaliser's count is in the millions, so its
//! statistics for the new inputs would hardly move from wherever they start.
//!
//! The task config and observation layout stored in the output are the preset's. The
//! output is written atomically. Resume it with `train --resume` from a run folder
//! holding it as `checkpoint.safetensors` (and the old run's `metrics.csv`).
//!
//! `cargo run --release --example widen_checkpoint -- IN PRESETS_FILE PRESET OUT`

use std::path::Path;

use cat_rl::widen_checkpoint_inputs;
use lunar_cat::policy_file::{load_lunar_policy, policy_metadata};
use lunar_cat::presets::parse_presets;
use lunar_sim::env::EnvPool;
use policy::io::SafeTensors;
use policy::RunningNorm;

const ENVS: usize = 128;
const SEED: u64 = 0;

fn run(args: &[String]) -> Result<(), String> {
    let [input, presets, name, out] = args else {
        return Err("usage: widen_checkpoint IN PRESETS_FILE PRESET OUT".into());
    };
    let (input, out) = (Path::new(input), Path::new(out));
    let (mut policy, old_task) = load_lunar_policy(input, ENVS)?;
    let text =
        std::fs::read_to_string(presets).map_err(|e| format!("cannot read {presets}: {e}"))?;
    let task = parse_presets(&text)?
        .remove(name.as_str())
        .ok_or_else(|| format!("{presets} has no preset '{name}'"))?
        .task;
    task.validate()?;
    let (old, new) = (old_task.obs_layout(), task.obs_layout());
    if new.len() <= old.len() || new[..old.len()] != old[..] {
        return Err(format!(
            "preset '{name}' does not append observations to the checkpoint's: {old:?} against {new:?}"
        ));
    }
    let (at, dim) = (old_task.obs_dim(), task.obs_dim());
    let n = dim - at;
    let mut pool = EnvPool::new(task.clone(), ENVS, SEED)?;
    pool.reset();
    // The new inputs' statistics, merged step by step as the trainer's normaliser does.
    let mut stats = RunningNorm::new(n, 5.0, 1e-2);
    let (mut narrow, mut appended) = (vec![0.0f32; ENVS * at], vec![0.0f32; ENVS * n]);
    for _ in 0..task.episode_steps() {
        let rows = narrow
            .chunks_exact_mut(at)
            .zip(appended.chunks_exact_mut(n));
        for ((row, tail), wide) in rows.zip(pool.observations().chunks_exact(dim)) {
            row.copy_from_slice(&wide[..at]);
            tail.copy_from_slice(&wide[at..]);
        }
        stats.update(&appended);
        let actions = policy.act(&narrow).to_vec();
        pool.step(&actions)?;
    }
    let (mean, var) = (stats.mean(), stats.var());
    for (label, range) in &new[old.len()..] {
        for k in range.clone() {
            let (m, v) = (mean[k - at], var[k - at]);
            println!(
                "{label}[{}]: mean {m:.4}, std {:.4}",
                k - range.start,
                v.sqrt()
            );
        }
    }
    let st = SafeTensors::read(input).map_err(|e| format!("{}: {e}", input.display()))?;
    let mut wide = widen_checkpoint_inputs(&st, at, mean, var).map_err(|e| e.to_string())?;
    for (key, value) in policy_metadata(&task)? {
        wide.metadata.insert(key.into(), value);
    }
    wide.write_atomic(out)
        .map_err(|e| format!("{}: {e}", out.display()))?;
    println!(
        "{}: {at} -> {dim} observations, written to {}",
        input.display(),
        out.display()
    );
    Ok(())
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Err(e) = run(&args) {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
