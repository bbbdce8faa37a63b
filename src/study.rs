//! `umwelt study`: many independent agents per sweep point, statistics and plots,
//! resumable and sharded.
//!
//! The work is the Cartesian product of the sweeps (first sweep slowest) times
//! `agents` agents per point, in a fixed order, cut into blocks of
//! [`BLOCK`] agents. Agent `a` of point `p` draws its streams from
//! `(seed, p · 2³² + a, scene, purpose)`, so its row depends on nothing else:
//! any thread count, any shard, any interruption gives the same rows. Each
//! finished block is written to `parts/block-NNNNNN.csv` (to a temporary file,
//! synced, then renamed), so a killed study resumes (`--resume`) from the blocks
//! on disk; shard `I/N` runs the blocks `b ≡ I (mod N)`, and [`merge`] combines
//! the shards' parts into the files one run writes.
//!
//! ```
//! use umwelt::study::{StudyOptions, study};
//! let dir = std::env::temp_dir().join(format!("umwelt-study-doc-{}", std::process::id()));
//! let _ = std::fs::remove_dir_all(&dir);
//! let done = study(&StudyOptions {
//!     source: "sim1".into(),
//!     agents: 4,
//!     sweeps: vec!["scenes.p_env=0,0.05".into()],
//!     sets: vec!["scenes.changes=20".into()],
//!     out: Some(dir.clone()),
//!     ..StudyOptions::default()
//! })
//! .unwrap();
//! assert_eq!(done.rows, 8);
//! assert!(dir.join("runs.csv").exists() && dir.join("summary.csv").exists());
//! ```

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, anyhow, bail};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, StudentsT};
use umwelt_explore::{Agent, Algorithm};
use umwelt_figures::{Bins, Histogram, LineBand, Series, histogram, line_band};

use crate::budget::{Budget, STUDY_PAIR_BYTES, memory_bytes, world_bytes};
use crate::config::{Config, ForDimension, set};
use crate::error::AtRunTime;
use crate::output::{check_replaceable, replace_dir, sync_dir, write_json, write_text};
use crate::profile::{Stage, Timing, peak_rss_bytes};
use crate::run::{Clustered, RunOptions, cluster, resolve};

/// Agents per block: the unit of work, of resumption and of sharding.
pub const BLOCK: usize = 16;

/// What `umwelt study` was asked to do.
#[derive(Clone, Debug, Default)]
pub struct StudyOptions {
    /// A preset name or a TOML file.
    pub source: String,
    /// Agents per sweep point.
    pub agents: usize,
    /// `KEY=V1,V2,...` sweeps; their Cartesian product is the set of points.
    pub sweeps: Vec<String>,
    /// `KEY=VALUE` overrides applied before the sweeps.
    pub sets: Vec<String>,
    /// Overrides the config's seed.
    pub seed: Option<u64>,
    /// Output directory (default `out/study-<name>`).
    pub out: Option<PathBuf>,
    /// Run only shard `I` of `N` (`(I, N)`, `I < N`); `None` runs everything.
    pub shard: Option<(usize, usize)>,
    /// Continue the study already in the output directory.
    pub resume: bool,
    /// Show a progress bar (only ever drawn on a terminal).
    pub progress: bool,
    /// The memory the study may use (default: what the system has available).
    pub max_memory: Option<u64>,
}

/// One swept key and its values (TOML texts).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Sweep {
    /// The dotted key.
    pub key: String,
    /// Its values, as written.
    pub values: Vec<String>,
}

