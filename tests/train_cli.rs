//! The `train` binary end to end on the `smoke` preset: files, resume, errors.

use std::path::{Path, PathBuf};
use std::process::Command;

fn train(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_train"))
        .args(args)
        .arg("--quiet")
        .output()
        .expect("the train binary runs")
}

fn assert_success(run: &std::process::Output) {
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lunar_cat_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn csv_rows(dir: &Path) -> Vec<String> {
    std::fs::read_to_string(dir.join("metrics.csv"))
        .expect("metrics.csv")
        .lines()
        .map(str::to_string)
        .collect()
}

#[test]
fn smoke_training_writes_its_files_and_resumes() {
    let dir = scratch("smoke");
    let out = dir.to_str().expect("utf-8 path");
    let first = train(&["--preset", "smoke", "--iterations", "2", "--out", out]);
    assert_success(&first);
    for f in [
        "checkpoint.safetensors",
        "policy.safetensors",
        "metrics.csv",
        "metrics-0.mcap",
        "run.toml",
    ] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    let rows = csv_rows(&dir);
    assert_eq!(rows.len(), 3, "header + 2 iterations");
    assert!(rows[0].starts_with("iteration,total_env_steps"));
    assert!(
        rows[0].contains("violation_rate_foot_impact"),
        "per-constraint rates are logged"
    );

    // A second run into the same folder must not overwrite it silently.
    let again = train(&["--preset", "smoke", "--iterations", "2", "--out", out]);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--resume"));

    // Resume to 4 iterations: two more rows, a new MCAP segment.
    let resumed = train(&[
        "--preset",
        "smoke",
        "--iterations",
        "4",
        "--out",
        out,
        "--resume",
    ]);
    assert_success(&resumed);
    let rows = csv_rows(&dir);
    assert_eq!(rows.len(), 5);
    assert!(
        rows[3].starts_with("2,") && rows[4].starts_with("3,"),
        "{:?}",
        &rows[3..]
    );
    assert!(dir.join("metrics-2.mcap").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The value of `column` in each data row of the run's metrics.csv.
fn csv_column(dir: &Path, column: &str) -> Vec<f64> {
    let rows = csv_rows(dir);
    let k = rows[0]
        .split(',')
        .position(|c| c == column)
        .unwrap_or_else(|| panic!("no {column} column"));
    rows[1..]
        .iter()
        .map(|r| r.split(',').nth(k).expect("cell").parse().expect("number"))
        .collect()
}

#[test]
fn a_resumed_run_continues_its_sigma_schedule() {
    let dir = scratch("sigma");
    std::fs::create_dir_all(&dir).expect("dir");
    let cfg = dir.join("sigma.toml");
    let out = dir.join("run");
    let (c, o) = (cfg.to_str().expect("utf-8"), out.to_str().expect("utf-8"));
    // Episodes of 0.2 s (10 policy steps), so that 8 envs finish 8 episodes every 10
    // steps and the schedule (warm after 1/0.25 = 4 episodes) tightens at once.
    let preset = |pos: &str, rot: &str| {
        format!(
            "[s]\nnum_envs = 8\n[s.train]\nnum_steps_per_env = 16\nactor_hidden = [32]\n\
             critic_hidden = [32]\n[s.task]\ndecimation = 4\nepisode_length = 0.2\n\
             [s.task.reward]\nsigma_pos = 0.5\nsigma_rot = 0.5\n\
             [s.task.reward.sigma_schedule]\nenabled = true\nsmoothing = 0.25\n\
             pos = [[{pos}, 0.3]]\nrot = [[{rot}, 0.2]]\n"
        )
    };
    // Every error is below 100 m² and 10 rad.
    std::fs::write(&cfg, preset("100.0", "10.0")).expect("write");
    let first = train(&[
        "--config",
        c,
        "--preset",
        "s",
        "--iterations",
        "2",
        "--out",
        o,
    ]);
    assert_success(&first);
    let st = policy::io::SafeTensors::read(&out.join("checkpoint.safetensors")).expect("read");
    let state = st.get_f32("env.curriculum", Some(&[6])).expect("stored");
    assert_eq!((state[0], state[1]), (0.3, 0.2), "{state:?}");
    assert!(state[5] >= 4.0, "episodes averaged: {}", state[5]);
    // Resumed with thresholds no error reaches: a schedule started again would stay
    // at 0.5; the restored one is still at 0.3 / 0.2.
    std::fs::write(&cfg, preset("1e-9", "1e-9")).expect("write");
    let resumed = train(&[
        "--config",
        c,
        "--preset",
        "s",
        "--iterations",
        "4",
        "--out",
        o,
        "--resume",
    ]);
    assert_success(&resumed);
    assert_eq!(
        csv_column(&out, "sigma_pos"),
        [0.3, 0.3, 0.3, 0.3].map(|v: f32| v as f64)
    );
    assert_eq!(
        csv_column(&out, "sigma_rot"),
        [0.2, 0.2, 0.2, 0.2].map(|v: f32| v as f64)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_gives_a_clear_error() {
    let dir = scratch("bad");
    let out = dir.to_str().expect("utf-8 path");
    let unknown = train(&["--preset", "moonwalk", "--out", out]);
    assert_eq!(unknown.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&unknown.stderr).contains("unknown preset 'moonwalk'"));

    let missing = train(&["--preset", "smoke", "--out", out, "--resume"]);
    assert!(String::from_utf8_lossy(&missing.stderr).contains("no checkpoint"));

    std::fs::create_dir_all(&dir).expect("dir");
    let cfg = dir.join("bad.toml");
    std::fs::write(&cfg, "[mine]\nnum_envs = 4\n[mine.task]\ndecimation = 0\n").expect("write");
    let bad = train(&[
        "--config",
        cfg.to_str().expect("utf-8"),
        "--preset",
        "mine",
        "--out",
        out,
    ]);
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("decimation"),
        "{}",
        String::from_utf8_lossy(&bad.stderr)
    );

    // A checkpoint from another network does not load into this run.
    let other = dir.join("other");
    let o = other.to_str().expect("utf-8");
    assert!(
        train(&["--preset", "smoke", "--iterations", "1", "--out", o])
            .status
            .success()
    );
    std::fs::write(&cfg, "[wide]\nnum_envs = 16\n[wide.train]\nnum_steps_per_env = 16\nactor_hidden = [32]\ncritic_hidden = [32]\n[wide.task]\ndecimation = 4\n").expect("write");
    let mismatched = train(&[
        "--config",
        cfg.to_str().expect("utf-8"),
        "--preset",
        "wide",
        "--out",
        o,
        "--resume",
        "--iterations",
        "3",
    ]);
    assert!(!mismatched.status.success());
    assert!(
        String::from_utf8_lossy(&mismatched.stderr).contains("does not match"),
        "{}",
        String::from_utf8_lossy(&mismatched.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Iteration stored in a checkpoint's metadata (`"checkpoint": {"iteration": N, ...}`).
fn checkpoint_iteration(path: &Path) -> usize {
    let st = policy::io::SafeTensors::read(path).expect("checkpoint");
    let meta: serde_json::Value =
        serde_json::from_str(st.meta("checkpoint").expect("checkpoint metadata"))
            .expect("checkpoint JSON");
    meta["iteration"].as_u64().expect("iteration") as usize
}

#[test]
fn sigterm_stops_after_the_iteration_with_its_checkpoint_and_resume_continues() {
    use std::io::{BufRead, BufReader};
    let dir = scratch("sigterm");
    let out = dir.to_str().expect("utf-8 path");
    let mut child = Command::new(env!("CARGO_BIN_EXE_train"))
        .args([
            "--preset",
            "smoke",
            "--iterations",
            "100000",
            "--out",
            out,
            "--quiet",
        ])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("the train binary runs");
    // Signal once the run is under way (its third iteration logged), not after a sleep.
    let mut lines = BufReader::new(child.stdout.take().expect("stdout")).lines();
    for line in lines.by_ref() {
        if line.expect("utf-8 line").starts_with("it 3 ") {
            break;
        }
    }
    let kill = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(kill.success());
    let rest: Vec<String> = lines.map(|l| l.expect("utf-8 line")).collect();
    let status = child.wait().expect("the run ends");
    assert_eq!(status.code(), Some(130), "{rest:?}");
    assert!(
        rest.iter()
            .any(|l| l.starts_with("stopped by signal after iteration")),
        "{rest:?}"
    );
    // Nothing lost: the checkpoint holds every logged iteration.
    let done = csv_rows(&dir).len() - 1;
    assert!((3..100_000).contains(&done), "{done} iterations");
    assert_eq!(
        checkpoint_iteration(&dir.join("checkpoint.safetensors")),
        done
    );
    let more = (done + 1).to_string();
    let resumed = train(&[
        "--preset",
        "smoke",
        "--iterations",
        &more,
        "--out",
        out,
        "--resume",
    ]);
    assert_success(&resumed);
    assert_eq!(csv_rows(&dir).len() - 1, done + 1);
    let _ = std::fs::remove_dir_all(&dir);
}
