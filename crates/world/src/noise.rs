//! Sensor noise: what the agent reads at each position of a scene.
//!
//! Each cell of each reading is independently corrupted with probability `p`
//! ([`NoiseSpec`]): under [`NoiseKind::Uniform`] the cell reads a value drawn
//! uniformly from `1..=V` (possibly its own, so a cell *changes* with
//! probability `p (1 − 1/V)`); under [`NoiseKind::Jitter`] it reads its value
//! ±1 (each with probability ½), clamped to `1..=V` (so a cell of value 1 or
//! `V` changes with probability `p / 2`).
//!
//! The sensor reads once per position per scene: two overlapping positions
//! see the same world elements through independent noise. The noise of a
//! reading comes from its own stream, keyed `(seed, agent, scene, position)`
//! like every other draw ([`crate::key`]), so a scene's readings do not depend
//! on the order, thread or batch in which scenes and positions are read.
//!
//! A reading's stream is SplitMix64 from its key (the scene's key XOR the
//! position: the draws of two positions are a finaliser's outputs on distinct
//! inputs, since a reading takes at most `2 · 32 + 1` draws and no
//! difference of two positions is a small multiple of SplitMix64's
//! increment). Its first draw `u` decides
//! how many cells stay clean before the first corrupted one: the gap is `g`
//! with probability `(1 − p)^g p`, read off integer thresholds
//! `t_g = ⌊(1 − p)^g · 2^64⌋` (the gap is at least `g` iff `u < t_g`); the next
//! draw is the corrupted cell's value, and so on from the cell after it (the
//! geometric gap is memoryless). This is an exact sampler of independent
//! Bernoulli(`p`) cells (up to the 2^-64 resolution of the thresholds), and a
//! clean reading, the common case, costs one draw: `u < t_cells`.
//!
//! Saliency is computed on the noisy reading, as a real agent would:
//! [`SceneNoise::scan`] visits the positions whose *reading* is salient, with
//! the reading's state. It takes the clean scan (SIMD) for positions whose
//! reading is clean and reads the corrupted ones cell by cell; its results are
//! those of [`SceneNoise::reading`] and [`Saliency::is_salient`] at every
//! position (property tests in `tests/noise.rs`).
//!
//! ```
//! use umwelt_world::{Filter, Grid, Noise, NoiseKind, NoiseSpec, Rational, Saliency, Scale, Sensor};
//! let sensor = Sensor::new([8], [3], 10).unwrap();
//! let scene = Grid::from_values([8], vec![1, 9, 1, 5, 5, 1, 9, 1]);
//! // p = 1: every cell is corrupted; jitter moves each by one, clamped to 1..=10.
//! let noise = Noise::new(NoiseSpec { p: 1.0, kind: NoiseKind::Jitter }, &sensor, 10, 7, 0).unwrap();
//! let reading = sensor.cells(noise.scene(3).reading(&sensor, &scene, 1));
//! for (&noisy, clean) in reading.iter().zip([9u8, 1, 5]) {
//!     assert!(noisy.abs_diff(clean) == 1 || (clean == 1 && noisy == 1));
//! }
//! // p = 0 reads the scene as it is.
//! let none = Noise::none();
//! assert_eq!(none.scene(3).reading(&sensor, &scene, 1), sensor.state(&scene, 1));
//! ```

use multiversion::multiversion;
use serde::{Deserialize, Serialize};

use crate::{Grid, Purpose, Saliency, ScanBuffer, Sensor, State, WorldError, key, mix};

/// How a corrupted cell reads.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NoiseKind {
    /// A value drawn uniformly from `1..=V`.
    #[default]
    Uniform,
    /// The cell's value ±1, clamped to `1..=V`.
    Jitter,
}

/// The sensor's noise: each cell of each reading is corrupted with probability `p`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NoiseSpec {
    /// Probability that a cell of a reading is corrupted.
    pub p: f64,
    /// What a corrupted cell reads.
    pub kind: NoiseKind,
}

/// Most cells a sensor can have (a [`State`] holds at most 32 of 4 bits).
const MAX_CELLS: usize = 32;