impl Sweep {
    /// Parses `KEY=V1,V2,...`; commas inside brackets or quotes do not split.
    pub fn parse(text: &str) -> Result<Self> {
        let (key, values) = text
            .split_once('=')
            .ok_or_else(|| anyhow!("--sweep `{text}`: expected KEY=V1,V2,..."))?;
        let mut parts = vec![String::new()];
        let (mut depth, mut quoted) = (0i32, false);
        for c in values.chars() {
            match c {
                '"' => quoted = !quoted,
                '[' | '{' if !quoted => depth += 1,
                ']' | '}' if !quoted => depth -= 1,
                ',' if depth == 0 && !quoted => {
                    parts.push(String::new());
                    continue;
                }
                _ => {}
            }
            parts.last_mut().expect("never empty").push(c);
        }
        let values: Vec<String> = parts.iter().map(|v| v.trim().to_string()).collect();
        if key.trim().is_empty() || values.iter().any(String::is_empty) {
            bail!("--sweep `{text}`: expected KEY=V1,V2,... with no empty value");
        }
        Ok(Self {
            key: key.trim().to_string(),
            values,
        })
    }
}

/// What identifies a study: resuming or merging checks that it is the same.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// umwelt's version.
    pub version: String,
    /// The preset or file.
    pub source: String,
    /// The base config, after `--set` and `--seed`.
    pub config: Config,
    /// The sweeps.
    pub sweeps: Vec<Sweep>,
    /// Agents per point.
    pub agents: usize,
    /// Agents per block.
    pub block: usize,
}

impl Manifest {
    /// The sweep points: one value index per sweep, first sweep slowest.
    pub fn points(&self) -> Vec<Vec<usize>> {
        self.sweeps.iter().fold(vec![vec![]], |points, sweep| {
            points
                .iter()
                .flat_map(|p| {
                    (0..sweep.values.len()).map(move |v| {
                        let mut p = p.clone();
                        p.push(v);
                        p
                    })
                })
                .collect()
        })
    }

    /// Number of blocks of the whole study.
    pub fn blocks(&self) -> usize {
        (self.points().len() * self.agents).div_ceil(self.block)
    }

    /// The config of sweep point `point`.
    fn point_config(&self, point: &[usize]) -> Result<Config> {
        let mut table: toml::Table = toml::Table::try_from(&self.config)?;
        for (sweep, &v) in self.sweeps.iter().zip(point) {
            set(&mut table, &format!("{}={}", sweep.key, sweep.values[v]))?;
        }
        let config = Config::from_table(table)?;
        config.validate()?;
        Ok(config)
    }
}

/// One agent's results: a row of `runs.csv`.
#[derive(Clone, Debug, PartialEq)]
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
    pub ari: f64,
    /// True objects recovered.
    pub objects_recovered: usize,
    /// Mean of the object block means (objects with ≥ 2 entries).
    pub object_block_mean: Option<f64>,
    /// Smallest object block mean.
    pub object_block_min: Option<f64>,
    /// Background block mean.
    pub background_block: Option<f64>,
    /// Seconds per stage, columns `<stage>_seconds`, and the agent's whole
    /// time, `total_seconds`. A study records nothing and writes whole blocks,
    /// so its `record` and `output` are 0 (the trace's `block` spans show the
    /// writing).
    pub timing: Timing,
    /// The process's peak resident memory when the agent finished, in bytes.
    pub peak_rss_bytes: Option<u64>,
}

