//! Tolerant matching: which memory states a noisy reading matches.
//!
//! A reading `r` matches a memory state `s` under [`Tolerance`] `(h, d)` when
//! at most `h` of its cells differ, two cell values counting as equal when
//! they differ by at most `d`: `#{k : |r_k − s_k| > d} ≤ h`. The default
//! `(0, 0)` is equality of states.
//!
//! [`Neighbours`] finds every matching class of a memory with pigeonhole
//! multi-index hashing. The cells are split into `G ≥ h + 1` contiguous
//! groups; a reading with at most `h` differing cells agrees (within `d`) with
//! `s` on all cells of at least one group. Agreement within `d` is made an
//! exact key by *buckets*: cell value `v` is in bucket `⌊v / (d + 1)⌋`, and a
//! value within `d` of `s_k` lies in `[s_k − d, s_k + d]`, a range of `2d + 1
//! < 2(d + 1)` values, so in one of the (at most two) buckets of `s_k − d`
//! and `s_k + d`. Each class is indexed in every group under every
//! combination of its cells' possible buckets (`≤ 2^g` keys for a group of
//! `g` cells; one key when `d = 0`, where the bucket is the value); a reading
//! looks up its own buckets' key in each group, once per group, and every
//! candidate found is verified against the definition. With `d > 0` the
//! groups are kept to at most 4 cells (`G = max(h + 1, ⌈cells / 4⌉)`), so a
//! class has at most 16 keys per group. When `h` is at least the number of
//! cells, every class matches every reading. A reading equal to a memory
//! state (most readings of a rigid object) is answered from a list made once
//! per class, with one exact lookup.
//!
//! ```
//! use umwelt_explore::{Memory, Neighbours, Tolerance};
//! use umwelt_world::{Filter, Grid, Rational, Saliency, Scale, Sensor};
//! let filter = Filter::Paper1d.coefficients([3]).unwrap();
//! let saliency = Saliency::new(&filter, Rational::new(2, 5), Scale::MinMax, 10).unwrap();
//! let sensor = Sensor::new([8], [3], 10).unwrap();
//! let scene = Grid::from_values([8], vec![1, 9, 1, 5, 5, 2, 9, 1]);
//! let memory = Memory::from_scene(&sensor, &saliency, &scene).unwrap();
//! // Two classes: (1, 9, 1) and (2, 9, 1).
//! assert_eq!(memory.classes(), 2);
//! let one_cell = Tolerance { cells: 1, delta: 0 };
//! assert!(one_cell.matches(&[3, 9, 1], &[1, 9, 1]));
//! let mut index = Neighbours::new(&memory, &sensor, one_cell);
//! let reading = sensor.pack_cells(&[3, 9, 1]);
//! assert_eq!(index.matches(&memory, reading).len(), 2);
//! let within_one = Tolerance { cells: 0, delta: 1 };
//! let mut index = Neighbours::new(&memory, &sensor, within_one);
//! assert_eq!(index.matches(&memory, sensor.pack_cells(&[1, 8, 2])).len(), 2);
//! assert_eq!(index.matches(&memory, sensor.pack_cells(&[3, 8, 2])), [1]);
//! // A memory state matches itself and the states within the tolerance.
//! assert_eq!(index.matches(&memory, sensor.pack_cells(&[1, 9, 1])).len(), 2);
//! ```

use rustc_hash::FxHashMap;
use umwelt_world::{Sensor, State};

use crate::Memory;

/// The filter bit of group `g`'s `key`: the top bits of a multiplicative
/// hash of the key's halves and the group.
#[inline]
fn bucket(g: usize, key: u128, shift: u32) -> usize {
    let folded = key as u64 ^ (key >> 64) as u64 ^ (g as u64) << 59;
    (folded.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> shift) as usize
}

/// How far a reading may be from a memory state and still match it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Tolerance {
    /// `h`: most cells that may differ.
    pub cells: usize,
    /// `d`: two cell values differing by at most this count as equal.
    pub delta: u8,
}

impl Tolerance {
    /// Equality of states (the paper's matching).
    pub const EXACT: Self = Self { cells: 0, delta: 0 };