/// One agent's sensor noise: its spec, the gap thresholds and the agent's key.
#[derive(Clone, Debug, PartialEq)]
pub struct Noise {
    spec: NoiseSpec,
    values: u8,
    /// `t_g = ⌊(1 − p)^g · 2^64⌋` for `g = 0..=cells` (empty without noise).
    thresholds: Vec<u64>,
    seed: u64,
    agent: u64,
}

/// One scene's noise: readings of that scene.
#[derive(Clone, Copy, Debug)]
pub struct SceneNoise<'a> {
    noise: &'a Noise,
    /// The scene's key; position `p`'s stream is SplitMix64 from `key ^ p`.
    key: u64,
}

/// SplitMix64 from a key: one `mix` per draw.
struct Draws(u64);

impl Draws {
    fn next(&mut self) -> u64 {
        let draw = mix(self.0);
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        draw
    }
}

impl Noise {
    /// No noise: every reading is the scene as it is.
    pub fn none() -> Self {
        Self {
            spec: NoiseSpec::default(),
            values: 0,
            thresholds: Vec::new(),
            seed: 0,
            agent: 0,
        }
    }

    /// The noise of agent `agent` under `seed`, for `sensor` in a world of
    /// values `1..=values`; an error if `p` is not in `[0, 1]`.
    pub fn new<const D: usize>(
        spec: NoiseSpec,
        sensor: &Sensor<D>,
        values: u8,
        seed: u64,
        agent: u64,
    ) -> Result<Self, WorldError> {
        if !(0.0..=1.0).contains(&spec.p) {
            return Err(WorldError::NoiseProbability(spec.p));
        }
        if spec.p == 0.0 {
            return Ok(Self::none());
        }
        let clean = 1.0 - spec.p;
        // `as` saturates: t_0 = 2^64 becomes u64::MAX, which every draw but
        // one in 2^64 is below; p > 0 makes the rest strictly smaller.
        let thresholds = (0..=sensor.cell_count() as i32)
            .map(|g| (clean.powi(g) * 18_446_744_073_709_551_616.0) as u64)
            .collect();
        Ok(Self {
            spec,
            values,
            thresholds,
            seed,
            agent,
        })
    }

    /// The spec.
    pub fn spec(&self) -> NoiseSpec {
        self.spec
    }

    /// The seed that keys the noise streams (0 without noise).
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The agent whose noise streams these are (0 without noise).
    pub fn agent(&self) -> u64 {
        self.agent
    }

    /// Whether readings are the scene as it is (`p = 0`).
    pub fn is_none(&self) -> bool {
        self.thresholds.is_empty()
    }

    /// The noise of scene `scene`.
    pub fn scene(&self, scene: usize) -> SceneNoise<'_> {
        SceneNoise {
            noise: self,
            key: key(self.seed, self.agent, scene as u64, Purpose::Noise),
        }
    }
}

