//! Training presets (`assets/presets/train.toml`, embedded in the binary).

use std::collections::BTreeMap;

use cat_rl::runner::TrainConfig;
use lunar_sim::task::TaskConfig;
use serde::{Deserialize, Serialize};

/// The presets shipped with lunar_cat.
pub const PRESETS_TOML: &str = include_str!("../assets/presets/train.toml");

/// One training set-up: how many envs, the trainer, the task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Preset {
    /// Number of parallel environments.
    pub num_envs: usize,
    /// Trainer settings (defaults: the paper's).
    #[serde(default)]
    pub train: TrainConfig,
    /// Task settings (defaults: SPEC §4–5).
    #[serde(default)]
    pub task: TaskConfig,
}

/// Parses a presets document (a table of named presets).
pub fn parse_presets(text: &str) -> Result<BTreeMap<String, Preset>, String> {
    toml::from_str(text).map_err(|e| format!("bad presets file: {e}"))
}

/// The embedded preset called `name`, validated.
pub fn preset(name: &str) -> Result<Preset, String> {
    let mut all = parse_presets(PRESETS_TOML)?;
    let names: Vec<String> = all.keys().cloned().collect();
    let p = all.remove(name).ok_or_else(|| {
        format!(
            "unknown preset '{name}'; choose one of {}",
            names.join(", ")
        )
    })?;
    p.task.validate()?;
    Ok(p)
}
