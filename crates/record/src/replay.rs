//! Replay: rebuild a run's counts from its log alone, three ways.

use std::collections::BTreeMap;
use std::io;
use std::path::{Path, PathBuf};
use std::time::Duration;

use ndarray::Array2;
use thiserror::Error;
use umwelt_explore::{
    Algorithm, Counts, Entry, Memory, MemoryMode, Tally, Tolerance, TurnMatcher, Validity,
};
use umwelt_world::{
    ForDimension, Grid, Noise, NoiseKind, NoiseSpec, Rational, Saliency, Scale, ScanBuffer, Sensor,
    State, Turn, volume, with_dimension,
};

use crate::read::{Contents, Damage, walk};
use crate::schema;

/// Why a log cannot be replayed.
#[derive(Debug, Error)]
pub enum ReplayError {
    /// The file cannot be read.
    #[error("cannot read the log {}: {source}", path.display())]
    Read {
        /// The log's path.
        path: PathBuf,
        /// The I/O error.
        source: io::Error,
    },
    /// The log is cut, corrupt or inconsistent.
    #[error(
        "{damage}; {recovered} complete scenes recoverable{}",
        planned.map(|p| format!(" (of {p} planned)")).unwrap_or_default()
    )]
    Damaged {
        /// What is wrong.
        damage: Damage,
        /// Scenes whose `/scene` and `/outcomes` were both read intact.
        recovered: usize,
        /// Scenes the run planned, if `/world` was read.
        planned: Option<usize>,
    },
}

impl ReplayError {
    /// Whether the caller's input is at fault (a log that is cut, corrupt,
    /// inconsistent or not an umwelt log, or a path with no file or with a
    /// directory): bad input, exit code 2 on a command line. A log that
    /// exists but cannot be read is a failure at run time (exit code 1).
    pub fn is_bad_input(&self) -> bool {
        match self {
            ReplayError::Damaged { .. } => true,
            ReplayError::Read { source, .. } => matches!(
                source.kind(),
                io::ErrorKind::NotFound | io::ErrorKind::IsADirectory
            ),
        }
    }

    /// How many complete scenes (`/scene` and `/outcomes`) a damaged log still holds.
    pub fn recovered(&self) -> Option<usize> {
        match self {
            ReplayError::Read { .. } => None,
            ReplayError::Damaged { recovered, .. } => Some(*recovered),
        }
    }

    /// What is wrong with a damaged log.
    pub fn damage(&self) -> Option<&Damage> {
        match self {
            ReplayError::Read { .. } => None,
            ReplayError::Damaged { damage, .. } => Some(damage),
        }
    }
}

/// A run rebuilt from its log.
#[derive(Clone, Debug, PartialEq)]
pub struct Replay {
    /// Number of axes of the world.
    pub dimension: usize,
    /// Scenes logged.
    pub scenes: usize,
    /// Memory entries.
    pub memory_size: usize,
    /// Counts rebuilt from the logged outcomes alone.
    pub from_outcomes: Counts,
    /// Counts from re-checking every triplet on the logged scenes and memory.
    pub rederived: Counts,
    /// The final counts stored in the log.
    pub logged: Counts,
    /// The run's configuration as logged.
    pub config_json: String,
    /// Log time between two scenes.
    pub scene_period: Duration,
    /// The run's seed.
    pub seed: u64,
    /// The sensor's noise as logged (`p = 0` in logs written before noise was recorded).
    pub noise: NoiseSpec,
    /// The matching tolerance as logged (exact in logs written before tolerance was recorded).
    pub tolerance: Tolerance,
    /// The run's summary as logged.
    pub summary_json: String,
}

impl Replay {
    /// Whether the three counts are identical.
    pub fn agrees(&self) -> bool {
        self.from_outcomes == self.logged && self.rederived == self.logged
    }
}