impl SceneNoise<'_> {
    /// Corrupts `cells` (a reading's clean cells) as position `position`'s
    /// stream says.
    fn corrupt(&self, position: usize, cells: &mut [u8]) {
        let noise = self.noise;
        if noise.is_none() {
            return;
        }
        let mut draws = Draws(self.key ^ position as u64);
        let t = &noise.thresholds;
        let mut cell = 0;
        while cell < cells.len() {
            let u = draws.next();
            let rest = cells.len() - cell;
            // The gap is how many of the next `rest` cells stay clean: all of
            // them (the common case, one comparison) or the g with
            // t_{g+1} ≤ u < t_g.
            if u < t[rest] {
                break;
            }
            // A branchless count (the thresholds decrease, so it is a prefix).
            let gap: usize = t[1..rest].iter().map(|&t_g| usize::from(u < t_g)).sum();
            cell += gap;
            let v = draws.next();
            cells[cell] = match noise.spec.kind {
                NoiseKind::Uniform => 1 + ((u128::from(v) * u128::from(noise.values)) >> 64) as u8,
                NoiseKind::Jitter if v >> 63 == 0 => cells[cell].saturating_sub(1).max(1),
                NoiseKind::Jitter => cells[cell].saturating_add(1).min(noise.values),
            };
            cell += 1;
        }
    }

    /// The cells of the scene under the sensor at `position`, as read.
    fn cells<const D: usize>(
        &self,
        sensor: &Sensor<D>,
        scene: &Grid<D>,
        position: usize,
        cells: &mut [u8; MAX_CELLS],
    ) {
        let base = sensor.base(position);
        let values = scene.values();
        let cells = &mut cells[..sensor.cell_count()];
        for (cell, &o) in cells.iter_mut().zip(sensor.offsets()) {
            *cell = values[base + o];
        }
        self.corrupt(position, cells);
    }

    /// What the sensor reads at `position` of `scene`: the definition, cell by cell.
    pub fn reading<const D: usize>(
        &self,
        sensor: &Sensor<D>,
        scene: &Grid<D>,
        position: usize,
    ) -> State {
        let mut cells = [0; MAX_CELLS];
        self.cells(sensor, scene, position, &mut cells);
        sensor.pack_cells(&cells[..sensor.cell_count()])
    }

    /// Calls `visit(position, reading)` for every position whose reading is
    /// salient, in position order: [`Sensor::scan`] when there is no noise;
    /// otherwise the clean scan's results for clean readings, and the
    /// corrupted readings (found by `corrupted_positions`) read cell by cell.
    pub fn scan<const D: usize>(
        &self,
        sensor: &Sensor<D>,
        scene: &Grid<D>,
        saliency: &Saliency,
        buffer: &mut ScanBuffer,
        mut visit: impl FnMut(usize, State),
    ) {
        if self.noise.is_none() {
            return sensor.scan(scene, saliency, buffer, visit);
        }
        let (mut clean, mut corrupted) = (
            std::mem::take(&mut buffer.sensed),
            std::mem::take(&mut buffer.corrupted),
        );
        clean.clear();
        sensor.scan(scene, saliency, buffer, |p, state| {
            clean.push((p as u32, state));
        });
        let all_clean = self.noise.thresholds[sensor.cell_count()];
        let count = corrupted_positions(self.key, sensor.len(), all_clean, &mut corrupted);
        let mut cells = [0; MAX_CELLS];
        let mut read = |p: usize| {
            self.cells(sensor, scene, p, &mut cells);
            let cells = &cells[..sensor.cell_count()];
            saliency
                .is_salient(cells)
                .then(|| (p, sensor.pack_cells(cells)))
        };
        // Merge the clean salient positions with the corrupted ones.
        let mut rest = corrupted[..count].iter().map(|&p| p as usize).peekable();
        for &(p, state) in &clean {
            let p = p as usize;
            while let Some(q) = rest.next_if(|&q| q < p) {
                if let Some((q, reading)) = read(q) {
                    visit(q, reading);
                }
            }
            if rest.next_if_eq(&p).is_some() {
                if let Some((p, reading)) = read(p) {
                    visit(p, reading);
                }
            } else {
                visit(p, state);
            }
        }
        for q in rest {
            if let Some((q, reading)) = read(q) {
                visit(q, reading);
            }
        }
        (buffer.sensed, buffer.corrupted) = (clean, corrupted);
    }
}

