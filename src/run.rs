//! `umwelt run`: one agent explores one configuration and writes its outputs.
//!
//! The pipeline is generic over the world's dimension `D`; [`run`] resolves the
//! configuration and dispatches on `world.shape`'s length.
//!
//! ```
//! use umwelt::run::{RunOptions, run};
//! let dir = std::env::temp_dir().join("umwelt-run-doc");
//! let options = RunOptions {
//!     source: "sim2".into(),
//!     out: Some(dir.clone()),
//!     sets: vec!["scenes.changes=3".into()],
//!     ..RunOptions::default()
//! };
//! let summary = run(&options).unwrap();
//! let c: ndarray::Array2<f64> = ndarray_npy::read_npy(dir.join("C.npy")).unwrap();
//! assert_eq!(c.nrows(), summary.findings.memory_size);
//! assert_eq!(summary.findings.scenes, 4);
//! ```

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use ndarray::{Array1, Array2, Array3, ArrayD, IxDyn};
use serde::Serialize;
use umwelt_cluster::order_by_means;
use umwelt_explore::{Algorithm, split};
use umwelt_record::{RecordStats, Recorder};

use crate::agent::{AgentRun, Findings, LARGE, dense};
use crate::budget::{Budget, mpi_reduction_bytes, peak_bytes};
use crate::config::{ClusterCount, Config, ForDimension, Learning, Source, set};
use crate::error::{AtRunTime, record_error};
use crate::output::{StagedDir, check_replaceable, write_counts, write_json, write_npy};
use crate::panels::{Panels, Snapshot, draw};
use crate::profile::{Stage, Timing, peak_rss_bytes, progress_bar};

/// What `umwelt run` was asked to do.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// A preset name or a TOML file.
    pub source: String,
    /// Overrides the config's seed.
    pub seed: Option<u64>,
    /// Output directory (default `out/<name>`).
    pub out: Option<PathBuf>,
    /// `KEY=VALUE` overrides, applied in order.
    pub sets: Vec<String>,
    /// Which validity implementation to run.
    pub algorithm: Algorithm,
    /// Show a progress bar (only ever drawn on a terminal).
    pub progress: bool,
    /// Record every scene and triplet outcome to this MCAP log.
    pub record: Option<PathBuf>,
    /// The memory the run may use (default: what the system has available).
    pub max_memory: Option<u64>,
}

/// `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// umwelt's version.
    pub version: &'static str,
    /// The preset or file run.
    pub source: String,
    /// The seed of every stream.
    pub seed: u64,
    /// The validity implementation used.
    pub algorithm: &'static str,
    /// The resolved configuration.
    pub config: Config,
    /// What the agent found.
    #[serde(flatten)]
    pub findings: Findings,
    /// Wall seconds per stage (see [`crate::profile`]).
    pub timing: Timing,
    /// Worker threads.
    pub threads: usize,
    /// The process's peak resident memory in bytes, when the system reports it.
    pub peak_rss_bytes: Option<u64>,
    /// Where the outputs are.
    #[serde(skip)]
    pub out: PathBuf,
    /// The MCAP log written, if any.
    #[serde(skip)]
    pub record: Option<RecordStats>,
}

/// Loads the source, applies the overrides and the seed, and validates.
pub fn resolve(options: &RunOptions) -> Result<(Source, Config)> {
    let source = Source::parse(&options.source);
    let mut table = source.load()?;
    for assignment in &options.sets {
        set(&mut table, assignment)?;
    }
    let mut config = Config::from_table(table)?;
    if let Some(seed) = options.seed {
        config.seed = seed;
    }
    config.validate()?;
    Ok((source, config))
}

/// Whether `name` is a file or folder that a run writes in its directory.
pub fn run_output(name: &str) -> bool {
    name == "summary.json" || name == "figures" || name.ends_with(".npy")
}

/// Checks a `--record` path before anything is opened: it is not a
/// directory, its directory exists, and it does not lie inside the run's
/// directory, which the run replaces whole.
fn check_log(log: &Path, out: &Path) -> Result<()> {
    if log.is_dir() {
        bail!(
            "cannot create the log {}: it is a directory (give a file, e.g. {}/run.mcap)",
            log.display(),
            log.display()
        );
    }
    let dir = match log.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        bail!(
            "cannot create the log {}: its directory {} does not exist",
            log.display(),
            dir.display()
        );
    }
    let absolute = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    if absolute(log).starts_with(absolute(out)) {
        bail!(
            "--record {} lies inside the output directory {}, which the run replaces whole: put the log elsewhere",
            log.display(),
            out.display()
        );
    }
    Ok(())
}