    /// Whether this is equality of states.
    pub fn is_exact(self) -> bool {
        self == Self::EXACT
    }

    /// Whether `reading` matches `state` (cell values, one per cell): at most
    /// `cells` of them differ by more than `delta`.
    pub fn matches(self, reading: &[u8], state: &[u8]) -> bool {
        let differ = reading
            .iter()
            .zip(state)
            .filter(|&(r, s)| r.abs_diff(*s) > self.delta)
            .count();
        differ <= self.cells
    }
}

/// The classes of a memory indexed by groups of cells, for tolerant lookups
/// (see the module docs); it holds the scratch space of its lookups.
#[derive(Clone, Debug)]
pub struct Neighbours {
    tolerance: Tolerance,
    /// Bits per cell in a [`State`] and the number of cells.
    bits: u32,
    cells: usize,
    /// The cells of each group, as a range, and the group's fields in a state.
    groups: Vec<std::ops::Range<usize>>,
    masks: Vec<u128>,
    /// Bit 0 of every cell's field.
    low_bits: u128,
    /// Per group: bucket key → range of `lists`.
    tables: Vec<FxHashMap<u128, (u32, u32)>>,
    /// A one-hash Bloom filter of every group's keys (at least 16 bits per
    /// key), so that most keys no class has are refused without probing.
    filter: Vec<u64>,
    /// `64 − log2(filter bits)`.
    shift: u32,
    lists: Vec<u32>,
    /// The state of each class.
    states: Vec<State>,
    /// Per class `c`: the range of `near_lists` holding the classes that
    /// `c`'s own state matches (a reading equal to a memory state, the
    /// common case, needs no group lookup).
    near: Vec<(u32, u32)>,
    near_lists: Vec<u32>,
    /// Per class: the lookup that last saw it as a candidate.
    seen: Vec<u32>,
    lookup: u32,
    found: Vec<u32>,
}

impl Neighbours {
    /// The index of `memory`'s classes under `tolerance`, for states of `sensor`.
    pub fn new<const D: usize>(
        memory: &Memory<D>,
        sensor: &Sensor<D>,
        tolerance: Tolerance,
    ) -> Self {
        let cells = sensor.cell_count();
        let bits = sensor.bits();
        let states: Vec<State> = (0..memory.classes())
            .map(|c| memory.class_state(c))
            .collect();
        let count = if tolerance.cells >= cells {
            0
        } else if tolerance.delta == 0 {
            tolerance.cells + 1
        } else {
            (tolerance.cells + 1).max(cells.div_ceil(4)).min(cells)
        };
        let groups: Vec<_> = (0..count)
            .map(|g| g * cells / count..(g + 1) * cells / count)
            .collect();
        let delta = u32::from(tolerance.delta);
        let width = delta + 1;
        let field =
            |state: State, k: usize| (state.0 >> (k as u32 * bits)) as u32 & ((1 << bits) - 1);
        let fields = |cells: std::ops::Range<usize>, one: u128| {
            cells.fold(0u128, |mask, k| mask | one << (k as u32 * bits))
        };
        let masks = groups
            .iter()
            .map(|g| fields(g.clone(), (1u128 << bits) - 1))
            .collect();
        let mut tables = Vec::with_capacity(count);
        let mut lists = Vec::new();
        for group in &groups {
            let mut keyed: Vec<(u128, u32)> = Vec::new();
            for (class, &state) in states.iter().enumerate() {
                // Every combination of each cell's (one or two) buckets.
                let mut keys = vec![0u128];
                for k in group.clone() {
                    let s = field(state, k);
                    let low = s.saturating_sub(delta) / width;
                    let high = (s + delta) / width;
                    let at = k as u32 * bits;
                    keys = keys
                        .iter()
                        .flat_map(|&key| (low..=high).map(move |b| key | u128::from(b) << at))
                        .collect();
                }
                keyed.extend(keys.into_iter().map(|key| (key, class as u32)));
            }
            keyed.sort_unstable();
            keyed.dedup();
            let mut table = FxHashMap::default();
            for chunk in keyed.chunk_by(|a, b| a.0 == b.0) {
                table.insert(chunk[0].0, (lists.len() as u32, chunk.len() as u32));
                lists.extend(chunk.iter().map(|&(_, class)| class));
            }
            tables.push(table);
        }
        let keys: usize = tables.iter().map(|t| t.len()).sum();
        let filter_bits = (16 * keys).next_power_of_two().max(64);
        let shift = 64 - filter_bits.trailing_zeros();
        let mut filter = vec![0u64; filter_bits / 64];
        for (g, table) in tables.iter().enumerate() {
            for &key in table.keys() {
                let bit = bucket(g, key, shift);
                filter[bit / 64] |= 1 << (bit % 64);
            }
        }
        let mut index = Self {
            tolerance,
            bits,
            cells,
            filter,
            shift,
            low_bits: fields(0..cells, 1),
            groups,
            masks,
            tables,
            lists,
            seen: vec![0; states.len()],
            states,
            lookup: 0,
            found: Vec::new(),
            near: Vec::new(),
            near_lists: Vec::new(),
        };
        for class in 0..index.states.len() {
            let start = index.near_lists.len() as u32;
            index.lookup_groups(index.states[class]);
            index.near_lists.extend_from_slice(&index.found);
            index.near.push((start, index.found.len() as u32));
        }
        index
    }

