//! The `eval` binary end to end: a smoke-trained policy, a small evaluation, the
//! report files and their consistency, the overrides, and clear errors.

use std::path::PathBuf;
use std::process::Command;

fn run(bin: &str, args: &[&str]) -> std::process::Output {
    Command::new(bin)
        .args(args)
        .arg("--quiet")
        .output()
        .expect("the binary runs")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lunar_cat_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn ok(o: &std::process::Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn eval_writes_a_consistent_report() {
    let dir = scratch("eval");
    let run_dir = dir.join("run");
    ok(&run(
        env!("CARGO_BIN_EXE_train"),
        &[
            "--preset",
            "smoke",
            "--iterations",
            "1",
            "--out",
            run_dir.to_str().unwrap(),
        ],
    ));
    let policy = run_dir.join("policy.safetensors");
    let report_dir = dir.join("report");
    ok(&run(
        env!("CARGO_BIN_EXE_eval"),
        &[
            "--checkpoint",
            policy.to_str().unwrap(),
            "--envs",
            "6",
            "--gravity",
            "earth",
            "--terrain",
            "flat",
            "--out",
            report_dir.to_str().unwrap(),
        ],
    ));
    for f in [
        "report.md",
        "report.json",
        "position_error_hist.png",
        "orientation_error_hist.png",
        "error_vs_distance.png",
        "violation_time.png",
    ] {
        let p = report_dir.join(f);
        assert!(p.metadata().map(|m| m.len() > 100).unwrap_or(false), "{f}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report_dir.join("report.json")).unwrap())
            .unwrap();
    assert_eq!(json["gravity_m_s2"].as_f64().unwrap(), 9.81f32 as f64);
    assert_eq!(json["terrain"], "flat");
    let episodes = json["episodes"].as_array().unwrap();
    assert_eq!(episodes.len(), 6);
    let s = &json["summary"];
    // The summary agrees with the per-episode records.
    let mean: f64 = episodes
        .iter()
        .map(|e| e["position_error_m"].as_f64().unwrap())
        .sum::<f64>()
        / 6.0;
    assert!((s["position_error_m"]["mean"].as_f64().unwrap() - mean).abs() < 1e-6);
    let terminated = episodes
        .iter()
        .filter(|e| e["terminated"].as_bool().unwrap())
        .count();
    assert!(
        (s["terminated_percent"].as_f64().unwrap() - 100.0 * terminated as f64 / 6.0).abs() < 1e-9
    );
    // An episode that ran to the time limit has 10 s / (5 ms × decimation 4) steps; one
    // ended by a hard constraint has a hard violation on its last step.
    for e in episodes {
        let hard: u64 = e["violation_steps"].as_array().unwrap()[6..]
            .iter()
            .map(|v| v.as_u64().unwrap())
            .sum();
        if e["terminated"].as_bool().unwrap() {
            assert!(hard >= 1);
        } else {
            assert_eq!(e["length"].as_u64().unwrap(), 500);
            assert_eq!(hard, 0);
        }
    }
    // The Moon/Earth traces of the same policy: both gravities, one row per policy step.
    let traces = dir.join("traces.png");
    ok(&Command::new(env!("CARGO_BIN_EXE_gravity-traces"))
        .args(["--checkpoint", policy.to_str().unwrap(), "--out"])
        .arg(&traces)
        .output()
        .unwrap());
    let csv = std::fs::read_to_string(traces.with_extension("csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    let moon = rows.iter().filter(|r| r.starts_with("moon,")).count();
    let earth = rows.iter().filter(|r| r.starts_with("earth,")).count();
    assert!(moon > 0 && earth > 0 && moon + earth == rows.len());
    assert!(moon <= 500 && earth <= 500);
    assert!(traces.metadata().unwrap().len() > 1000);
    let md = std::fs::read_to_string(report_dir.join("report.md")).unwrap();
    assert!(md.contains("| mean EE position error |") && md.contains("| 4.0 cm |"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn eval_errors_are_clear() {
    let missing = run(
        env!("CARGO_BIN_EXE_eval"),
        &["--checkpoint", "/nonexistent/policy.safetensors"],
    );
    assert!(!missing.status.success());
    assert!(String::from_utf8_lossy(&missing.stderr).contains("no policy file"));
    let dir = scratch("eval_bad");
    std::fs::create_dir_all(&dir).unwrap();
    let junk = dir.join("junk.safetensors");
    std::fs::write(&junk, b"not a safetensors file").unwrap();
    let bad = run(
        env!("CARGO_BIN_EXE_eval"),
        &["--checkpoint", junk.to_str().unwrap()],
    );
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).starts_with("error:"));
    let _ = std::fs::remove_dir_all(&dir);
}
