//! Count matrices: in how many scenes each transition was valid.
//!
//! [`Counts`] is a dense `n × n` matrix of `u32` with the number of scenes it
//! covers; counts of the same memory merge by addition, exactly, in any order,
//! and `C = counts / scenes`. Dense is the right representation: the first
//! scene validates every transition, so C has no zero entry by construction,
//! and `n` is a few hundred for the paper's worlds. The clustering crate takes
//! C as a sprs matrix, built from it by the caller.
//!
//! [`Tally`] accumulates per-scene [`Validity`] bit matrices into counts with
//! bit-sliced ("vertical") counters: bit `k` of 64 counts lives in one word of
//! bit plane `k`, so adding a scene costs one word operation per plane per 64
//! transitions instead of one addition per valid transition, and only for the
//! non-zero words of the validity's non-empty rows (in sim2, about 2.9 of 6
//! words in each of about 110 of 327 rows). The counters have two levels: a
//! scene ripples through 3 low planes only, and a row's low planes are added
//! into its high ones (as many as the capacity needs, 9 for sim2's 351
//! scenes) every 7 scenes of that row and when the tally is drained; a row
//! never flushed is drained from its low planes, so the high planes' pages of
//! rows seen in fewer than 7 scenes are never touched.
//!
//! ```
//! use umwelt_explore::{Counts, Tally, Validity};
//! let mut v = Validity::new(3);
//! v.set(0, 1);
//! v.set(2, 2);
//! let mut tally = Tally::new(3, 10);
//! tally.add(&v);
//! tally.add(&v);
//! let counts = tally.drain();
//! assert_eq!(counts.scenes(), 2);
//! assert_eq!(counts.valid().get(0, 1), 2);
//! assert_eq!(counts.valid().get(1, 0), 0);
//! // Ten scenes fit in bytes.
//! assert_eq!(counts.valid().element_bytes(), 1);
//! let mut total = Counts::zeros(3, 4);
//! total.merge(&counts);
//! total.merge(&counts);
//! assert_eq!(total.probability()[[2, 2]], 1.0);
//! ```

use std::ops::Range;

use multiversion::multiversion;
use ndarray::{Array2, ArrayView2, ArrayViewMut2};
use rayon::prelude::*;

use crate::{Entry, Memory, Validity};

/// A count matrix in the smallest unsigned type that holds its capacity in
/// scenes: `u8` up to 255 scenes, `u16` up to 65 535, `u32` beyond.
#[derive(Clone, Debug)]
pub enum CountMatrix {
    /// Up to 255 scenes.
    U8(Array2<u8>),
    /// Up to 65 535 scenes.
    U16(Array2<u16>),
    /// Up to `u32::MAX` scenes.
    U32(Array2<u32>),
}

/// Applies `$body` to the array of a [`CountMatrix`], whatever its type.
macro_rules! each {
    ($matrix:expr, $a:ident => $body:expr) => {
        match $matrix {
            CountMatrix::U8($a) => $body,
            CountMatrix::U16($a) => $body,
            CountMatrix::U32($a) => $body,
        }
    };
}

/// The element types of a [`CountMatrix`].
trait Count: Copy + Send + Sync {
    /// `value`, known to fit.
    fn narrow(value: u32) -> Self;
    /// The count as `u32`.
    fn wide(self) -> u32;
}

impl Count for u8 {
    fn narrow(value: u32) -> Self {
        value as u8
    }
    fn wide(self) -> u32 {
        self.into()
    }
}
impl Count for u16 {
    fn narrow(value: u32) -> Self {
        value as u16
    }
    fn wide(self) -> u32 {
        self.into()
    }
}
impl Count for u32 {
    fn narrow(value: u32) -> Self {
        value
    }
    fn wide(self) -> u32 {
        self
    }
}

impl CountMatrix {
    /// An `n × n` zero matrix whose type holds counts up to `capacity`.
    pub fn zeros(n: usize, capacity: u32) -> Self {
        match Self::element_bytes_for(capacity) {
            1 => Self::U8(Array2::zeros((n, n))),
            2 => Self::U16(Array2::zeros((n, n))),
            _ => Self::U32(Array2::zeros((n, n))),
        }
    }

    /// Bytes per element of a matrix that holds counts up to `capacity`.
    pub fn element_bytes_for(capacity: u32) -> usize {
        if capacity <= u32::from(u8::MAX) {
            1
        } else if capacity <= u32::from(u16::MAX) {
            2
        } else {
            4
        }
    }

