//! Exact saliency: a linear filter on the sensed intensities against a threshold.
//!
//! A sensory state `s` (the values of the sensor's cells) is salient iff
//! `Σ_k f_k · scale(s_k) > θ`. Filter coefficients and threshold are rationals
//! (decimals such as `0.4` are read exactly as `2/5`), and the scale is an affine
//! map `(x − a) / b` with integers `a`, `b`; the test is rewritten once into an
//! integer dot product against an integer bound, so no state's salience depends
//! on float rounding.
//!
//! ```
//! use umwelt_world::{Filter, Rational, Saliency, Scale};
//! let filter = Filter::Paper1d.coefficients([3]).unwrap();
//! let saliency = Saliency::new(&filter, Rational::new(2, 5), Scale::MinMax, 10).unwrap();
//! // With minmax, (a, b, c) is salient iff 2b − a − c ≥ 8.
//! assert!(saliency.is_salient(&[1, 5, 1]));
//! assert!(!saliency.is_salient(&[2, 5, 1]));
//! ```

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::WorldError;

/// An exact rational number `num / den`, `den > 0`, in lowest terms.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rational {
    num: i64,
    den: i64,
}

fn gcd(a: i64, b: i64) -> i64 {
    let (mut a, mut b) = (a.unsigned_abs(), b.unsigned_abs());
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a.max(1) as i64
}

impl Rational {
    /// `num / den` in lowest terms.
    ///
    /// # Panics
    /// If `den` is zero.
    pub fn new(num: i64, den: i64) -> Self {
        assert!(den != 0, "zero denominator");
        let g = gcd(num, den) * den.signum();
        Self {
            num: num / g,
            den: den / g,
        }
    }

    /// Numerator.
    pub fn num(self) -> i64 {
        self.num
    }

    /// Denominator (positive).
    pub fn den(self) -> i64 {
        self.den
    }

    /// Parses `"3/16"`, `"-0.0625"`, `"1"` or `"2.5e-1"` exactly.
    pub fn parse(text: &str) -> Option<Self> {
        let text = text.trim();
        if let Some((num, den)) = text.split_once('/') {
            let (num, den) = (Self::parse(num)?, Self::parse(den)?);
            if den.num == 0 {
                return None;
            }
            return Some(Self::new(
                num.num.checked_mul(den.den)?,
                den.num.checked_mul(num.den)?,
            ));
        }
        let (mantissa, exponent) = match text.split_once(['e', 'E']) {
            Some((m, e)) => (m, e.parse::<i32>().ok()?),
            None => (text, 0),
        };
        let (negative, digits) = match mantissa.strip_prefix('-') {
            Some(rest) => (true, rest),
            None => (false, mantissa.strip_prefix('+').unwrap_or(mantissa)),
        };
        let (int, frac) = digits.split_once('.').unwrap_or((digits, ""));
        if int.is_empty() && frac.is_empty()
            || !int.chars().chain(frac.chars()).all(|c| c.is_ascii_digit())
        {
            return None;
        }
        let mut num: i64 = 0;
        for c in int.chars().chain(frac.chars()) {
            num = num
                .checked_mul(10)?
                .checked_add(i64::from(c as u8 - b'0'))?;
        }
        let scale = exponent - frac.len() as i32;
        let power = 10i64.checked_pow(scale.unsigned_abs())?;
        let num = if negative { -num } else { num };
        Some(if scale >= 0 {
            Self::new(num.checked_mul(power)?, 1)
        } else {
            Self::new(num, power)
        })
    }

    /// The rational that a finite `f64` was written as: its shortest round-trip
    /// decimal, so the TOML value `0.4` becomes exactly `2/5`.
    pub fn from_f64(value: f64) -> Option<Self> {
        value.is_finite().then(|| Self::parse(&value.to_string()))?
    }

    /// The nearest `f64`.
    pub fn to_f64(self) -> f64 {
        self.num as f64 / self.den as f64
    }
}

impl fmt::Display for Rational {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.den == 1 {
            write!(f, "{}", self.num)
        } else {
            write!(f, "{}/{}", self.num, self.den)
        }
    }
}

/// How element values `1..=V` are seen as intensities.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scale {
    /// `(x − 1) / (V − 1)`, into `[0, 1]`: `(x − 1)/9` for the paper's `V = 10`.
    #[default]
    MinMax,
    /// `x / 10`.
    Div10,
    /// `x` itself.
    Raw,
}

impl Scale {
    /// `(a, b)` such that the intensity of `x` is `(x − a) / b`.
    pub fn affine(self, values: u8) -> (i64, i64) {
        match self {
            Scale::MinMax => (1, i64::from(values) - 1),
            Scale::Div10 => (0, 10),
            Scale::Raw => (0, 1),
        }
    }

