//! The explorer: one agent's scenes checked against its memory, in parallel
//! batches whose counts merge exactly.
//!
//! An [`Agent`] is a world, its scene plan and the memory of its first scene.
//! [`Explorer::batch`] explores a range of scenes in order on one thread;
//! [`Explorer::explore`] runs batches (from [`split`]) across rayon's threads,
//! and [`snapshots`] adds their integer counts in scene order, so the result is
//! the same for any thread count and any batch size.
//!
//! ```
//! use umwelt_explore::{Agent, Algorithm, snapshots, split};
//! use umwelt_world::{Filter, Rational, Saliency, Scale, WorldSpec};
//! let filter = Filter::Paper1d.coefficients([3]).unwrap();
//! let spec = WorldSpec {
//!     shape: [150],
//!     values: 10,
//!     objects: vec![[40]],
//!     sensor: [3],
//!     saliency: Saliency::new(&filter, Rational::new(2, 5), Scale::MinMax, 10).unwrap(),
//!     changes: 50,
//!     p_env: 0.0,
//!     placement_tries: 1000,
//! };
//! let agent = Agent::new(spec, 7, 0).unwrap();
//! let explorer = agent.explorer(Algorithm::Fast);
//! let ends = [5, 51];
//! let batches = split(51, &ends, 8);
//! let counts = snapshots(&batches, &explorer.explore(&batches, &|_| {}).counts, &ends);
//! assert_eq!(counts[0].scenes(), 5);
//! assert_eq!(counts[1].scenes(), 51);
//! // Sequential and parallel exploration agree exactly.
//! assert_eq!(counts[1], explorer.batch(0..51, |_, _, _| {}));
//! ```

use std::ops::{Add, Range};

use rayon::prelude::*;
use umwelt_world::{Grid, Layout, Noise, NoiseSpec, SceneBuffer, Truth, World, WorldSpec};

use crate::stages::Lap;
use crate::{Counts, ExploreError, Matcher, Memory, Stages, Tally, Tolerance, Validity, literal};

/// Which implementation decides validity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Algorithm {
    /// The paper's active checking (the reference).
    Literal,
    /// Offset cliques over salient positions.
    #[default]
    Fast,
}

/// One agent: its world, its scene plan, and the memory of its first scene.
#[derive(Clone, Debug)]
pub struct Agent<const D: usize> {
    /// The agent's world.
    pub world: World<D>,
    /// The layout of every scene.
    pub plan: Vec<Layout<D>>,
    /// The memory of the first scene (what the sensor read there).
    pub memory: Memory<D>,
    /// The sensor's noise.
    pub noise: Noise,
    /// How readings match memory states.
    pub tolerance: Tolerance,
}

impl<const D: usize> Agent<D> {
    /// Builds agent `agent`'s world under `seed`, plans its scenes and
    /// memorises the first, with an exact sensor and exact matching.
    pub fn new(spec: WorldSpec<D>, seed: u64, agent: u64) -> Result<Self, ExploreError> {
        Self::sensing(spec, NoiseSpec::default(), Tolerance::EXACT, seed, agent)
    }

    /// [`Agent::new`] with a noisy sensor (every reading, the first scene's
    /// too, goes through `noise`) and tolerant matching; an error if the
    /// tolerance allows more differing cells than the sensor has.
    pub fn sensing(
        spec: WorldSpec<D>,
        noise: NoiseSpec,
        tolerance: Tolerance,
        seed: u64,
        agent: u64,
    ) -> Result<Self, ExploreError> {
        let world = World::new(spec, seed, agent)?;
        let sensor = world.sensor();
        if tolerance.cells > sensor.cell_count() {
            return Err(ExploreError::Tolerance {
                cells: tolerance.cells,
                sensor: sensor.cell_count(),
            });
        }
        let noise = Noise::new(noise, sensor, world.spec().values, seed, agent)?;
        let plan = world.plan()?;
        let first = SceneBuffer::new(&world).render(&plan[0]).clone();
        let memory = Memory::from_readings(sensor, world.saliency(), noise.scene(0), &first)?;
        Ok(Self {
            world,
            plan,
            memory,
            noise,
            tolerance,
        })
    }

    /// The first scene.
    pub fn first_scene(&self) -> Grid<D> {
        SceneBuffer::new(&self.world).render(&self.plan[0]).clone()
    }

    /// The ground truth of each entry in the first scene: the object all its
    /// cells lay on, the background, or mixed.
    pub fn truth(&self) -> Vec<Truth> {
        let owners = self.world.owners(&self.plan[0]);
        self.memory
            .entries()
            .iter()
            .map(|e| self.world.owner_of_position(&owners, e.position))
            .collect()
    }

    /// An explorer of this agent's scenes.
    pub fn explorer(&self, algorithm: Algorithm) -> Explorer<'_, D> {
        Explorer {
            world: &self.world,
            plan: &self.plan,
            memory: &self.memory,
            noise: &self.noise,
            tolerance: self.tolerance,
            algorithm,
        }
    }
}

/// Explores an agent's scenes against its memory.
#[derive(Clone, Copy, Debug)]
pub struct Explorer<'a, const D: usize> {
    world: &'a World<D>,
    plan: &'a [Layout<D>],
    memory: &'a Memory<D>,
    noise: &'a Noise,
    tolerance: Tolerance,
    algorithm: Algorithm,
}

