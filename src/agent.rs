//! One agent's pipeline, written once for `run` and `study`: build its world
//! and memory, explore its scenes in batches and merge their
//! counts into C, cluster C and measure the clusters against the truth. Each
//! step is timed in the agent's [`Timing`].
//!
//! ```
//! use umwelt::agent::AgentRun;
//! use umwelt::config::{Config, Source};
//! use umwelt::explore::Algorithm;
//! let mut table = Source::Preset("sim1".into()).load().unwrap();
//! umwelt::config::set(&mut table, "scenes.changes=20").unwrap();
//! let config = Config::from_table(table).unwrap();
//! let mut run = AgentRun::<1>::new(&config, 0).unwrap();
//! let scenes = run.agent.plan.len();
//! let history = run.explore(&[0..scenes], &[scenes], Algorithm::Fast, &|_| {}, None);
//! let found = run.cluster(&config, &history[0].1, None).unwrap();
//! assert_eq!(found.memory_size, run.agent.memory.len());
//! assert_eq!(found.scenes, 21);
//! ```

use std::borrow::Cow;
use std::ops::Range;
use std::time::Instant;

use anyhow::Result;
use ndarray::Array2;
use rayon::prelude::*;
use serde::Serialize;
use umwelt_cluster::affinity::NormalisedAffinity;
use umwelt_cluster::{
    ClusterError, K, SpectralOptions, adjusted_rand_index, knn_ranked, knn_similarity,
    objects_recovered, spectral_affinity,
};
use umwelt_explore::{
    Agent, Algorithm, CountMatrix, Counts, ExploreError, Explored, Explorer, Observation,
};
use umwelt_record::Recorder;
use umwelt_world::Truth;

use crate::config::{Affinity, ClusterConfig, ClusterCount, Config, key_error, world_error};
use crate::metrics::{Blocks, blocks, group_mean};
use crate::profile::{Stage, Timing};

/// From this many memory entries on, a memory is large: with
/// `cluster.affinity = "auto"` its C is clustered through the sparse
/// k-nearest-neighbour affinity ([`knn_similarity`], `cluster.neighbours` per
/// entry) rather than as a dense `n × n` matrix, and `umwelt run` writes no
/// `n × n` file that the others derive (`C.npy` from `counts.npy`, `T.npy`
/// from `memory.npy`). Below it, the dense path costs 16 bytes per pair, well
/// under a gigabyte; above, it would grow past the 12 bytes per pair that the
/// rest of a run needs.
pub const LARGE: usize = 5000;

/// An agent and the time its pipeline has taken so far.
pub struct AgentRun<const D: usize> {
    /// The agent: its world, scene plan and memory.
    pub agent: Agent<D>,
    /// The ground truth of each memory entry.
    pub truth: Vec<Truth>,
    /// Wall seconds per stage.
    pub timing: Timing,
}

/// What an agent found: the part of `summary.json` and of a `runs.csv` row
/// that is its result (the rest says how it was run).
#[derive(Clone, Debug, Serialize)]
pub struct Findings {
    /// Number of memory entries (salient positions of the first scene, or
    /// all the entries a continuous memory acquired).
    pub memory_size: usize,
    /// Number of scenes explored (the first one and one per change).
    pub scenes: usize,
    /// Number of clusters.
    pub k: usize,
    /// The leading eigenvalues of the normalised affinity, descending.
    pub eigenvalues: Vec<f64>,
    /// The cluster of each memory entry.
    pub labels: Vec<usize>,
    /// The ground truth of each entry (written as its code: object index, −1
    /// background, −2 mixed).
    pub truth: Vec<Truth>,
    /// Metrics against the ground truth.
    pub metrics: Metrics,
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

impl<const D: usize> AgentRun<D> {
    /// Builds agent `id`'s world, plan and first-scene memory (stage `world`).
    pub fn new(config: &Config, id: u64) -> Result<Self> {
        let mut timing = Timing::default();
        let (agent, truth) = timing.time(Stage::World, || -> Result<_> {
            let sensing = (config.noise.spec(), config.matching.tolerance());
            let (spec, mode) = (config.world_spec::<D>()?, config.memory.mode());
            let agent = Agent::sensing(spec, sensing, mode, config.seed, id)
                .map_err(|e| match e {
                    ExploreError::World(e) => world_error(e),
                    ExploreError::Tolerance { .. } => key_error("matching.cells", e),
                    ExploreError::EmptyMemory => key_error("saliency.threshold", e),
                })?
                .with_rotations(config.matching.rotations);
            let truth = agent.truth();
            Ok((agent, truth))
        })?;
        Ok(Self {
            agent,
            truth,
            timing,
        })
    }

