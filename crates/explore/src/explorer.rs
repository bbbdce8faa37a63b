//! The explorer: one agent's scenes checked against its memory, in parallel
//! batches whose counts merge exactly.
//!
//! An [`Agent`] is a world, its scene plan and the memory of its first scene.
//! [`Explorer::batch`] explores a range of scenes in order on one thread;
//! [`Explorer::explore`] runs batches (from [`split`]) across rayon's threads
//! and adds their integer counts up to each snapshot end, so the result is the
//! same for any thread count and any batch size.
//!
//! ```
//! use umwelt_explore::{Agent, Algorithm, split};
//! use umwelt_world::{Appearance, Filter, Rational, Saliency, Scale, WorldSpec};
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
//!     appearance: Appearance::default(),
//! };
//! let agent = Agent::new(spec, 7, 0).unwrap();
//! let explorer = agent.explorer(Algorithm::Fast);
//! let ends = [5, 51];
//! let batches = split(51, &ends, 8);
//! let counts = explorer.explore(&batches, &ends, &|_| {}).counts;
//! assert_eq!(counts[0].scenes(), 5);
//! assert_eq!(counts[1].scenes(), 51);
//! // Sequential and parallel exploration agree exactly.
//! assert_eq!(counts[1], explorer.batch(0..51, |_| {}));
//! // Or keep of the counts after the earlier ends only what is needed.
//! let unobserved = |_: &std::ops::Range<usize>| |_: umwelt_explore::Observation<'_, 1>| {};
//! let (last, scenes) =
//!     explorer.explore_snapshots(&batches, &ends, &|_| {}, unobserved, |c, _| c.scenes());
//! assert_eq!(scenes, [5]);
//! assert_eq!(last.counts, [counts[1].clone()]);
//! ```

use std::ops::{Add, Range};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use rayon::prelude::*;
use umwelt_world::{
    Grid, Layout, Noise, NoiseSpec, ScanBuffer, SceneBuffer, State, Truth, World, WorldSpec,
};

use crate::stages::Lap;
use crate::{
    Counts, ExploreError, Memory, MemoryMode, Stages, Tally, Tolerance, TurnMatcher, Validity,
    literal_rotating,
};

/// Which implementation decides validity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Algorithm {
    /// The paper's active checking (the reference).
    Literal,
    /// Offset cliques over salient positions.
    #[default]
    Fast,
}

/// What an observer of an exploration sees of each scene, on the thread that
/// explores it (see [`Explorer::batch`] and [`Explorer::explore_with`]): e.g. a
/// recorder encoding the scene's messages.
#[derive(Clone, Copy, Debug)]
pub struct Observation<'a, const D: usize> {
    /// The scene's index in the plan.
    pub index: usize,
    /// The scene as the world renders it (before any sensor noise).
    pub scene: &'a Grid<D>,
    /// The validity of every transition in the scene.
    pub validity: &'a Validity,
    /// The salient positions of the agent's reading of the scene (through its
    /// sensor noise), ascending, with their states.
    pub sensed: &'a [(u32, State)],
    /// The fast matcher that found `validity` (`None` on the literal path):
    /// [`TurnMatcher::cliques`] lists the offset cliques whose squares' union
    /// is `validity`.
    pub matcher: Option<&'a TurnMatcher<D>>,
}

/// One agent: its world, its scene plan, and its memory.
#[derive(Clone, Debug)]
pub struct Agent<const D: usize> {
    /// The agent's world.
    pub world: World<D>,
    /// The layout of every scene.
    pub plan: Vec<Layout<D>>,
    /// The memory: of the first scene (what the sensor read there), or
    /// acquired over the scenes ([`MemoryMode`]).
    pub memory: Memory<D>,
    /// How the memory was acquired.
    pub mode: MemoryMode,
    /// The sensor's noise.
    pub noise: Noise,
    /// How readings match memory states.
    pub tolerance: Tolerance,
    /// Whether quarter-turned copies of transitions hold too ([`Agent::with_rotations`]).
    pub rotations: bool,
}