/// Runs one configuration and writes its outputs: into a directory beside
/// `out`, swapped in whole when complete (see [`StagedDir`]), so that `out`
/// holds either its earlier outputs or all of this run's.
pub fn run(options: &RunOptions) -> Result<Summary> {
    let (source, config) = resolve(options)?;
    let out = options
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(source.name()));
    check_replaceable(&out, run_output)?;
    if let Some(log) = &options.record {
        check_log(log, &out)?;
    }
    let budget = Budget::new(options.max_memory);
    budget.check_world(&config)?;
    config.dispatch(Pipeline {
        options,
        config: &config,
        source,
        out,
        budget,
    })
}

/// One run, once its dimension is known.
struct Pipeline<'a> {
    options: &'a RunOptions,
    config: &'a Config,
    source: Source,
    out: PathBuf,
    budget: Budget,
}

impl ForDimension for Pipeline<'_> {
    type Output = Result<Summary>;
    fn call<const D: usize>(self) -> Result<Summary> {
        let config = self.config.clone();
        run_in::<D>(self, config)
    }
}

/// Snapshot ends: C after scenes 1, 5, 50 and the last, as in the paper's figures.
pub fn snapshot_ends(scenes: usize) -> Vec<usize> {
    let mut ends: Vec<usize> = [1, 5, 50].into_iter().filter(|&e| e < scenes).collect();
    ends.push(scenes);
    ends
}

/// The batches a run explores: about four per thread, at least 8 scenes each,
/// none straddling one of `ends`.
pub fn batches(scenes: usize, ends: &[usize]) -> Vec<Range<usize>> {
    let threads = rayon::current_num_threads();
    split(scenes, ends, scenes.div_ceil(4 * threads).max(8))
}