    /// Explores `batches` (in parallel) and returns the counts after each of
    /// `ends` (the last is every scene), with their exploration and merge
    /// times; a recorder, if any, sees every scene on its batch's thread.
    pub fn explore(
        &mut self,
        batches: &[Range<usize>],
        ends: &[usize],
        algorithm: Algorithm,
        progress: &(dyn Fn(usize) + Sync),
        recorder: Option<&Recorder<D>>,
    ) -> Vec<(usize, Counts)> {
        let recorded = recorder.is_some();
        let (explored, ()) = self.timed((batches.len(), algorithm, recorded), |explorer| {
            let explored = match recorder {
                Some(recorder) => {
                    explorer.explore_with(batches, ends, progress, |range| recorder.observer(range))
                }
                None => explorer.explore(batches, ends, progress),
            };
            (explored, ())
        });
        ends.iter().copied().zip(explored.counts).collect()
    }

    /// [`AgentRun::explore`] keeping, after each end but the last, what
    /// `snapshot` makes of the counts so far and the batches they cover
    /// ([`Explorer::explore_snapshots`](umwelt_explore::Explorer::explore_snapshots)):
    /// those, and the counts after the last end.
    pub fn explore_snapshots<S>(
        &mut self,
        batches: &[Range<usize>],
        ends: &[usize],
        (algorithm, progress): (Algorithm, &(dyn Fn(usize) + Sync)),
        recorder: Option<&Recorder<D>>,
        snapshot: impl FnMut(&Counts, &[Range<usize>]) -> S,
    ) -> (Vec<(usize, S)>, Counts) {
        let recorded = recorder.is_some();
        let (mut explored, snapshots) = self.timed(
            (batches.len(), algorithm, recorded),
            |explorer| match recorder {
                Some(recorder) => explorer.explore_snapshots(
                    batches,
                    ends,
                    progress,
                    |range| recorder.observer(range),
                    snapshot,
                ),
                None => explorer.explore_snapshots(
                    batches,
                    ends,
                    progress,
                    |_| |_: Observation<'_, D>| {},
                    snapshot,
                ),
            },
        );
        let counts = explored
            .counts
            .pop()
            .expect("the counts after the last end");
        (ends.iter().copied().zip(snapshots).collect(), counts)
    }

