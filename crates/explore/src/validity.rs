//! Per-scene validity of every memory transition, in two implementations that
//! give identical results.
//!
//! Transition `(i, j)` is valid in a scene iff there is a position `p` with
//! `S(p) = s_i` such that `p + Δm_ij` is a sensor position with `S(p + Δm_ij) = s_j`.
//!
//! - [`literal`] is the paper's active checking: at every position whose state
//!   equals some `s_i`, perform every `Δm_ij` and compare what is sensed with `s_j`.
//! - [`Matcher`] is the fast form: `(i, j)` is valid iff the offset sets
//!   `{p − m_i : S(p) = s_i}` and `{q − m_j : S(q) = s_j}` intersect. Each offset
//!   shared by several entries is a *clique* of valid transitions (a rigid object
//!   moved by `d` puts all its entries on offset `d`). Since saliency depends on
//!   the state alone, only salient positions can match a memory state, so the
//!   fast form looks up salient positions only.
//!
//! ```
//! use umwelt_explore::{Matcher, Memory, Validity, literal};
//! use umwelt_world::{Filter, Grid, Rational, Saliency, Scale, Sensor};
//! let filter = Filter::Paper1d.coefficients([3]).unwrap();
//! let saliency = Saliency::new(&filter, Rational::new(2, 5), Scale::MinMax, 10).unwrap();
//! let sensor = Sensor::new([10], [3], 10).unwrap();
//! let first = Grid::from_values([10], vec![1, 9, 1, 1, 1, 1, 8, 1, 1, 1]);
//! let memory = Memory::from_scene(&sensor, &saliency, &first).unwrap();
//! // The pattern moved right by 2: both entries are still 5 apart, on offset 2.
//! let moved = Grid::from_values([10], vec![1, 1, 1, 9, 1, 1, 1, 1, 8, 1]);
//! let mut fast = Validity::new(memory.len());
//! Matcher::new(&memory, &sensor).validity(&memory, &sensor, &saliency, &moved, &mut fast);
//! assert_eq!(fast, literal(&memory, &sensor, &moved));
//! assert!(fast.get(0, 1) && fast.get(1, 0));
//! // Both rows hold a valid transition; clearing touches only listed rows.
//! assert_eq!(fast.nonempty_rows().len(), 2);
//! fast.clear();
//! assert_eq!(fast, Validity::new(memory.len()));
//! ```

use umwelt_world::{Grid, Saliency, ScanBuffer, Sensor, State, strides, volume};

use crate::Memory;

/// The positions of the set bits of `word`, ascending (bit 0 is the least
/// significant).
///
/// ```
/// assert!(umwelt_explore::ones(0b1010_0001).eq([0, 5, 7]));
/// ```
pub fn ones(word: u64) -> impl Iterator<Item = usize> {
    let mut rest = word;
    std::iter::from_fn(move || {
        (rest != 0).then(|| {
            let bit = rest.trailing_zeros() as usize;
            rest &= rest - 1;
            bit
        })
    })
}

/// An `n × n` bit matrix: `get(i, j)` says whether transition `(i, j)` is valid.
///
/// It keeps the list of its non-empty rows, so that clearing it and adding it
/// to a [`Tally`](crate::Tally) cost in proportion to the rows in use (a sim2
/// scene validates the transitions of about 90 of 327 entries).
#[derive(Clone, Debug)]
pub struct Validity {
    n: usize,
    words: usize,
    bits: Vec<u64>,
    /// The non-empty rows, each once, in the order they were first set.
    rows: Vec<u32>,
    /// Bit `i` says whether row `i` is in `rows`.
    listed: Vec<u64>,
}

impl PartialEq for Validity {
    fn eq(&self, other: &Self) -> bool {
        self.n == other.n && self.bits == other.bits
    }
}

impl Eq for Validity {}

