//! A left-to-right `f64` sum of values drawn from a small table, bit for bit
//! what the plain loop `s = s + table[c]` gives, in integers where it can.
//!
//! The block means of C are each one sequential sum (so that their bits do
//! not depend on threads), and a sequential `f64` sum runs at the latency of
//! an addition, one value every few cycles: 144 M of them for a 300² world's
//! background. But while a sum of non-negative values stays in one binade
//! `[2^e, 2^(e+1))`, every sum it takes is a multiple of that binade's unit
//! `u = 2^(e−52)`, and adding `q` rounds `q / u` to an integer: `s + q` is
//! `s + w(q)·u`, where `w(q)` is `q / u` rounded to the nearest integer, the
//! same for every `s` of the binade, unless `q / u` lies halfway between two
//! integers (a tie, broken towards the even sum: it depends on `s`). So
//! [`SequentialSum`] keeps the sum as an integer count of units, adds a
//! chunk's `w` in one integer sum (in any order: integers add exactly), and
//! takes the chunk one value at a time, as `f64`, when the chunk could leave
//! the binade or holds a tie (and while the sum is still small beside its
//! chunks, whose binades would not last). The result is the loop's, bit for bit
//! (property-tested against it, ties and binade crossings included).
//!
//! ```
//! use umwelt::metrics::sequential::SequentialSum;
//! let table: Vec<f64> = (0..=7).map(|c| f64::from(c) / 7.0).collect();
//! let codes: Vec<usize> = (0..10_000).map(|k| (k * 5 + k / 3) % 8).collect();
//! let mut sum = SequentialSum::new(&table);
//! for chunk in codes.chunks(64) {
//!     sum.add(chunk.iter().copied());
//! }
//! let literal = codes.iter().fold(0.0, |s, &c| s + table[c]);
//! assert_eq!(sum.value().to_bits(), literal.to_bits());
//! ```

/// Units at and beyond this (`2^53`) leave the binade: the chunk is taken
/// value by value.
const LIMIT: u64 = 1 << 53;

/// How many times a chunk's sum the sum must be before its binade's units
/// are taken up.
const SPAN: f64 = 64.0;

/// A sequential sum, from `+0.0`, of values `table[c]` (finite,
/// non-negative) given by their codes `c`.
#[derive(Clone, Debug)]
pub struct SequentialSum<'a> {
    table: &'a [f64],
    /// The sum, while no binade is entered.
    value: f64,
    /// The binade entered: the sum in its units, and each table value's
    /// increment in them.
    binade: Option<Binade>,
}

/// A binade `[2^e, 2^(e+1))` of the sum, with unit `u = 2^(e−52)`.
#[derive(Clone, Debug)]
struct Binade {
    /// The biased exponent of the sums in the binade, which identifies it.
    exponent: u64,
    /// The unit `u`.
    unit: f64,
    /// The sum over `u`, in `[2^52, 2^53)`.
    units: u64,
    /// Per code, `table[c] / u` rounded to the nearest integer, or
    /// [`LIMIT`] for a tie (or a value too large for the binade).
    increments: Vec<u64>,
}

impl<'a> SequentialSum<'a> {
    /// An empty sum of values from `table`.
    pub fn new(table: &'a [f64]) -> Self {
        debug_assert!(table.iter().all(|q| q.is_finite() && *q >= 0.0));
        Self {
            table,
            value: 0.0,
            binade: None,
        }
    }

    /// Adds `table[c]` for each code `c`, in order. The codes are read once,
    /// or twice when the chunk is taken value by value: give them in chunks
    /// of some tens (64 is a good size).
    #[inline]
    pub fn add(&mut self, codes: impl Iterator<Item = usize> + Clone) {
        if let Some(binade) = &mut self.binade {
            let total: u64 = codes.clone().map(|c| binade.increments[c]).sum();
            if binade.units + total < LIMIT {
                binade.units += total;
                return;
            }
        }
        let before = self.value();
        let mut value = before;
        for c in codes {
            value += self.table[c];
        }
        // A binade's units pay once it holds many chunks like this one: a
        // sum still small beside its chunks stays in `f64` (its binades
        // would each be entered for a chunk or two).
        if value >= SPAN * (value - before) {
            self.enter(value);
        } else {
            self.value = value;
            self.binade = None;
        }
    }

    /// The whole units each code adds while the sum stays in the binade it
    /// is in, if it is in one (a tie, or a value too large for the binade,
    /// adds `2^53`: more than [`add_units`](Self::add_units) takes). Codes'
    /// increments add as integers, in any order and on any thread.
    pub fn increments(&self) -> Option<&[u64]> {
        self.binade.as_ref().map(|b| b.increments.as_slice())
    }

    /// Adds `units`, a sum of [`increments`](Self::increments) of codes, if
    /// the sum stays in its binade: bit for bit those codes' values added in
    /// order. Returns whether it added them (nothing is added otherwise:
    /// add the values with [`add`](Self::add)).
    ///
    /// ```
    /// use umwelt::metrics::sequential::SequentialSum;
    /// let table: Vec<f64> = (0..=7).map(|c| f64::from(c) / 7.0).collect();
    /// let codes: Vec<usize> = (0..10_000).map(|k| (k * 5 + k / 3) % 8).collect();
    /// let mut sum = SequentialSum::new(&table);
    /// for chunk in codes.chunks(64) {
    ///     sum.add(chunk.iter().copied());
    /// }
    /// let units: u64 = codes[..640].iter().map(|&c| sum.increments().unwrap()[c]).sum();
    /// assert!(sum.add_units(units));
    /// let literal = codes.iter().chain(&codes[..640]).fold(0.0, |s, &c| s + table[c]);
    /// assert_eq!(sum.value().to_bits(), literal.to_bits());
    /// ```
    pub fn add_units(&mut self, units: u64) -> bool {
        match &mut self.binade {
            Some(binade) if binade.units.saturating_add(units) < LIMIT => {
                binade.units += units;
                true
            }
            _ => false,
        }
    }

