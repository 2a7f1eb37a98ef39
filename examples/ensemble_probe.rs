//! Is the gain of a policy averaged with its mirror image its symmetry, or that it averages
//! two different controllers? This evaluates the output average of several policy files,
//! (1/K) Σ π_k(o), under `eval`'s protocol and on `eval`'s own episodes (so that its report
//! pairs with theirs in `scripts/compare_reports.py`), and writes the report to OUT.
//!
//! `cargo run --release --example ensemble_probe -- OUT EPISODES POLICY...`
//!
//! The files must share their task config. A file averaged with its mirror image
//! (`mirror-average`) enters as that average. TRAINING_LOG.md, section 30.

use std::path::{Path, PathBuf};

use lunar_cat::eval::{run_eval_actor, EvalOptions};
use lunar_cat::policy_file::load_lunar_policy;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: ensemble_probe OUT EPISODES POLICY...";
    let (Some(out), Some(episodes)) = (args.first(), args.get(1)) else {
        panic!("{usage}");
    };
    let envs: usize = episodes.parse().expect("EPISODES is a count");
    let paths = &args[2..];
    assert!(paths.len() >= 2, "{usage}: give at least two policies");
    let mut policies = Vec::new();
    let mut task = None;
    for path in paths {
        let (policy, t) =
            load_lunar_policy(Path::new(path), envs).unwrap_or_else(|e| panic!("{e}"));
        match &task {
            None => task = Some(t),
            Some(first) => assert_eq!(
                first, &t,
                "{path}: its task config differs from {}",
                paths[0]
            ),
        }
        policies.push(policy);
    }
    // Symmetric if every member is (a file averaged with its mirror image).
    let mirror_averaged = policies.iter().all(|p| p.mirror().is_some());
    let inv_k = 1.0 / policies.len() as f32;
    let mut act = |obs: &[f32]| -> Vec<f32> {
        let mut sum = policies[0].act(obs).to_vec();
        for p in &mut policies[1..] {
            for (s, a) in sum.iter_mut().zip(p.act(obs)) {
                *s += a;
            }
        }
        sum.iter_mut().for_each(|s| *s *= inv_k);
        sum
    };
    let opts = EvalOptions {
        checkpoint: PathBuf::from(format!("ensemble of {}", paths.join(", "))),
        num_envs: envs,
        seed: 0,
        ..EvalOptions::default()
    };
    let report = run_eval_actor(
        &opts,
        task.expect("a task"),
        &mut act,
        mirror_averaged,
        &mut |_, _| {},
    )
    .unwrap_or_else(|e| panic!("{e}"));
    report
        .write(Path::new(out))
        .unwrap_or_else(|e| panic!("{e}"));
    let s = report.summary();
    println!(
        "{envs} episodes: {:.1} cm / {:.1} deg, {:.1} % ended early; report in {out}",
        100.0 * s.position_error_m.mean,
        s.orientation_error_deg.mean,
        s.terminated_percent
    );
}
