//! The sensor: a box of cells moved over the world by the agent's motors.
//!
//! A motor configuration `m` is the position of the sensor's first cell; it is
//! valid wherever the whole sensor lies in the world (`W − S + 1` positions per
//! axis). Positions are numbered row-major, like grid elements. The sensory
//! state at a position is the values of its cells, packed into a [`State`] key
//! so that two states compare equal iff all their cells are equal.
//!
//! [`Sensor::scan`] reads a whole scene: the filter response at every position,
//! 16 positions at a time in SIMD registers (compiled for several instruction
//! sets, chosen at run time), compacted without a branch per position, and the
//! state of each salient position from the scene's row words (one load per
//! sensor row). Its results are those of [`Saliency::is_salient`] and
//! [`Sensor::state`] at every position (property tests in `tests/scan.rs`).
//!
//! ```
//! use umwelt_world::{Grid, Sensor};
//! let world = Grid::from_values([6], vec![1, 2, 3, 4, 5, 6]);
//! let sensor = Sensor::new([6], [3], 10).unwrap();
//! assert_eq!(sensor.len(), 4);
//! assert_eq!(sensor.cells(sensor.state(&world, 2)), vec![3, 4, 5]);
//! assert_eq!(sensor.motor(2), [2]);
//! ```

use multiversion::multiversion;

use crate::grid::{strides, unravel, volume};
use crate::{Grid, Saliency, WorldError};

/// A motor configuration: the sensor's position, one coordinate per axis.
pub type Motor<const D: usize> = [i32; D];

/// A sensory state, its cell values packed into one key: a power-of-two number
/// of bits per cell (4 for values up to 15), cell `k` in the `k`-th field.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct State(pub u128);

/// Scratch space of [`Sensor::scan`]: the salient positions of the scene and
/// its row words.
#[derive(Clone, Debug, Default)]
pub struct ScanBuffer {
    /// Room for every position; the first `count` are the salient ones.
    salient: Vec<u32>,
    count: usize,
    words: Vec<u32>,
    /// The clean scan's salient positions and states, for a noisy scan
    /// ([`SceneNoise::scan`](crate::SceneNoise::scan)).
    pub(crate) sensed: Vec<(u32, State)>,
    /// Room for the positions whose reading is corrupted (a noisy scan).
    pub(crate) corrupted: Vec<u32>,
}

/// An integer lane for filter responses.
trait Lane:
    Copy
    + Default
    + PartialOrd
    + std::ops::Add<Output = Self>
    + std::ops::AddAssign
    + std::ops::Mul<Output = Self>
    + From<u8>
{
    /// `bound` clamped into the lane's range.
    fn clamp(bound: i64) -> Self;
}

impl Lane for i16 {
    fn clamp(bound: i64) -> Self {
        bound.clamp(i64::from(i16::MIN), i64::from(i16::MAX)) as i16
    }
}

impl Lane for i32 {
    fn clamp(bound: i64) -> Self {
        bound.clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32
    }
}

/// Positions whose responses are summed together: one vector register of
/// 16-bit lanes with AVX2, two with SSE2 or NEON.
const LANES: usize = 16;

/// Chunks of [`LANES`] positions whose responses are summed together, each
/// weight applied to all of them in turn.
const BLOCK: usize = 8;

/// `PICK[b][..8]`: the indices of the bits set in byte `b`, lowest first
/// (then 0s); `PICK[b][8]`: how many there are.
const PICK: [[u8; 9]; 256] = {
    let mut table = [[0; 9]; 256];
    let mut b = 0;
    while b < 256 {
        let (mut k, mut bit) = (0, 0);
        while bit < 8 {
            if b >> bit & 1 == 1 {
                table[b][k] = bit as u8;
                k += 1;
            }
            bit += 1;
        }
        table[b][8] = k as u8;
        b += 1;
    }
    table
};