    /// The intensity of element value `x`, for display.
    pub fn intensity(self, x: u8, values: u8) -> f64 {
        let (a, b) = self.affine(values);
        (f64::from(x) - a as f64) / b as f64
    }
}

/// A saliency filter: one of the paper's, a generic centre–surround, or explicit coefficients.
#[derive(Clone, Debug, PartialEq)]
pub enum Filter {
    /// `[-1/2, 1, -1/2]`, the paper's 1D contrast filter (3 cells).
    Paper1d,
    /// The paper's 3×3 filter: centre 1, edges −3/16, corners −1/16.
    Paper2d,
    /// Centre 1, every other cell `−1/(N−1)`; any sensor with an odd extent on every axis.
    CenterSurround,
    /// One coefficient per sensor cell, row-major.
    Explicit(Vec<Rational>),
}

impl Filter {
    /// The filter's coefficients for a sensor of `shape`, row-major.
    pub fn coefficients<const D: usize>(
        &self,
        shape: [usize; D],
    ) -> Result<Vec<Rational>, WorldError> {
        let cells: usize = shape.iter().product();
        let mismatch = |name: &str, needs: String| WorldError::FilterShape {
            filter: name.to_string(),
            needs,
            sensor: shape.to_vec(),
        };
        match self {
            Filter::Paper1d if shape[..] == [3] => Ok(vec![
                Rational::new(-1, 2),
                Rational::new(1, 1),
                Rational::new(-1, 2),
            ]),
            Filter::Paper1d => Err(mismatch("paper1d", "[3]".into())),
            Filter::Paper2d if shape[..] == [3, 3] => Ok([-1, -3, -1, -3, 16, -3, -1, -3, -1]
                .into_iter()
                .map(|n| Rational::new(n, 16))
                .collect()),
            Filter::Paper2d => Err(mismatch("paper2d", "[3, 3]".into())),
            Filter::CenterSurround if cells > 1 && shape.iter().all(|&s| s % 2 == 1) => {
                let surround = Rational::new(-1, cells as i64 - 1);
                let mut coefficients = vec![surround; cells];
                coefficients[cells / 2] = Rational::new(1, 1);
                Ok(coefficients)
            }
            Filter::CenterSurround => Err(mismatch(
                "center-surround",
                "an odd extent on every axis and more than one cell".into(),
            )),
            Filter::Explicit(c) if c.len() == cells => Ok(c.clone()),
            Filter::Explicit(c) => Err(mismatch(
                &format!("{} coefficients", c.len()),
                format!("{cells} coefficients, one per sensor cell"),
            )),
        }
    }
}

/// The exact saliency test, compiled to integers: `Σ_k w_k x_k > bound`.
///
/// The weights are divided by their greatest common divisor. Construction
/// guarantees that every response (at most `Σ_k |w_k| · V`) fits an `i32`, so
/// scans may accumulate responses in 32-bit lanes, and in 16-bit lanes when
/// [`Saliency::narrow_weights`] is given.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Saliency {
    weights: Vec<i32>,
    /// The weights as `i16` when every response fits 16 bits.
    narrow: Option<Vec<i16>>,
    bound: i64,
}