/// The columns after the metrics that measure the run rather than its
/// results: they differ from run to run, and identity is judged without them.
pub fn measured_columns() -> Vec<String> {
    Stage::ALL
        .iter()
        .map(|s| s.name())
        .chain(["total"])
        .map(|name| format!("{name}_seconds"))
        .chain(["peak_rss_bytes".to_string()])
        .collect()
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
    fn metric(&self, name: &str) -> Option<f64> {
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

/// Agent `agent` of sweep point `point`, with the memory it may use.
struct Analysis {
    point: usize,
    agent: usize,
    budget: Budget,
}

impl ForDimension for Analysis {
    type Output = Result<Row>;
    fn call<const D: usize>(self, config: &Config) -> Result<Row> {
        analyse::<D>(config, self)
    }
}

/// Runs agent `agent` of sweep point `point`.
fn analyse<const D: usize>(config: &Config, analysis: Analysis) -> Result<Row> {
    let Analysis {
        point,
        agent,
        budget,
    } = analysis;
    let start = Instant::now();
    let mut timing = Timing::default();
    let id = ((point as u64) << 32) | agent as u64;
    let (explorer, truth) = timing.time(Stage::World, || -> Result<_> {
        let explorer = Agent::new(config.world_spec::<D>()?, config.seed, id)?;
        let truth = explorer.truth();
        Ok((explorer, truth))
    })?;
    let n = explorer.memory.len();
    let threads = rayon::current_num_threads();
    budget.check(memory_bytes(n, STUDY_PAIR_BYTES, threads), || {
        format!("agent {agent} of point {point}: {threads} agents at once with {n} memory entries")
    })?;
    let counts = timing.time_exploration(1, || {
        let scenes = explorer.plan.len();
        let (counts, stages) = explorer
            .explorer(Algorithm::Fast)
            .batch_timed(0..scenes, |_, _, _| {});
        (counts, stages.without_observer())
    });
    let c = timing.time(Stage::Merge, || counts.probability());
    let objects = explorer.world.objects().len();
    let Clustered {
        clustering,
        metrics,
    } = timing.time(Stage::Cluster, || cluster(config, &c, &truth, objects))?;
    let b = &metrics.blocks;
    let present: Vec<f64> = b.object_blocks.iter().flatten().copied().collect();
    timing.total = start.elapsed().as_secs_f64();
    Ok(Row {
        point,
        agent,
        seed: config.seed,
        memory_size: explorer.memory.len(),
        k: clustering.k,
        ari: metrics.ari,
        objects_recovered: metrics.objects_recovered,
        object_block_mean: (!present.is_empty())
            .then(|| present.iter().sum::<f64>() / present.len() as f64),
        object_block_min: present.iter().copied().reduce(f64::min),
        background_block: b.background_block,
        timing,
        peak_rss_bytes: peak_rss_bytes(),
    })
}

fn cell(v: Option<f64>) -> String {
    v.map_or_else(String::new, |v| v.to_string())
}

fn header(manifest: &Manifest) -> String {
    let mut h: Vec<String> = manifest.sweeps.iter().map(|s| s.key.clone()).collect();
    h.extend(["point", "agent", "seed"].map(String::from));
    h.extend(METRICS.map(String::from));
    h.extend(measured_columns());
    h.join(",")
}

fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

fn line(manifest: &Manifest, points: &[Vec<usize>], row: &Row) -> String {
    let mut fields: Vec<String> = manifest
        .sweeps
        .iter()
        .zip(&points[row.point])
        .map(|(s, &v)| csv_field(&s.values[v]))
        .collect();
    fields.extend([
        row.point.to_string(),
        row.agent.to_string(),
        row.seed.to_string(),
    ]);
    fields.extend(METRICS.iter().map(|m| cell(row.metric(m))));
    fields.extend(Stage::ALL.iter().map(|&s| row.timing[s].to_string()));
    fields.push(row.timing.total.to_string());
    fields.push(
        row.peak_rss_bytes
            .map_or_else(String::new, |b| b.to_string()),
    );
    fields.join(",")
}

fn parse_record(manifest: &Manifest, record: &csv::StringRecord) -> Result<Row> {
    let f: Vec<&str> = record.iter().skip(manifest.sweeps.len()).collect();
    let fields = 3 + METRICS.len() + measured_columns().len();
    if f.len() != fields {
        bail!(
            "expected {} fields, found {}",
            fields + manifest.sweeps.len(),
            record.len()
        );
    }
    let opt =
        |s: &str| -> Result<Option<f64>> { Ok(if s.is_empty() { None } else { Some(s.parse()?) }) };
    let mut timing = Timing::default();
    let times = &f[3 + METRICS.len()..];
    for (&stage, text) in Stage::ALL.iter().zip(times) {
        timing[stage] = text.parse()?;
    }
    timing.total = times[Stage::ALL.len()].parse()?;
    let rss = times[Stage::ALL.len() + 1];
    Ok(Row {
        point: f[0].parse()?,
        agent: f[1].parse()?,
        seed: f[2].parse()?,
        memory_size: f[3].parse()?,
        k: f[4].parse()?,
        ari: f[5].parse()?,
        objects_recovered: f[6].parse()?,
        object_block_mean: opt(f[7])?,
        object_block_min: opt(f[8])?,
        background_block: opt(f[9])?,
        timing,
        peak_rss_bytes: if rss.is_empty() {
            None
        } else {
            Some(rss.parse()?)
        },
    })
}

fn block_path(dir: &Path, block: usize) -> PathBuf {
    dir.join("parts").join(format!("block-{block:06}.csv"))
}

/// Reads a finished block, checking it holds exactly the block's agents.
fn read_block(dir: &Path, manifest: &Manifest, block: usize) -> Result<Vec<Row>> {
    let path = block_path(dir, block);
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let (first, rest) = text.split_once('\n').unwrap_or((&text, ""));
    if first != header(manifest) {
        bail!(
            "{}: not a block of this study (header differs)",
            path.display()
        );
    }
    // One reader for the whole block: building one per line costs more than
    // parsing the line.
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(rest.as_bytes());
    let rows = reader
        .records()
        .enumerate()
        .map(|(i, record)| {
            parse_record(manifest, &record?)
                .with_context(|| format!("{} line {}", path.display(), i + 2))
        })
        .collect::<Result<Vec<Row>>>()?;
    let expected = block_items(manifest, block);
    if rows
        .iter()
        .map(|r| r.point * manifest.agents + r.agent)
        .ne(expected)
    {
        bail!(
            "{}: incomplete or corrupt block (its agents differ from the block's)",
            path.display()
        );
    }
    Ok(rows)
}

fn block_items(manifest: &Manifest, block: usize) -> std::ops::Range<usize> {
    let total = manifest.points().len() * manifest.agents;
    block * manifest.block..((block + 1) * manifest.block).min(total)
}

/// What a study did.
#[derive(Clone, Debug)]
pub struct Done {
    /// Rows written to `runs.csv` (0 for a shard, whose rows wait for [`merge`]).
    pub rows: usize,
    /// Agents computed in this invocation (the rest were on disk).
    pub computed: usize,
    /// Where the outputs are.
    pub out: PathBuf,
}

/// Most agents a study may hold (sweep points × `--agents`): its rows are
/// merged in memory.
pub const MAX_AGENTS: usize = 10_000_000;

/// Checks a world's size against the budget, for a study.
struct WorldCheck(Budget);

impl ForDimension for WorldCheck {
    type Output = Result<()>;
    fn call<const D: usize>(self, config: &Config) -> Result<()> {
        let threads = rayon::current_num_threads();
        let scenes = config.scenes.changes as u64 + 1;
        self.0.check(
            world_bytes(
                &config.world.shape,
                &config.sensor.shape,
                config.objects.count,
                scenes,
                threads,
            ),
            || {
                format!(
                    "world.shape {:?} with sensor.shape {:?} over {scenes} scenes on {threads} threads",
                    config.world.shape, config.sensor.shape
                )
            },
        )?;
        config.world_spec::<D>().map(drop)
    }
}

fn manifest_of(options: &StudyOptions) -> Result<(Manifest, Budget)> {
    if options.agents == 0 {
        bail!("--agents must be at least 1");
    }
    let (source, config) = resolve(&RunOptions {
        source: options.source.clone(),
        seed: options.seed,
        sets: options.sets.clone(),
        ..RunOptions::default()
    })?;
    let sweeps = options
        .sweeps
        .iter()
        .map(|s| Sweep::parse(s))
        .collect::<Result<Vec<_>>>()?;
    for (i, sweep) in sweeps.iter().enumerate() {
        if sweeps[..i].iter().any(|s| s.key == sweep.key) {
            bail!(
                "--sweep {}: the key is swept twice (give all its values in one --sweep)",
                sweep.key
            );
        }
    }
    sweeps
        .iter()
        .try_fold(options.agents, |n, s| n.checked_mul(s.values.len()))
        .filter(|&n| n <= MAX_AGENTS)
        .ok_or_else(|| {
            anyhow!(
                "--agents {} over {} sweep points: a study holds at most {MAX_AGENTS} agents (split it into studies)",
                options.agents,
                sweeps.iter().map(|s| s.values.len() as f64).product::<f64>()
            )
        })?;
    let manifest = Manifest {
        version: env!("CARGO_PKG_VERSION").into(),
        source: source.name(),
        config,
        sweeps,
        agents: options.agents,
        block: BLOCK,
    };
    // Every point must be a valid config, within the budget, before any agent runs.
    let budget = Budget::new(options.max_memory);
    for point in manifest.points() {
        manifest
            .point_config(&point)?
            .dispatch(WorldCheck(budget))?;
    }
    Ok((manifest, budget))
}

/// Runs (or resumes) a study and writes its outputs.
pub fn study(options: &StudyOptions) -> Result<Done> {
    let (manifest, budget) = manifest_of(options)?;
    let out = options
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(format!("study-{}", manifest.source)));
    let (shard, shards) = options.shard.unwrap_or((0, 1));
    if shards == 0 || shard >= shards {
        bail!("--shard {shard}/{shards}: expected I/N with I < N");
    }
    let _lock = lock(&out)?;
    let manifest_path = out.join("study.json");
    match read_manifest(&out)? {
        Some(_) if !options.resume => bail!(
            "{} holds a study already: pass --resume to continue it, or another --out",
            out.display()
        ),
        Some(on_disk) if on_disk != manifest => bail!(
            "--resume: {} was started with other options (config, sweeps or agents differ)",
            out.display()
        ),
        Some(_) => {}
        None => write_json(&manifest_path, &manifest)?,
    }
    std::fs::create_dir_all(out.join("parts"))
        .with_context(|| format!("cannot create {}", out.join("parts").display()))
        .at_run_time()?;

    let points = manifest.points();
    let configs = points
        .iter()
        .map(|p| manifest.point_config(p))
        .collect::<Result<Vec<_>>>()?;
    let mine: Vec<usize> = (0..manifest.blocks())
        .filter(|b| b % shards == shard)
        .collect();
    let todo: Vec<usize> = mine
        .iter()
        .copied()
        .filter(|&b| read_block(&out, &manifest, b).is_err())
        .collect();
    let agents: usize = todo.iter().map(|&b| block_items(&manifest, b).len()).sum();
    let bar = if options.progress {
        ProgressBar::new(agents as u64).with_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} agents  {per_sec}  eta {eta}")
                .expect("valid template"),
        )
    } else {
        ProgressBar::hidden()
    };
    // Blocks are the unit of writing; agents, the unit of parallel work (so the
    // last blocks do not leave a core idle).
    todo.par_iter().try_for_each(|&block| -> Result<()> {
        let rows = block_items(&manifest, block)
            .into_par_iter()
            .map(|item| {
                let (point, agent) = (item / manifest.agents, item % manifest.agents);
                let _span = tracing::info_span!("agent", point, agent).entered();
                configs[point].dispatch(Analysis {
                    point,
                    agent,
                    budget,
                })
            })
            .collect::<Result<Vec<Row>>>()?;
        let mut text = header(&manifest);
        for row in &rows {
            write!(text, "\n{}", line(&manifest, &points, row))?;
        }
        text.push('\n');
        let _span = tracing::info_span!("block", block).entered();
        write_text(&block_path(&out, block), &text)?;
        bar.inc(block_items(&manifest, block).len() as u64);
        Ok(())
    })?;
    bar.finish_and_clear();
    let rows = if shards == 1 {
        finish(std::slice::from_ref(&out), &manifest, &out)?
    } else {
        0
    };
    Ok(Done {
        rows,
        computed: agents,
        out,
    })
}