/// Writes to the front of `salient` (grown to room for every position) the
/// index of every position whose response `Σ_k w_k x_k` exceeds `bound`, in
/// index order, and returns how many there are.
///
/// Positions come in rows of `row` (the last axis), contiguous in the world;
/// `rows` holds the flat world index of each row's first position. A row is
/// read in blocks of up to [`BLOCK`] chunks of [`LANES`] positions, the sum of
/// shifted, weighted slices of the world; each chunk is compared with the
/// bound into a mask, and each byte's [`PICK`] entry writes the salient
/// positions of its 8 at the end of the list (8 writes, the salient ones
/// kept): no branch per position. The last `row % LANES` positions of a row
/// are summed one at a time, each written at the end of the list, which grows
/// by one if it is salient.
///
/// Compiled for several instruction sets, the best one the CPU has chosen
/// at run time.
#[multiversion(targets = "simd")]
fn salient_positions<L: Lane>(
    values: &[u8],
    weights: &[L],
    offsets: &[usize],
    rows: &[usize],
    row: usize,
    bound: L,
    salient: &mut Vec<u32>,
) -> usize {
    if salient.len() < rows.len() * row {
        salient.resize(rows.len() * row, 0);
    }
    let mut count = 0;
    let full = row - row % LANES;
    for (r, &base) in rows.iter().enumerate() {
        let first = r * row;
        for start in (0..full).step_by(LANES * BLOCK) {
            let chunks = ((full - start) / LANES).min(BLOCK);
            let mut acc = [[L::default(); LANES]; BLOCK];
            for (&w, &o) in weights.iter().zip(offsets) {
                let x = &values[base + o + start..][..chunks * LANES];
                for (acc, x) in acc.iter_mut().zip(x.chunks_exact(LANES)) {
                    for (a, &x) in acc.iter_mut().zip(x) {
                        *a += w * L::from(x);
                    }
                }
            }
            for (c, acc) in acc[..chunks].iter().enumerate() {
                // Bit `j` says whether position `start + c·LANES + j` is salient.
                let mask = acc.iter().enumerate().fold(0, |m, (j, &response)| {
                    m | usize::from(response > bound) << j
                });
                for h in 0..LANES / 8 {
                    let byte = mask >> (8 * h) & 0xff;
                    let at = (first + start + c * LANES + 8 * h) as u32;
                    // At most `at` positions were salient before these 8
                    // (positions `at..at + 8`), so their 8 writes fit.
                    let out: &mut [u32; 8] = (&mut salient[count..count + 8])
                        .try_into()
                        .expect("8 positions");
                    let pick = &PICK[byte];
                    for (out, &bit) in out.iter_mut().zip(&pick[..8]) {
                        *out = at + u32::from(bit);
                    }
                    count += usize::from(pick[8]);
                }
            }
        }
        for p in full..row {
            let response = weights
                .iter()
                .zip(offsets)
                .fold(L::default(), |s, (&w, &o)| {
                    s + w * L::from(values[base + o + p])
                });
            salient[count] = (first + p) as u32;
            count += usize::from(response > bound);
        }
    }
    count
}

/// The row words of a world: `words[e] = Σ_{c < width} x_{e+c} << (c · bits)`
/// for every element `e` that `width` cells fit after, into `words` (resized).
///
/// A sensor row (its cells along the last axis) lies on consecutive elements of
/// the world and on consecutive fields of a [`State`], so a state is its rows'
/// words side by side: one load per row instead of one per cell.
///
/// Compiled for several instruction sets, the best one the CPU has chosen at
/// run time.
#[multiversion(targets = "simd")]
fn row_words(values: &[u8], width: usize, bits: u32, words: &mut Vec<u32>) {
    // Resized without clearing: the first cell's pass overwrites every word.
    words.resize(values.len() + 1 - width, 0);
    for (word, &x) in words.iter_mut().zip(values) {
        *word = u32::from(x);
    }
    for c in 1..width {
        let shift = c as u32 * bits;
        for (word, &x) in words.iter_mut().zip(&values[c..]) {
            *word |= u32::from(x) << shift;
        }
    }
}

/// A box-shaped sensor in a world of a given shape.
#[derive(Clone, Debug)]
pub struct Sensor<const D: usize> {
    shape: [usize; D],
    motor_shape: [usize; D],
    /// Flat world offsets of the cells from the sensor's origin, row-major.
    offsets: Vec<usize>,
    /// Flat world index of the origin of each position.
    bases: Vec<usize>,
    /// Flat world index of the first position of each row of positions (along the last axis).
    rows: Vec<usize>,
    /// Bits per cell in a [`State`].
    bits: u32,
    /// Flat world offsets of the first cell of each sensor row (along the last axis).
    row_offsets: Vec<usize>,
    /// Bits of a sensor row in a [`State`], when a `u32` row word holds them.
    row_bits: Option<u32>,
    /// `(offset, shift)` of the cells packed into the low and high 64-bit halves.
    low: Vec<(usize, u32)>,
    high: Vec<(usize, u32)>,
}

