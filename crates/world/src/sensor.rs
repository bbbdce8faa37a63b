//! The sensor: a box of cells moved over the world by the agent's motors.
//!
//! A motor configuration `m` is the position of the sensor's first cell; it is
//! valid wherever the whole sensor lies in the world (`W − S + 1` positions per
//! axis). Positions are numbered row-major, like grid elements. The sensory
//! state at a position is the values of its cells, packed into a [`State`] key
//! so that two states compare equal iff all their cells are equal.
//!
//! [`Sensor::scan`] reads a whole scene: the filter response at every world
//! element as if the sensor's origin were on it, 128 elements at a time in SIMD
//! registers (compiled for several instruction sets, chosen at run time), one
//! bit per element kept where the element is a position's origin; then the
//! state of each salient position, taken from those bits in order, from the
//! scene's row words (one load per sensor row, unrolled for the usual row
//! counts). Its results are
//! those of [`Saliency::is_salient`] and [`Sensor::state`] at every position
//! (property tests in `tests/scan.rs`).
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

/// Scratch space of [`Sensor::scan`]: the scene padded for whole groups,
/// the bits of its salient positions and its row words.
#[derive(Clone, Debug, Default)]
pub struct ScanBuffer {
    padded: Vec<u8>,
    /// Bit `e % 64` of word `e / 64`: the position whose origin is element `e` is salient.
    bits: Vec<u64>,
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

/// World elements whose responses are summed together: eight vector
/// registers of 16-bit lanes with AVX2, and [`WORDS`] bit words of the result.
const GROUP: usize = 128;

/// Bit words per group.
const WORDS: usize = GROUP / 64;

/// Sets bit `e % 64` of `bits[e / 64]` for every position origin `e`
/// (a bit of `origins`) whose response `Σ_k w_k x_{e + o_k}` exceeds `bound`,
/// and clears the others; `values` holds every element the groups read (the
/// world's, or a padded copy of its tail for the last groups).
///
/// Every element is summed as if the sensor's origin were on it, whether or
/// not it is a position (`origins` then masks its bit out): one pass over
/// the world in groups of [`GROUP`] elements, each weight applied to a whole
/// group in turn, without a branch or a row boundary. In every lane the sum is
/// the same as the position's response, term by term in weight order.
///
/// Compiled for several instruction sets, the best one the CPU has chosen
/// at run time.
#[multiversion(targets = "simd")]
fn responses_above<L: Lane>(
    values: &[u8],
    weights: &[L],
    offsets: &[usize],
    origins: &[u64],
    bound: L,
    bits: &mut [u64],
) {
    let groups = bits
        .chunks_exact_mut(WORDS)
        .zip(origins.chunks_exact(WORDS));
    for (g, (bits, origins)) in groups.enumerate() {
        let start = g * GROUP;
        let mut acc = [L::default(); GROUP];
        for (&w, &o) in weights.iter().zip(offsets) {
            let x: &[u8; GROUP] = values[start + o..][..GROUP].try_into().expect("a group");
            for (a, &x) in acc.iter_mut().zip(x) {
                *a += w * L::from(x);
            }
        }
        let mut flags = [0u8; GROUP];
        for (flag, &response) in flags.iter_mut().zip(&acc) {
            *flag = u8::from(response > bound);
        }
        // Eight flags at a time: bytes of 0 or 1 gathered into the top byte
        // by one multiplication (byte `j` lands on bit `56 + j`, no carries).
        for ((bits, &origins), flags) in bits.iter_mut().zip(origins).zip(flags.chunks_exact(64)) {
            let above = flags.chunks_exact(8).enumerate().fold(0, |m, (c, flags)| {
                let flags = u64::from_le_bytes(flags.try_into().expect("8 flags"));
                m | (flags.wrapping_mul(0x0102_0408_1020_4080) >> 56) << (8 * c)
            });
            *bits = above & origins;
        }
    }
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

/// Calls `f(e)` for every set bit `e % 64` of `bits[e / 64]`, ascending.
#[inline(always)]
fn each_set_bit(bits: &[u64], mut f: impl FnMut(u32)) {
    for (k, &word) in bits.iter().enumerate() {
        let mut rest = word;
        while rest != 0 {
            f((k * 64) as u32 + rest.trailing_zeros());
            rest &= rest - 1;
        }
    }
}

/// Calls `visit(e, state)` for each origin `e` whose bit is set in
/// `salient` ([`each_set_bit`]), in order, with its state from the world's
/// row words: `Σ_k words[e + o_k] <<
/// (k · row_bits)` for the sensor rows' offsets `o_k` (`rows` = the offsets
/// and `row_bits`). Inlined into calls whose number of rows is a constant,
/// it reads each state in a few unrolled loads, shifts and ors.
#[inline(always)]
fn join<T>(
    words: &[u32],
    (offsets, row_bits): (&[usize], u32),
    salient: &[u64],
    mut visit: impl FnMut(u32, T),
) where
    T: Copy + From<u32> + std::ops::Shl<u32, Output = T> + std::ops::BitOr<Output = T>,
{
    each_set_bit(salient, |e| {
        let at = e as usize;
        let state = offsets
            .iter()
            .enumerate()
            .fold(T::from(0), |state, (k, &o)| {
                state | T::from(words[at + o]) << (k as u32 * row_bits)
            });
        visit(e, state);
    });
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
    /// Bit `e % 64` of word `e / 64`: element `e` is the origin of a position
    /// (up to the last position's origin, in whole words).
    origins: Vec<u64>,
    /// The position whose origin is element `e` (for every origin `e`).
    position_of: Vec<u32>,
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
        if cells.saturating_mul(bits as usize) > u128::BITS as usize {
            return Err(WorldError::StateTooLarge { cells, values });
        }
        let world_strides = strides(world);
        let flat = |coords: [usize; D]| (0..D).map(|k| coords[k] * world_strides[k]).sum();
        let motor_shape: [usize; D] = std::array::from_fn(|k| world[k] - shape[k] + 1);
        // Scans index positions as `u32` (below 2^31) and world elements as `u32`.
        if volume(motor_shape) > i32::MAX as usize || volume(world) > u32::MAX as usize {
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
        let span = bases[bases.len() - 1] + 1;
        let mut origins = vec![0; span.div_ceil(GROUP) * WORDS];
        let mut position_of = vec![0; span];
        for (p, &e) in bases.iter().enumerate() {
            origins[e / 64] |= 1 << (e % 64);
            position_of[e] = p as u32;
        }
        Ok(Self {
            shape,
            motor_shape,
            low: fields(0),
            high: fields(1),
            origins,
            position_of,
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
        let ScanBuffer {
            padded,
            bits,
            words,
            ..
        } = buffer;
        let (offsets, bound) = (&self.offsets, saliency.bound());
        // Group `g` reads elements `128 g ..= 128 g + 127 + o_max`: the groups
        // whose reads lie inside the values read them, the last few a padded
        // copy of the values from their first element.
        let groups = self.origins.len() / WORDS;
        let reads = GROUP + offsets[offsets.len() - 1];
        let inside = (values.len() + GROUP).saturating_sub(reads) / GROUP;
        let inside = inside.min(groups);
        padded.clear();
        padded.extend_from_slice(&values[inside * GROUP..]);
        padded.resize((groups - inside) * GROUP + reads - GROUP, 0);
        bits.resize(self.origins.len(), 0);
        let (head, tail) = bits.split_at_mut(inside * WORDS);
        let (origins, last) = self.origins.split_at(inside * WORDS);
        // Responses fit the lanes (see `Saliency`), so clamping keeps `r > bound` exact.
        match saliency.narrow_weights() {
            Some(w) => {
                let bound = <i16 as Lane>::clamp(bound);
                responses_above(values, w, offsets, origins, bound, head);
                responses_above(padded, w, offsets, last, bound, tail);
            }
            None => {
                let (w, bound) = (saliency.weights(), <i32 as Lane>::clamp(bound));
                responses_above(values, w, offsets, origins, bound, head);
                responses_above(padded, w, offsets, last, bound, tail);
            }
        }
        let salient = &bits[..];
        let position = |e: u32| self.position_of[e as usize] as usize;
        match self.row_bits {
            Some(row_bits) if salient.iter().any(|&word| word != 0) => {
                row_words(values, self.shape[D - 1], self.bits, words);
                let rows = &self.row_offsets[..];
                let narrow = |e, state: u64| visit(position(e), State(u128::from(state)));
                // In 64 bits when the whole state fits them; the usual row
                // counts (1D, and a 2D sensor of three rows) as constants.
                match (
                    rows.len(),
                    self.cell_count() as u32 * self.bits <= u64::BITS,
                ) {
                    (1, true) => join(words, (&rows[..1], row_bits), salient, narrow),
                    (3, true) => join(words, (&rows[..3], row_bits), salient, narrow),
                    (_, true) => join(words, (rows, row_bits), salient, narrow),
                    (_, false) => join(words, (rows, row_bits), salient, |e, state: u128| {
                        visit(position(e), State(state));
                    }),
                }
            }
            _ => each_set_bit(salient, |e| {
                visit(position(e), self.pack(values, e as usize));
            }),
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
        // 2^32 cells would wrap to none in a 32-bit product.
        assert!(matches!(
            Sensor::new([1 << 16, 1 << 16], [1 << 16, 1 << 16], 1),
            Err(WorldError::StateTooLarge { .. })
        ));
    }

    #[test]
    fn a_world_beyond_32_bit_element_indices_is_an_error_before_any_allocation() {
        // 2^27 sensor positions (fewer than 2^31) but 2^33 world elements.
        assert!(matches!(
            Sensor::new([1 << 27, 64], [1, 64], 1),
            Err(WorldError::TooManyPositions(_))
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
