//! Training presets (`assets/presets/train.toml`, embedded in the binary).
//!
//! A preset may name another in `extends = "base"`: it then holds only what it changes.
//! Tables merge key by key, at any depth; any other value (a number, a string, an
//! array) replaces the base's. The base is looked up in the same file first, then among
//! the embedded presets, so a user's file can start from `cpu`. Why: the presets of one
//! experiment differ in a line or two, and a file that repeats every block hides which
//! lines those are.

use std::collections::BTreeMap;

use cat_rl::runner::TrainConfig;
use lunar_sim::task::TaskConfig;
use serde::{Deserialize, Serialize};
use toml::{Table, Value};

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

/// Parses a presets document (a table of named presets), resolving `extends` in it and
/// then among the embedded presets.
pub fn parse_presets(text: &str) -> Result<BTreeMap<String, Preset>, String> {
    let raw: Table = toml::from_str(text).map_err(|e| format!("bad presets file: {e}"))?;
    let embedded: Table =
        toml::from_str(PRESETS_TOML).map_err(|e| format!("bad embedded presets file: {e}"))?;
    raw.keys()
        .map(|name| {
            let table = resolve(&[&raw, &embedded], name, &mut Vec::new())?;
            let preset = Value::Table(table)
                .try_into()
                .map_err(|e| format!("bad presets file: preset '{name}': {e}"))?;
            Ok((name.clone(), preset))
        })
        .collect()
}

/// The table of preset `name` (from the first of `files` that has it) with its `extends`
/// chain merged in, base first. `chain` holds the presets being resolved, to name a cycle.
fn resolve(files: &[&Table], name: &str, chain: &mut Vec<String>) -> Result<Table, String> {
    if chain.iter().any(|c| c == name) {
        chain.push(name.into());
        return Err(format!(
            "bad presets file: 'extends' goes round in a circle: {}",
            chain.join(" → ")
        ));
    }
    let mut own = match files.iter().find_map(|f| f.get(name)) {
        Some(Value::Table(t)) => t.clone(),
        Some(_) => return Err(format!("bad presets file: '{name}' is not a table")),
        None => {
            return Err(format!(
                "bad presets file: '{}' extends '{name}', which is neither in the file nor an embedded preset",
                chain.last().map(String::as_str).unwrap_or_default()
            ))
        }
    };
    match own.remove("extends") {
        None => Ok(own),
        Some(Value::String(base)) => {
            chain.push(name.into());
            let mut merged = resolve(files, &base, chain)?;
            chain.pop();
            merge(&mut merged, own);
            Ok(merged)
        }
        Some(other) => Err(format!(
            "bad presets file: '{name}': extends must be a preset name, not {other}"
        )),
    }
}

/// Merges `over` into `base`: tables key by key, anything else replaced.
pub fn merge(base: &mut Table, over: Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(Value::Table(b)), Value::Table(o)) => merge(b, o),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str = r#"
[base]
num_envs = 8
[base.train]
num_steps_per_env = 16
actor_hidden = [64, 64]
[base.task]
decimation = 4
[base.task.reward]
sigma_pos = 0.5
sigma_rot = 0.5

[child]
extends = "base"
[child.train]
actor_hidden = [32]
[child.task.reward]
sigma_rot = 0.3

[grandchild]
extends = "child"
num_envs = 2
"#;

    #[test]
    fn extends_merges_tables_and_replaces_values() {
        let all = parse_presets(DOC).unwrap();
        let (base, child, grand) = (&all["base"], &all["child"], &all["grandchild"]);
        // The child keeps what it does not name, at every depth...
        assert_eq!(child.num_envs, 8);
        assert_eq!(child.train.num_steps_per_env, 16);
        assert_eq!(child.task.decimation, 4);
        assert_eq!(child.task.reward.sigma_pos, 0.5);
        // ...replaces what it names, arrays whole...
        assert_eq!(child.train.actor_hidden, vec![32]);
        assert_eq!(child.task.reward.sigma_rot, 0.3);
        // ...and leaves the base alone.
        assert_eq!(base.train.actor_hidden, vec![64, 64]);
        assert_eq!(base.task.reward.sigma_rot, 0.5);
        // A chain resolves base first.
        assert_eq!(grand.num_envs, 2);
        assert_eq!(grand.train.actor_hidden, vec![32]);
        assert_eq!(grand.task.reward.sigma_rot, 0.3);
        // The same as writing the child out in full.
        let full = r#"
[child]
num_envs = 8
[child.train]
num_steps_per_env = 16
actor_hidden = [32]
[child.task]
decimation = 4
[child.task.reward]
sigma_pos = 0.5
sigma_rot = 0.3
"#;
        assert_eq!(&parse_presets(full).unwrap()["child"], child);
    }

    #[test]
    fn bad_extends_say_what_is_wrong() {
        let err = |doc: &str| parse_presets(doc).unwrap_err();
        let missing = err("[a]\nextends = \"nope\"\nnum_envs = 1\n");
        assert!(
            missing.contains("'a' extends 'nope', which is neither"),
            "{missing}"
        );
        let circle = err("[a]\nextends = \"b\"\n[b]\nextends = \"a\"\nnum_envs = 1\n");
        assert!(circle.contains("a → b → a"), "{circle}");
        let number = err("[a]\nextends = 3\nnum_envs = 1\n");
        assert!(number.contains("extends must be a preset name"), "{number}");
        let unknown = err("[a]\nnum_envs = 1\n[b]\nextends = \"a\"\nbogus = 2\n");
        assert!(
            unknown.contains("preset 'b'") && unknown.contains("bogus"),
            "{unknown}"
        );
        // A misspelt key in the trainer's tables is an error too, not a silent default.
        for table in ["train", "train.ppo", "train.ppo.adam", "train.cat"] {
            let typo = err(&format!(
                "[a]\nnum_envs = 1\n[a.{table}]\nreward_scal = 0.5\n"
            ));
            assert!(
                typo.contains("preset 'a'") && typo.contains("reward_scal"),
                "{table}: {typo}"
            );
        }
    }

    #[test]
    fn a_users_file_can_extend_an_embedded_preset() {
        let all =
            parse_presets("[mine]\nextends = \"cpu\"\n[mine.task]\ndecimation = 2\n").unwrap();
        let cpu = preset("cpu").unwrap();
        assert_eq!(all["mine"].task.decimation, 2);
        assert_eq!(all["mine"].num_envs, cpu.num_envs);
        assert_eq!(all["mine"].train, cpu.train);
        assert_eq!(all["mine"].task.reward, cpu.task.reward);
        // Only the file's own presets come back.
        assert_eq!(all.len(), 1);
    }

    #[test]
    fn every_embedded_preset_parses_and_validates() {
        for name in parse_presets(PRESETS_TOML).unwrap().keys() {
            preset(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
    }
}
