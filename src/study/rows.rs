//! `runs.csv` and its blocks: one [`Row`] per agent, written and read by the
//! `csv` crate through serde, so the columns are the row's fields, named once.
//! A row's columns follow the sweep values of its point.
//!
//! ```
//! use umwelt::study::rows::{Row, columns, measured_columns};
//! assert_eq!(&columns()[..3], ["point", "agent", "seed"]);
//! assert!(measured_columns().contains(&"total_seconds".to_string()));
//! let row = Row { point: 1, ari: 1.0, object_block_mean: Some(0.5), ..Row::default() };
//! assert_eq!(row.metric("ari"), Some(1.0));
//! ```

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize, Serializer};

use super::sweep::Manifest;
use crate::agent::Findings;
use crate::profile::{Stage, Timing};

/// One agent's results: a row of `runs.csv`, after the sweep values.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Index of the sweep point.
    pub point: usize,
    /// Agent index within the point.
    pub agent: usize,
    /// The study's seed.
    pub seed: u64,
    /// Memory entries.
    pub memory_size: usize,
    /// Clusters.
    pub k: usize,
    /// Adjusted Rand index over non-mixed entries.
    #[serde(serialize_with = "shortest")]
    pub ari: f64,
    /// True objects recovered.
    pub objects_recovered: usize,
    /// Mean of the object block means (objects with ≥ 2 entries); empty
    /// without such an object.
    #[serde(serialize_with = "shortest_or_empty")]
    pub object_block_mean: Option<f64>,
    /// Smallest object block mean.
    #[serde(serialize_with = "shortest_or_empty")]
    pub object_block_min: Option<f64>,
    /// Background block mean.
    #[serde(serialize_with = "shortest_or_empty")]
    pub background_block: Option<f64>,
    /// Seconds of stage `world`, and so on for every stage of
    /// [`Stage::ALL`]: a study records nothing and writes whole blocks, so
    /// its `record` and `output` are 0 (the trace's `block` spans show the
    /// writing).
    #[serde(serialize_with = "shortest")]
    pub world_seconds: f64,
    /// Seconds of stage `scan`.
    #[serde(serialize_with = "shortest")]
    pub scan_seconds: f64,
    /// Seconds of stage `match`.
    #[serde(serialize_with = "shortest")]
    pub match_seconds: f64,
    /// Seconds of stage `count`.
    #[serde(serialize_with = "shortest")]
    pub count_seconds: f64,
    /// Seconds of stage `merge`.
    #[serde(serialize_with = "shortest")]
    pub merge_seconds: f64,
    /// Seconds of stage `cluster`.
    #[serde(serialize_with = "shortest")]
    pub cluster_seconds: f64,
    /// Seconds of stage `record`.
    #[serde(serialize_with = "shortest")]
    pub record_seconds: f64,
    /// Seconds of stage `output`.
    #[serde(serialize_with = "shortest")]
    pub output_seconds: f64,
    /// The agent's whole time.
    #[serde(serialize_with = "shortest")]
    pub total_seconds: f64,
    /// The process's peak resident memory when the agent finished, in bytes.
    pub peak_rss_bytes: Option<u64>,
}

/// A float as Rust writes it (shortest round trip, never an exponent), as
/// `runs.csv` always had it.
fn shortest<S: Serializer>(value: &f64, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(value)
}

fn shortest_or_empty<S: Serializer>(value: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
    match value {
        Some(v) => s.collect_str(v),
        None => s.serialize_none(),
    }
}

/// The metrics summarised per sweep point, in column order.
pub const METRICS: [&str; 7] = [
    "memory_size",
    "k",
    "ari",
    "objects_recovered",
    "object_block_mean",
    "object_block_min",
    "background_block",
];

impl Row {
    /// The row of agent `agent` of point `point`: its findings and timing.
    pub fn new(
        point: usize,
        agent: usize,
        seed: u64,
        findings: &Findings,
        timing: &Timing,
        peak_rss_bytes: Option<u64>,
    ) -> Self {
        let present: Vec<f64> = findings
            .metrics
            .blocks
            .object_blocks
            .iter()
            .flatten()
            .copied()
            .collect();
        Self {
            point,
            agent,
            seed,
            memory_size: findings.memory_size,
            k: findings.k,
            ari: findings.metrics.ari,
            objects_recovered: findings.metrics.objects_recovered,
            object_block_mean: (!present.is_empty())
                .then(|| present.iter().sum::<f64>() / present.len() as f64),
            object_block_min: present.iter().copied().reduce(f64::min),
            background_block: findings.metrics.blocks.background_block,
            world_seconds: timing[Stage::World],
            scan_seconds: timing[Stage::Scan],
            match_seconds: timing[Stage::Match],
            count_seconds: timing[Stage::Count],
            merge_seconds: timing[Stage::Merge],
            cluster_seconds: timing[Stage::Cluster],
            record_seconds: timing[Stage::Record],
            output_seconds: timing[Stage::Output],
            total_seconds: timing.total,
            peak_rss_bytes,
        }
    }

    /// The value of metric `name` (one of [`METRICS`]).
    pub fn metric(&self, name: &str) -> Option<f64> {
        match name {
            "memory_size" => Some(self.memory_size as f64),
            "k" => Some(self.k as f64),
            "ari" => Some(self.ari),
            "objects_recovered" => Some(self.objects_recovered as f64),
            "object_block_mean" => self.object_block_mean,
            "object_block_min" => self.object_block_min,
            "background_block" => self.background_block,
            _ => None,
        }
    }
}

