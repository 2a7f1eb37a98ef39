//! Training metrics: one flat record of named numbers per iteration, written
//! to a CSV file (quick plotting) and an MCAP file (Foxglove: JSON messages on
//! `/train/metrics`, one per iteration, plottable by field name).

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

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
    // Last, so that a log resumed from before it existed only gains a column.
    out.push(("symmetry_loss".into(), m.symmetry_loss));
    out
}

/// Appends metric records to a CSV file and an MCAP file.
pub struct MetricsLog {
    csv_path: PathBuf,
    csv: BufWriter<File>,
    columns: Option<Vec<String>>,
    mcap: mcap::Writer<BufWriter<File>>,
    channel: u16,
    sequence: u32,
}

impl MetricsLog {
    /// Opens `csv_path` for appending from iteration `start` on and creates
    /// `mcap_path` (an MCAP file cannot be appended to). An existing CSV keeps
    /// its header, extended if a record brings new names, and loses its rows of
    /// iterations `start` and later: those came after the checkpoint a resumed
    /// run restarts from, and are about to be logged again.
    pub fn open(csv_path: &Path, mcap_path: &Path, start: usize) -> Result<Self, String> {
        let existing = std::fs::read_to_string(csv_path).ok();
        let columns: Option<Vec<String>> = existing
            .as_deref()
            .and_then(|t| t.lines().next())
            .map(|h| h.split(',').map(str::to_string).collect());
        if let (Some(text), Some(cols)) = (&existing, &columns) {
            let at = cols.iter().position(|c| c == "iteration");
            let kept: Vec<&str> = text
                .lines()
                .skip(1)
                .filter(|line| {
                    let it = at.and_then(|i| line.split(',').nth(i)?.parse::<f64>().ok());
                    it.is_none_or(|it| it < start as f64)
                })
                .collect();
            if kept.len() + 1 < text.lines().count() {
                rewrite_csv(csv_path, cols, kept, "")?;
            }
        }
        let csv = open_append(csv_path)?;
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
            csv_path: csv_path.to_path_buf(),
            csv: BufWriter::new(csv),
            columns,
            mcap,
            channel,
            sequence: 0,
        })
    }

    /// Writes one record; the first record of a new CSV fixes its columns.
    pub fn write(&mut self, record: &[(String, f64)]) -> Result<(), String> {
        if let Some(columns) = &self.columns {
            let new: Vec<String> = record
                .iter()
                .map(|(k, _)| k)
                .filter(|k| !columns.contains(k))
                .cloned()
                .collect();
            if !new.is_empty() {
                self.extend_header(new)?;
            }
        }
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

    /// Adds `new` columns to an existing CSV: a resumed run whose code logs more
    /// metrics than the one that started it keeps them all. The file is rewritten
    /// atomically, with empty cells in the earlier rows.
    fn extend_header(&mut self, new: Vec<String>) -> Result<(), String> {
        self.csv.flush().map_err(|e| e.to_string())?;
        let text = std::fs::read_to_string(&self.csv_path)
            .map_err(|e| format!("cannot read {}: {e}", self.csv_path.display()))?;
        let padding = ",".repeat(new.len());
        let mut columns = self.columns.take().unwrap_or_default();
        columns.extend(new);
        rewrite_csv(&self.csv_path, &columns, text.lines().skip(1), &padding)?;
        self.csv = BufWriter::new(open_append(&self.csv_path)?);
        self.columns = Some(columns);
        Ok(())
    }

    /// Finishes the MCAP file (writes its summary); the CSV is flushed after every record.
    pub fn finish(mut self) -> Result<(), String> {
        self.mcap
            .finish()
            .map_err(|e| format!("mcap: {e}"))
            .map(|_| ())
    }
}

/// Writes `columns` as the header, then each of `rows` followed by `padding`
/// (empty cells for columns the rows predate), atomically.
fn rewrite_csv<'a>(
    path: &Path,
    columns: &[String],
    rows: impl IntoIterator<Item = &'a str>,
    padding: &str,
) -> Result<(), String> {
    let mut out = columns.join(",");
    out.push('\n');
    for row in rows {
        out.push_str(row);
        out.push_str(padding);
        out.push('\n');
    }
    crate::write_atomic(path, out.as_bytes())
}

fn open_append(path: &Path) -> Result<File, String> {
    OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(|e| format!("cannot open {}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(pairs: &[(&str, f64)]) -> Vec<(String, f64)> {
        pairs.iter().map(|(k, v)| (k.to_string(), *v)).collect()
    }

    #[test]
    fn a_resumed_log_keeps_its_rows_and_gains_new_columns() {
        let dir = std::env::temp_dir().join(format!("lunar_cat_metrics_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let csv = dir.join("metrics.csv");
        let _ = std::fs::remove_file(&csv);
        let mut log = MetricsLog::open(&csv, &dir.join("a.mcap"), 0).unwrap();
        log.write(&record(&[("iteration", 0.0), ("a", 1.5)]))
            .unwrap();
        // Logged after the checkpoint the run resumes from: dropped on resume.
        log.write(&record(&[("iteration", 1.0), ("a", 9.0)]))
            .unwrap();
        log.finish().unwrap();
        let mut log = MetricsLog::open(&csv, &dir.join("b.mcap"), 1).unwrap();
        log.write(&record(&[("iteration", 1.0), ("a", 2.0), ("b", 3.0)]))
            .unwrap();
        log.write(&record(&[("iteration", 2.0), ("b", 4.0)]))
            .unwrap();
        log.finish().unwrap();
        let text = std::fs::read_to_string(&csv).unwrap();
        assert_eq!(text, "iteration,a,b\n0,1.5,\n1,2,3\n2,,4\n");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