impl Saliency {
    /// Compiles `Σ f_k (x_k − a)/b > θ` for values `1..=values` into integer weights.
    pub fn new(
        filter: &[Rational],
        threshold: Rational,
        scale: Scale,
        values: u8,
    ) -> Result<Self, WorldError> {
        if values < 2 {
            return Err(WorldError::TooFewValues(values));
        }
        let overflow = WorldError::InexactSaliency;
        let lcm = filter.iter().try_fold(1i64, |l, f| {
            (l / gcd(l, f.den))
                .checked_mul(f.den)
                .ok_or(WorldError::InexactSaliency)
        })?;
        let (a, b) = scale.affine(values);
        let (tn, td) = (threshold.num, threshold.den);
        // n_k = f_k · lcm are integers; the test is td·Σ n_k x_k > tn·lcm·b + td·a·Σ n_k.
        let numerators: Vec<i64> = filter.iter().map(|f| f.num * (lcm / f.den)).collect();
        let weights = numerators
            .iter()
            .map(|&n| n.checked_mul(td))
            .collect::<Option<Vec<_>>>()
            .ok_or(overflow.clone())?;
        let sum: i64 = numerators
            .iter()
            .try_fold(0i64, |s, &n| s.checked_add(n))
            .ok_or(overflow.clone())?;
        let bound = tn
            .checked_mul(lcm)
            .and_then(|v| v.checked_mul(b))
            .and_then(|v| v.checked_add(td.checked_mul(a)?.checked_mul(sum)?))
            .ok_or(overflow.clone())?;
        // Σ w x > B ⇔ Σ (w/g) x > ⌊B/g⌋ for the weights' gcd g: smaller integers.
        let g = weights.iter().fold(0, |g, &w| gcd(g, w));
        let weights: Vec<i64> = weights.iter().map(|&w| w / g).collect();
        let bound = bound.div_euclid(g);
        // Every response must fit 32 bits.
        let largest = weights
            .iter()
            .try_fold(0i64, |s, &w| {
                s.checked_add(w.checked_abs()?.checked_mul(i64::from(values))?)
            })
            .ok_or(overflow.clone())?;
        if largest > i64::from(i32::MAX) {
            return Err(overflow);
        }
        let narrow =
            (largest <= i64::from(i16::MAX)).then(|| weights.iter().map(|&w| w as i16).collect());
        let weights = weights.into_iter().map(|w| w as i32).collect();
        let saliency = Self {
            weights,
            narrow,
            bound,
        };
        if saliency.max_response(values) <= saliency.bound {
            let max = filter
                .iter()
                .map(|f| {
                    let f = f.to_f64();
                    (f * scale.intensity(1, values)).max(f * scale.intensity(values, values))
                })
                .sum();
            return Err(WorldError::NoSalientState {
                threshold: threshold.to_f64(),
                max,
            });
        }
        Ok(saliency)
    }

    /// Number of sensor cells the filter applies to.
    pub fn cells(&self) -> usize {
        self.weights.len()
    }

    /// The integer weights `w_k`.
    pub fn weights(&self) -> &[i32] {
        &self.weights
    }

    /// The weights as `i16`, when every response fits 16 bits (the paper's filters).
    pub fn narrow_weights(&self) -> Option<&[i16]> {
        self.narrow.as_deref()
    }

    /// The integer bound: a state is salient iff its response exceeds it.
    pub fn bound(&self) -> i64 {
        self.bound
    }

    /// The integer response `Σ_k w_k x_k` of a state.
    pub fn response(&self, cells: &[u8]) -> i64 {
        self.weights
            .iter()
            .zip(cells)
            .map(|(&w, &x)| i64::from(w) * i64::from(x))
            .sum()
    }

    /// Whether the state with these cell values is salient.
    pub fn is_salient(&self, cells: &[u8]) -> bool {
        self.response(cells) > self.bound
    }