fn run_in<const D: usize>(pipeline: Pipeline<'_>, config: Config) -> Result<Summary> {
    let Pipeline {
        options,
        source,
        out,
        budget,
        ..
    } = pipeline;
    let start = Instant::now();
    let mut run = AgentRun::<D>::new(&config, 0)?;
    let scenes = run.agent.plan.len();
    let ends = snapshot_ends(scenes);
    let threads = rayon::current_num_threads();
    let batches = batches(scenes, &ends);
    // Everything that can be checked is checked before any output is opened.
    let n = run.agent.memory.len();
    if let ClusterCount::Fixed(k) = config.cluster.k
        && k > n
    {
        bail!("cluster.k: k = {k} is larger than the number of entries ({n})");
    }
    budget.check(
        peak_bytes(
            n,
            scenes,
            ends.len() - 1,
            threads,
            dense(&config.cluster, n),
            Some(D),
        )
        .saturating_add(
            match crate::mpi::shares_exploration(options.record.is_some()) {
                true => mpi_reduction_bytes(n, scenes),
                false => 0,
            },
        ),
        || {
            let set_by = match config.memory.mode {
                Learning::FirstScene => "world.shape, sensor.shape and saliency.threshold",
                Learning::Continuous => "memory.max_entries",
            };
            format!("the memory's {n} entries (set by {set_by})")
        },
    )?;
    let recorder = match &options.record {
        Some(path) => Some(run.timing.time(Stage::Record, || {
            let record = config.record.options()?;
            let json = serde_json::to_string(&config)?;
            Recorder::with_options(path, &json, config.seed, &run.agent, record)
                .map_err(record_error)
        })?),
        None => None,
    };

    let bar = progress_bar(scenes as u64, "scenes", options.progress);
    let progress = |done: usize| bar.inc(done as u64);
    // After the early ends, only what C_history.png draws is kept.
    let (snapshots, counts) = crate::mpi::explore(
        &mut run,
        (&batches, &ends),
        options.algorithm,
        &progress,
        recorder.as_ref(),
        Snapshot::of,
    );
    bar.finish_and_clear();
    let counts = &counts;
    let staged = StagedDir::new(&out, run_output)?;
    let dir = staged.path();
    // The counts (n² values, the largest file by far) are written on their own
    // thread from the end of the exploration on, beside the clustering and the
    // figures: the one is the kernel's copying and the disk's, the others
    // arithmetic. The output stage times what is left once clustering is done.
    let (findings, timing) = std::thread::scope(|scope| -> Result<_> {
        let writer = scope.spawn(|| write_counts(&dir.join("counts.npy"), counts.valid()));
        // A learning memory's C (not `counts / scenes`) is built once, for
        // the clustering and for C.npy.
        let probability = (!counts.uniform() && n < LARGE)
            .then(|| run.timing.time(Stage::Cluster, || counts.probability()));
        let findings = run.cluster(&config, counts, probability.as_ref())?;
        let labels = &findings.labels;
        let order = order_by_means(labels, &findings.metrics.cluster_means);
        let AgentRun {
            agent,
            truth,
            mut timing,
        } = run;
        timing.time(Stage::Output, || -> Result<()> {
            let boundaries: Vec<usize> = (1..order.len())
                .filter(|&i| labels[order[i]] != labels[order[i - 1]])
                .collect();
            std::fs::create_dir_all(dir.join("figures"))
                .with_context(|| format!("cannot create {}", dir.join("figures").display()))
                .at_run_time()?;
            let first = agent.first_scene();
            let world = &agent.world;
            let memory = &agent.memory;
            write_npy(
                &dir.join("scene.npy"),
                &ArrayD::from_shape_vec(IxDyn(&first.shape()), first.values().to_vec())?,
            )?;
            write_npy(
                &dir.join("salient.npy"),
                &ArrayD::from_shape_vec(
                    IxDyn(&world.sensor().motor_shape()),
                    world.sensor().salient_map(&first, world.saliency()),
                )?,
            )?;
            let drawn = draw(
                &dir.join("figures"),
                &agent,
                &Panels {
                    snapshots: &snapshots,
                    counts: (scenes, counts),
                    order: &order,
                    boundaries: &boundaries,
                    k: findings.k,
                    scale: config.world.scale,
                },
            )
            .at_run_time();
            writer.join().expect("the counts' writer does not panic")?;
            drawn?;
            // A memory that kept learning: each entry's acquisition scene, and
            // the scenes each pair was explored (derived from them).
            if !counts.uniform() {
                let acquired = Array1::from_vec(memory.acquisitions());
                write_npy(&dir.join("acquired.npy"), &acquired)?;
                if n < LARGE {
                    write_counts(&dir.join("explored.npy"), &counts.explored_matrix())?;
                }
            }
            // C and T follow from the counts and the memory: written below `LARGE` entries only.
            if n < LARGE {
                // C is let go before T is built: one n × n matrix at a time.
                let c = probability.unwrap_or_else(|| counts.probability());
                write_npy(&dir.join("C.npy"), &c)?;
                drop(c);
                write_npy(
                    &dir.join("T.npy"),
                    &Array3::from_shape_fn((n, n, D), |(i, j, k)| memory.transition(i, j)[k]),
                )?;
            }
            let cells = world.sensor().cell_count();
            let mut entries = Array2::<i32>::zeros((n, D + cells));
            for (mut row, entry) in entries.rows_mut().into_iter().zip(memory.entries()) {
                let state = world.sensor().cells(entry.state);
                let values = entry
                    .motor
                    .iter()
                    .copied()
                    .chain(state.iter().map(|&x| i32::from(x)));
                for (k, v) in values.enumerate() {
                    row[k] = v;
                }
            }
            write_npy(&dir.join("memory.npy"), &entries)?;
            let column = |v: &[i64]| Array1::from_vec(v.to_vec());
            write_npy(
                &dir.join("truth.npy"),
                &Array1::from_iter(truth.iter().map(|t| t.code())),
            )?;
            let label_column: Vec<i64> = labels.iter().map(|&l| l as i64).collect();
            write_npy(&dir.join("labels.npy"), &column(&label_column))?;
            let order_column: Vec<i64> = order.iter().map(|&i| i as i64).collect();
            write_npy(&dir.join("order.npy"), &column(&order_column))?;
            Ok(())
        })?;
        Ok((findings, timing))
    })?;
    let mut summary = Summary {
        version: env!("CARGO_PKG_VERSION"),
        source: source.name(),
        seed: config.seed,
        algorithm: match options.algorithm {
            Algorithm::Fast => "fast",
            Algorithm::Literal => "literal",
        },
        config,
        findings,
        timing,
        threads,
        peak_rss_bytes: None,
        out,
        record: None,
    };
    if let Some(recorder) = recorder {
        let json = serde_json::to_string(&summary)?;
        let stats = summary
            .timing
            .time(Stage::Record, || recorder.finish(counts, &json))
            .map_err(record_error)?;
        summary.record = Some(stats);
    }
    summary.peak_rss_bytes = peak_rss_bytes();
    summary.timing.total = start.elapsed().as_secs_f64();
    // The summary is written last, and the directory swapped in: its
    // presence marks a complete output. Its own writing is the one step its
    // timing leaves out.
    let _span = Stage::Output.span().entered();
    write_json(&dir.join("summary.json"), &summary)?;
    staged.commit()?;
    Ok(summary)
}
