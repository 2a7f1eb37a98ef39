//! `eval --stochastic`: actions sampled from the policy's Gaussian (a diagnostic beside the
//! paper's protocol, TRAINING_LOG §33). The noise has the policy's σ, leaves the episodes'
//! targets those of the deterministic evaluation (the reports pair), and is reproducible.

use std::path::{Path, PathBuf};

use lunar_cat::eval::{add_action_noise, run_eval, run_eval_actor, EvalOptions};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn committed_policy() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("models/lunar-cpu/policy.safetensors")
}

#[test]
fn action_noise_has_the_given_sigma_per_action() {
    let sigma = [0.0f32, 2.0, 0.5];
    let rows = 20_000;
    let mut actions: Vec<f32> = (0..rows * 3).map(|i| (i % 3) as f32).collect();
    add_action_noise(&mut actions, &sigma, &mut ChaCha8Rng::seed_from_u64(3));
    for (j, &s) in sigma.iter().enumerate() {
        let col: Vec<f64> = actions
            .iter()
            .skip(j)
            .step_by(3)
            .map(|&a| a as f64)
            .collect();
        let mean = col.iter().sum::<f64>() / rows as f64;
        let sd = (col.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / (rows - 1) as f64).sqrt();
        // Mean j (the action's own value) within 4 standard errors, σ within 3 %.
        assert!((mean - j as f64).abs() <= 4.0 * s as f64 / (rows as f64).sqrt() + 1e-9);
        assert!(
            (sd - s as f64).abs() <= 0.03 * s as f64 + 1e-9,
            "action {j}: sd {sd}"
        );
    }
}

#[test]
fn stochastic_eval_pairs_with_the_deterministic_one_and_repeats() {
    let opts = EvalOptions {
        checkpoint: committed_policy(),
        num_envs: 3,
        seed: 5,
        ..EvalOptions::default()
    };
    let noisy = EvalOptions {
        stochastic: true,
        ..opts.clone()
    };
    let mean = run_eval(&opts, &mut |_, _| {}).expect("deterministic eval");
    let a = run_eval(&noisy, &mut |_, _| {}).expect("stochastic eval");
    let b = run_eval(&noisy, &mut |_, _| {}).expect("stochastic eval again");
    let field = |r: &lunar_cat::eval::EvalReport, k: &str| -> Vec<f64> {
        r.to_json()["episodes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e[k].as_f64().unwrap())
            .collect()
    };
    // The same targets: the action noise has its own stream.
    assert_eq!(
        field(&mean, "target_distance_m"),
        field(&a, "target_distance_m")
    );
    // The noise changes the episodes, and the same seed repeats them.
    assert_ne!(
        field(&mean, "position_error_m"),
        field(&a, "position_error_m")
    );
    assert_eq!(field(&a, "position_error_m"), field(&b, "position_error_m"));
    assert_eq!(a.to_json()["stochastic_actions"], true);
    assert_eq!(mean.to_json()["stochastic_actions"], false);
    assert!(a.markdown().contains("not the paper's protocol"));
    assert!(!mean.markdown().contains("not the paper's protocol"));
}

#[test]
fn stochastic_eval_refuses_an_actor_of_its_own() {
    let opts = EvalOptions {
        num_envs: 1,
        stochastic: true,
        ..EvalOptions::default()
    };
    let task = lunar_sim::task::TaskConfig::default();
    let Err(err) = run_eval_actor(
        &opts,
        task,
        &mut |o: &[f32]| vec![0.0; o.len()],
        false,
        &mut |_, _| {},
    ) else {
        panic!("a stochastic evaluation of an actor ran");
    };
    assert!(err.contains("stochastic"), "{err}");
}