    /// The largest count the type holds.
    pub fn capacity(&self) -> u32 {
        match self {
            Self::U8(_) => u8::MAX.into(),
            Self::U16(_) => u16::MAX.into(),
            Self::U32(_) => u32::MAX,
        }
    }

    /// Number of rows (and columns).
    pub fn len(&self) -> usize {
        each!(self, a => a.nrows())
    }

    /// Whether the matrix is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The count at `(i, j)`.
    pub fn get(&self, i: usize, j: usize) -> u32 {
        each!(self, a => a[[i, j]].wide())
    }

    /// Bytes per element: 1, 2 or 4.
    pub fn element_bytes(&self) -> usize {
        match self {
            Self::U8(_) => 1,
            Self::U16(_) => 2,
            Self::U32(_) => 4,
        }
    }

    /// Every count, row by row, as `u32`.
    pub fn to_u32(&self) -> Array2<u32> {
        each!(self, a => a.mapv(Count::wide))
    }

    /// The same counts in a matrix whose type holds `capacity`: each count
    /// written once into a fresh matrix, in parallel (a large memory's
    /// snapshot is a copy of hundreds of megabytes).
    pub fn with_capacity(&self, capacity: u32) -> Self {
        fn copy<T: Count, S: Count>(a: &Array2<S>) -> Array2<T> {
            let a = a.as_standard_layout();
            let values = a.as_slice().expect("standard layout");
            // At least 64 Ki counts per task: small matrices stay on one thread.
            let copied = values
                .par_iter()
                .with_min_len(1 << 16)
                .map(|&c| T::narrow(c.wide()))
                .collect();
            Array2::from_shape_vec(a.dim(), copied).expect("the same shape")
        }
        match Self::element_bytes_for(capacity) {
            1 => Self::U8(each!(self, a => copy(a))),
            2 => Self::U16(each!(self, a => copy(a))),
            _ => Self::U32(each!(self, a => copy(a))),
        }
    }

    /// An `n × n` matrix of `value(i, j) ≤ capacity`, in the type for `capacity`.
    fn from_fn(n: usize, capacity: u32, value: impl Fn(usize, usize) -> u32) -> Self {
        let mut out = Self::zeros(n, capacity);
        each!(&mut out, a => a.indexed_iter_mut().for_each(|((i, j), c)| *c = Count::narrow(value(i, j))));
        out
    }

    /// Adds `other` element by element (the caller guarantees no overflow).
    fn add(&mut self, other: &CountMatrix) {
        each!(self, o => each!(other, a => add(o.view_mut(), a.view())));
    }
}

/// `target += source`, element by element.
fn add<T: Count, S: Count>(mut target: ArrayViewMut2<T>, source: ArrayView2<S>) {
    ndarray::Zip::from(&mut target)
        .and(&source)
        .for_each(|t, &s| *t = T::narrow(t.wide() + s.wide()));
}

impl PartialEq for CountMatrix {
    /// Equal counts, whatever the types that hold them.
    fn eq(&self, other: &Self) -> bool {
        self.len() == other.len() && self.to_u32() == other.to_u32()
    }
}

impl Eq for CountMatrix {}

/// Scenes in which each transition was valid, over a number of scenes.
///
/// The counts are held in the smallest type that holds the capacity given at
/// creation ([`CountMatrix`]); two `Counts` are equal when they cover the same
/// scenes with the same values, whatever their types.
///
/// A pair is counted over the scenes *explored* since both its entries were
/// acquired ([`Counts::explored`]): every scene counted, for the paper's
/// memory. With a memory that keeps learning ([`Counts::since`]), entry `i`
/// is known in `e_i` of the counted scenes (those from its acquisition on),
/// and the scenes since both of `i` and `j` are known are the smaller set:
/// `explored(i, j) = min(e_i, e_j)`. Counts of any scenes merge by adding
/// both the counts and the `e_i`. `C = counts / explored`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Counts {
    scenes: u32,
    valid: CountMatrix,
    /// `e_i`, the counted scenes in which entry `i` was known; empty when
    /// every entry was known in every scene counted.
    exposed: Vec<u32>,
}

impl Counts {
    /// No scene for an `n`-entry memory, with room for `capacity` scenes.
    pub fn zeros(n: usize, capacity: u32) -> Self {
        Self::from_matrix(0, CountMatrix::zeros(n, capacity))
    }