    /// The largest response any state of values `1..=values` can give.
    pub fn max_response(&self, values: u8) -> i64 {
        self.weights
            .iter()
            .map(|&w| i64::from(w).max(i64::from(w) * i64::from(values)))
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper1d(scale: Scale) -> Saliency {
        let filter = Filter::Paper1d.coefficients([3]).unwrap();
        Saliency::new(&filter, Rational::new(2, 5), scale, 10).unwrap()
    }

    fn paper2d() -> Saliency {
        let filter = Filter::Paper2d.coefficients([3, 3]).unwrap();
        Saliency::new(&filter, Rational::new(2, 5), Scale::MinMax, 10).unwrap()
    }

    #[test]
    fn rationals_parse_exactly() {
        assert_eq!(Rational::parse("0.4"), Some(Rational::new(2, 5)));
        assert_eq!(Rational::parse("-0.0625"), Some(Rational::new(-1, 16)));
        assert_eq!(Rational::parse("-3/16"), Some(Rational::new(-3, 16)));
        assert_eq!(Rational::parse("2.5e-1"), Some(Rational::new(1, 4)));
        assert_eq!(Rational::parse("12"), Some(Rational::new(12, 1)));
        assert_eq!(Rational::parse("1/0"), None);
        assert_eq!(Rational::parse("abc"), None);
        assert_eq!(Rational::parse("."), None);
        assert_eq!(Rational::from_f64(0.4), Some(Rational::new(2, 5)));
        assert_eq!(Rational::from_f64(0.1875), Some(Rational::new(3, 16)));
        assert_eq!(Rational::from_f64(f64::NAN), None);
    }

    #[test]
    fn paper1d_minmax_is_two_b_minus_a_minus_c_at_least_8() {
        let saliency = paper1d(Scale::MinMax);
        for a in 1..=10u8 {
            for b in 1..=10u8 {
                for c in 1..=10u8 {
                    let expected = 2 * i32::from(b) - i32::from(a) - i32::from(c) >= 8;
                    assert_eq!(saliency.is_salient(&[a, b, c]), expected, "{a} {b} {c}");
                }
            }
        }
    }

    #[test]
    fn paper1d_boundaries_under_each_scale() {
        // minmax: 2b − a − c = 8 is salient (8/18 > 0.4), 7 is not (7/18 < 0.4).
        let minmax = paper1d(Scale::MinMax);
        assert!(minmax.is_salient(&[1, 5, 1]));
        assert!(!minmax.is_salient(&[1, 5, 2]));
        // div10: (2b − a − c)/20 > 0.4 ⇔ 2b − a − c > 8: exactly 8 is *not* salient.
        let div10 = paper1d(Scale::Div10);
        assert!(!div10.is_salient(&[1, 5, 1]));
        assert!(div10.is_salient(&[1, 6, 2]));
        // raw: (2b − a − c)/2 > 0.4 ⇔ 2b − a − c ≥ 1.
        let raw = paper1d(Scale::Raw);
        assert!(raw.is_salient(&[1, 1, 0]));
        assert!(!raw.is_salient(&[3, 3, 3]));
    }

    #[test]
    fn paper2d_boundaries() {
        // Response in minmax units: (16·c − corners − 3·edges) / (16·9) > 0.4
        // ⇔ 16c − corners − 3 edges > 57.6 ⇔ ≥ 58.
        let saliency = paper2d();
        // c = 5, all neighbours 1: 80 − 4 − 12 = 64 > 57.6.
        assert!(saliency.is_salient(&[1, 1, 1, 1, 5, 1, 1, 1, 1]));
        // Uniform state: response 0.
        assert!(!saliency.is_salient(&[7; 9]));
        // c = 5, one edge 3 (+6), one corner 1: 80 − 4 − 18 = 58 is salient ...
        assert!(saliency.is_salient(&[1, 3, 1, 1, 5, 1, 1, 1, 1]));
        // ... one more corner unit (57) is not.
        assert!(!saliency.is_salient(&[2, 3, 1, 1, 5, 1, 1, 1, 1]));
    }

    #[test]
    fn center_surround_matches_paper1d_on_three_cells() {
        assert_eq!(
            Filter::CenterSurround.coefficients([3]).unwrap(),
            Filter::Paper1d.coefficients([3]).unwrap()
        );
        let c = Filter::CenterSurround.coefficients([3, 3, 3]).unwrap();
        assert_eq!(c[13], Rational::new(1, 1));
        assert_eq!(c[0], Rational::new(-1, 26));
        assert!(Filter::CenterSurround.coefficients([2, 3]).is_err());
        assert!(Filter::Paper2d.coefficients([3]).is_err());
    }

    #[test]
    fn a_threshold_no_state_can_pass_is_an_error() {
        let filter = Filter::Paper1d.coefficients([3]).unwrap();
        // The largest minmax response of [-1/2, 1, -1/2] is 1 (state 1, 10, 1).
        assert!(Saliency::new(&filter, Rational::new(99, 100), Scale::MinMax, 10).is_ok());
        assert!(matches!(
            Saliency::new(&filter, Rational::new(1, 1), Scale::MinMax, 10),
            Err(WorldError::NoSalientState { max, .. }) if max == 1.0
        ));
    }

    #[test]
    fn weights_are_reduced_and_narrow_for_the_paper_filters() {
        // paper2d: 16·centre − 3·edges − corners > 57.6, i.e. > 57.
        let s = paper2d();
        assert_eq!(s.weights(), &[-1, -3, -1, -3, 16, -3, -1, -3, -1]);
        assert_eq!(s.bound(), 57);
        assert_eq!(
            s.narrow_weights(),
            Some(&[-1i16, -3, -1, -3, 16, -3, -1, -3, -1][..])
        );
        // paper1d minmax: 2b − a − c > 7.2, i.e. > 7.
        let s = paper1d(Scale::MinMax);
        assert_eq!((s.weights(), s.bound()), (&[-1, 2, -1][..], 7));
        // A negative bound is floored: −0.5 x > −1.25 ⇔ x < 2.5 ⇔ −x > −3.
        let s = Saliency::new(
            &[Rational::new(-1, 2)],
            Rational::new(-5, 4),
            Scale::Raw,
            10,
        )
        .unwrap();
        assert_eq!((s.weights(), s.bound()), (&[-1][..], -3));
        assert!(s.is_salient(&[2]) && !s.is_salient(&[3]));
    }

    #[test]
    fn max_response_bounds_every_state() {
        let saliency = paper1d(Scale::MinMax);
        assert_eq!(saliency.max_response(10), saliency.response(&[1, 10, 1]));
    }
}
