//! Self-contained policy files: the network, its normaliser and the task config it
//! was trained on, in one safetensors file.
//!
//! The trainer (`cat-rl`) knows nothing of the task, so `train` stores the task
//! config as a metadata entry ([`TASK_CONFIG_KEY`]) in every policy file and
//! checkpoint. Evaluation, replay, the Python package and the ONNX contract read
//! it back from there, so a policy never runs with action scales or a decimation
//! other than those it learned with.

use std::path::Path;

use lunar_sim::task::mirror::Mirror;
use lunar_sim::task::{TaskConfig, ACTION_DIM};
use policy::io::SafeTensors;
use policy::{InferencePolicy, PolicyMirror, SignedPermutation};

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
/// observations, with its task config. The shapes must be the lunar task's, and a mirror
/// the policy is averaged with ([`mirror_averaged`]) must be the task's.
pub fn load_lunar_policy(
    path: &Path,
    max_rows: usize,
) -> Result<(InferencePolicy, TaskConfig), String> {
    lunar_policy_from(&read_policy_file(path)?, path, max_rows)
}

fn read_policy_file(path: &Path) -> Result<SafeTensors, String> {
    if !path.exists() {
        return Err(format!("no policy file at {}", path.display()));
    }
    SafeTensors::read(path).map_err(|e| format!("{}: {e}", path.display()))
}

/// [`load_lunar_policy`] on a file already read from `path`.
fn lunar_policy_from(
    st: &SafeTensors,
    path: &Path,
    max_rows: usize,
) -> Result<(InferencePolicy, TaskConfig), String> {
    let task = task_config_from(st, path)?;
    let policy = InferencePolicy::from_safetensors(st, max_rows.max(1))
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let (d, a) = (policy.obs_dim(), policy.action_dim());
    let want = task.obs_dim();
    if (d, a) != (want, ACTION_DIM) {
        return Err(format!(
            "{}: the policy maps {d} observations to {a} actions; its lunar task needs \
             {want} to {ACTION_DIM}",
            path.display()
        ));
    }
    if let Some(mirror) = policy.mirror() {
        if mirror != &task_mirror(&task) {
            return Err(format!(
                "{}: its mirror is not its task's left-right mirror",
                path.display()
            ));
        }
    }
    Ok((policy, task))
}

/// The task's left–right mirror ([`lunar_sim::task::mirror::Mirror`]) as the policy crate's
/// maps.
pub fn task_mirror(task: &TaskConfig) -> PolicyMirror {
    let mirror = Mirror::new(task);
    let map = |(source, sign): (&[usize], &[f32])| SignedPermutation {
        source: source.to_vec(),
        sign: sign.to_vec(),
    };
    PolicyMirror {
        observation: map(mirror.observation_map()),
        action: map(mirror.action_map()),
    }
}

/// Writes to `out` the policy of the policy file or checkpoint `input`, averaged with its
/// mirror image under its task's mirror: ½ (π(o) + M_a π(M_o o)), a policy symmetric by
/// construction (`policy::mirror`). The result is a policy file (format version 2) with
/// the input's task config and observation layout, and `mirror_averaged_from` naming the
/// input; the optimiser and runner state of a checkpoint are left behind. Written
/// atomically.
///
/// Why: the policies trained here lean and fall to one side, and the average of a policy
/// with its mirror image ended fewer episodes early at no cost in position error
/// (TRAINING_LOG §30).
pub fn mirror_averaged(input: &Path, out: &Path) -> Result<(), String> {
    let st = read_policy_file(input)?;
    let (policy, task) = lunar_policy_from(&st, input, 1)?;
    if policy.mirror().is_some() {
        return Err(format!(
            "{} is already averaged with its mirror image",
            input.display()
        ));
    }
    let (ac, norm) = policy.network();
    let mut file = policy::io::policy_to_safetensors(ac, norm);
    for key in [TASK_CONFIG_KEY, OBS_LAYOUT_KEY] {
        if let Some(value) = st.metadata.get(key) {
            file.metadata.insert(key.into(), value.clone());
        }
    }
    file.metadata
        .insert("mirror_averaged_from".into(), input.display().to_string());
    task_mirror(&task).insert_into(&mut file);
    file.write_atomic(out)
        .map_err(|e| format!("{}: {e}", out.display()))
}