/// Reads the log at `path` and rebuilds its counts.
///
/// It reads the whole log (see [`Damage`] for what it reports when the
/// log is cut or corrupt), then, in the logged world's dimension:
///
/// - adds up the logged `/outcomes` into [`Replay::from_outcomes`];
/// - re-checks every triplet on the logged `/scene` values against the logged
///   `/memory` with the explorer's fast checker ([`TurnMatcher`]), under the
///   saliency test rebuilt from the logged integer weights and bound, each
///   scene read through the logged sensor noise (rebuilt from its spec, the
///   logged agent and the seed of `/config`) and matched under the logged
///   tolerance, into [`Replay::rederived`];
/// - reads the logged final `/counts` into [`Replay::logged`].
///
/// It also checks that the memory is the set of salient readings of scene 0
/// (through the noise) or, for a memory that kept learning, the memory the
/// logged scenes teach under the logged `max_entries` ([`Memory::acquire`];
/// each pair is then counted over the scenes since both entries exist), and that each scene shows its objects at their logged
/// placements. A log written before noise and tolerance were recorded has
/// neither field, and replays as an exact sensor with exact matching.
///
/// ```
/// use umwelt_explore::{Agent, Algorithm};
/// use umwelt_record::{Recorder, replay};
/// use umwelt_world::{Appearance, Filter, Rational, Saliency, Scale, WorldSpec};
/// let filter = Filter::Paper1d.coefficients([3]).unwrap();
/// let spec = WorldSpec {
///     shape: [40], values: 10, objects: vec![[10]], sensor: [3],
///     saliency: Saliency::new(&filter, Rational::new(2, 5), Scale::MinMax, 10).unwrap(),
///     changes: 5, p_env: 0.5, placement_tries: 100,
///     appearance: Appearance::default(),
/// };
/// let agent = Agent::new(spec, 9, 0).unwrap();
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("run.mcap");
/// let recorder = Recorder::create(&path, "{}", 9, &agent).unwrap();
/// let counts = agent.explorer(Algorithm::Fast).batch(0..6, recorder.observer(&(0..6)));
/// recorder.finish(&counts, "{}").unwrap();
/// let replayed = replay(&path).unwrap();
/// assert!(replayed.agrees());
/// assert_eq!(replayed.logged, counts);
/// // A log cut short is an error that says what can still be recovered.
/// let bytes = std::fs::read(&path).unwrap();
/// std::fs::write(&path, &bytes[..bytes.len() - 10]).unwrap();
/// let error = replay(&path).unwrap_err();
/// assert!(error.to_string().starts_with("log cut at byte"));
/// assert_eq!(error.recovered(), Some(6));
/// ```
pub fn replay(path: &Path) -> Result<Replay, ReplayError> {
    let bytes = std::fs::read(path).map_err(|source| ReplayError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let (contents, damage) = walk(&bytes);
    let rebuilt = match damage {
        Some(damage) => Err(damage),
        None => rebuild(&contents),
    };
    rebuilt.map_err(|damage| ReplayError::Damaged {
        damage,
        recovered: contents.complete_scenes(),
        planned: contents.world.as_ref().map(|w| w.scenes as usize),
    })
}

/// Rebuilds the counts in the logged world's dimension.
fn rebuild(contents: &Contents) -> Result<Replay, Damage> {
    let world = contents.world.as_ref().ok_or(Damage::Missing("/world"))?;
    let d = world.dimension as usize;
    with_dimension(d, Rebuild(contents)).unwrap_or_else(|| {
        Err(invalid(format!(
            "the world has {d} axes; replay handles 1, 2 or 3"
        )))
    })
}

/// [`rebuild_in`] for the dimension of the logged world.
struct Rebuild<'a>(&'a Contents);

impl ForDimension for Rebuild<'_> {
    type Output = Result<Replay, Damage>;
    fn call<const D: usize>(self) -> Self::Output {
        rebuild_in::<D>(self.0)
    }
}

fn invalid(what: impl Into<String>) -> Damage {
    Damage::Invalid(what.into())
}

/// `D` numbers of `what` as an extent or point.
fn axes<const D: usize>(what: &str, values: &[u32]) -> Result<[usize; D], Damage> {
    <[u32; D]>::try_from(values)
        .map(|a| a.map(|v| v as usize))
        .map_err(|_| invalid(format!("{what} has {} numbers, not {D}", values.len())))
}

/// The integer saliency test `Σ w_k x_k > bound`, rebuilt as the filter `w`
/// with threshold `bound` on raw values: the same test, exactly.
fn saliency(weights: &[i32], bound: i64, values: u8) -> Result<Saliency, Damage> {
    let filter: Vec<Rational> = weights
        .iter()
        .map(|&w| Rational::new(i64::from(w), 1))
        .collect();
    Saliency::new(&filter, Rational::new(bound, 1), Scale::Raw, values)
        .map_err(|e| invalid(format!("/world saliency: {e}")))
}

