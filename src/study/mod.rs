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

pub mod plots;
pub mod rows;
pub mod stats;
pub mod sweep;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, anyhow, bail};
use rayon::prelude::*;
use umwelt_explore::Algorithm;
use umwelt_record::Recorder;

pub use rows::{METRICS, Row, measured_columns};
pub use stats::{Stat, stat};
pub use sweep::{Manifest, Sweep};

use crate::agent::{AgentRun, dense};
use crate::budget::{Budget, peak_bytes};
use crate::config::{Config, ForDimension, world_error};
use crate::error::{AtRunTime, record_error};
use crate::output::{check_replaceable, replace_dir, sync_dir, write_json, write_text};
use crate::profile::{Stage, peak_rss_bytes, progress_bar};
use crate::run::{RunOptions, resolve};
use rows::{block_items, block_path, read_block, to_csv};
use stats::{statistics, summary_csv};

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
    /// Record the selected agents' runs as MCAP logs in this directory.
    pub record: Option<PathBuf>,
    /// Which agents of each sweep point to record.
    pub record_agents: RecordAgents,
    /// The memory the study may use (default: what the system has available).
    pub max_memory: Option<u64>,
}

/// Which agents of each sweep point a recorded study logs.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum RecordAgents {
    /// Every agent.
    #[default]
    All,
    /// Agents `0..N` of each point.
    First(usize),
    /// These agents of each point.
    List(Vec<usize>),
}

impl RecordAgents {
    /// Parses `all`, `N` or a list `A,B,C` (agent indices within a point).
    pub fn parse(text: &str) -> Result<Self> {
        let text = text.trim();
        if text == "all" {
            return Ok(Self::All);
        }
        let numbers = text
            .split(',')
            .map(|a| a.trim().parse::<usize>())
            .collect::<Result<Vec<_>, _>>()
            .map_err(|_| {
                anyhow!(
                    "--record-agents `{text}`: expected all, a number N or a list such as 0,5,7"
                )
            })?;
        Ok(match numbers[..] {
            [n] if !text.contains(',') => Self::First(n),
            _ => Self::List(numbers),
        })
    }

    /// Whether agent `agent` (of any point) is recorded.
    pub fn includes(&self, agent: usize) -> bool {
        match self {
            Self::All => true,
            Self::First(n) => agent < *n,
            Self::List(list) => list.contains(&agent),
        }
    }
}

/// The log of agent `agent` of point `point` in `dir`.
pub fn log_path(dir: &Path, point: usize, agent: usize) -> PathBuf {
    dir.join(format!("point-{point:04}-agent-{agent:06}.mcap"))
}

/// Agent `agent` of sweep point `point`, with the memory it may use, and
/// the log it writes, if any.
struct Analysis<'a> {
    config: &'a Config,
    point: usize,
    agent: usize,
    budget: Budget,
    log: Option<&'a Path>,
}

impl ForDimension for Analysis<'_> {
    type Output = Result<Row>;
    fn call<const D: usize>(self) -> Result<Row> {
        let Analysis {
            config,
            point,
            agent,
            budget,
            log,
        } = self;
        let start = Instant::now();
        let mut run = AgentRun::<D>::new(config, ((point as u64) << 32) | agent as u64)?;
        let n = run.agent.memory.len();
        let threads = rayon::current_num_threads();
        let scenes = run.agent.plan.len();
        let dense = dense(&config.cluster, n);
        let bytes = peak_bytes(n, scenes, 0, 1, dense, None).saturating_mul(threads as u64);
        budget.check(bytes, || {
            format!(
                "agent {agent} of point {point}: {threads} agents at once with {n} memory entries"
            )
        })?;
        let recorder = match log {
            Some(path) => Some(run.timing.time(Stage::Record, || {
                let record = config.record.options()?;
                let config_json = serde_json::to_string(config)?;
                let id = ((point as u64) << 32) | agent as u64;
                Recorder::with_options(path, &config_json, config.seed, &run.agent, record)
                    .map_err(record_error)
                    .with_context(|| format!("agent {id:#x}"))
            })?),
            None => None,
        };
        let whole = 0..scenes;
        let history = run.explore(
            std::slice::from_ref(&whole),
            &[scenes],
            Algorithm::Fast,
            &|_| {},
            recorder.as_ref(),
        );
        let counts = &history.last().expect("every scene").1;
        let findings = run.cluster(config, counts, None)?;
        if let Some(recorder) = recorder {
            let json = serde_json::to_string(&findings)?;
            run.timing
                .time(Stage::Record, || recorder.finish(counts, &json))
                .map_err(record_error)?;
        }
        run.timing.total = start.elapsed().as_secs_f64();
        Ok(Row::new(
            point,
            agent,
            config.seed,
            &findings,
            &run.timing,
            peak_rss_bytes(),
        ))
    }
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
    /// Over MPI, what rank 0 received from the other ranks.
    pub gathered: Option<Gathered>,
}

/// What rank 0 of an MPI study received from the other ranks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gathered {
    /// The ranks of the job.
    pub ranks: usize,
    /// Bytes received (the blocks' text and its framing).
    pub bytes: u64,
    /// Seconds spent receiving them.
    pub seconds: f64,
}

/// Most agents a study may hold (sweep points × `--agents`): its rows are
/// merged in memory.
pub const MAX_AGENTS: usize = 10_000_000;

/// Checks a world's size against the budget, for a study.
struct WorldCheck<'a>(&'a Config, Budget);

