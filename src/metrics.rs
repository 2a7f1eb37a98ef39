//! Training metrics: one flat record of named numbers per iteration, written
//! to a CSV file (quick plotting) and an MCAP file (Foxglove: JSON messages on
//! `/train/metrics`, one per iteration, plottable by field name).

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::Path;

use cat_rl::runner::IterationMetrics;

/// The iteration's metrics as (name, value) pairs, in a stable order.
pub fn flatten(m: &IterationMetrics) -> Vec<(String, f64)> {
    let mut out: Vec<(String, f64)> = vec![
        ("iteration".into(), m.iteration as f64),
        ("total_env_steps".into(), m.total_env_steps as f64),
        ("learning_rate".into(), m.learning_rate),
        ("action_std".into(), m.action_std),
        ("surrogate_loss".into(), m.surrogate_loss),
        ("value_loss".into(), m.value_loss),
        ("entropy".into(), m.entropy),
        ("kl".into(), m.kl),
        ("clip_fraction".into(), m.clip_fraction),
        ("grad_norm".into(), m.grad_norm),
        ("mean_reward".into(), m.mean_reward),
        ("mean_cat_reward".into(), m.mean_cat_reward),
        ("mean_delta".into(), m.mean_delta),
        ("episodes".into(), m.episodes as f64),
        (
            "mean_episode_return".into(),
            m.mean_episode_return.unwrap_or(f64::NAN),
        ),
        (
            "mean_episode_length".into(),
            m.mean_episode_length.unwrap_or(f64::NAN),
        ),
        ("samples_per_s".into(), m.timing.samples_per_s),
        ("env_s".into(), m.timing.env_s),
        ("policy_s".into(), m.timing.policy_s),
        ("update_s".into(), m.timing.update_s),
    ];
    for c in &m.constraints {
        out.push((format!("violation_rate_{}", c.name), c.violation_rate));
        out.push((format!("mean_p_{}", c.name), c.mean_p));
    }
    out.extend(m.env_info.iter().cloned());
    out
}

/// Appends metric records to a CSV file and an MCAP file.
pub struct MetricsLog {
    csv: BufWriter<File>,
    columns: Option<Vec<String>>,
    mcap: mcap::Writer<BufWriter<File>>,
    channel: u16,
    sequence: u32,
}

impl MetricsLog {
    /// Opens `csv_path` for appending (its header is kept if it exists) and
    /// creates `mcap_path` (an MCAP file cannot be appended to).
    pub fn open(csv_path: &Path, mcap_path: &Path) -> Result<Self, String> {
        let existing = std::fs::read_to_string(csv_path).ok();
        let columns = existing
            .as_deref()
            .and_then(|t| t.lines().next())
            .map(|h| h.split(',').map(str::to_string).collect());
        let csv = OpenOptions::new()
            .create(true)
            .append(true)
            .open(csv_path)
            .map_err(|e| format!("cannot open {}: {e}", csv_path.display()))?;
        let file = File::create(mcap_path)
            .map_err(|e| format!("cannot create {}: {e}", mcap_path.display()))?;
        let mut mcap = mcap::WriteOptions::new()
            .compression(None)
            .create(BufWriter::new(file))
            .map_err(|e| format!("mcap: {e}"))?;
        let schema = br#"{"type":"object","additionalProperties":{"type":"number"}}"#;
        let sid = mcap
            .add_schema("lunar_cat.TrainMetrics", "jsonschema", schema)
            .map_err(|e| format!("mcap: {e}"))?;
        let channel = mcap
            .add_channel(sid, "/train/metrics", "json", &BTreeMap::new())
            .map_err(|e| format!("mcap: {e}"))?;
        Ok(Self {
            csv: BufWriter::new(csv),
            columns,
            mcap,
            channel,
            sequence: 0,
        })
    }

    /// Writes one record; the first record of a new CSV fixes its columns.
    pub fn write(&mut self, record: &[(String, f64)]) -> Result<(), String> {
        if self.columns.is_none() {
            let names: Vec<String> = record.iter().map(|(k, _)| k.clone()).collect();
            writeln!(self.csv, "{}", names.join(",")).map_err(|e| e.to_string())?;
            self.columns = Some(names);
        }
        let map: BTreeMap<&str, f64> = record.iter().map(|(k, v)| (k.as_str(), *v)).collect();
        let row: Vec<String> = self
            .columns
            .as_ref()
            .map(|cols| {
                cols.iter()
                    .map(|c| {
                        map.get(c.as_str())
                            .map_or(String::new(), |v| format!("{v}"))
                    })
                    .collect()
            })
            .unwrap_or_default();
        writeln!(self.csv, "{}", row.join(",")).map_err(|e| e.to_string())?;
        self.csv.flush().map_err(|e| e.to_string())?;
        // JSON has no NaN: leave undefined values out of the message.
        let json: serde_json::Map<String, serde_json::Value> = record
            .iter()
            .filter(|(_, v)| v.is_finite())
            .map(|(k, v)| (k.clone(), serde_json::json!(v)))
            .collect();
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        let header = mcap::records::MessageHeader {
            channel_id: self.channel,
            sequence: self.sequence,
            log_time: now,
            publish_time: now,
        };
        self.sequence += 1;
        let bytes = serde_json::Value::Object(json).to_string();
        self.mcap
            .write_to_known_channel(&header, bytes.as_bytes())
            .map_err(|e| format!("mcap: {e}"))
    }

    /// Finishes the MCAP file (writes its summary); the CSV is flushed after every record.
    pub fn finish(mut self) -> Result<(), String> {
        self.mcap
            .finish()
            .map_err(|e| format!("mcap: {e}"))
            .map(|_| ())
    }
}