/// Combines the parts of the study directories `dirs` (shards of one study)
/// into `runs.csv`, `summary.csv` and `figures/` in `out`; returns the rows.
/// `out` may be one of `dirs`, a new directory, or one that holds the same
/// study; anything else is refused.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<usize> {
    let first = dirs
        .first()
        .ok_or_else(|| anyhow!("merge: no study directory given"))?;
    let manifest = read_manifest(first)?
        .ok_or_else(|| anyhow!("merge: {} holds no study (no study.json)", first.display()))?;
    let same = |dir: &Path| {
        dir == out || std::fs::canonicalize(dir).ok() == std::fs::canonicalize(out).ok()
    };
    if !dirs.iter().any(|d| same(d)) {
        match read_manifest(out)? {
            Some(other) if other != manifest => bail!(
                "merge: {} holds another study than {}: choose another --out",
                out.display(),
                first.display()
            ),
            Some(_) => {}
            None => check_replaceable(out, |name| {
                matches!(
                    name,
                    "runs.csv" | "summary.csv" | "figures" | "study.json" | LOCK
                ) || name.starts_with(FINISH)
            })?,
        }
    }
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create {}", out.display()))
        .at_run_time()?;
    let _lock = lock(out)?;
    finish(dirs, &manifest, out)
}

