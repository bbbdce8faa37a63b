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
//! assert_eq!(c.nrows(), summary.memory_size);
//! assert_eq!(summary.scenes, 4);
//! ```

use std::ops::Range;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use ndarray::{Array1, Array2, Array3, ArrayD, IxDyn};
use serde::Serialize;
use umwelt_cluster::affinity::{NormalisedAffinity, sparse_from_dense};
use umwelt_cluster::{
    Clustering, K, SpectralOptions, adjusted_rand_index, objects_recovered, order_by_cluster,
    spectral_affinity,
};
use umwelt_explore::{Agent, Algorithm, snapshots, split};
use umwelt_record::{RecordStats, Recorder};
use umwelt_world::MIXED;

use crate::config::{ClusterCount, Config, Source, set};
use crate::figures::{Panels, draw};
use crate::metrics::{Blocks, blocks, group_mean};
use crate::output::{write_json, write_npy};
use crate::profile::{Stage, Timing, peak_rss_bytes};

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
}

/// Metrics of C and of its clustering against the ground truth.
#[derive(Clone, Debug, Serialize)]
pub struct Metrics {
    /// Block means of C over the true objects and the background.
    #[serde(flatten)]
    pub blocks: Blocks,
    /// Adjusted Rand index of the clusters against the truth, over non-mixed entries.
    pub ari: f64,
    /// True objects recovered: among non-mixed entries, one cluster holds ≥ 90 %
    /// of the object's entries, and they make ≥ 90 % of that cluster.
    pub objects_recovered: usize,
    /// Mean of C within each cluster (off-diagonal), in cluster order.
    pub cluster_means: Vec<f64>,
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
    /// Number of memory entries (salient positions of the first scene).
    pub memory_size: usize,
    /// Number of scenes explored (the first one and one per change).
    pub scenes: usize,
    /// Number of clusters.
    pub k: usize,
    /// The leading eigenvalues of the normalised affinity, descending.
    pub eigenvalues: Vec<f64>,
    /// The cluster of each memory entry.
    pub labels: Vec<usize>,
    /// The ground truth of each entry: object index, −1 background, −2 mixed.
    pub truth: Vec<i16>,
    /// Metrics against the ground truth.
    pub metrics: Metrics,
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
    config.dimension()?;
    Ok((source, config))
}

/// Runs one configuration and writes its outputs.
pub fn run(options: &RunOptions) -> Result<Summary> {
    let (source, config) = resolve(options)?;
    let out = options
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(source.name()));
    match config.dimension()? {
        1 => run_in::<1>(options, source, config, out),
        2 => run_in::<2>(options, source, config, out),
        3 => run_in::<3>(options, source, config, out),
        _ => unreachable!("Config::dimension admits 1, 2 or 3 axes"),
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

fn progress_bar(scenes: usize, enabled: bool) -> ProgressBar {
    if !enabled {
        return ProgressBar::hidden();
    }
    // indicatif draws on stderr only when it is a terminal.
    ProgressBar::new(scenes as u64).with_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} scenes  {per_sec}  eta {eta}")
            .expect("valid template"),
    )
}