impl<const D: usize> Sensor<D> {
    /// A sensor of `shape` in a world of `world` for element values `1..=values`.
    pub fn new(world: [usize; D], shape: [usize; D], values: u8) -> Result<Self, WorldError> {
        if (0..D).any(|k| shape[k] == 0 || shape[k] > world[k]) {
            return Err(WorldError::SensorTooLarge {
                sensor: shape.to_vec(),
                world: world.to_vec(),
            });
        }
        let bits = (u8::BITS - values.leading_zeros()).next_power_of_two();
        let cells = volume(shape);
        if cells as u32 * bits > u128::BITS {
            return Err(WorldError::StateTooLarge { cells, values });
        }
        let world_strides = strides(world);
        let flat = |coords: [usize; D]| (0..D).map(|k| coords[k] * world_strides[k]).sum();
        let motor_shape: [usize; D] = std::array::from_fn(|k| world[k] - shape[k] + 1);
        if volume(motor_shape) > i32::MAX as usize {
            return Err(WorldError::TooManyPositions(world.to_vec()));
        }
        let offsets: Vec<usize> = (0..cells).map(|c| flat(unravel(shape, c))).collect();
        let bases: Vec<usize> = (0..volume(motor_shape))
            .map(|p| flat(unravel(motor_shape, p)))
            .collect();
        let fields = |half: u32| {
            (0..cells)
                .map(|k| (offsets[k], k as u32 * bits))
                .filter(|&(_, at)| at / 64 == half)
                .map(|(o, at)| (o, at % 64))
                .collect()
        };
        Ok(Self {
            shape,
            motor_shape,
            low: fields(0),
            high: fields(1),
            rows: bases.iter().step_by(motor_shape[D - 1]).copied().collect(),
            row_offsets: offsets.iter().step_by(shape[D - 1]).copied().collect(),
            row_bits: Some(shape[D - 1] as u32 * bits).filter(|&b| b <= u32::BITS),
            bases,
            offsets,
            bits,
        })
    }

    /// The sensor's extent along each axis.
    pub fn shape(&self) -> [usize; D] {
        self.shape
    }

    /// Number of positions along each axis.
    pub fn motor_shape(&self) -> [usize; D] {
        self.motor_shape
    }

    /// Number of sensor positions.
    pub fn len(&self) -> usize {
        self.bases.len()
    }

    /// Whether there is no position (never true for a valid sensor).
    pub fn is_empty(&self) -> bool {
        self.bases.is_empty()
    }

    /// Number of cells.
    pub fn cell_count(&self) -> usize {
        self.offsets.len()
    }

    /// Bits per cell in a [`State`] (a power of two).
    pub fn bits(&self) -> u32 {
        self.bits
    }

    /// Flat world offsets of the cells from the sensor's origin, row-major.
    pub fn offsets(&self) -> &[usize] {
        &self.offsets
    }

    /// The flat world index of the first cell at position `index`.
    pub fn base(&self, index: usize) -> usize {
        self.bases[index]
    }

    /// The motor configuration of position `index`.
    pub fn motor(&self, index: usize) -> Motor<D> {
        unravel(self.motor_shape, index).map(|c| c as i32)
    }

    /// The position index of motor configuration `m`, or `None` where the sensor
    /// would leave the world.
    pub fn index(&self, m: Motor<D>) -> Option<usize> {
        let mut index = 0;
        for (&c, &extent) in m.iter().zip(&self.motor_shape) {
            let c = usize::try_from(c).ok().filter(|&c| c < extent)?;
            index = index * extent + c;
        }
        Some(index)
    }

    fn pack(&self, values: &[u8], base: usize) -> State {
        let cells = &values[base..];
        let half = |fields: &[(usize, u32)]| {
            fields.iter().fold(0u64, |word, &(o, shift)| {
                word | u64::from(cells[o]) << shift
            })
        };
        State(u128::from(half(&self.low)) | u128::from(half(&self.high)) << 64)
    }

    /// The state of these cell values (row-major, one per cell).
    pub fn pack_cells(&self, cells: &[u8]) -> State {
        debug_assert_eq!(cells.len(), self.cell_count());
        State(
            cells
                .iter()
                .enumerate()
                .fold(0, |s, (k, &x)| s | u128::from(x) << (k as u32 * self.bits)),
        )
    }

    /// The sensory state at position `index`.
    pub fn state(&self, grid: &Grid<D>, index: usize) -> State {
        self.pack(grid.values(), self.bases[index])
    }

    /// The cell values of a state, row-major.
    pub fn cells(&self, state: State) -> Vec<u8> {
        let mask = (1u128 << self.bits) - 1;
        (0..self.cell_count())
            .map(|k| ((state.0 >> (k as u32 * self.bits)) & mask) as u8)
            .collect()
    }