/// The lock file of a study directory: held while a study or merge writes there.
const LOCK: &str = ".lock";

/// The prefix of the directory in which a study's outputs are drawn.
const FINISH: &str = ".finish-";

/// Takes the study directory's lock (creating the directory), or says who holds it.
fn lock(dir: &Path) -> Result<std::fs::File> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create {}", dir.display()))
        .at_run_time()?;
    let path = dir.join(LOCK);
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .with_context(|| format!("cannot open the lock {}", path.display()))
        .at_run_time()?;
    match file.try_lock() {
        Ok(()) => Ok(file),
        Err(std::fs::TryLockError::WouldBlock) => bail!(
            "another umwelt study or merge is writing to {} (it holds {}): wait for it to end, or choose another --out",
            dir.display(),
            path.display()
        ),
        Err(std::fs::TryLockError::Error(e)) => Err(e)
            .with_context(|| format!("cannot lock {}", path.display()))
            .at_run_time(),
    }
}

/// The study manifest in `dir`, if it has one.
fn read_manifest(dir: &Path) -> Result<Option<Manifest>> {
    let path = dir.join("study.json");
    let text = match std::fs::read_to_string(&path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
    };
    serde_json::from_str(&text)
        .map(Some)
        .with_context(|| format!("{} is not a study manifest", path.display()))
}