    /// Whether `reading` matches `state`: [`Tolerance::matches`] on packed states.
    #[inline]
    fn matches_state(&self, reading: State, state: State) -> bool {
        let differ = if self.tolerance.delta == 0 {
            // The fields where the states differ: OR each field's bits into its bit 0.
            let mut x = reading.0 ^ state.0;
            let mut shift = 1;
            while shift < self.bits {
                x |= x >> shift;
                shift *= 2;
            }
            (x & self.low_bits).count_ones() as usize
        } else {
            let mask = (1u32 << self.bits) - 1;
            (0..self.cells)
                .map(|k| k as u32 * self.bits)
                .filter(|&at| {
                    let r = (reading.0 >> at) as u32 & mask;
                    let s = (state.0 >> at) as u32 & mask;
                    r.abs_diff(s) > u32::from(self.tolerance.delta)
                })
                .count()
        };
        differ <= self.tolerance.cells
    }

    /// The key of `reading` in group `g`: its cells' buckets.
    #[inline]
    fn key(&self, g: usize, reading: State) -> u128 {
        if self.tolerance.delta == 0 {
            return reading.0 & self.masks[g];
        }
        let (width, mask) = (u32::from(self.tolerance.delta) + 1, (1u32 << self.bits) - 1);
        self.groups[g].clone().fold(0u128, |key, k| {
            let at = k as u32 * self.bits;
            key | u128::from(((reading.0 >> at) as u32 & mask) / width) << at
        })
    }

    /// The classes of `memory` (the memory this index was built from) that
    /// `reading` matches, in no particular order.
    #[inline]
    pub fn matches<const D: usize>(&mut self, memory: &Memory<D>, reading: State) -> &[u32] {
        if let Some(class) = memory.class(reading) {
            let (start, len) = self.near[class];
            return &self.near_lists[start as usize..(start + len) as usize];
        }
        self.lookup_groups(reading);
        &self.found
    }

    /// Finds into `found` the classes that `reading` matches, through the groups.
    fn lookup_groups(&mut self, reading: State) {
        self.found.clear();
        if self.groups.is_empty() {
            self.found.extend(0..self.states.len() as u32);
            return;
        }
        if self.lookup == u32::MAX {
            self.seen.fill(0);
            self.lookup = 0;
        }
        self.lookup += 1;
        for g in 0..self.groups.len() {
            let key = self.key(g, reading);
            let bit = bucket(g, key, self.shift);
            if self.filter[bit / 64] >> (bit % 64) & 1 == 0 {
                continue;
            }
            let Some(&(start, len)) = self.tables[g].get(&key) else {
                continue;
            };
            for &class in &self.lists[start as usize..(start + len) as usize] {
                if self.seen[class as usize] != self.lookup {
                    self.seen[class as usize] = self.lookup;
                    if self.matches_state(reading, self.states[class as usize]) {
                        self.found.push(class);
                    }
                }
            }
        }
    }
}