    /// Calls `visit(index, state)` for every salient position, in index order;
    /// `buffer` is scratch space reused across calls.
    pub fn scan(
        &self,
        grid: &Grid<D>,
        saliency: &Saliency,
        buffer: &mut ScanBuffer,
        mut visit: impl FnMut(usize, State),
    ) {
        let values = grid.values();
        let row = self.motor_shape[D - 1];
        let (offsets, rows, bound) = (&self.offsets, &self.rows, saliency.bound());
        // Responses fit the lanes (see `Saliency`), so clamping keeps `r > bound` exact.
        buffer.count = match saliency.narrow_weights() {
            Some(w) => salient_positions(
                values,
                w,
                offsets,
                rows,
                row,
                <i16 as Lane>::clamp(bound),
                &mut buffer.salient,
            ),
            None => salient_positions(
                values,
                saliency.weights(),
                offsets,
                rows,
                row,
                <i32 as Lane>::clamp(bound),
                &mut buffer.salient,
            ),
        };
        let salient = &buffer.salient[..buffer.count];
        match self.row_bits {
            Some(row_bits) if !salient.is_empty() => {
                row_words(values, self.shape[D - 1], self.bits, &mut buffer.words);
                let words = &buffer.words;
                // Side by side, in 64 bits when the whole state fits them.
                let join = |base: usize| -> State {
                    let rows = self.row_offsets.iter().map(|&o| words[base + o]);
                    if self.cell_count() as u32 * self.bits <= u64::BITS {
                        let word = rows.rev().fold(0, |s, w| s << row_bits | u64::from(w));
                        State(u128::from(word))
                    } else {
                        State(rows.rev().fold(0, |s, w| s << row_bits | u128::from(w)))
                    }
                };
                for &index in salient {
                    visit(index as usize, join(self.bases[index as usize]));
                }
            }
            _ => {
                for &index in salient {
                    let index = index as usize;
                    visit(index, self.pack(values, self.bases[index]));
                }
            }
        }
    }

    /// The saliency map of a scene: one flag per position.
    pub fn salient_map(&self, grid: &Grid<D>, saliency: &Saliency) -> Vec<bool> {
        let mut map = vec![false; self.len()];
        self.scan(grid, saliency, &mut ScanBuffer::default(), |index, _| {
            map[index] = true;
        });
        map
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Filter, Rational, Scale};

    #[test]
    fn positions_cover_exactly_where_the_sensor_fits() {
        let sensor = Sensor::new([50, 50], [3, 3], 10).unwrap();
        assert_eq!(sensor.motor_shape(), [48, 48]);
        assert_eq!(sensor.len(), 48 * 48);
        assert_eq!(sensor.motor(48 + 5), [1, 5]);
        assert_eq!(sensor.index([1, 5]), Some(53));
        assert_eq!(sensor.index([48, 0]), None);
        assert_eq!(sensor.index([0, -1]), None);
        assert_eq!(sensor.base(53), 50 + 5);
    }

    #[test]
    fn too_large_sensor_is_an_error() {
        assert!(matches!(
            Sensor::new([150], [151], 10),
            Err(WorldError::SensorTooLarge { .. })
        ));
        assert!(Sensor::new([10, 10], [3, 0], 10).is_err());
        assert!(matches!(
            Sensor::new([100, 100], [6, 6], 10),
            Err(WorldError::StateTooLarge { .. })
        ));
    }

    #[test]
    fn states_are_equal_iff_cells_are_equal() {
        let world = Grid::from_values([2, 4], vec![1, 2, 1, 2, 3, 4, 3, 4]);
        let sensor = Sensor::new([2, 4], [2, 2], 10).unwrap();
        assert_eq!(sensor.state(&world, 0), sensor.state(&world, 2));
        assert_ne!(sensor.state(&world, 0), sensor.state(&world, 1));
        assert_eq!(sensor.cells(sensor.state(&world, 1)), vec![2, 1, 4, 3]);
    }

    #[test]
    fn scan_agrees_with_is_salient_on_every_position() {
        let values: Vec<u8> = (0..7 * 9).map(|i| (i * 7 % 10 + 1) as u8).collect();
        let world = Grid::from_values([7, 9], values);
        let sensor = Sensor::new([7, 9], [3, 3], 10).unwrap();
        let filter = Filter::Paper2d.coefficients([3, 3]).unwrap();
        let saliency = Saliency::new(&filter, Rational::new(1, 5), Scale::MinMax, 10).unwrap();
        let map = sensor.salient_map(&world, &saliency);
        for (index, &salient) in map.iter().enumerate() {
            let cells = sensor.cells(sensor.state(&world, index));
            assert_eq!(salient, saliency.is_salient(&cells));
        }
        assert!(map.iter().any(|&s| s) && map.iter().any(|&s| !s));
    }
}