    /// These counts as the counts of the scenes in `ranges` of `memory`'s
    /// agent: each entry is known from the scene it was acquired in
    /// ([`Counts::explored`]; no change for the paper's memory).
    ///
    /// # Panics
    /// If the memory or the number of scenes differ.
    pub fn since<const D: usize>(mut self, ranges: &[Range<usize>], memory: &Memory<D>) -> Self {
        assert_eq!(memory.len(), self.len(), "counts of a different memory");
        let scenes: usize = ranges.iter().map(Range::len).sum();
        assert_eq!(scenes, self.scenes as usize, "counts of other scenes");
        self.exposed = if memory.is_first_scene() {
            Vec::new()
        } else {
            let known = |e: &Entry<D>, r: &Range<usize>| {
                r.end.saturating_sub(r.start.max(e.scene as usize))
            };
            let exposure = |e: &Entry<D>| ranges.iter().map(|r| known(e, r)).sum::<usize>();
            memory
                .entries()
                .iter()
                .map(|e| exposure(e) as u32)
                .collect()
        };
        self
    }

    /// `e_i`: the counted scenes in which entry `i` was known.
    #[inline]
    fn exposure(&self, i: usize) -> u32 {
        self.exposed.get(i).copied().unwrap_or(self.scenes)
    }

    /// Scenes explored for pair `(i, j)`: the counted scenes in which both
    /// entries were known (every scene counted, for the paper's memory).
    #[inline]
    pub fn explored(&self, i: usize, j: usize) -> u32 {
        self.exposure(i).min(self.exposure(j))
    }

    /// [`Counts::explored`] of every pair, in the smallest type for the scenes.
    pub fn explored_matrix(&self) -> CountMatrix {
        CountMatrix::from_fn(self.len(), self.scenes, |i, j| self.explored(i, j))
    }

    /// Whether every pair is explored over every scene counted (the paper's
    /// memory), so that `C = counts / scenes`.
    pub fn uniform(&self) -> bool {
        self.exposed.is_empty()
    }

    /// Counts over `scenes` scenes (`valid[[i, j]] ≤ scenes`), held in the
    /// smallest type for `scenes`.
    pub fn from_parts(scenes: u32, valid: Array2<u32>) -> Self {
        debug_assert!(valid.iter().all(|&c| c <= scenes));
        let valid = CountMatrix::U32(valid).with_capacity(scenes);
        Self::from_matrix(scenes, valid)
    }

    /// Counts over `scenes` scenes held in `valid` (`valid.get(i, j) ≤ scenes`;
    /// its type must hold them).
    ///
    /// # Panics
    /// If `valid`'s type cannot hold `scenes`.
    pub fn from_matrix(scenes: u32, valid: CountMatrix) -> Self {
        assert!(scenes <= valid.capacity(), "counts capacity exceeded");
        Self {
            scenes,
            valid,
            exposed: Vec::new(),
        }
    }

    /// Number of scenes counted.
    pub fn scenes(&self) -> u32 {
        self.scenes
    }

    /// `valid.get(i, j)`: scenes in which `(i, j)` was valid.
    pub fn valid(&self) -> &CountMatrix {
        &self.valid
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.valid.len()
    }

    /// Whether the memory is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Adds one scene's validity (the plain form of [`Tally::add`]).
    ///
    /// # Panics
    /// If the counts' type cannot hold one more scene.
    pub fn add(&mut self, validity: &Validity) {
        self.reserve(1);
        each!(&mut self.valid, a => {
            for (i, mut row) in a.rows_mut().into_iter().enumerate() {
                for (j, count) in row.iter_mut().enumerate() {
                    *count = Count::narrow(count.wide() + u32::from(validity.get(i, j)));
                }
            }
        });
        self.scenes += 1;
    }

    /// Adds counts of the same memory over other scenes.
    ///
    /// # Panics
    /// If the memories differ or the counts' type cannot hold the sum.
    pub fn merge(&mut self, other: &Counts) {
        assert_eq!(self.len(), other.len(), "counts of different memories");
        if !(self.uniform() && other.uniform()) {
            self.exposed = (0..self.len())
                .map(|i| self.exposure(i) + other.exposure(i))
                .collect();
        }
        self.reserve(other.scenes);
        self.valid.add(&other.valid);
        self.scenes += other.scenes;
    }

    /// A copy in the smallest type for the scenes it covers (a snapshot).
    pub fn compact(&self) -> Counts {
        Self {
            scenes: self.scenes,
            valid: self.valid.with_capacity(self.scenes),
            exposed: self.exposed.clone(),
        }
    }

    /// Checks that `more` scenes still fit the counts' type.
    fn reserve(&self, more: u32) {
        assert!(
            self.scenes
                .checked_add(more)
                .is_some_and(|s| s <= self.valid.capacity()),
            "counts capacity exceeded"
        );
    }