/// The objects of `/world`, checked against the world's shape.
fn objects<const D: usize>(
    world: &schema::World,
    shape: [usize; D],
) -> Result<Vec<Grid<D>>, Damage> {
    let shapes = world.object_shapes.chunks(D.max(1));
    let mut values = world.object_values.as_slice();
    let mut objects = Vec::new();
    for object in shapes {
        let extent = axes::<D>("an object shape", object)?;
        if (0..D).any(|k| extent[k] == 0 || extent[k] > shape[k]) {
            return Err(invalid(format!(
                "object shape {extent:?} does not fit the world {shape:?}"
            )));
        }
        let size = volume(extent);
        if values.len() < size {
            return Err(invalid(
                "/world has fewer object values than its objects' shapes need",
            ));
        }
        let (own, rest) = values.split_at(size);
        objects.push(Grid::from_values(extent, own.to_vec()));
        values = rest;
    }
    if !values.is_empty() {
        return Err(invalid(
            "/world has more object values than its objects' shapes need",
        ));
    }
    Ok(objects)
}

/// The sensor noise and the matching tolerance of `/world`, the noise keyed
/// by the run's `seed`.
fn sensing<const D: usize>(
    world: &schema::World,
    sensor: &Sensor<D>,
    values: u8,
    seed: u64,
) -> Result<(Noise, Tolerance), Damage> {
    let kind = match (world.noise_p == 0.0, world.noise_kind.as_str()) {
        (true, "") => NoiseKind::default(),
        (false, "uniform") => NoiseKind::Uniform,
        (false, "jitter") => NoiseKind::Jitter,
        (_, kind) => {
            return Err(invalid(format!(
                "/world noise p = {} with kind {kind:?}: a noisy sensor's kind is \"uniform\" \
                 or \"jitter\", a noise-free one has none",
                world.noise_p
            )));
        }
    };
    let spec = NoiseSpec {
        p: world.noise_p,
        kind,
    };
    let noise = Noise::new(spec, sensor, values, seed, world.noise_agent)
        .map_err(|e| invalid(format!("/world noise: {e}")))?;
    let cells = world.matching_cells as usize;
    let delta = u8::try_from(world.matching_delta).ok();
    let Some(delta) = delta.filter(|_| cells <= sensor.cell_count()) else {
        return Err(invalid(format!(
            "/world matching tolerance ({cells} cells, delta {}) does not fit a sensor of {} \
             cells and values up to 255",
            world.matching_delta,
            sensor.cell_count()
        )));
    };
    Ok((noise, Tolerance { cells, delta }))
}