impl<const D: usize> Agent<D> {
    /// Builds agent `agent`'s world under `seed`, plans its scenes and
    /// memorises the first, with an exact sensor and exact matching.
    pub fn new(spec: WorldSpec<D>, seed: u64, agent: u64) -> Result<Self, ExploreError> {
        let exact = (NoiseSpec::default(), Tolerance::EXACT);
        Self::sensing(spec, exact, MemoryMode::FirstScene, seed, agent)
    }

    /// [`Agent::new`] with a noisy sensor (every reading, the first scene's
    /// too, goes through `noise`), tolerant matching and a memory acquired
    /// under `mode` ([`Memory::learn`]); an error if the tolerance allows
    /// more differing cells than the sensor has.
    pub fn sensing(
        spec: WorldSpec<D>,
        (noise, tolerance): (NoiseSpec, Tolerance),
        mode: MemoryMode,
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
        let memory = Memory::learn(&world, &plan, &noise, (tolerance, mode), Algorithm::Fast)?;
        Ok(Self {
            world,
            plan,
            memory,
            mode,
            noise,
            tolerance,
            rotations: false,
        })
    }

    /// The first scene.
    pub fn first_scene(&self) -> Grid<D> {
        SceneBuffer::new(&self.world).render(&self.plan[0]).clone()
    }

