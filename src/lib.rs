//! `lunar_cat`: the glue between the physics/task crate (`lunar-sim`) and the
//! learner (`cat-rl`, `policy`), and the user-facing binaries (`train`, `stand`,
//! benches). Neither side knows the other: this crate adapts the env pool to
//! `cat_rl::VecEnv` and logs training metrics.

pub mod eval;
pub mod lunar_env;
pub mod metrics;
pub mod play;
pub mod plots;
pub mod policy_file;
pub mod presets;
pub mod training;

/// Writes `bytes` to `path` atomically (a temporary file in the same folder, fsync,
/// rename), so that an interrupted run never leaves half a file; errors name the path.
pub fn write_atomic(path: &std::path::Path, bytes: &[u8]) -> Result<(), String> {
    policy::io::write_atomic(path, bytes)
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// Ends a command-line tool's `main`: on failure, prints `error: …` to stderr and
/// exits with status 2 (the convention of every lunar_cat binary).
pub fn exit_on_error(result: Result<(), String>) {
    if let Err(e) = result {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn write_atomic_replaces_the_file_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("lunar_cat_atomic_{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("run.toml");
        super::write_atomic(&path, b"a = 1\n").expect("write");
        super::write_atomic(&path, b"a = 2\n").expect("rewrite");
        assert_eq!(std::fs::read_to_string(&path).expect("read"), "a = 2\n");
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("run.toml")]);
        let _ = std::fs::remove_dir_all(&dir);
        let err = super::write_atomic(&dir.join("missing/x.toml"), b"").unwrap_err();
        assert!(err.contains("missing/x.toml"), "{err}");
    }
}