/// Writes `runs.csv`, `summary.csv` and `figures/` of the shards `dirs` into
/// `out`. They are drawn in a staging directory first; `runs.csv` is removed,
/// the others moved in, and `runs.csv` moved in last, so that a directory
/// with `runs.csv` holds the summary and figures of exactly those rows.
fn finish(dirs: &[PathBuf], manifest: &Manifest, out: &Path) -> Result<usize> {
    let first = &dirs[0];
    for dir in &dirs[1..] {
        if read_manifest(dir)?.as_ref() != Some(manifest) {
            bail!(
                "merge: {} holds another study than {}",
                dir.display(),
                first.display()
            );
        }
    }
    let manifest = manifest.clone();
    // What the outputs will replace must be of their kind, or the swap below
    // could stop half-way.
    for (name, dir) in [
        ("runs.csv", false),
        ("summary.csv", false),
        ("figures", true),
    ] {
        let path = out.join(name);
        if path.exists() && path.is_dir() != dir {
            bail!(
                "{} is a {}: move it away so the study's {name} can be written",
                path.display(),
                if dir { "file" } else { "directory" }
            );
        }
    }
    let mut rows = Vec::new();
    for block in 0..manifest.blocks() {
        let found = dirs
            .iter()
            .find(|d| block_path(d, block).exists())
            .ok_or_else(|| {
                anyhow!(
                    "block {block} of {} is missing: run its shard (or --resume) before merging",
                    manifest.blocks()
                )
            })?;
        rows.extend(read_block(found, &manifest, block)?);
    }
    if read_manifest(out)?.is_none() {
        write_json(&out.join("study.json"), &manifest)?;
    }
    // The lock is held: a staging directory already there was left by a
    // killed process.
    for entry in std::fs::read_dir(out).into_iter().flatten().flatten() {
        if entry.file_name().to_string_lossy().starts_with(FINISH) {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
    let staging = tempfile::Builder::new()
        .prefix(FINISH)
        .tempdir_in(out)
        .with_context(|| format!("cannot create a directory in {}", out.display()))
        .at_run_time()?;
    let dir = staging.path();
    std::fs::create_dir_all(dir.join("figures"))
        .with_context(|| format!("cannot create {}", dir.display()))
        .at_run_time()?;
    let points = manifest.points();
    let mut runs = header(&manifest);
    for row in &rows {
        write!(runs, "\n{}", line(&manifest, &points, row))?;
    }
    runs.push('\n');
    write_text(&dir.join("runs.csv"), &runs)?;
    let stats = statistics(&manifest, &rows);
    write_text(
        &dir.join("summary.csv"),
        &summary_csv(&manifest, &points, &stats),
    )?;
    plots(&dir.join("figures"), &manifest, &points, &rows, &stats).at_run_time()?;
    let swap = || -> std::io::Result<()> {
        match std::fs::remove_file(out.join("runs.csv")) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(e),
            _ => sync_dir(out)?,
        }
        std::fs::rename(dir.join("summary.csv"), out.join("summary.csv"))?;
        replace_dir(&dir.join("figures"), &out.join("figures"))?;
        std::fs::rename(dir.join("runs.csv"), out.join("runs.csv"))?;
        sync_dir(out)
    };
    swap()
        .with_context(|| format!("cannot move the study's outputs into {}", out.display()))
        .at_run_time()?;
    Ok(rows.len())
}

/// Mean, standard deviation and 95 % interval of one metric at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stat {
    /// Agents with a value.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (0 for one value).
    pub std: f64,
    /// Student-t 95 % interval of the mean.
    pub low: f64,
    /// Its upper end.
    pub high: f64,
}

