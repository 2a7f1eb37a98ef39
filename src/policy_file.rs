//! Self-contained policy files: the network, its normaliser and the task config it
//! was trained on, in one safetensors file.
//!
//! The trainer (`cat-rl`) knows nothing of the task, so `train` stores the task
//! config as a metadata entry ([`TASK_CONFIG_KEY`]) in every policy file and
//! checkpoint. Evaluation, replay, the Python package and the ONNX contract read
//! it back from there, so a policy never runs with action scales or a decimation
//! other than those it learned with.

use std::path::Path;

use lunar_sim::task::{TaskConfig, ACTION_DIM};
use policy::io::SafeTensors;
use policy::InferencePolicy;

/// Metadata key holding the task config (TOML) in policy files and checkpoints.
pub const TASK_CONFIG_KEY: &str = "task_config";

/// Metadata key holding the observation layout (JSON: `[[name, start, end], …]`).
pub const OBS_LAYOUT_KEY: &str = "obs_layout";

/// The metadata `train` writes into every policy file and checkpoint: the task
/// config (TOML) and the observation layout (JSON), so that tools in any language
/// can read what the network's inputs and outputs mean.
pub fn policy_metadata(task: &TaskConfig) -> Result<Vec<(&'static str, String)>, String> {
    let layout: Vec<(&str, usize, usize)> = task
        .obs_layout()
        .into_iter()
        .map(|(name, r)| (name, r.start, r.end))
        .collect();
    Ok(vec![
        (
            TASK_CONFIG_KEY,
            toml::to_string(task).map_err(|e| format!("task config: {e}"))?,
        ),
        (
            OBS_LAYOUT_KEY,
            serde_json::to_string(&layout).map_err(|e| e.to_string())?,
        ),
    ])
}

fn task_config_from(st: &SafeTensors, path: &Path) -> Result<TaskConfig, String> {
    let text = st.metadata.get(TASK_CONFIG_KEY).ok_or_else(|| {
        format!(
            "{} has no `{TASK_CONFIG_KEY}` metadata; it was not written by lunar_cat's train",
            path.display()
        )
    })?;
    TaskConfig::from_toml(text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Loads a policy file or checkpoint for inference on batches of up to `max_rows`
/// observations, with its task config. The shapes must be the lunar task's.
pub fn load_lunar_policy(
    path: &Path,
    max_rows: usize,
) -> Result<(InferencePolicy, TaskConfig), String> {
    if !path.exists() {
        return Err(format!("no policy file at {}", path.display()));
    }
    let st = SafeTensors::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let task = task_config_from(&st, path)?;
    let (ac, norm) = policy::io::policy_from_safetensors(&st, None)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let (d, a) = (ac.config().obs_dim, ac.config().action_dim);
    let want = task.obs_dim();
    if (d, a) != (want, ACTION_DIM) {
        return Err(format!(
            "{}: the policy maps {d} observations to {a} actions; its lunar task needs \
             {want} to {ACTION_DIM}",
            path.display()
        ));
    }
    Ok((InferencePolicy::new(ac, norm, max_rows.max(1)), task))
}