fn run_in<const D: usize>(
    options: &RunOptions,
    source: Source,
    config: Config,
    out: PathBuf,
) -> Result<Summary> {
    let start = Instant::now();
    let mut timing = Timing::default();
    let (agent, first, truth) = timing.time(Stage::World, || -> Result<_> {
        let agent = Agent::new(config.world_spec::<D>()?, config.seed, 0)?;
        let (first, truth) = (agent.first_scene(), agent.truth());
        Ok((agent, first, truth))
    })?;
    let recorder = match &options.record {
        Some(path) => Some(timing.time(Stage::Record, || {
            let options = config.record.options()?;
            let json = serde_json::to_string(&config)?;
            Recorder::with_options(path, &json, config.seed, &agent, options)
                .map_err(anyhow::Error::from)
        })?),
        None => None,
    };

    let scenes = agent.plan.len();
    let ends = snapshot_ends(scenes);
    let threads = rayon::current_num_threads();
    let batches = batches(scenes, &ends);
    let explored = timing.time_exploration(threads, || {
        let bar = progress_bar(scenes, options.progress);
        let progress = |done: usize| bar.inc(done as u64);
        let explorer = agent.explorer(options.algorithm);
        let explored = match &recorder {
            Some(recorder) => {
                explorer.explore_with(&batches, &progress, |range| recorder.observer(range))
            }
            None => explorer.explore(&batches, &progress),
        };
        bar.finish_and_clear();
        // Without a recorder the observer's slot is the loop's bookkeeping.
        let stages = if recorder.is_some() {
            explored.stages
        } else {
            explored.stages.without_observer()
        };
        (explored.counts, stages)
    });

    let (history, c) = timing.time(Stage::Merge, || {
        let history: Vec<_> = ends
            .iter()
            .copied()
            .zip(snapshots(&batches, &explored, &ends))
            .collect();
        let c = history.last().expect("at least one scene").1.probability();
        (history, c)
    });
    let counts = &history.last().expect("at least one scene").1;

    let objects = agent.world.objects().len();
    let (clustered, order) = timing.time(Stage::Cluster, || -> Result<_> {
        let clustered = cluster(&config, &c, &truth, objects)?;
        // C is symmetric by construction: `(i, j)` and `(j, i)` hold in the
        // same scenes (their offset sets meet).
        let order = order_by_cluster(&sparse_from_dense(c.view()), &clustered.clustering.labels);
        Ok((clustered, order))
    })?;
    let Clustered {
        clustering,
        metrics,
    } = clustered;

    let n = agent.memory.len();
    timing.time(Stage::Output, || -> Result<()> {
        let boundaries: Vec<usize> = (1..order.len())
            .filter(|&i| clustering.labels[order[i]] != clustering.labels[order[i - 1]])
            .collect();
        std::fs::create_dir_all(out.join("figures"))
            .with_context(|| format!("cannot create {}", out.join("figures").display()))?;
        let world = &agent.world;
        let memory = &agent.memory;
        write_npy(
            &out.join("scene.npy"),
            &ArrayD::from_shape_vec(IxDyn(&first.shape()), first.values().to_vec())?,
        )?;
        write_npy(
            &out.join("salient.npy"),
            &ArrayD::from_shape_vec(
                IxDyn(&world.sensor().motor_shape()),
                world.sensor().salient_map(&first, world.saliency()),
            )?,
        )?;
        write_npy(&out.join("C.npy"), &c)?;
        write_npy(&out.join("counts.npy"), counts.valid())?;
        write_npy(
            &out.join("T.npy"),
            &Array3::from_shape_fn((n, n, D), |(i, j, k)| memory.transition(i, j)[k]),
        )?;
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
        write_npy(&out.join("memory.npy"), &entries)?;
        let column = |v: &[i64]| Array1::from_vec(v.to_vec());
        write_npy(
            &out.join("truth.npy"),
            &Array1::from_iter(truth.iter().map(|&t| i32::from(t))),
        )?;
        let labels: Vec<i64> = clustering.labels.iter().map(|&l| l as i64).collect();
        write_npy(&out.join("labels.npy"), &column(&labels))?;
        let order_column: Vec<i64> = order.iter().map(|&i| i as i64).collect();
        write_npy(&out.join("order.npy"), &column(&order_column))?;
        draw(
            &out.join("figures"),
            &agent,
            &Panels {
                history: &history,
                order: &order,
                boundaries: &boundaries,
                k: clustering.k,
                scale: config.world.scale,
            },
        )?;
        Ok(())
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
        memory_size: n,
        scenes,
        k: clustering.k,
        eigenvalues: clustering.eigenvalues,
        labels: clustering.labels,
        truth,
        metrics,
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
            .time(Stage::Record, || recorder.finish(counts, &json))?;
        summary.record = Some(stats);
    }
    summary.peak_rss_bytes = peak_rss_bytes();
    summary.timing.total = start.elapsed().as_secs_f64();
    // The summary is written last: its presence marks a complete output. Its
    // own writing is the one step its timing leaves out.
    let _span = Stage::Output.span().entered();
    write_json(&summary.out.join("summary.json"), &summary)?;
    Ok(summary)
}

/// C clustered and measured against the truth.
#[derive(Clone, Debug)]
pub struct Clustered {
    /// The spectral clustering.
    pub clustering: Clustering,
    /// Its metrics against the truth.
    pub metrics: Metrics,
}

/// Clusters C (`config.cluster`, seeded by `config.seed`) and measures the
/// clustering against the truth (object index, −1 background, −2 mixed).
pub fn cluster(
    config: &Config,
    c: &Array2<f64>,
    truth: &[i16],
    objects: usize,
) -> Result<Clustered> {
    let options = SpectralOptions {
        k: match config.cluster.k {
            ClusterCount::Fixed(k) => K::Fixed(k),
            ClusterCount::Auto => K::Auto,
        },
        seed: config.seed,
        restarts: config.cluster.restarts,
        max_k: config.cluster.max_k,
        solver: None,
    };
    let clustering = NormalisedAffinity::from_dense(c.view())
        .and_then(|affinity| spectral_affinity(&affinity, &options))
        .map_err(|e| anyhow::anyhow!("cluster.k: {e}"))?;
    // The ARI and recovery are judged over non-mixed entries.
    let scored: Vec<usize> = (0..truth.len()).filter(|&i| truth[i] != MIXED).collect();
    let scored_labels: Vec<usize> = scored.iter().map(|&i| clustering.labels[i]).collect();
    let class = |t: i16| if t < 0 { objects } else { t as usize };
    let scored_truth: Vec<usize> = scored.iter().map(|&i| class(truth[i])).collect();
    let object_truth: Vec<Option<usize>> = scored
        .iter()
        .map(|&i| usize::try_from(truth[i]).ok())
        .collect();
    let metrics = Metrics {
        blocks: blocks(c, truth, objects),
        ari: adjusted_rand_index(&scored_truth, &scored_labels),
        objects_recovered: objects_recovered(&object_truth, &scored_labels),
        cluster_means: (0..clustering.k)
            .map(|k| group_mean(c, &clustering.labels, &k).unwrap_or(0.0))
            .collect(),
    };
    Ok(Clustered {
        clustering,
        metrics,
    })
}