impl Validity {
    /// All transitions of an `n`-entry memory, none valid.
    pub fn new(n: usize) -> Self {
        let words = n.div_ceil(64);
        Self {
            n,
            words,
            bits: vec![0; n * words],
            rows: Vec::new(),
            listed: vec![0; words],
        }
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether the memory is empty.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// 64-bit words per row.
    pub fn words(&self) -> usize {
        self.words
    }

    /// Marks every transition invalid.
    pub fn clear(&mut self) {
        for &i in &self.rows {
            let i = i as usize;
            self.bits[i * self.words..(i + 1) * self.words].fill(0);
        }
        self.rows.clear();
        self.listed.fill(0);
    }

    /// Whether `(i, j)` is valid.
    pub fn get(&self, i: usize, j: usize) -> bool {
        self.bits[i * self.words + j / 64] >> (j % 64) & 1 == 1
    }

    /// Marks `(i, j)` valid.
    pub fn set(&mut self, i: usize, j: usize) {
        self.touch(i);
        self.bits[i * self.words + j / 64] |= 1 << (j % 64);
    }

    /// Marks valid `(i, j)` for every bit `j` of `bits` (a row's words, not all zero).
    #[inline]
    fn set_row(&mut self, i: usize, bits: &[u64]) {
        debug_assert!(bits.iter().any(|&b| b != 0));
        self.touch(i);
        for (word, &b) in self.row_mut(i).iter_mut().zip(bits) {
            *word |= b;
        }
    }

    /// Row `i` as bits, entry `j` at bit `j % 64` of word `j / 64`.
    pub fn row(&self, i: usize) -> &[u64] {
        &self.bits[i * self.words..(i + 1) * self.words]
    }

    /// The rows with at least one valid transition, each once, in no
    /// particular order.
    pub fn nonempty_rows(&self) -> &[u32] {
        &self.rows
    }

    /// The rows with at least one valid transition, in ascending order.
    pub fn nonempty_rows_ascending(&self) -> impl Iterator<Item = usize> + '_ {
        self.listed
            .iter()
            .enumerate()
            .flat_map(|(k, &word)| ones(word).map(move |b| 64 * k + b))
    }

    #[inline]
    fn row_mut(&mut self, i: usize) -> &mut [u64] {
        &mut self.bits[i * self.words..(i + 1) * self.words]
    }

    /// Lists row `i` among the non-empty rows (before a bit of it is set).
    #[inline]
    fn touch(&mut self, i: usize) {
        let (word, bit) = (i / 64, 1 << (i % 64));
        if self.listed[word] & bit == 0 {
            self.listed[word] |= bit;
            self.rows.push(i as u32);
        }
    }

    /// Number of valid transitions.
    pub fn count(&self) -> usize {
        self.rows
            .iter()
            .flat_map(|&i| self.row(i as usize))
            .map(|w| w.count_ones() as usize)
            .sum()
    }
}

/// The paper's active checking, literally: for every position `p` and every
/// entry `i` with `S(p) = s_i`, perform every `Δm_ij` and compare with `s_j`.
pub fn literal<const D: usize>(
    memory: &Memory<D>,
    sensor: &Sensor<D>,
    scene: &Grid<D>,
) -> Validity {
    let entries = memory.entries();
    let mut validity = Validity::new(entries.len());
    for p in 0..sensor.len() {
        let sensed = sensor.state(scene, p);
        let m = sensor.motor(p);
        for (i, entry) in entries.iter().enumerate() {
            if entry.state != sensed {
                continue;
            }
            for (j, target) in entries.iter().enumerate() {
                let dm = memory.transition(i, j);
                let q = std::array::from_fn(|k| m[k] + dm[k]);
                if sensor
                    .index(q)
                    .is_some_and(|q| sensor.state(scene, q) == target.state)
                {
                    validity.set(i, j);
                }
            }
        }
    }
    validity
}