impl ForDimension for WorldCheck<'_> {
    type Output = Result<()>;
    fn call<const D: usize>(self) -> Result<()> {
        let config = self.0;
        self.1.check_world(config)?;
        umwelt_world::World::new(config.world_spec::<D>()?, config.seed, 0)
            .map(drop)
            .map_err(world_error)
    }
}

/// Checks a study's options and makes its manifest: every sweep point a valid
/// config whose world fits the memory budget.
pub fn manifest(options: &StudyOptions) -> Result<Manifest> {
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
        let config = manifest.point_config(&point)?;
        config.dispatch(WorldCheck(&config, budget))?;
    }
    Ok(manifest)
}

/// The work of a study, once its directory is set up: its manifest and the
/// blocks still to compute (in order). What [`setup`] decides, and what the
/// ranks of an MPI study share.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Plan {
    /// The study.
    pub manifest: Manifest,
    /// The blocks of this shard that are not on disk yet.
    pub todo: Vec<usize>,
}

impl Plan {
    /// The agents of `blocks`.
    pub fn agents(&self, blocks: &[usize]) -> usize {
        blocks
            .iter()
            .map(|&b| block_items(&self.manifest, b).len())
            .sum()
    }
}

/// A study's directory, set up and locked: its [`Plan`], where its blocks go,
/// and what ends it.
#[derive(Debug)]
pub struct Setup {
    /// The blocks to compute.
    pub plan: Plan,
    /// The output directory.
    pub out: PathBuf,
    shards: usize,
    _lock: std::fs::File,
}

/// Checks a study's options and sets up its directory: takes its lock, writes
/// (or, with `--resume`, checks) `study.json`, and finds the blocks of the
/// shard that are not on disk yet.
pub fn setup(options: &StudyOptions) -> Result<Setup> {
    let manifest = manifest(options)?;
    let out = options
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(format!("study-{}", manifest.source)));
    let (shard, shards) = options.shard.unwrap_or((0, 1));
    if shards == 0 || shard >= shards {
        bail!("--shard {shard}/{shards}: expected I/N with I < N");
    }
    if let Some(dir) = &options.record {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("--record: cannot create {}", dir.display()))?;
    }
    let lock = lock(&out)?;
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
    let todo: Vec<usize> = (0..manifest.blocks())
        .filter(|b| b % shards == shard)
        .filter(|&b| read_block(&out, &manifest, b).is_err())
        .collect();
    Ok(Setup {
        plan: Plan { manifest, todo },
        out,
        shards,
        _lock: lock,
    })
}

impl Setup {
    /// Writes block `block`, as [`compute`] made it.
    pub fn write_block(&self, block: usize, text: &str) -> Result<()> {
        let _span = tracing::info_span!("block", block).entered();
        write_text(&block_path(&self.out, block), text)
    }

    /// Ends the study once every block of [`Plan::todo`] is written, `computed`
    /// agents of them in this invocation: merges the blocks into `runs.csv`,
    /// `summary.csv` and `figures/` (unless this is one shard of several).
    pub fn finish(self, computed: usize) -> Result<Done> {
        let rows = if self.shards == 1 {
            finish(
                std::slice::from_ref(&self.out),
                &self.plan.manifest,
                &self.out,
            )?
        } else {
            0
        };
        Ok(Done {
            rows,
            computed,
            out: self.out,
            gathered: None,
        })
    }
}

/// Computes `blocks` of `plan` in parallel and hands each finished block, as
/// the text of its file, to `done(block, text)` (on the thread that finished
/// it). Blocks are the unit of writing; agents, the unit of parallel work (so
/// the last blocks do not leave a core idle).
pub fn compute(
    plan: &Plan,
    blocks: &[usize],
    options: &StudyOptions,
    done: &(dyn Fn(usize, String) -> Result<()> + Sync),
) -> Result<()> {
    let manifest = &plan.manifest;
    let budget = Budget::new(options.max_memory);
    let points = manifest.points();
    let configs = points
        .iter()
        .map(|p| manifest.point_config(p))
        .collect::<Result<Vec<_>>>()?;
    blocks.par_iter().try_for_each(|&block| -> Result<()> {
        let rows = block_items(manifest, block)
            .into_par_iter()
            .map(|item| {
                let (point, agent) = (item / manifest.agents, item % manifest.agents);
                let _span = tracing::info_span!("agent", point, agent).entered();
                let log = options
                    .record
                    .as_deref()
                    .filter(|_| options.record_agents.includes(agent))
                    .map(|dir| log_path(dir, point, agent));
                configs[point].dispatch(Analysis {
                    config: &configs[point],
                    point,
                    agent,
                    budget,
                    log: log.as_deref(),
                })
            })
            .collect::<Result<Vec<Row>>>()?;
        done(block, to_csv(manifest, &points, &rows)?)
    })
}

/// Runs (or resumes) a study and writes its outputs.
pub fn study(options: &StudyOptions) -> Result<Done> {
    let setup = setup(options)?;
    let plan = &setup.plan;
    let agents = plan.agents(&plan.todo);
    let bar = progress_bar(agents as u64, "agents", options.progress);
    compute(plan, &plan.todo, options, &|block, text| {
        setup.write_block(block, &text)?;
        bar.inc(block_items(&plan.manifest, block).len() as u64);
        Ok(())
    })?;
    bar.finish_and_clear();
    setup.finish(agents)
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
    write_text(&dir.join("runs.csv"), &to_csv(&manifest, &points, &rows)?)?;
    let stats = statistics(&manifest, &rows);
    write_text(
        &dir.join("summary.csv"),
        &summary_csv(&manifest, &points, &stats),
    )?;
    plots::plots(&dir.join("figures"), &manifest, &points, &rows, &stats).at_run_time()?;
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