/// Statistics of `values` (in order; the sums are sequential, hence reproducible).
pub fn stat(values: &[f64]) -> Option<Stat> {
    let n = values.len();
    if n == 0 {
        return None;
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let std = if n > 1 {
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    let half = if n > 1 {
        let t = StudentsT::new(0.0, 1.0, (n - 1) as f64)
            .expect("n > 1")
            .inverse_cdf(0.975);
        t * std / (n as f64).sqrt()
    } else {
        0.0
    };
    Some(Stat {
        n,
        mean,
        std,
        low: mean - half,
        high: mean + half,
    })
}

/// `stats[point][metric]`.
fn statistics(manifest: &Manifest, rows: &[Row]) -> Vec<Vec<Option<Stat>>> {
    (0..manifest.points().len())
        .map(|p| {
            METRICS
                .iter()
                .map(|m| {
                    let values: Vec<f64> = rows
                        .iter()
                        .filter(|r| r.point == p)
                        .filter_map(|r| r.metric(m))
                        .collect();
                    stat(&values)
                })
                .collect()
        })
        .collect()
}

fn summary_csv(manifest: &Manifest, points: &[Vec<usize>], stats: &[Vec<Option<Stat>>]) -> String {
    let mut text: Vec<String> = manifest.sweeps.iter().map(|s| s.key.clone()).collect();
    text.extend(["metric", "n", "mean", "std", "ci95_low", "ci95_high"].map(String::from));
    let mut out = text.join(",");
    for (p, point) in points.iter().enumerate() {
        for (m, name) in METRICS.iter().enumerate() {
            let mut fields: Vec<String> = manifest
                .sweeps
                .iter()
                .zip(point)
                .map(|(s, &v)| csv_field(&s.values[v]))
                .collect();
            fields.push(name.to_string());
            match stats[p][m] {
                Some(s) => {
                    fields.push(s.n.to_string());
                    fields.extend([s.mean, s.std, s.low, s.high].map(|x| x.to_string()));
                }
                None => fields.extend(["0", "", "", "", ""].map(String::from)),
            }
            write!(out, "\n{}", fields.join(",")).expect("writing to a String");
        }
    }
    out.push('\n');
    out
}

fn plots(
    dir: &Path,
    manifest: &Manifest,
    points: &[Vec<usize>],
    rows: &[Row],
    stats: &[Vec<Option<Stat>>],
) -> Result<()> {
    // One figure per metric, drawn in parallel: they share nothing.
    METRICS
        .par_iter()
        .enumerate()
        .try_for_each(|(m, name)| -> Result<()> {
            let path = dir.join(format!("{name}.png"));
            let Some(first) = manifest.sweeps.first() else {
                let values: Vec<f64> = rows.iter().filter_map(|r| r.metric(name)).collect();
                if !values.is_empty() {
                    histogram(
                        &path,
                        &Histogram {
                            values: &values,
                            bins: Bins::Auto,
                            title: &format!("{name} over {} agents", values.len()),
                            x_label: name,
                            y_label: "agents",
                        },
                    )?;
                }
                return Ok(());
            };
            let Ok(xs) = first
                .values
                .iter()
                .map(|v| v.parse::<f64>())
                .collect::<Result<Vec<f64>, _>>()
            else {
                return Ok(()); // a non-numeric first sweep has no x axis to plot against
            };
            // One series per combination of the other sweeps' values.
            let mut series: Vec<(String, Vec<(f64, Stat)>)> = Vec::new();
            for (p, point) in points.iter().enumerate() {
                let label: Vec<String> = manifest.sweeps[1..]
                    .iter()
                    .zip(&point[1..])
                    .map(|(s, &v)| format!("{}={}", s.key, s.values[v]))
                    .collect();
                let label = label.join(", ");
                let slot = match series.iter().position(|(l, _)| *l == label) {
                    Some(i) => i,
                    None => {
                        series.push((label, Vec::new()));
                        series.len() - 1
                    }
                };
                if let Some(s) = stats[p][m] {
                    series[slot].1.push((xs[point[0]], s));
                }
            }
            let columns: Vec<(String, [Vec<f64>; 4])> = series
                .into_iter()
                .filter(|(_, v)| !v.is_empty())
                .map(|(label, mut v)| {
                    v.sort_by(|a, b| a.0.total_cmp(&b.0));
                    let col = |f: fn(&(f64, Stat)) -> f64| v.iter().map(f).collect::<Vec<f64>>();
                    (
                        label,
                        [
                            col(|p| p.0),
                            col(|p| p.1.mean),
                            col(|p| p.1.low),
                            col(|p| p.1.high),
                        ],
                    )
                })
                .collect();
            if columns.is_empty()
                || columns
                    .iter()
                    .any(|(_, c)| c[0].windows(2).any(|w| w[0] >= w[1]))
            {
                return Ok(());
            }
            let series: Vec<Series> = columns
                .iter()
                .map(|(label, [x, mean, lower, upper])| Series {
                    label,
                    x,
                    mean,
                    lower,
                    upper,
                })
                .collect();
            line_band(
                &path,
                &LineBand {
                    series: &series,
                    title: &format!(
                        "{name} against {} (mean, 95 % interval, {} agents per point)",
                        first.key, manifest.agents
                    ),
                    x_label: &first.key,
                    y_label: name,
                    y_range: None,
                },
            )?;
            Ok(())
        })
}