/// Writes to the front of `corrupted` (grown to room for every position) the
/// positions `p < positions` whose reading has a corrupted cell — whose
/// stream's first draw `mix(key ^ p)` is not below `all_clean` — in order,
/// and returns how many there are.
///
/// Draws are made 16 positions at a time (vectorised where the CPU can
/// multiply 64-bit lanes) and compacted without a branch per position.
/// Compiled for several instruction sets, the best one the CPU has chosen at
/// run time.
#[multiversion(targets = "simd")]
fn corrupted_positions(
    key: u64,
    positions: usize,
    all_clean: u64,
    corrupted: &mut Vec<u32>,
) -> usize {
    const CHUNK: usize = 16;
    if corrupted.len() < positions + CHUNK {
        corrupted.resize(positions + CHUNK, 0);
    }
    let mut count = 0;
    for start in (0..positions).step_by(CHUNK) {
        let mut hit = [false; CHUNK];
        for (j, hit) in hit.iter_mut().enumerate() {
            *hit = mix(key ^ (start + j) as u64) >= all_clean;
        }
        let out = &mut corrupted[count..count + CHUNK];
        let mut k = 0;
        for (j, &hit) in hit.iter().enumerate().take(positions - start) {
            out[k & (CHUNK - 1)] = (start + j) as u32;
            k += usize::from(hit);
        }
        count += k;
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise(p: f64, kind: NoiseKind, cells: usize) -> (Sensor<1>, Noise) {
        let sensor = Sensor::new([cells + 99], [cells], 10).unwrap();
        let noise = Noise::new(NoiseSpec { p, kind }, &sensor, 10, 3, 1).unwrap();
        (sensor, noise)
    }

    #[test]
    fn corrupted_cells_occur_at_rate_p_independently_of_their_place() {
        for p in [0.02, 0.3, 0.9] {
            let (sensor, noise) = noise(p, NoiseKind::Jitter, 9);
            let scene = Grid::from_values([108], vec![5; 108]);
            let mut per_cell = [0usize; 9];
            let readings = (0..200).flat_map(|s| (0..sensor.len()).map(move |q| (s, q)));
            let mut total = 0;
            for (s, q) in readings {
                let cells = sensor.cells(noise.scene(s).reading(&sensor, &scene, q));
                for (k, &c) in cells.iter().enumerate() {
                    per_cell[k] += usize::from(c != 5);
                }
                total += 1;
            }
            // Jitter always changes a 5: the rate is p, within 4 standard errors.
            let rate = |hits: usize, n: usize| hits as f64 / n as f64;
            let se = (p * (1.0 - p) / total as f64).sqrt();
            for &hits in &per_cell {
                assert!(
                    (rate(hits, total) - p).abs() < 4.0 * se,
                    "p = {p}: {per_cell:?}"
                );
            }
        }
    }

    #[test]
    fn extremes_and_kinds() {
        let scene = Grid::from_values([12], vec![1, 10, 1, 10, 1, 10, 1, 10, 1, 10, 1, 10]);
        let (sensor, all) = noise(1.0, NoiseKind::Jitter, 3);
        let sensor12 = Sensor::new([12], [3], 10).unwrap();
        let all12 = Noise::new(all.spec(), &sensor12, 10, 3, 1).unwrap();
        // Jitter at the ends of 1..=V either stays or moves inward.
        for q in 0..sensor12.len() {
            let read = sensor12.cells(all12.scene(0).reading(&sensor12, &scene, q));
            let clean = sensor12.cells(sensor12.state(&scene, q));
            for (r, c) in read.iter().zip(&clean) {
                assert!(r.abs_diff(*c) <= 1 && (1..=10).contains(r));
            }
        }
        assert_eq!(sensor.cell_count(), 3);
        let (sensor, uniform) = noise(1.0, NoiseKind::Uniform, 4);
        let flat = Grid::from_values([103], vec![5; 103]);
        let mut seen = [false; 11];
        for q in 0..sensor.len() {
            for c in sensor.cells(uniform.scene(1).reading(&sensor, &flat, q)) {
                seen[c as usize] = true;
            }
        }
        assert_eq!(
            seen,
            [
                false, true, true, true, true, true, true, true, true, true, true
            ]
        );
        assert!(
            Noise::new(
                NoiseSpec {
                    p: 1.5,
                    ..NoiseSpec::default()
                },
                &sensor,
                10,
                0,
                0
            )
            .is_err()
        );
        assert!(
            Noise::new(
                NoiseSpec {
                    p: f64::NAN,
                    ..NoiseSpec::default()
                },
                &sensor,
                10,
                0,
                0
            )
            .is_err()
        );
    }

    #[test]
    fn readings_differ_by_scene_and_position_and_repeat_exactly() {
        let (sensor, noise) = noise(0.5, NoiseKind::Uniform, 9);
        let scene = Grid::from_values([108], vec![5; 108]);
        let read = |s: usize, q: usize| noise.scene(s).reading(&sensor, &scene, q);
        assert_eq!(read(4, 7), read(4, 7));
        assert_ne!(read(4, 7), read(5, 7));
        assert_ne!(read(4, 7), read(4, 8));
    }
}