    /// How many times over the sum can still grow by before it leaves its
    /// binade, if it is in one.
    pub fn room(&self) -> Option<f64> {
        self.binade
            .as_ref()
            .map(|b| (LIMIT - b.units) as f64 / b.units as f64)
    }

    /// The sum so far.
    pub fn value(&self) -> f64 {
        match &self.binade {
            Some(binade) => binade.units as f64 * binade.unit,
            None => self.value,
        }
    }

    /// Continues from the sum `value`: in its binade's units if it is a
    /// positive normal number whose unit is normal too, as `f64` otherwise.
    fn enter(&mut self, value: f64) {
        self.value = value;
        let exponent = value.to_bits() >> 52;
        if !value.is_normal() || exponent <= 52 {
            self.binade = None;
            return;
        }
        // `u = 2^(e − 52)` and `1 / u`, both powers of two: scaling by them is exact.
        let unit = f64::from_bits((exponent - 52) << 52);
        let scale = f64::from_bits((2 * 1023 - (exponent - 52)) << 52);
        let units = (value * scale) as u64;
        match &mut self.binade {
            Some(binade) if binade.exponent == exponent => binade.units = units,
            _ => {
                let increments = self
                    .table
                    .iter()
                    .map(|&q| {
                        let x = q * scale;
                        if x >= LIMIT as f64 {
                            return LIMIT;
                        }
                        // `x < 2^53`, non-negative: truncation is `floor`.
                        let whole = x as u64;
                        let rest = x - whole as f64;
                        match rest == 0.5 {
                            true => LIMIT,
                            false => whole + u64::from(rest > 0.5),
                        }
                    })
                    .collect();
                self.binade = Some(Binade {
                    exponent,
                    unit,
                    units,
                    increments,
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn literal(table: &[f64], codes: &[usize]) -> f64 {
        codes.iter().fold(0.0, |s, &c| s + table[c])
    }

    fn chunked(table: &[f64], codes: &[usize], chunk: usize) -> f64 {
        let mut sum = SequentialSum::new(table);
        for chunk in codes.chunks(chunk) {
            sum.add(chunk.iter().copied());
        }
        sum.value()
    }

    #[test]
    fn ties_and_crossings_give_the_loops_bits() {
        // 0.5 and 1.5 are ties in the binade [2^52, 2^53) (unit 1); 3 and 1.25
        // are not: from 2^52 on, every addition of a tie depends on the parity.
        let table = [0.0, 0.5, 1.5, 3.0, 1.25, 2f64.powi(52)];
        let mut codes = vec![5];
        codes.extend((0..5_000).map(|k| [1, 2, 3, 4, 0, 1, 1, 2][k % 8]));
        for chunk in [1, 3, 64, 5_001] {
            assert_eq!(
                chunked(&table, &codes, chunk).to_bits(),
                literal(&table, &codes).to_bits(),
                "chunks of {chunk}"
            );
        }
        // An empty sum, and one of zeros, is +0.0.
        assert_eq!(chunked(&table, &[], 64).to_bits(), 0.0f64.to_bits());
        assert_eq!(chunked(&table, &[0; 100], 64).to_bits(), 0.0f64.to_bits());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        /// C's values `c / scenes`, summed in any chunks, over sums long
        /// enough to cross many binades.
        #[test]
        fn quotient_sums_equal_the_loop_bit_for_bit(
            scenes in 1u32..400,
            seed in any::<u64>(),
            len in 0usize..20_000,
            chunk in 1usize..130,
        ) {
            let table: Vec<f64> = (0..=scenes).map(|c| f64::from(c) / f64::from(scenes)).collect();
            let codes: Vec<usize> = (0..len as u64)
                .map(|k| (umwelt_world::mix(seed ^ k) % (u64::from(scenes) + 1)) as usize)
                .collect();
            prop_assert_eq!(chunked(&table, &codes, chunk).to_bits(), literal(&table, &codes).to_bits());
        }

        /// Arbitrary non-negative values, many of them with few bits (ties
        /// in most binades).
        #[test]
        fn any_values_sum_as_the_loop_does(
            values in prop::collection::vec(
                prop_oneof![
                    (0u32..64, -8i32..8).prop_map(|(m, e)| f64::from(m) * 2f64.powi(e)),
                    0.0f64..1e6,
                ],
                1..12,
            ),
            seed in any::<u64>(),
            len in 0usize..5_000,
            chunk in 1usize..100,
        ) {
            let codes: Vec<usize> = (0..len as u64)
                .map(|k| (umwelt_world::mix(seed ^ k) % values.len() as u64) as usize)
                .collect();
            prop_assert_eq!(chunked(&values, &codes, chunk).to_bits(), literal(&values, &codes).to_bits());
        }
    }
}