    /// `C = counts / explored` (`counts / scenes` for the paper's memory;
    /// zero for a pair not explored yet).
    pub fn probability(&self) -> Array2<f64> {
        if self.uniform() {
            let scenes = f64::from(self.scenes.max(1));
            return each!(&self.valid, a => a.mapv(|c| f64::from(c.wide()) / scenes));
        }
        let mut c = Array2::zeros((self.len(), self.len()));
        for (i, mut row) in c.rows_mut().into_iter().enumerate() {
            self.probability_row(i, row.as_slice_mut().expect("standard layout"));
        }
        c
    }

    /// `C[i][j]` for each `j` of `columns`, in order, folded into `init` by
    /// `f(acc, j, C[i][j])`: the values of [`Counts::probability_row`] at
    /// those columns, bit for bit, without the rest of the row, and without
    /// a row of them written (a sum over a group's columns adds each value
    /// as it is read).
    pub fn fold_probability_columns<A>(
        &self,
        i: usize,
        columns: &[usize],
        init: A,
        mut f: impl FnMut(A, usize, f64) -> A,
    ) -> A {
        if !self.uniform() {
            return columns.iter().fold(init, |acc, &j| {
                let c = f64::from(self.valid.get(i, j)) / f64::from(self.explored(i, j).max(1));
                f(acc, j, c)
            });
        }
        let scenes = f64::from(self.scenes.max(1));
        if columns.len() > self.scenes as usize {
            // As `probability_row`: a table of the quotients, the same bits.
            let quotients = self.quotients();
            each!(&self.valid, a => {
                let row = a.row(i);
                columns
                    .iter()
                    .fold(init, |acc, &j| f(acc, j, quotients[row[j].wide() as usize]))
            })
        } else {
            each!(&self.valid, a => {
                let row = a.row(i);
                columns
                    .iter()
                    .fold(init, |acc, &j| f(acc, j, f64::from(row[j].wide()) / scenes))
            })
        }
    }

    /// The values C takes for the paper's memory ([`Counts::uniform`]):
    /// `c / scenes` for each count `c` in `0..=scenes`, the division
    /// [`Counts::probability`] makes, so a count's quotient read from the
    /// table has the same bits.
    pub fn quotients(&self) -> Vec<f64> {
        let scenes = f64::from(self.scenes.max(1));
        (0..=self.scenes).map(|c| f64::from(c) / scenes).collect()
    }

    /// Row `i` of C into `out` (length `n`): the same values as
    /// [`Counts::probability`], without the `n × n` matrix.
    ///
    /// For the paper's memory, a row longer than the scene count reads each quotient `c / scenes`
    /// from a table of the `scenes + 1` possible ones (the same bits, one
    /// division per count value instead of one per entry).
    pub fn probability_row(&self, i: usize, out: &mut [f64]) {
        if !self.uniform() {
            // `explored(i, j) = min(e_i, e_j)`, read along the row of `e`.
            let e_i = self.exposed[i];
            each!(&self.valid, a => {
                let row = a.row(i);
                let row = row.as_slice().expect("count matrices are in standard layout");
                for ((o, &c), &e_j) in out.iter_mut().zip(row).zip(&self.exposed) {
                    *o = f64::from(c.wide()) / f64::from(e_i.min(e_j).max(1));
                }
            });
            return;
        }
        let scenes = f64::from(self.scenes.max(1));
        if self.len() > self.scenes as usize {
            let quotients = self.quotients();
            each!(&self.valid, a => {
                for (o, &c) in out.iter_mut().zip(a.row(i)) {
                    *o = quotients[c.wide() as usize];
                }
            });
        } else {
            each!(&self.valid, a => {
                for (o, &c) in out.iter_mut().zip(a.row(i)) {
                    *o = f64::from(c.wide()) / scenes;
                }
            });
        }
    }
}

/// Bit-sliced counters for up to `2^planes − 1` scenes of an `n`-entry memory,
/// in two levels: each scene is added into 3 low planes, and a row's low
/// counters are added into its `planes` high ones every 7 scenes of that row,
/// and when the tally is drained: `n²·(planes + 3)/8` bytes.
#[derive(Clone, Debug)]
pub struct Tally {
    n: usize,
    words: usize,
    /// High planes: enough for the capacity.
    planes: usize,
    scenes: u32,
    /// `[row][word][plane]`: the [`LOW`] low planes of each word of counters.
    low: Vec<[u64; LOW]>,
    /// `[row][word][plane]`: the `planes` high planes of each word of counters.
    high: Vec<u64>,
    /// Per row, the scenes since the tally was last drained in which it held
    /// a valid transition: its low planes hold the last `seen % FLUSH`, and
    /// a row not seen holds no count at all.
    seen: Vec<u32>,
}