impl<'a, const D: usize> Explorer<'a, D> {
    /// An explorer of `plan`'s scenes in `world` against `memory`, read
    /// through `noise` and matched under `tolerance`.
    pub fn new(
        world: &'a World<D>,
        plan: &'a [Layout<D>],
        memory: &'a Memory<D>,
        (noise, tolerance): (&'a Noise, Tolerance),
        algorithm: Algorithm,
    ) -> Self {
        Self {
            world,
            plan,
            memory,
            noise,
            tolerance,
            algorithm,
        }
    }

    /// Explores `scenes` in order on this thread; `observe(index, scene, validity)`
    /// sees every scene and its validity.
    pub fn batch(
        &self,
        scenes: Range<usize>,
        observe: impl FnMut(usize, &Grid<D>, &Validity),
    ) -> Counts {
        self.batch_timed(scenes, observe).0
    }

    /// [`Explorer::batch`] with the thread time spent in each stage.
    pub fn batch_timed(
        &self,
        scenes: Range<usize>,
        mut observe: impl FnMut(usize, &Grid<D>, &Validity),
    ) -> (Counts, Stages) {
        let mut lap = Lap::start();
        let mut stages = Stages::default();
        let n = self.memory.len();
        let (sensor, saliency) = (self.world.sensor(), self.world.saliency());
        let mut buffer = SceneBuffer::new(self.world);
        let mut tally = Tally::new(n, scenes.len() as u32);
        let mut validity = Validity::new(n);
        let mut matcher = match self.algorithm {
            Algorithm::Fast => Some(Matcher::with_tolerance(self.memory, sensor, self.tolerance)),
            Algorithm::Literal => None,
        };
        stages.matching += lap.next();
        for index in scenes {
            let scene = buffer.render(&self.plan[index]);
            let noise = self.noise.scene(index);
            stages.world += lap.next();
            match &mut matcher {
                Some(m) => {
                    m.sense_through(sensor, saliency, noise, scene);
                    stages.scan += lap.next();
                    m.check(self.memory, &mut validity);
                }
                None => {
                    let (memory, tolerance) = (self.memory, self.tolerance);
                    validity = literal(memory, sensor, saliency, noise, tolerance, scene);
                }
            }
            stages.matching += lap.next();
            tally.add(&validity);
            stages.count += lap.next();
            observe(index, scene, &validity);
            stages.record += lap.next();
        }
        let counts = tally.counts();
        stages.count += lap.next();
        (counts, stages)
    }

    /// Explores `batches` (ranges of scene indices) in parallel, one [`Counts`]
    /// per batch, in order, with the stages' thread time summed over batches;
    /// `progress(scenes)` is called as each batch ends.
    pub fn explore(&self, batches: &[Range<usize>], progress: &(dyn Fn(usize) + Sync)) -> Explored {
        self.explore_with(batches, progress, |_| {
            |_: usize, _: &Grid<D>, _: &Validity| {}
        })
    }

    /// [`Explorer::explore`] with an observer per batch: `observer(range)` makes
    /// the function that sees each of the batch's scenes and its validity, on the
    /// batch's thread (e.g. a recorder encoding the scene's messages).
    ///
    /// Each batch runs inside a `tracing` span `batch` (fields `first`,
    /// `scenes`), so a trace shows how the batches spread over the threads.
    pub fn explore_with<O, F>(
        &self,
        batches: &[Range<usize>],
        progress: &(dyn Fn(usize) + Sync),
        observer: F,
    ) -> Explored
    where
        F: Fn(&Range<usize>) -> O + Sync,
        O: FnMut(usize, &Grid<D>, &Validity),
    {
        let timed: Vec<(Counts, Stages)> = batches
            .par_iter()
            .map(|range| {
                let _span = tracing::info_span!("batch", first = range.start, scenes = range.len())
                    .entered();
                let timed = self.batch_timed(range.clone(), observer(range));
                progress(range.len());
                timed
            })
            .collect();
        let stages = timed.iter().map(|t| t.1).fold(Stages::default(), Add::add);
        Explored {
            counts: timed.into_iter().map(|t| t.0).collect(),
            stages,
        }
    }
}

/// What [`Explorer::explore`] returns.
#[derive(Clone, Debug, PartialEq)]
pub struct Explored {
    /// The counts of each batch, in batch order.
    pub counts: Vec<Counts>,
    /// Thread time per stage, summed over batches (hence over threads).
    pub stages: Stages,
}

/// Splits scenes `0..scenes` into consecutive batches of at most `batch` scenes,
/// none straddling one of `ends`, so that the counts after each end are sums of
/// whole batches (see [`snapshots`]).
pub fn split(scenes: usize, ends: &[usize], batch: usize) -> Vec<Range<usize>> {
    let mut cuts: Vec<usize> = ends
        .iter()
        .copied()
        .filter(|&e| e > 0 && e < scenes)
        .collect();
    cuts.push(scenes);
    cuts.sort_unstable();
    cuts.dedup();
    let mut start = 0;
    let mut batches = Vec::new();
    for cut in cuts {
        while start < cut {
            let end = (start + batch.max(1)).min(cut);
            batches.push(start..end);
            start = end;
        }
    }
    batches
}

/// The counts after scenes `0..end` for each `end` of `ends`, adding up the
/// counts of `batches` (from [`split`] with the same ends) in scene order.
///
/// # Panics
/// If an end falls inside a batch.
pub fn snapshots(batches: &[Range<usize>], counts: &[Counts], ends: &[usize]) -> Vec<Counts> {
    let n = counts.first().map_or(0, Counts::len);
    let mut total = Counts::zeros(n);
    let mut next = batches.iter().zip(counts).peekable();
    ends.iter()
        .map(|&end| {
            while let Some((range, c)) = next.next_if(|(range, _)| range.end <= end) {
                assert!(range.start < end, "batches out of order");
                total.merge(c);
            }
            assert!(
                next.peek().is_none_or(|(range, _)| range.start >= end),
                "scene {end} falls inside a batch"
            );
            total.clone()
        })
        .collect()
}