    /// The ground truth of each entry in the scene in which it was acquired
    /// (the first, for the paper's memory): the object all its cells lay
    /// on, the background, or mixed.
    pub fn truth(&self) -> Vec<Truth> {
        let mut owners = (0, self.world.owners(&self.plan[0]));
        // Entries come in acquisition order: one scene's owners at a time.
        self.memory
            .entries()
            .iter()
            .map(|e| {
                let scene = e.scene as usize;
                if owners.0 != scene {
                    owners = (scene, self.world.owners(&self.plan[scene]));
                }
                self.world.owner_of_position(&owners.1, e.position)
            })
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
            rotations: self.rotations,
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
    rotations: bool,
    algorithm: Algorithm,
}

impl<'a, const D: usize> Explorer<'a, D> {
    /// An explorer of `plan`'s scenes in `world` against `memory`, read
    /// through `noise` and matched under `tolerance`, with the turned copies
    /// of transitions if `rotations`.
    pub fn new(
        world: &'a World<D>,
        plan: &'a [Layout<D>],
        memory: &'a Memory<D>,
        (noise, tolerance, rotations): (&'a Noise, Tolerance, bool),
        algorithm: Algorithm,
    ) -> Self {
        Self {
            world,
            plan,
            memory,
            noise,
            tolerance,
            rotations,
            algorithm,
        }
    }

    /// Explores `scenes` in order on this thread; `observe` sees every scene,
    /// its validity and its salient readings ([`Observation`]).
    pub fn batch(&self, scenes: Range<usize>, observe: impl FnMut(Observation<'_, D>)) -> Counts {
        self.batch_timed(scenes, observe).0
    }

    /// [`Explorer::batch`] with the thread time spent in each stage.
    pub fn batch_timed(
        &self,
        scenes: Range<usize>,
        observe: impl FnMut(Observation<'_, D>),
    ) -> (Counts, Stages) {
        let mut lap = Lap::start();
        let mut worker = self.worker(scenes.len() as u32);
        let mut stages = Stages {
            matching: lap.next(),
            ..Stages::default()
        };
        stages += self.tally(scenes.clone(), &mut worker, observe);
        let mut lap = Lap::start();
        let counts = worker.tally.drain().since(&[scenes], self.memory);
        stages.count += lap.next();
        (counts, stages)
    }

    /// A worker for this explorer's scenes, with a tally for `capacity` scenes.
    fn worker(&self, capacity: u32) -> Worker<'a, D> {
        Worker {
            tally: Tally::new(self.memory.len(), capacity),
            buffer: SceneBuffer::new(self.world),
            validity: Validity::new(self.memory.len()),
            matcher: match self.algorithm {
                Algorithm::Fast => Some(TurnMatcher::new(
                    self.memory,
                    self.world.sensor(),
                    self.tolerance,
                    self.rotations,
                )),
                Algorithm::Literal => None,
            },
            scan: ScanBuffer::default(),
            sensed: Vec::new(),
        }
    }

    /// Explores `scenes` in order on this thread into `worker`'s tally,
    /// returning the thread time per stage.
    fn tally(
        &self,
        scenes: Range<usize>,
        worker: &mut Worker<'a, D>,
        mut observe: impl FnMut(Observation<'_, D>),
    ) -> Stages {
        let mut lap = Lap::start();
        let mut stages = Stages::default();
        let (sensor, saliency) = (self.world.sensor(), self.world.saliency());
        let Worker {
            tally,
            buffer,
            validity,
            matcher,
            scan,
            sensed,
        } = worker;
        for index in scenes {
            let scene = buffer.render(&self.plan[index]);
            let noise = self.noise.scene(index);
            stages.world += lap.next();
            match matcher {
                Some(m) => {
                    m.sense_through(sensor, saliency, noise, scene);
                    stages.scan += lap.next();
                    m.check_at(self.memory, index, validity);
                }
                None => {
                    let (memory, tolerance) = (self.memory, self.tolerance);
                    let reading = (noise, tolerance);
                    let rotations = self.rotations;
                    *validity = literal_rotating(
                        memory, sensor, saliency, reading, rotations, scene, index,
                    );
                }
            }
            stages.matching += lap.next();
            tally.add(validity);
            stages.count += lap.next();
            let observed = match &*matcher {
                Some(m) => m.sensed(),
                None => {
                    sensed.clear();
                    noise.scan(sensor, scene, saliency, scan, |p, state| {
                        sensed.push((p as u32, state));
                    });
                    &*sensed
                }
            };
            observe(Observation {
                index,
                scene,
                validity,
                sensed: observed,
                matcher: matcher.as_ref(),
            });
            stages.record += lap.next();
        }
        stages
    }

    /// Explores `batches` (ranges of scene indices, from [`split`] with the
    /// same `ends`) in parallel and returns the counts after each of `ends`,
    /// with the stages' thread time summed over batches; `progress(scenes)` is
    /// called as each batch ends.
    pub fn explore(
        &self,
        batches: &[Range<usize>],
        ends: &[usize],
        progress: &(dyn Fn(usize) + Sync),
    ) -> Explored {
        self.explore_with(batches, ends, progress, |_| |_: Observation<'_, D>| {})
    }

    /// [`Explorer::explore`] with an observer per batch: `observer(range)` makes
    /// the function that sees each of the batch's scenes ([`Observation`]), on
    /// the batch's thread (e.g. a recorder encoding the scene's messages).
    ///
    /// The scenes up to each end are explored together: each thread adds its
    /// batches into a [`Tally`] of its own (bit-sliced, `n²·(⌈log₂(s+1)⌉ + 3)/8`
    /// bytes for the `s` scenes of the longest segment between two ends: the
    /// pool's tallies are drained at each end and reused), and the tallies are
    /// added into one total, in any order (integer sums are exact). The counts after an end are a copy of
    /// the total in the smallest type for their scenes ([`Counts::compact`]);
    /// the last end's are the total itself. So an `n`-entry memory holds the
    /// total, one tally per thread and the snapshots: no count matrix per batch.
    ///
    /// Each batch runs inside a `tracing` span `batch` (fields `first`,
    /// `scenes`), so a trace shows how the batches spread over the threads.
    ///
    /// # Panics
    /// If an end falls inside a batch, or a batch lies beyond the last end.
    pub fn explore_with<O, F>(
        &self,
        batches: &[Range<usize>],
        ends: &[usize],
        progress: &(dyn Fn(usize) + Sync),
        observer: F,
    ) -> Explored
    where
        F: Fn(&Range<usize>) -> O + Sync,
        O: FnMut(Observation<'_, D>),
    {
        let copy = |total: &Counts, done: &[Range<usize>]| total.compact().since(done, self.memory);
        let (mut explored, snapshots) =
            self.explore_snapshots(batches, ends, progress, observer, copy);
        explored.counts.splice(0..0, snapshots);
        explored
    }

    /// [`Explorer::explore_with`], keeping at each end but the last what
    /// `snapshot(total, batches)` makes of the total counts so far and the
    /// batches they cover (every entry counted as known in every scene:
    /// [`Counts::since`] is the caller's) rather than a copy of them: the
    /// [`Explored`] counts are the last end's only, the snapshots come in
    /// order beside them. E.g. a large memory's figures need only the block
    /// sums of C after the early ends, not `n²` copies.
    ///
    /// # Panics
    /// As [`Explorer::explore_with`].
    pub fn explore_snapshots<O, F, S>(
        &self,
        batches: &[Range<usize>],
        ends: &[usize],
        progress: &(dyn Fn(usize) + Sync),
        observer: F,
        mut snapshot: impl FnMut(&Counts, &[Range<usize>]) -> S,
    ) -> (Explored, Vec<S>)
    where
        F: Fn(&Range<usize>) -> O + Sync,
        O: FnMut(Observation<'_, D>),
    {
        let n = self.memory.len();
        let scenes: usize = batches.iter().map(Range::len).sum();
        let capacity = u32::try_from(scenes).expect("at most u32::MAX scenes");
        let mut total = Counts::zeros(n, capacity);
        let mut explored = Explored {
            counts: Vec::with_capacity(1),
            stages: Stages::default(),
            merge: Duration::ZERO,
        };
        let mut snapshots = Vec::with_capacity(ends.len().saturating_sub(1));
        // The batches up to each end, and the scenes they hold.
        let mut segments = Vec::with_capacity(ends.len());
        let mut rest = batches;
        for &end in ends {
            let cut = rest.iter().position(|r| r.end > end).unwrap_or(rest.len());
            let (segment, later) = rest.split_at(cut);
            assert!(
                later.first().is_none_or(|r| r.start >= end),
                "scene {end} falls inside a batch"
            );
            let scenes = segment.iter().map(Range::len).sum::<usize>() as u32;
            segments.push((segment, scenes));
            rest = later;
        }
        assert!(rest.is_empty(), "a batch lies beyond the last end");
        // One pool of workers for every segment, each with a tally made for
        // the largest segment, drained into the total at each end and reset
        // for the next: a thread's counters and scratch are paged in once,
        // and never cleared whole.
        let largest = segments
            .iter()
            .map(|&(_, scenes)| scenes)
            .max()
            .unwrap_or(0);
        let pool = Mutex::new(Vec::<Worker<'a, D>>::new());
        let mut done = 0;
        for (e, &(segment, capacity)) in segments.iter().enumerate() {
            for worker in pool.lock().expect("no panic holding the pool").iter_mut() {
                worker.tally.reset(capacity);
            }
            explored.stages += segment
                .par_iter()
                .map(|range| {
                    let _span =
                        tracing::info_span!("batch", first = range.start, scenes = range.len())
                            .entered();
                    let mut lap = Lap::start();
                    let taken = pool.lock().expect("no panic holding the pool").pop();
                    let mut worker = taken.unwrap_or_else(|| {
                        let mut worker = self.worker(largest);
                        worker.tally.reset(capacity);
                        worker
                    });
                    let mut stages = Stages {
                        matching: lap.next(),
                        ..Stages::default()
                    };
                    stages += self.tally(range.clone(), &mut worker, observer(range));
                    pool.lock().expect("no panic holding the pool").push(worker);
                    progress(range.len());
                    stages
                })
                .reduce(Stages::default, Add::add);
            done += segment.len();
            let _span = tracing::info_span!("merge").entered();
            let clock = Instant::now();
            let mut tallies = pool.lock().expect("no panic holding the pool");
            for tally in tallies
                .iter_mut()
                .map(|w| &mut w.tally)
                .filter(|t| t.scenes() > 0)
            {
                tally.drain_into(&mut total);
            }
            if e + 1 < ends.len() {
                snapshots.push(snapshot(&total, &batches[..done]));
            }
            explored.merge += clock.elapsed();
        }
        if !ends.is_empty() {
            explored.counts.push(total.since(batches, self.memory));
        }
        (explored, snapshots)
    }
}

/// What one thread explores scenes with, kept from one batch to the next (a
/// batch's scenes need not follow the last one's): the tally its batches add
/// into, and the scratch of every scene (the scene buffer and its cached
/// environment, the validity, the matcher), each sized for the memory once.
struct Worker<'a, const D: usize> {
    tally: Tally,
    buffer: SceneBuffer<'a, D>,
    validity: Validity,
    /// The fast form's matcher (none for the literal form).
    matcher: Option<TurnMatcher<D>>,
    /// The literal form's scan of each scene, for its observer.
    scan: ScanBuffer,
    sensed: Vec<(u32, State)>,
}

/// What [`Explorer::explore`] returns.
#[derive(Clone, Debug, PartialEq)]
pub struct Explored {
    /// The counts after each end, in order (after the last end only, from
    /// [`Explorer::explore_snapshots`]).
    pub counts: Vec<Counts>,
    /// Thread time per stage, summed over batches (hence over threads).
    pub stages: Stages,
    /// Wall time spent adding the threads' tallies into the total and copying
    /// the snapshots.
    pub merge: Duration,
}

/// Splits scenes `0..scenes` into consecutive batches of at most `batch` scenes,
/// none straddling one of `ends`, so that the counts after each end are sums of
/// whole batches (see [`Explorer::explore`]): each stretch between two ends
/// in as few batches as that allows, of sizes that differ by at most one
/// (45 scenes in batches of at most 44 are 23 and 22, not 44 and 1: the
/// threads share a stretch evenly).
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
        let (len, parts) = (cut - start, (cut - start).div_ceil(batch.max(1)));
        // The first `len % parts` batches hold one scene more.
        for part in 0..parts {
            let end = start + len / parts + usize::from(part < len % parts);
            batches.push(start..end);
            start = end;
        }
    }
    batches
}

#[cfg(test)]
mod tests {
    use super::split;

    #[test]
    fn batches_cover_each_stretch_evenly_in_as_few_as_fit() {
        assert_eq!(split(45, &[], 44), [0..23, 23..45]);
        assert_eq!(split(0, &[1], 8), []);
        for scenes in 0..60 {
            for batch in 1..20 {
                let ends = [1, 5, 50, scenes];
                let batches = split(scenes, &ends, batch);
                // Consecutive, covering every scene.
                let mut next = 0;
                for b in &batches {
                    assert_eq!(b.start, next);
                    assert!(!b.is_empty() && b.len() <= batch);
                    assert!(
                        !ends.iter().any(|&e| b.start < e && e < b.end),
                        "{b:?} straddles"
                    );
                    next = b.end;
                }
                assert_eq!(next, scenes);
                // Within a stretch: ⌈len / batch⌉ batches, sizes within one.
                let mut cuts: Vec<usize> = ends.iter().copied().filter(|&e| e < scenes).collect();
                cuts.push(scenes);
                cuts.dedup();
                let mut start = 0;
                for cut in cuts {
                    let stretch: Vec<_> = batches
                        .iter()
                        .filter(|b| b.start >= start && b.end <= cut)
                        .collect();
                    assert_eq!(stretch.len(), (cut - start).div_ceil(batch));
                    let sizes = stretch.iter().map(|b| b.len());
                    let (lo, hi) = (sizes.clone().min(), sizes.max());
                    assert!(hi.zip(lo).is_none_or(|(hi, lo)| hi - lo <= 1));
                    start = cut;
                }
            }
        }
    }
}