/// Low planes of a [`Tally`]: a scene ripples through these only, and every
/// [`FLUSH`] scenes of a row they are added into its high planes (a sim2
/// row's non-zero word thus costs 3 planes per scene and a 3-plane addition
/// into 9 every 7 scenes, rather than up to 9 planes per scene).
const LOW: usize = 3;

/// The scenes of a row between two flushes of its low planes: as many as
/// they hold.
const FLUSH: u32 = (1 << LOW) - 1;

impl Tally {
    /// Bits a tally holds per memory pair for at most `capacity` scenes: its
    /// high planes and its three low ones.
    ///
    /// ```
    /// use umwelt_explore::Tally;
    /// assert_eq!(Tally::bits_per_pair(351), 9 + 3);
    /// ```
    pub fn bits_per_pair(capacity: u32) -> u32 {
        (planes_for(capacity) + LOW) as u32
    }

    /// Counters for an `n`-entry memory and at most `capacity` scenes.
    pub fn new(n: usize, capacity: u32) -> Self {
        let words = n.div_ceil(64);
        let planes = planes_for(capacity);
        Self {
            n,
            words,
            planes,
            scenes: 0,
            low: vec![[0; LOW]; n * words],
            high: vec![0; n * words * planes],
            seen: vec![0; n],
        }
    }

    /// Empties the tally and gives it room for `capacity` scenes, in the
    /// memory it already holds where that suffices: a tally made for the
    /// largest capacity first and drained ([`Tally::drain_into`]) is reused
    /// for each later one without touching a page it has not used, so it
    /// costs no fresh pages (and their faults); one that is not drained has
    /// only the rows it saw cleared.
    pub fn reset(&mut self, capacity: u32) {
        let (words, stride) = (self.words, self.words * self.planes);
        for (i, seen) in self.seen.iter_mut().enumerate() {
            if std::mem::take(seen) > 0 {
                self.low[i * words..][..words].fill([0; LOW]);
                self.high[i * stride..][..stride].fill(0);
            }
        }
        self.scenes = 0;
        // Counters that are all zero read as zero in any number of planes.
        self.planes = planes_for(capacity);
        let len = self.n * self.words * self.planes;
        if self.high.len() < len {
            self.high.resize(len, 0);
        }
    }

    /// Number of scenes added.
    pub fn scenes(&self) -> u32 {
        self.scenes
    }

    /// Adds one scene: every valid transition's counter goes up by one.
    ///
    /// Only the validity's non-empty rows are visited, and only their non-zero
    /// words; each of those is added through the 3 low planes, without a
    /// branch per plane. A row in its 7th scene since its last flush then has
    /// its low planes added into its high ones, while it is in cache.
    ///
    /// # Panics
    /// If more scenes are added than the capacity given to [`Tally::new`].
    pub fn add(&mut self, validity: &Validity) {
        assert!(
            u64::from(self.scenes) < (1u64 << self.planes) - 1,
            "tally capacity exceeded"
        );
        debug_assert_eq!(validity.len(), self.n);
        let (words, planes) = (self.words, self.planes);
        let stride = words * planes;
        self.scenes += 1;
        let reached = planes_for(self.scenes);
        for &i in validity.nonempty_rows() {
            let i = i as usize;
            let low = &mut self.low[i * words..][..words];
            for (&valid, planes) in validity.listed_row(i).iter().zip(low.iter_mut()) {
                if valid == 0 {
                    continue;
                }
                let mut carry = valid;
                for plane in planes {
                    let next = *plane & carry;
                    *plane ^= carry;
                    carry = next;
                }
            }
            let seen = &mut self.seen[i];
            *seen += 1;
            if seen.is_multiple_of(FLUSH) {
                let high = &mut self.high[i * stride..][..stride];
                flush_row(low, high, planes, reached);
            }
        }
    }

    /// The counts accumulated so far, in the smallest type for the tally's
    /// capacity; the tally is left empty ([`Tally::drain_into`]).
    pub fn drain(&mut self) -> Counts {
        let mut counts = Counts::zeros(self.n, self.capacity());
        self.drain_into(&mut counts);
        counts
    }

    /// The most scenes the tally holds.
    pub fn capacity(&self) -> u32 {
        ((1u64 << self.planes) - 1).min(u64::from(u32::MAX)) as u32
    }

