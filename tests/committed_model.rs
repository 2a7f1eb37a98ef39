//! The committed lunar policies load, and a 64-episode evaluation of each reproduces
//! its committed 4096-episode report within statistical tolerance: the first full run
//! (`models/lunar-cpu/`) and the closest to the targets so far, a policy averaged
//! with its mirror image (`models/experiments/arm-servo-pf-fine-mirror/`, TRAINING_LOG
//! §30), the averaged actor trained on for 400 iterations (`arm-servo-pf-mirror-trained/`,
//! §31), for 800 more, which falls more often than the closest (`arm-servo-pf-mirror-10000/`,
//! a resumable checkpoint, §32), for 50 more with rollouts four times as long
//! (`arm-servo-pf-mirror-long-10050/`, §33), for 200 more with an additive orientation
//! term (`arm-servo-pf-mirror-orient-10250/`, §35), for 550 more with that term weighted 2
//! (`arm-servo-pf-mirror-orient2-10800/`, §36), and that checkpoint with its arm servo's
//! far goals priced (`arm-servo-pf-mirror-orient2-10800-engage/`, §37), and trained on with
//! that price for 500 and 700 iterations (`arm-servo-pf-mirror-engage-11300/` and
//! `arm-servo-pf-mirror-engage-11500/`, §37), and for 100 more, the closest in position
//! (`arm-servo-pf-mirror-engage-11600/`, §38), and that checkpoint with its EE servo
//! weighing the orientation near the goal (`arm-servo-pf-mirror-engage-11600-tw/`, §40),
//! and that trained on for 400 iterations with the calves' clearance constrained, the
//! closest in position (`arm-servo-pf-mirror-calf25-12000/`, §42).
//! The full evaluations stay out of CI.

use std::path::{Path, PathBuf};

use lunar_cat::eval::{run_eval, EvalOptions, EvalReport};
use lunar_cat::policy_file::load_lunar_policy;

fn model_dir(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(relative)
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, var.sqrt())
}

#[test]
fn committed_model_reproduces_its_report() {
    let dir = model_dir("models/lunar-cpu");
    reproduces_its_report(&dir.join("policy.safetensors"), &dir.join("eval"));
}

#[test]
fn closest_model_reproduces_its_report() {
    mirror_averaged_file_reproduces_its_report(
        "models/experiments/arm-servo-pf-fine-mirror",
        "policy.safetensors",
    );
}

#[test]
fn mirror_trained_model_reproduces_its_report() {
    mirror_averaged_file_reproduces_its_report(
        "models/experiments/arm-servo-pf-mirror-trained",
        "policy.safetensors",
    );
}

#[test]
fn mirror_10000_model_reproduces_its_report() {
    let dir = "models/experiments/arm-servo-pf-mirror-10000";
    mirror_averaged_file_reproduces_its_report(dir, "checkpoint.safetensors");
}

#[test]
fn long_rollout_model_reproduces_its_report() {
    let dir = "models/experiments/arm-servo-pf-mirror-long-10050";
    mirror_averaged_file_reproduces_its_report(dir, "checkpoint.safetensors");
}

#[test]
fn orientation_term_model_reproduces_its_report() {
    let dir = "models/experiments/arm-servo-pf-mirror-orient-10250";
    mirror_averaged_file_reproduces_its_report(dir, "checkpoint.safetensors");
}

#[test]
fn orientation_term_weighted_2_model_reproduces_its_report() {
    let dir = "models/experiments/arm-servo-pf-mirror-orient2-10800";
    mirror_averaged_file_reproduces_its_report(dir, "checkpoint.safetensors");
}

#[test]
fn servo_price_model_reproduces_its_report() {
    let dir = "models/experiments/arm-servo-pf-mirror-orient2-10800-engage";
    mirror_averaged_file_reproduces_its_report(dir, "checkpoint.safetensors");
}

#[test]
fn trained_with_the_price_model_reproduces_its_report() {
    let dir = "models/experiments/arm-servo-pf-mirror-engage-11300";
    mirror_averaged_file_reproduces_its_report(dir, "checkpoint.safetensors");
}

#[test]
fn trained_700_iterations_with_the_price_model_reproduces_its_report() {
    let dir = "models/experiments/arm-servo-pf-mirror-engage-11500";
    mirror_averaged_file_reproduces_its_report(dir, "checkpoint.safetensors");
}

#[test]
fn closest_in_position_model_reproduces_its_report() {
    let dir = "models/experiments/arm-servo-pf-mirror-engage-11600";
    mirror_averaged_file_reproduces_its_report(dir, "checkpoint.safetensors");
}

#[test]
fn orientation_weighed_servo_model_reproduces_its_report() {
    let dir = "models/experiments/arm-servo-pf-mirror-engage-11600-tw";
    assert_eq!(
        checkpoint_task(dir).arm_twist_orientation_weight,
        0.2,
        "the EE servo weighs a radian as 0.2 m"
    );
    mirror_averaged_file_reproduces_its_report(dir, "checkpoint.safetensors");
}