/// A row's columns, as serde names them.
pub fn columns() -> &'static [String] {
    static COLUMNS: OnceLock<Vec<String>> = OnceLock::new();
    COLUMNS.get_or_init(|| {
        let mut writer = csv::Writer::from_writer(Vec::new());
        writer.serialize(Row::default()).expect("a row serialises");
        let bytes = writer.into_inner().expect("an in-memory writer");
        let mut reader = csv::Reader::from_reader(&bytes[..]);
        let header = reader.headers().expect("the header just written");
        header.iter().map(String::from).collect()
    })
}

/// The columns that measure the run rather than its results: they differ from
/// run to run, and identity is judged without them.
pub fn measured_columns() -> Vec<String> {
    columns()
        .iter()
        .filter(|c| c.ends_with("_seconds") || *c == "peak_rss_bytes")
        .cloned()
        .collect()
}

/// A CSV field as written: quoted when it holds a comma, a quote or a line break.
pub fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// The header of `runs.csv` and of every block: the sweep keys, then the row's columns.
fn header(manifest: &Manifest) -> Vec<String> {
    manifest
        .sweeps
        .iter()
        .map(|s| s.key.clone())
        .chain(columns().iter().cloned())
        .collect()
}

/// `rows` as CSV, with the header and each row's sweep values.
pub fn to_csv(manifest: &Manifest, points: &[Vec<usize>], rows: &[Row]) -> Result<String> {
    let mut writer = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    writer.write_record(header(manifest))?;
    for row in rows {
        for (sweep, &v) in manifest.sweeps.iter().zip(&points[row.point]) {
            writer.write_field(&sweep.values[v])?;
        }
        writer.serialize(row)?;
    }
    Ok(String::from_utf8(writer.into_inner()?)?)
}

/// Where block `block` of a study in `dir` is.
pub fn block_path(dir: &Path, block: usize) -> PathBuf {
    dir.join("parts").join(format!("block-{block:06}.csv"))
}

/// The agents of block `block`, as indices `point · agents + agent`.
pub fn block_items(manifest: &Manifest, block: usize) -> std::ops::Range<usize> {
    let total = manifest.points().len() * manifest.agents;
    block * manifest.block..((block + 1) * manifest.block).min(total)
}

/// Reads a finished block, checking it holds exactly the block's agents.
pub fn read_block(dir: &Path, manifest: &Manifest, block: usize) -> Result<Vec<Row>> {
    let path = block_path(dir, block);
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let mut reader = csv::ReaderBuilder::new()
        .flexible(true)
        .from_reader(text.as_bytes());
    let found = reader
        .headers()
        .with_context(|| format!("{}: no header", path.display()))?;
    if found.iter().ne(header(manifest).iter().map(String::as_str)) {
        bail!(
            "{}: not a block of this study (header differs)",
            path.display()
        );
    }
    let names = csv::StringRecord::from(columns().to_vec());
    let sweeps = manifest.sweeps.len();
    let rows = reader
        .records()
        .map(|record| -> Result<Row> {
            let record = record?;
            if record.len() != sweeps + names.len() {
                bail!(
                    "expected {} fields, found {}",
                    sweeps + names.len(),
                    record.len()
                );
            }
            let rest: csv::StringRecord = record.iter().skip(sweeps).collect();
            Ok(rest.deserialize(Some(&names))?)
        })
        .enumerate()
        .map(|(i, row)| row.with_context(|| format!("{} line {}", path.display(), i + 2)))
        .collect::<Result<Vec<Row>>>()?;
    if rows
        .iter()
        .map(|r| r.point * manifest.agents + r.agent)
        .ne(block_items(manifest, block))
    {
        bail!(
            "{}: incomplete or corrupt block (its agents differ from the block's)",
            path.display()
        );
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_measured_columns_are_every_stage_the_total_and_the_memory() {
        let expected: Vec<String> = Stage::ALL
            .iter()
            .map(|s| format!("{}_seconds", s.name()))
            .chain(["total_seconds".into(), "peak_rss_bytes".into()])
            .collect();
        assert_eq!(measured_columns(), expected);
        let metrics: Vec<&str> = columns()[3..3 + METRICS.len()]
            .iter()
            .map(String::as_str)
            .collect();
        assert_eq!(metrics, METRICS, "the metrics follow point, agent and seed");
    }

    #[test]
    fn a_row_survives_its_csv() {
        let row = Row {
            point: 2,
            agent: 7,
            seed: 9,
            memory_size: 16,
            k: 2,
            ari: 0.25,
            objects_recovered: 1,
            object_block_mean: Some(1.0),
            object_block_min: None,
            background_block: Some(1e-7),
            world_seconds: 0.5,
            total_seconds: 1.5,
            peak_rss_bytes: Some(1 << 20),
            ..Row::default()
        };
        let mut writer = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(Vec::new());
        writer.serialize(&row).unwrap();
        let text = String::from_utf8(writer.into_inner().unwrap()).unwrap();
        assert!(
            text.starts_with("2,7,9,16,2,0.25,1,1,,0.0000001,0.5,"),
            "{text}"
        );
        let record = csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(text.as_bytes())
            .records()
            .next()
            .unwrap()
            .unwrap();
        let names = csv::StringRecord::from(columns().to_vec());
        assert_eq!(record.deserialize::<Row>(Some(&names)).unwrap(), row);
    }
}