    /// Adds the counts accumulated so far into `counts` (of the same memory,
    /// every entry known in every scene: [`Counts::since`] applies after) and
    /// empties the tally, without an `n × n` matrix of its own: only the rows
    /// seen since the last drain are read (flushed, then drained, their
    /// words that held a count cleared), so the pages of the others are not
    /// touched. Rows are spread over rayon's threads when the memory is large.
    ///
    /// # Panics
    /// If the memories differ, `counts` are not [`Counts::uniform`], or
    /// `counts`' type cannot hold the sum.
    pub fn drain_into(&mut self, counts: &mut Counts) {
        assert_eq!(counts.len(), self.n, "counts of different memories");
        assert!(counts.uniform(), "a tally adds into uniform counts");
        counts.reserve(self.scenes);
        if self.n > 0 {
            let (n, words, planes) = (self.n, self.words, self.planes);
            let reached = planes_for(self.scenes);
            let high = &mut self.high[..n * words * planes];
            // At least 64 Ki pairs per task: small memories stay on one thread.
            let min_rows = (1 << 16) / n + 1;
            each!(&mut counts.valid, a => {
                let rows = a.as_slice_mut().expect("standard layout");
                rows.par_chunks_mut(n)
                    .zip(self.low.par_chunks_mut(words))
                    .zip(high.par_chunks_mut(words * planes))
                    .zip(self.seen.par_iter_mut())
                    .with_min_len(min_rows)
                    .for_each(|(((row, low), high), seen)| {
                        let seen = std::mem::take(seen);
                        if seen == 0 {
                            return;
                        }
                        if seen < FLUSH {
                            // Never flushed: the counts are the low planes'.
                            let low = low.as_flattened_mut();
                            return drain_row::<_, u16>(row, low, LOW, LOW.min(reached));
                        }
                        if !seen.is_multiple_of(FLUSH) {
                            flush_row(low, high, planes, reached);
                        }
                        if reached <= 16 {
                            drain_row::<_, u16>(row, high, planes, reached);
                        } else {
                            drain_row::<_, u32>(row, high, planes, reached);
                        }
                    });
            });
        }
        counts.scenes += std::mem::take(&mut self.scenes);
    }
}

/// Bit planes for counters up to `capacity`: `⌈log₂(capacity + 1)⌉`, at least one.
fn planes_for(capacity: u32) -> usize {
    (u32::BITS - capacity.leading_zeros()).max(1) as usize
}

/// Adds the low counters of one row of a [`Tally`] into its high ones
/// (`[word][plane]`) and clears them: a bit-sliced addition of the [`LOW`]
/// low planes into the first `reached` high planes (those the counts so far
/// can reach: no carry leaves the last), skipping words whose low planes are
/// all zero.
fn flush_row(low: &mut [[u64; LOW]], high: &mut [u64], planes: usize, reached: usize) {
    for (low, high) in low.iter_mut().zip(high.chunks_exact_mut(planes)) {
        if *low == [0; LOW] {
            continue;
        }
        let (added, rippled) = high[..reached].split_at_mut(LOW.min(reached));
        let mut carry = 0;
        for (h, &l) in added.iter_mut().zip(&*low) {
            let sum = *h ^ l;
            let next = (*h & l) | (sum & carry);
            *h = sum ^ carry;
            carry = next;
        }
        for h in rippled {
            let next = *h & carry;
            *h ^= carry;
            carry = next;
        }
        *low = [0; LOW];
    }
}

/// The lanes in which [`drain_row`] sums a word's planes: `u16` for counts
/// of up to 16 planes (twice the lanes of a vector of `u32`), `u32` beyond.
trait Lane:
    Count + Default + Eq + std::ops::BitAnd<Output = Self> + std::ops::AddAssign + 'static
{
    /// `BITS[b]`: bit `b` alone.
    const BITS: &'static [Self];
    /// Bits `w·p .. w·(p + 1)` of `plane`, `w` the lane's width.
    fn piece(plane: u64, p: usize) -> Self;
    /// `2^k` if `bit`, else zero.
    fn weight(bit: bool, k: usize) -> Self;
}

/// Bit `b` alone, for each bit `b` of a `$t`.
macro_rules! bits {
    ($t:ty) => {{
        let mut bits = [0; <$t>::BITS as usize];
        let mut b = 0;
        while b < bits.len() {
            bits[b] = 1 << b;
            b += 1;
        }
        bits
    }};
}