#[test]
fn calf_clearance_constraint_model_reproduces_its_report() {
    let dir = "models/experiments/arm-servo-pf-mirror-calf25-12000";
    assert_eq!(
        checkpoint_task(dir).constraints.min_calf_clearance,
        0.025,
        "trained with the calves' clearance constrained at 2.5 cm"
    );
    mirror_averaged_file_reproduces_its_report(dir, "checkpoint.safetensors");
}

#[test]
fn calf_clearance_continued_model_reproduces_its_report() {
    let dir = "models/experiments/arm-servo-pf-mirror-calf25-12200";
    let task = checkpoint_task(dir);
    assert_eq!(
        (
            task.constraints.min_calf_clearance,
            task.constraints.stance_foot_force_radius
        ),
        (0.025, 0.0),
        "calf25-12000's task, trained on unchanged"
    );
    mirror_averaged_file_reproduces_its_report(dir, "checkpoint.safetensors");
}

/// The task config that the committed checkpoint in the model folder `relative` carries.
fn checkpoint_task(relative: &str) -> lunar_sim::task::TaskConfig {
    let (_, task) = load_lunar_policy(&model_dir(relative).join("checkpoint.safetensors"), 1)
        .expect("the committed checkpoint loads");
    task
}

/// `file` in the model folder `relative`, a policy file or a checkpoint (which is one too).
fn mirror_averaged_file_reproduces_its_report(relative: &str, file: &str) {
    let dir = model_dir(relative);
    let report = reproduces_its_report(&dir.join(file), &dir.join("eval-4096"));
    assert!(
        report.mirror_averaged,
        "it runs averaged with its mirror image"
    );
}

/// A 64-episode evaluation of `policy` matches the first 64 episodes of the full
/// evaluation in `report_dir` (its `report.json`); returns the 64-episode report.
fn reproduces_its_report(policy: &Path, report_dir: &Path) -> EvalReport {
    let committed: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(report_dir.join("report.json")).expect("committed report.json"),
    )
    .expect("report.json is JSON");
    let episodes = committed["episodes"].as_array().expect("episode records");
    assert!(
        episodes.len() >= 1024,
        "the committed report is a full evaluation"
    );
    let column = |k: &str| -> Vec<f64> {
        episodes
            .iter()
            .map(|e| e[k].as_f64().expect("number"))
            .collect()
    };
    let opts = EvalOptions {
        checkpoint: policy.to_path_buf(),
        num_envs: 64,
        seed: committed["seed"].as_u64().expect("seed"),
        ..EvalOptions::default()
    };
    let report = run_eval(&opts, &mut |_, _| {}).expect("the committed policy evaluates");
    let ours = report.summary();
    // Env i draws from stream seed + i, so these are the committed run's first 64
    // episodes; the check is statistical, so that a different CPU's float rounding
    // (a diverging rollout) still passes when the policy is the same.
    for (key, got) in [
        ("position_error_m", ours.position_error_m.mean),
        ("orientation_error_deg", ours.orientation_error_deg.mean),
    ] {
        let (m, sd) = mean_sd(&column(key));
        let tol = 4.0 * sd / 8.0 + 1e-3 * m.abs().max(1.0);
        assert!(
            (got - m).abs() <= tol,
            "{key}: 64-episode mean {got:.4} against the committed {m:.4} ± {tol:.4}"
        );
    }
    let committed_terminated = committed["summary"]["terminated_percent"].as_f64().unwrap() / 100.0;
    let sd = (committed_terminated * (1.0 - committed_terminated) / 64.0).sqrt();
    let got = ours.terminated_percent / 100.0;
    assert!(
        (got - committed_terminated).abs() <= 4.0 * sd + 1.0 / 64.0,
        "terminated fraction {got:.3} against the committed {committed_terminated:.3}"
    );
    // Per constraint: the per-episode fraction of steps in violation.
    let fractions = |records: &mut dyn Iterator<Item = (Vec<u64>, u64)>, k: usize| -> Vec<f64> {
        records
            .map(|(v, len)| v[k] as f64 / len.max(1) as f64)
            .collect()
    };
    // Every constraint the committed report has (SPEC's 11, or 12 with ours).
    let recorded = episodes[0]["violation_steps"].as_array().unwrap().len();
    for k in 0..recorded {
        let mut theirs = episodes.iter().map(|e| {
            let v = e["violation_steps"].as_array().unwrap();
            (
                v.iter().map(|x| x.as_u64().unwrap()).collect::<Vec<_>>(),
                e["length"].as_u64().unwrap(),
            )
        });
        let (m, sd) = mean_sd(&fractions(&mut theirs, k));
        let mut mine = report
            .episodes
            .iter()
            .map(|e| (e.violation_steps.map(u64::from).to_vec(), e.length as u64));
        let (got, _) = mean_sd(&fractions(&mut mine, k));
        let tol = 4.0 * sd / 8.0 + 1e-3;
        assert!(
            (got - m).abs() <= tol,
            "constraint {k}: violated fraction {got:.5} against the committed {m:.5} ± {tol:.5}"
        );
    }
    report
}