    /// Runs `explore` on the agent's explorer of `algorithm` over `batches`
    /// batches, `recorded` or not, and adds its stages (the exploration's
    /// wall time shared out by their thread times) and its merge time to the
    /// agent's timing.
    fn timed<R>(
        &mut self,
        (batches, algorithm, recorded): (usize, Algorithm, bool),
        explore: impl FnOnce(Explorer<'_, D>) -> (Explored, R),
    ) -> (Explored, R) {
        let _span = tracing::info_span!("explore").entered();
        let threads = rayon::current_num_threads().min(batches);
        let clock = Instant::now();
        let (explored, more) = explore(self.agent.explorer(algorithm));
        let stages = match recorded {
            true => explored.stages,
            // Without a recorder the observer's slot is the loop's bookkeeping.
            false => explored.stages.without_observer(),
        };
        let wall = clock.elapsed().saturating_sub(explored.merge);
        self.timing
            .add_exploration(wall.as_secs_f64(), &stages, threads);
        self.timing[Stage::Merge] += explored.merge.as_secs_f64();
        (explored, more)
    }
    /// Clusters C from `counts` (`config.cluster`, seeded by `config.seed`)
    /// and measures the clusters against the truth (stage `cluster`).
    /// `probability` is C when the caller holds it already (a learning
    /// memory's, which is not `counts / scenes`): it is not built again.
    pub fn cluster(
        &mut self,
        config: &Config,
        counts: &Counts,
        probability: Option<&Array2<f64>>,
    ) -> Result<Findings> {
        let (truth, objects) = (&self.truth, self.agent.world.objects().len());
        let scenes = self.agent.plan.len();
        self.timing.time(Stage::Cluster, || {
            let (clustering, metrics) = cluster(config, counts, probability, truth, objects)?;
            Ok(Findings {
                memory_size: truth.len(),
                scenes,
                k: clustering.k,
                eigenvalues: clustering.eigenvalues,
                labels: clustering.labels,
                truth: truth.clone(),
                metrics,
            })
        })
    }
}

/// Whether `cluster` clusters C of an `n`-entry memory as a dense matrix
/// (`cluster.affinity`; `"auto"` is dense below [`LARGE`] entries).
pub fn dense(cluster: &ClusterConfig, n: usize) -> bool {
    match cluster.affinity {
        Affinity::Dense => true,
        Affinity::Knn => false,
        Affinity::Auto => n < LARGE,
    }
}

/// The k-nearest-neighbour similarity of C: for the paper's memory
/// (`C = counts / scenes`, in the order of the counts) selected on the
/// integer counts in place ([`knn_ranked`]), otherwise on the rows of C.
fn knn(counts: &Counts, neighbours: usize) -> Result<sprs::CsMat<f64>, ClusterError> {
    fn ranked<T: Copy + PartialOrd + Default + Into<f64> + Send + Sync>(
        counts: &Array2<T>,
        neighbours: usize,
        scenes: f64,
    ) -> Result<sprs::CsMat<f64>, ClusterError> {
        let row = |i| {
            counts
                .row(i)
                .to_slice()
                .expect("counts are in standard layout")
        };
        knn_ranked(counts.nrows(), neighbours, row, |c: T| c.into() / scenes)
    }
    if !counts.uniform() {
        return knn_similarity(counts.len(), neighbours, |i, row| {
            counts.probability_row(i, row);
        });
    }
    let scenes = f64::from(counts.scenes().max(1));
    match counts.valid() {
        CountMatrix::U8(a) => ranked(a, neighbours, scenes),
        CountMatrix::U16(a) => ranked(a, neighbours, scenes),
        CountMatrix::U32(a) => ranked(a, neighbours, scenes),
    }
}

/// The normalised affinity of C as a dense matrix: for the paper's memory
/// (`C = counts / scenes`) built from the integer counts in place
/// ([`NormalisedAffinity::from_dense_map`]), otherwise from C (`probability`
/// if given, else built from the counts).
pub fn dense_affinity(
    counts: &Counts,
    probability: Option<&Array2<f64>>,
) -> Result<NormalisedAffinity, ClusterError> {
    if !counts.uniform() {
        let c = probability.map_or_else(|| Cow::Owned(counts.probability()), Cow::Borrowed);
        return NormalisedAffinity::from_dense(c.view());
    }
    let scenes = f64::from(counts.scenes().max(1));
    match counts.valid() {
        CountMatrix::U8(a) => {
            NormalisedAffinity::from_dense_map(a.view(), |c| f64::from(c) / scenes)
        }
        CountMatrix::U16(a) => {
            NormalisedAffinity::from_dense_map(a.view(), |c| f64::from(c) / scenes)
        }
        CountMatrix::U32(a) => {
            NormalisedAffinity::from_dense_map(a.view(), |c| f64::from(c) / scenes)
        }
    }
}

/// Clusters C (`config.cluster`, seeded by `config.seed`; `probability` is
/// C if the caller holds it) and measures the clustering against the truth
/// of a world with `objects` objects.
pub fn cluster(
    config: &Config,
    counts: &Counts,
    probability: Option<&Array2<f64>>,
    truth: &[Truth],
    objects: usize,
) -> Result<(umwelt_cluster::Clustering, Metrics)> {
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
    let n = counts.len();
    let affinity = if dense(&config.cluster, n) {
        dense_affinity(counts, probability)
    } else {
        knn(counts, config.cluster.neighbours).and_then(|knn| NormalisedAffinity::new(&knn))
    };
    // The truth's block means need no clustering: they are taken beside it.
    // Each mean is one sequential sum, so its bits do not depend on threads.
    let (clustering, blocks) = rayon::join(
        || affinity.and_then(|affinity| spectral_affinity(&affinity, &options)),
        || blocks(counts, truth, objects),
    );
    let clustering = clustering.map_err(|e| anyhow::anyhow!("cluster.k: {e}"))?;
    // The ARI and recovery are judged over non-mixed entries.
    let scored: Vec<usize> = (0..truth.len())
        .filter(|&i| truth[i] != Truth::Mixed)
        .collect();
    let scored_labels: Vec<usize> = scored.iter().map(|&i| clustering.labels[i]).collect();
    let scored_truth: Vec<usize> = scored
        .iter()
        .map(|&i| truth[i].object().unwrap_or(objects))
        .collect();
    let object_truth: Vec<Option<usize>> = scored.iter().map(|&i| truth[i].object()).collect();
    let metrics = Metrics {
        blocks,
        ari: adjusted_rand_index(&scored_truth, &scored_labels),
        objects_recovered: objects_recovered(&object_truth, &scored_labels),
        cluster_means: (0..clustering.k)
            .into_par_iter()
            .map(|k| group_mean(counts, &clustering.labels, &k).unwrap_or(0.0))
            .collect(),
    };
    Ok((clustering, metrics))
}
