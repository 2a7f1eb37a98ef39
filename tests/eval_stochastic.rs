//! `eval --stochastic`: actions sampled from the policy's Gaussian (a diagnostic beside the
//! paper's protocol, TRAINING_LOG §33–34), all of them or one part's. The noise has the
//! policy's σ, leaves the episodes' targets those of the deterministic evaluation (the
//! reports pair), and is reproducible.

use std::path::{Path, PathBuf};
use std::process::Command;

use lunar_cat::eval::{add_action_noise, run_eval, run_eval_actor, ActionNoise, EvalOptions};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn committed_policy() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("models/lunar-cpu/policy.safetensors")
}

/// Field `k` of every episode record of a report's JSON.
fn episode_field(report: &serde_json::Value, k: &str) -> Vec<f64> {
    report["episodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e[k].as_f64().unwrap())
        .collect()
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
        action_noise: ActionNoise::All,
        ..opts.clone()
    };
    let mean = run_eval(&opts, &mut |_, _| {}).expect("deterministic eval");
    let a = run_eval(&noisy, &mut |_, _| {}).expect("stochastic eval");
    let b = run_eval(&noisy, &mut |_, _| {}).expect("stochastic eval again");
    let field = |r: &lunar_cat::eval::EvalReport, k: &str| episode_field(&r.to_json(), k);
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
    assert_eq!(a.to_json()["action_noise"], "all");
    assert_eq!(mean.to_json()["action_noise"], "off");
    assert!(a.markdown().contains("not the paper's protocol"));
    assert!(!mean.markdown().contains("not the paper's protocol"));
}

#[test]
fn stochastic_eval_refuses_an_actor_of_its_own() {
    let opts = EvalOptions {
        num_envs: 1,
        action_noise: ActionNoise::Arm,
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

#[test]
fn sigma_mask_keeps_the_chosen_parts_sigma() {
    // 12 leg actions (σ = 1 + j/100) then 6 arm actions (σ = 2 + j/100), zeroed by hand.
    let sigma: Vec<f32> = (0..18)
        .map(|j| if j < 12 { 1.0 } else { 2.0 } + j as f32 / 100.0)
        .collect();
    let legs: Vec<f32> = (0..18)
        .map(|j| if j < 12 { sigma[j] } else { 0.0 })
        .collect();
    let arm: Vec<f32> = (0..18)
        .map(|j| if j < 12 { 0.0 } else { sigma[j] })
        .collect();
    assert_eq!(ActionNoise::All.sigma_mask(&sigma), sigma);
    assert_eq!(ActionNoise::Legs.sigma_mask(&sigma), legs);
    assert_eq!(ActionNoise::Arm.sigma_mask(&sigma), arm);
    assert_eq!(ActionNoise::Off.sigma_mask(&sigma), vec![0.0; 18]);
    for name in ["off", "all", "legs", "arm"] {
        assert_eq!(name.parse::<ActionNoise>().unwrap().name(), name);
    }
    let err = "both".parse::<ActionNoise>().unwrap_err();
    assert!(err.contains("off, all, legs or arm"), "{err}");
}

#[test]
fn one_parts_noise_pairs_and_differs_from_the_others() {
    let run = |noise| {
        let opts = EvalOptions {
            checkpoint: committed_policy(),
            num_envs: 2,
            seed: 7,
            action_noise: noise,
            ..EvalOptions::default()
        };
        run_eval(&opts, &mut |_, _| {}).expect("eval").to_json()
    };
    let field = episode_field;
    let reports: Vec<_> = [
        ActionNoise::Off,
        ActionNoise::All,
        ActionNoise::Legs,
        ActionNoise::Arm,
    ]
    .into_iter()
    .map(run)
    .collect();
    for r in &reports[1..] {
        assert_eq!(
            field(r, "target_distance_m"),
            field(&reports[0], "target_distance_m")
        );
    }
    // Each choice moves the robot its own way.
    for i in 0..4 {
        for j in i + 1..4 {
            assert_ne!(
                field(&reports[i], "position_error_m"),
                field(&reports[j], "position_error_m"),
                "{} and {}",
                reports[i]["action_noise"],
                reports[j]["action_noise"]
            );
        }
    }
    assert_eq!(reports[2]["action_noise"], "legs");
    assert_eq!(reports[3]["stochastic_actions"], true);
}

#[test]
fn the_cli_takes_a_part_or_all_and_refuses_another() {
    let dir = std::env::temp_dir().join(format!("lunar_cat_noise_cli_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let eval = |extra: &[&str], out: &Path| {
        Command::new(env!("CARGO_BIN_EXE_eval"))
            .args(["--checkpoint", committed_policy().to_str().unwrap()])
            .args(["--envs", "1", "--quiet", "--out", out.to_str().unwrap()])
            .args(extra)
            .output()
            .expect("eval runs")
    };
    for (extra, want) in [
        (&["--stochastic"][..], "all"),
        (&["--stochastic", "arm"][..], "arm"),
    ] {
        let out = dir.join(want);
        let o = eval(extra, &out);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap())
                .unwrap();
        assert_eq!(json["action_noise"], want);
    }
    let o = eval(&["--stochastic", "hands"], &dir.join("bad"));
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("off, all, legs or arm"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}