impl Lane for u16 {
    const BITS: &'static [u16] = &bits!(u16);
    fn piece(plane: u64, p: usize) -> Self {
        (plane >> (16 * p)) as u16
    }
    fn weight(bit: bool, k: usize) -> Self {
        u16::from(bit) << k
    }
}
impl Lane for u32 {
    const BITS: &'static [u32] = &bits!(u32);
    fn piece(plane: u64, p: usize) -> Self {
        (plane >> (32 * p)) as u32
    }
    fn weight(bit: bool, k: usize) -> Self {
        u32::from(bit) << k
    }
}

/// Adds one row of a [`Tally`]'s counters (`[word][plane]`, `planes` planes
/// per word: its high planes, or its low ones if it was never flushed) into
/// `row` and clears them: for each word of 64 counters, the first `reached`
/// planes (the others are zero) are summed lane by lane in lanes of `S`
/// (`bit b of plane k` is worth `2^k` to counter `b`), each piece of a plane
/// as wide as a lane tested against [`Lane::BITS`] in a loop the compiler
/// vectorises across lanes. Words whose planes are all zero are skipped,
/// neither read further nor written, and so are planes that are zero (which
/// also keeps the compiler from vectorising across planes instead: `u16`
/// lanes took 2.8× the instructions of `u32` ones that way).
///
/// Compiled for several instruction sets, the best one the CPU has chosen at
/// run time.
#[multiversion(targets = "simd")]
fn drain_row<T: Count, S: Lane>(
    row: &mut [T],
    counters: &mut [u64],
    planes: usize,
    reached: usize,
) {
    for (chunk, planes) in row.chunks_mut(64).zip(counters.chunks_exact_mut(planes)) {
        let planes = &mut planes[..reached];
        if planes.iter().all(|&plane| plane == 0) {
            continue;
        }
        let mut sums = [S::default(); 64];
        for (k, &plane) in planes.iter().enumerate() {
            if plane == 0 {
                continue;
            }
            for (p, sums) in sums.chunks_exact_mut(S::BITS.len()).enumerate() {
                let bits = S::piece(plane, p);
                for (sum, &bit) in sums.iter_mut().zip(S::BITS) {
                    *sum += S::weight(bits & bit != S::default(), k);
                }
            }
        }
        planes.fill(0);
        // Bits past the memory's last entry are never set: the last chunk may be short.
        for (count, &sum) in chunk.iter_mut().zip(&sums) {
            *count = T::narrow(count.wide() + sum.wide());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tally_counts_like_plain_addition() {
        let n = 130;
        let mut tally = Tally::new(n, 300);
        let mut plain = Counts::zeros(n, 300);
        let mut v = Validity::new(n);
        for scene in 0..300u64 {
            v.clear();
            for i in 0..n {
                for j in 0..n {
                    let h = umwelt_world::mix(scene * 1_000_003 + (i * n + j) as u64);
                    if h.is_multiple_of(1 + (i as u64 % 7)) {
                        v.set(i, j);
                    }
                }
            }
            tally.add(&v);
            plain.add(&v);
        }
        assert_eq!(tally.drain(), plain);
        assert!(plain.valid().to_u32().iter().any(|&c| c == 300));
    }

    #[test]
    fn a_drained_or_reset_tally_counts_like_a_new_one() {
        let n = 70;
        let scene = |seed: u64| {
            let mut v = Validity::new(n);
            for i in 0..n {
                for j in 0..n {
                    if umwelt_world::mix(seed * 7_919 + (i * n + j) as u64).is_multiple_of(3) {
                        v.set(i, j);
                    }
                }
            }
            v
        };
        let fill = |tally: &mut Tally, scenes: Range<u64>| {
            scenes.for_each(|s| tally.add(&scene(s)));
        };
        // Filled to a large capacity, then drained or left full, and reset
        // to smaller and larger capacities.
        let mut reused = Tally::new(n, 300);
        fill(&mut reused, 0..200);
        for (capacity, scenes, drained) in [(4u32, 4, true), (1, 1, false), (300, 250, true)] {
            if drained {
                let mut into = Counts::zeros(n, 300);
                reused.drain_into(&mut into);
                assert_eq!(reused.scenes(), 0);
            }
            reused.reset(capacity);
            let mut fresh = Tally::new(n, capacity);
            fill(&mut reused, 1_000..1_000 + scenes);
            fill(&mut fresh, 1_000..1_000 + scenes);
            assert_eq!(reused.capacity(), fresh.capacity());
            assert_eq!(reused.drain(), fresh.drain());
            fill(&mut reused, 0..scenes);
        }
    }

    #[test]
    fn rows_of_c_are_the_rows_of_the_dense_c_bit_for_bit() {
        // Both ways of reading a row: divided (n ≤ scenes) and looked up (n > scenes).
        for (n, scenes) in [(5, 7u32), (40, 7), (3, 300), (300, 299)] {
            let valid = Array2::from_shape_fn((n, n), |(i, j)| {
                (umwelt_world::mix((i * n + j) as u64) % u64::from(scenes + 1)) as u32
            });
            let counts = Counts::from_parts(scenes, valid);
            let c = counts.probability();
            let mut row = vec![0.0; n];
            for i in 0..n {
                counts.probability_row(i, &mut row);
                let same = row
                    .iter()
                    .zip(c.row(i))
                    .all(|(a, b)| a.to_bits() == b.to_bits());
                assert!(same, "n = {n}, scenes = {scenes}, row {i}");
                let columns: Vec<usize> = (0..n).rev().step_by(2).collect();
                let some =
                    counts.fold_probability_columns(i, &columns, vec![], |mut some, _, c| {
                        some.push(c);
                        some
                    });
                let same = columns
                    .iter()
                    .zip(&some)
                    .all(|(&j, v)| v.to_bits() == row[j].to_bits());
                assert!(same, "n = {n}, scenes = {scenes}, columns of row {i}");
            }
        }
    }

    #[test]
    fn entries_of_c_of_a_learning_memory_are_its_dense_c_bit_for_bit() {
        // Entries known over different scenes: C = counts / min(e_i, e_j).
        let n = 40;
        let valid = Array2::from_shape_fn((n, n), |(i, j)| {
            (umwelt_world::mix((i * n + j) as u64) % 8) as u32
        });
        let counts = Counts {
            exposed: (0..n as u32).map(|i| 7 + i % 5).collect(),
            ..Counts::from_parts(11, valid)
        };
        assert!(!counts.uniform());
        let c = counts.probability();
        let columns: Vec<usize> = (0..n).rev().collect();
        for i in 0..n {
            let row = counts.fold_probability_columns(i, &columns, vec![], |mut row, _, c| {
                row.push(c);
                row
            });
            for (&j, v) in columns.iter().zip(&row) {
                assert_eq!(v.to_bits(), c[[i, j]].to_bits(), "({i}, {j})");
            }
        }
        assert!(c.iter().any(|&v| v > 0.5) && c.iter().any(|&v| v > 0.0 && v < 0.2));
    }

    #[test]
    fn a_copy_in_another_type_holds_the_same_counts() {
        // Wide to narrow and back, and a matrix not in standard layout.
        let n = 300;
        let valid = Array2::from_shape_fn((n, n), |(i, j)| {
            (umwelt_world::mix((i * n + j) as u64) % 200) as u32
        });
        let wide = CountMatrix::U32(valid.clone());
        for capacity in [200, 1_000, 100_000] {
            let copy = wide.with_capacity(capacity);
            assert_eq!(
                copy.element_bytes(),
                CountMatrix::element_bytes_for(capacity)
            );
            assert_eq!(copy.to_u32(), valid);
            assert_eq!(copy.with_capacity(u32::MAX).to_u32(), valid);
        }
        let transposed = CountMatrix::U32(valid.t().to_owned());
        assert_eq!(transposed.with_capacity(255).to_u32(), valid.t());
    }

    #[test]
    fn counts_take_the_smallest_type_that_holds_their_scenes() {
        for (capacity, bytes) in [
            (0, 1),
            (255, 1),
            (256, 2),
            (65_535, 2),
            (65_536, 4),
            (u32::MAX, 4),
        ] {
            assert_eq!(
                CountMatrix::zeros(2, capacity).element_bytes(),
                bytes,
                "{capacity}"
            );
        }
        let mut v = Validity::new(2);
        v.set(1, 0);
        let mut wide = Counts::zeros(2, 70_000);
        for _ in 0..300 {
            wide.add(&v);
        }
        let compact = wide.compact();
        assert_eq!(compact.valid().element_bytes(), 2);
        assert_eq!(compact, wide);
        assert_eq!(compact.valid().get(1, 0), 300);
    }

    #[test]
    #[should_panic(expected = "counts capacity exceeded")]
    fn counts_refuse_more_scenes_than_their_type_holds() {
        let mut counts = Counts::zeros(1, 255);
        let v = Validity::new(1);
        for _ in 0..256 {
            counts.add(&v);
        }
    }

    #[test]
    #[should_panic(expected = "capacity")]
    fn tally_refuses_more_scenes_than_its_capacity() {
        let mut tally = Tally::new(2, 3);
        let v = Validity::new(2);
        for _ in 0..4 {
            tally.add(&v);
        }
    }
}