/// The fast validity of one scene: offset cliques, with reusable scratch space.
///
/// Offsets `p − m_i` are keyed in a dense table over every possible offset
/// (`Π (2 P_k − 1)` slots for `P_k` positions per axis: 9 025 slots, 72 KB, for
/// the paper's 2D world), stamped per scene so that it is never cleared.
#[derive(Clone, Debug)]
pub struct Matcher {
    /// Flat offset key of each sensor position.
    position_keys: Vec<usize>,
    /// Flat offset key of each entry's motor configuration.
    entry_keys: Vec<usize>,
    /// Added to `position_key − entry_key` to make it non-negative.
    shift: usize,
    /// Per offset: the scene stamp (high 32 bits) and the clique id (low 32 bits).
    slots: Vec<u64>,
    stamp: u64,
    cliques: Vec<Vec<u32>>,
    used: usize,
    members: Vec<u64>,
    scan: ScanBuffer,
    /// The salient positions of the scene last sensed, with their states.
    sensed: Vec<(u32, State)>,
}

impl Matcher {
    /// Scratch space for `memory` under `sensor`.
    pub fn new<const D: usize>(memory: &Memory<D>, sensor: &Sensor<D>) -> Self {
        let span = sensor.motor_shape().map(|p| 2 * p - 1);
        let key_strides = strides(span);
        let key = |m: [i32; D]| -> usize { (0..D).map(|k| m[k] as usize * key_strides[k]).sum() };
        let shift = key(sensor.motor_shape().map(|p| p as i32 - 1));
        Self {
            position_keys: (0..sensor.len()).map(|p| key(sensor.motor(p))).collect(),
            entry_keys: memory.entries().iter().map(|e| key(e.motor)).collect(),
            shift,
            slots: vec![0; volume(span)],
            stamp: 0,
            cliques: Vec::new(),
            used: 0,
            members: vec![0; memory.len().div_ceil(64)],
            scan: ScanBuffer::default(),
            sensed: Vec::new(),
        }
    }

    /// Writes the validity of every transition in `scene` into `out`:
    /// [`Matcher::sense`] then [`Matcher::check`].
    pub fn validity<const D: usize>(
        &mut self,
        memory: &Memory<D>,
        sensor: &Sensor<D>,
        saliency: &Saliency,
        scene: &Grid<D>,
        out: &mut Validity,
    ) {
        self.sense(sensor, saliency, scene);
        self.check(memory, out);
    }

    /// Reads `scene` with the sensor: the position and state of every salient
    /// position, kept for [`Matcher::check`].
    pub fn sense<const D: usize>(
        &mut self,
        sensor: &Sensor<D>,
        saliency: &Saliency,
        scene: &Grid<D>,
    ) {
        let sensed = &mut self.sensed;
        sensed.clear();
        sensor.scan(scene, saliency, &mut self.scan, |p, state| {
            sensed.push((p as u32, state));
        });
    }

    /// Writes into `out` the validity of every transition in the scene last
    /// read by [`Matcher::sense`].
    pub fn check<const D: usize>(&mut self, memory: &Memory<D>, out: &mut Validity) {
        if self.stamp == u64::from(u32::MAX) {
            self.slots.fill(0);
            self.stamp = 0;
        }
        self.stamp += 1;
        self.used = 0;
        let Self {
            position_keys,
            entry_keys,
            shift,
            slots,
            stamp,
            cliques,
            used,
            sensed,
            ..
        } = self;
        for &(p, state) in sensed.iter() {
            let Some(members) = memory.members(state) else {
                continue;
            };
            for &i in members {
                let slot = &mut slots[position_keys[p as usize] + *shift - entry_keys[i as usize]];
                let clique = if *slot >> 32 == *stamp {
                    *slot as u32 as usize
                } else {
                    *slot = *stamp << 32 | *used as u64;
                    if *used == cliques.len() {
                        cliques.push(Vec::new());
                    }
                    cliques[*used].clear();
                    *used += 1;
                    *used - 1
                };
                cliques[clique].push(i);
            }
        }
        out.clear();
        for clique in &self.cliques[..self.used] {
            self.members.fill(0);
            for &i in clique {
                self.members[i as usize / 64] |= 1 << (i % 64);
            }
            for &i in clique {
                out.set_row(i as usize, &self.members);
            }
        }
    }
}