/// The logged memory, its states packed as the sensor packs them where they
/// lie in the scene that acquired them (scene 0 for the paper's memory), and
/// checked against the cells logged: what the sensor read there (`read`,
/// through the run's noise).
fn memory<const D: usize>(
    memory: &schema::Memory,
    sensor: &Sensor<D>,
    scenes: usize,
    mut read: impl FnMut(u32, usize) -> Result<State, Damage>,
) -> Result<Memory<D>, Damage> {
    let n = memory.entries as usize;
    let cells = sensor.cell_count();
    let acquired = |i: usize| memory.acquired.get(i).copied().unwrap_or(0);
    if memory.cells as usize != cells
        || memory.motors.len() != n.saturating_mul(D)
        || memory.positions.len() != n
        || memory.states.len() != n.saturating_mul(cells)
        || !(memory.acquired.is_empty() || memory.acquired.len() == n)
    {
        return Err(invalid(format!(
            "/memory of {n} entries has {} motor numbers, {} positions, {} state values and {} \
             acquisition scenes for {D} axes and {cells} cells",
            memory.motors.len(),
            memory.positions.len(),
            memory.states.len(),
            memory.acquired.len()
        )));
    }
    let entries = (0..n)
        .map(|i| {
            let motor: [i32; D] = memory.motors[i * D..(i + 1) * D]
                .try_into()
                .expect("D numbers");
            let position = memory.positions[i] as usize;
            if sensor.index(motor) != Some(position) {
                return Err(invalid(format!(
                    "/memory entry {i} has motor {motor:?} but position {position}"
                )));
            }
            let scene = acquired(i);
            if scene as usize >= scenes || (i > 0 && scene < acquired(i - 1)) {
                return Err(invalid(format!(
                    "/memory entry {i} is acquired in scene {scene}, out of order or beyond the \
                     {scenes} scenes"
                )));
            }
            let state = read(scene, position)?;
            if sensor.cells(state) != memory.states[i * cells..(i + 1) * cells] {
                return Err(invalid(format!(
                    "/memory entry {i} is not the reading of scene {scene} at its position"
                )));
            }
            Ok(Entry {
                motor,
                position,
                state,
                scene,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    // A state is acquired once, with all its positions in one scene.
    let mut scene_of = std::collections::HashMap::new();
    if let Some(e) = entries
        .iter()
        .find(|e| *scene_of.entry(e.state).or_insert(e.scene) != e.scene)
    {
        return Err(invalid(format!(
            "/memory holds the state at position {} twice, from two scenes",
            e.position
        )));
    }
    Ok(Memory::from_entries(entries))
}

/// Scene `index`: its environment with `objects` pasted at its logged
/// placements, in its logged paste order.
fn compose<const D: usize>(
    index: u32,
    scene: &schema::Scene,
    environment: &Grid<D>,
    objects: &[Grid<D>],
) -> Result<Grid<D>, Damage> {
    let bad = |what: &str| invalid(format!("scene {index}: {what}"));
    if scene.placements.len() != objects.len() * D {
        return Err(bad("its placements do not match the objects"));
    }
    let mut order = scene.paste_order.clone();
    order.sort_unstable();
    if !order.iter().copied().eq(0..objects.len() as u32) {
        return Err(bad("its paste order is not a permutation of the objects"));
    }
    if !(scene.turns.is_empty() || scene.turns.len() == objects.len())
        || scene.turns.iter().any(|&q| q > 3 || (q > 0 && D < 2))
    {
        return Err(bad(
            "its turns are not a quarter turn per object (2D and 3D)",
        ));
    }
    let mut grid = environment.clone();
    for &k in &scene.paste_order {
        let turn = Turn::new(scene.turns.get(k as usize).map_or(0, |&q| q as u8));
        let turned;
        let object = match turn.is_none() {
            true => &objects[k as usize],
            false => {
                turned = turn.grid(&objects[k as usize]);
                &turned
            }
        };
        let origin = axes::<D>("a placement", &scene.placements[k as usize * D..][..D])?;
        if (0..D).any(|a| origin[a].saturating_add(object.shape()[a]) > grid.shape()[a]) {
            return Err(bad("an object lies outside the world"));
        }
        grid.paste(object, origin);
    }
    Ok(grid)
}

/// Every logged environment as a grid of `shape`, checked to be the one
/// drawn at the scene of its id.
fn environments<const D: usize>(
    contents: &Contents,
    shape: [usize; D],
    values: u8,
) -> Result<BTreeMap<u32, Grid<D>>, Damage> {
    let size = volume(shape);
    contents
        .environments
        .iter()
        .map(|(&id, environment)| {
            if contents.scenes.get(&id).map(|s| s.environment) != Some(id) {
                return Err(invalid(format!(
                    "environment {id} is logged, but scene {id} does not draw it"
                )));
            }
            if environment.values.len() != size
                || environment.values.iter().any(|&v| v == 0 || v > values)
            {
                return Err(invalid(format!(
                    "environment {id} does not have {size} values in 1..={values} for the world \
                     shape {shape:?}"
                )));
            }
            Ok((id, Grid::from_values(shape, environment.values.clone())))
        })
        .collect()
}

/// Checks that every size the log states agrees: scenes planned, logged and
/// counted, and every scene's messages.
fn check_sizes(
    contents: &Contents,
    world: &schema::World,
    counts: &schema::Counts,
) -> Result<usize, Damage> {
    let scenes = counts.scenes as usize;
    if world.scenes != counts.scenes {
        return Err(invalid(format!(
            "/world plans {} scenes, /counts counts {scenes}",
            world.scenes
        )));
    }
    for (topic, logged) in [
        ("/scene", contents.scenes.len()),
        ("/scene/stats", contents.stats.len()),
        ("/outcomes", contents.outcomes.len()),
    ] {
        if logged != scenes {
            return Err(invalid(format!(
                "{logged} scenes logged on {topic}, {scenes} counted"
            )));
        }
    }
    if let Some(k) = (0..counts.scenes).find(|k| {
        !contents.scenes.contains_key(k)
            || !contents.outcomes.contains_key(k)
            || !contents.stats.contains_key(k)
    }) {
        return Err(invalid(format!(
            "scene {k} of the {scenes} counted lacks its /scene, /scene/stats or /outcomes"
        )));
    }
    Ok(scenes)
}

/// The final counts of the blocks of rows `/counts` was logged in (one block
/// in logs of before 2026-12-22), as one message holding every row: the
/// blocks must agree on the scenes and entries they count and hold whole
/// rows, every row once.
fn logged_counts(blocks: &[schema::Counts]) -> Result<schema::Counts, Damage> {
    let first = blocks.first().ok_or(Damage::Missing("/counts"))?;
    let (scenes, entries) = (first.scenes, first.entries);
    let n = entries as usize;
    let not_a_matrix = |what: String| {
        invalid(format!(
            "/counts is not a {n} × {n} matrix in blocks of rows: {what}"
        ))
    };
    if let Some(b) = blocks
        .iter()
        .find(|b| (b.scenes, b.entries) != (scenes, entries))
    {
        return Err(not_a_matrix(format!(
            "a block counts {} scenes of {} entries, another {scenes} of {entries}",
            b.scenes, b.entries
        )));
    }
    let mut order: Vec<&schema::Counts> = blocks.iter().collect();
    order.sort_by_key(|b| b.first_row);
    let mut next = 0usize;
    for b in &order {
        let first = b.first_row as usize;
        let rows = b.valid.len().checked_div(n).unwrap_or(0);
        // Whole rows, at least one; a memory of no entries is one empty block.
        let whole = rows * n == b.valid.len() && (rows > 0 || (n == 0 && blocks.len() == 1));
        if !whole {
            return Err(not_a_matrix(format!(
                "the block from row {first} holds {} counts",
                b.valid.len()
            )));
        }
        if first != next {
            return Err(not_a_matrix(if first < next {
                format!("row {first} is logged twice")
            } else {
                format!("rows {next}..{first} are missing")
            }));
        }
        next += rows;
    }
    if next != n {
        return Err(not_a_matrix(format!("rows {next}..{n} are missing")));
    }
    let mut valid = Vec::with_capacity(n * n);
    for b in order {
        valid.extend_from_slice(&b.valid);
    }
    Ok(schema::Counts {
        scenes,
        entries,
        valid,
        first_row: 0,
    })
}

fn rebuild_in<const D: usize>(contents: &Contents) -> Result<Replay, Damage> {
    let config = contents.config.as_ref().ok_or(Damage::Missing("/config"))?;
    let world = contents.world.as_ref().ok_or(Damage::Missing("/world"))?;
    let logged_memory = contents.memory.as_ref().ok_or(Damage::Missing("/memory"))?;
    let counts = logged_counts(&contents.counts)?;
    let summary = contents
        .summary
        .as_ref()
        .ok_or(Damage::Missing("/summary"))?;
    if config.scene_period_ns == 0 {
        return Err(invalid("/config has a scene period of 0 ns"));
    }
    let period = config.scene_period_ns;
    if let Some((topic, index, time)) = contents
        .times
        .iter()
        .filter(|&&(_, index, time)| u64::from(index).checked_mul(period) != Some(time))
        .min_by_key(|&&(topic, index, _)| (index, topic))
    {
        return Err(invalid(format!(
            "{topic} of scene {index} is logged at {time} ns, not {index} × {period} ns"
        )));
    }
    let scenes = check_sizes(contents, world, &counts)?;
    let first = contents
        .scenes
        .get(&0)
        .ok_or_else(|| invalid("scene 0, whose salient positions are the memory, is missing"))?;

    let shape = axes::<D>("/world shape", &world.shape)?;
    let values = u8::try_from(world.values)
        .map_err(|_| invalid(format!("/world values = {} exceeds 255", world.values)))?;
    // The shape must be that of a logged grid before anything is sized by it.
    let first_environment = contents.environments.get(&first.environment);
    let size = shape.iter().try_fold(1usize, |v, &s| v.checked_mul(s));
    if first.environment != 0 || size != first_environment.map(|e| e.values.len()) {
        return Err(invalid(format!(
            "scene 0's environment {} is not logged with {} values for the world shape {shape:?}",
            first.environment,
            size.map_or("that many".into(), |s| s.to_string())
        )));
    }
    let sensor_shape = axes::<D>("/world sensor", &world.sensor)?;
    let sensor =
        Sensor::new(shape, sensor_shape, values).map_err(|e| invalid(format!("/world: {e}")))?;
    if axes::<D>("/world motor shape", &world.motor_shape)? != sensor.motor_shape() {
        return Err(invalid(
            "/world motor shape does not match its world and sensor (shape - sensor + 1)",
        ));
    }
    if world.weights.len() != sensor.cell_count() {
        return Err(invalid(
            "/world saliency weights do not match the sensor's cells",
        ));
    }
    let saliency = saliency(&world.weights, world.bound, values)?;
    let (noise, tolerance) = sensing(world, &sensor, values, config.seed)?;
    let objects = objects(world, shape)?;
    let environments = environments(contents, shape, values)?;
    let grid = |index: u32, scene: &schema::Scene| -> Result<Grid<D>, Damage> {
        let environment = environments
            .get(&scene.environment)
            .filter(|_| scene.environment <= index)
            .ok_or_else(|| {
                invalid(format!(
                    "scene {index}: its environment {} is not logged",
                    scene.environment
                ))
            })?;
        compose(index, scene, environment, &objects)
    };
    let scene_grid = |index: u32| -> Result<Grid<D>, Damage> {
        let scene = contents
            .scenes
            .get(&index)
            .ok_or_else(|| invalid(format!("scene {index} is missing")))?;
        grid(index, scene)
    };
    // Entries come in acquisition order: each scene is composed once.
    let mut composed: Option<(u32, Grid<D>)> = None;
    let read = |scene: u32, position: usize| -> Result<State, Damage> {
        let grid = match composed.take() {
            Some((at, grid)) if at == scene => grid,
            _ => scene_grid(scene)?,
        };
        let state = noise
            .scene(scene as usize)
            .reading(&sensor, &grid, position);
        composed = Some((scene, grid));
        Ok(state)
    };
    let memory = memory(logged_memory, &sensor, scenes, read)?;
    // The memory the logged scenes teach, under the logged rule.
    let mode = match logged_memory.max_entries {
        0 => MemoryMode::FirstScene,
        max => MemoryMode::Continuous {
            max_entries: max as usize,
        },
    };
    let mut damage = None;
    let taught =
        (0..scenes as u32).map_while(|index| scene_grid(index).map_err(|e| damage = Some(e)).ok());
    let fast = Algorithm::Fast;
    let learned = Memory::acquire(&sensor, &saliency, &noise, (tolerance, mode), fast, taught)
        .map_err(|e| invalid(format!("scene 0: {e}")));
    if let Some(damage) = damage {
        return Err(damage);
    }
    if learned?.entries() != memory.entries() {
        return Err(invalid(match mode {
            MemoryMode::FirstScene => "/memory is not the salient readings of scene 0",
            MemoryMode::Continuous { .. } => "/memory is not the memory the logged scenes teach",
        }));
    }
    let n = memory.len();
    if counts.entries as usize != n
        || counts.valid.len() != n * n
        || counts.valid.iter().any(|&c| c > counts.scenes)
    {
        return Err(invalid(format!(
            "/counts is not a {n} × {n} matrix of counts up to {}",
            counts.scenes
        )));
    }

    let mut from_outcomes = Tally::new(n, scenes as u32);
    let mut rederived = Tally::new(n, scenes as u32);
    let rotations = match world.matching_rotations {
        0 => false,
        1 if D >= 2 => true,
        r => {
            return Err(invalid(format!(
                "/world matching_rotations = {r}: 0, or 1 in a 2D or 3D world"
            )));
        }
    };
    let mut matcher = TurnMatcher::new(&memory, &sensor, tolerance, rotations);
    let (mut validity, mut scan) = (Validity::new(n), ScanBuffer::default());
    let mut before: Option<&schema::Scene> = None;
    for (&index, scene) in &contents.scenes {
        let (outcomes, stats) = (&contents.outcomes[&index], &contents.stats[&index]);
        let grid = grid(index, scene)?;
        let logged = (outcomes.entries as usize == n)
            .then(|| outcomes.validity())
            .flatten()
            .ok_or_else(|| {
                invalid(format!(
                    "/outcomes of scene {index} is not the upper triangle or the cliques of a \
                     {n} × {n} bit matrix with {} valid triplets",
                    outcomes.valid_count
                ))
            })?;
        from_outcomes.add(&logged);
        let reading = noise.scene(index as usize);
        matcher.sense_through(&sensor, &saliency, reading, &grid);
        matcher.check_at(&memory, index as usize, &mut validity);
        rederived.add(&validity);
        let mut salient = 0;
        reading.scan(&sensor, &grid, &saliency, &mut scan, |_, _| salient += 1);
        let moved = before.map_or(0, |b| {
            let (now, then) = (scene.placements.chunks(D), b.placements.chunks(D));
            now.zip(then).filter(|(a, b)| a != b).count()
        });
        // What the scene shows, whatever its logged outcomes say.
        let expected = (validity.count() as u32, salient as u32, moved as u32);
        let stated = (
            stats.valid_triplets,
            stats.salient_readings,
            stats.objects_moved,
        );
        if stated != expected {
            return Err(invalid(format!(
                "/scene/stats of scene {index} states (valid triplets, salient readings, objects \
                 moved) = {stated:?}, the scene shows {expected:?}"
            )));
        }
        before = Some(scene);
    }

    let valid = Array2::from_shape_vec((n, n), counts.valid).expect("n × n values");
    // Every scene is logged: each pair counted over the scenes since both entries exist.
    let every = 0..scenes;
    let every = std::slice::from_ref(&every);
    Ok(Replay {
        dimension: D,
        scenes,
        memory_size: n,
        from_outcomes: from_outcomes.drain().since(every, &memory),
        rederived: rederived.drain().since(every, &memory),
        logged: Counts::from_parts(counts.scenes, valid).since(every, &memory),
        config_json: config.config_json.clone(),
        scene_period: Duration::from_nanos(config.scene_period_ns),
        seed: config.seed,
        noise: noise.spec(),
        tolerance,
        summary_json: summary.summary_json.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block(first_row: u32, rows: std::ops::Range<u32>, n: u32) -> schema::Counts {
        schema::Counts {
            scenes: 9,
            entries: n,
            valid: rows.flat_map(|r| (0..n).map(move |c| r * n + c)).collect(),
            first_row,
        }
    }

    #[test]
    fn count_blocks_in_any_order_make_the_matrix_and_gaps_or_repeats_are_refused() {
        let whole = logged_counts(&[block(0, 0..4, 4)]).unwrap();
        let parts = [block(3, 3..4, 4), block(0, 0..2, 4), block(2, 2..3, 4)];
        assert_eq!(logged_counts(&parts).unwrap(), whole);
        let error = |blocks: &[schema::Counts]| logged_counts(blocks).unwrap_err().to_string();
        assert!(error(&parts[..2]).ends_with("rows 2..3 are missing"));
        assert!(error(&parts[1..]).ends_with("rows 3..4 are missing"));
        assert!(error(&[block(0, 0..4, 4), block(2, 2..3, 4)]).ends_with("row 2 is logged twice"));
        let mut other = block(2, 2..4, 4);
        other.scenes = 8;
        assert!(error(&[block(0, 0..2, 4), other]).contains("another 9 of 4"));
        assert_eq!(error(&[]), Damage::Missing("/counts").to_string());
        // No entries: one empty block, not two; an empty block of a memory is refused.
        assert!(error(&[block(0, 0..0, 0), block(0, 0..0, 0)]).contains("holds 0 counts"));
        assert!(error(&[block(0, 0..4, 4), block(4, 4..4, 4)]).contains("holds 0 counts"));
        assert_eq!(
            logged_counts(&[block(0, 0..0, 0)]).unwrap().valid,
            Vec::<u32>::new()
        );
    }
}
