//! Colour maps for heatmaps and the qualitative palette for series and objects.
//!
//! Each map is a table of 17 colours sampled at `t = 0, 1/16, …, 1` from matplotlib's
//! definition and linearly interpolated in sRGB in between.

/// A colour in sRGB, 8 bits per channel: plotters' own.
pub use plotters::style::RGBColor as Rgb;
use plotters::style::{BLACK, WHITE};

/// How values are turned into colours in a heatmap; low values at `t = 0`, high at `t = 1`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Colormap {
    /// Dark purple → blue → green → yellow (matplotlib's `viridis`), perceptually uniform.
    #[default]
    Viridis,
    /// Dark blue → white → dark red (matplotlib's `RdBu_r`), for signed values over a range
    /// symmetric about zero.
    BlueWhiteRed,
    /// Dark blue → cyan → yellow → dark red (matplotlib's `jet`), as in the paper's figures.
    Jet,
}

#[rustfmt::skip]
const TABLES: [[u32; 17]; 3] = [
    [0x440154, 0x48186a, 0x472d7b, 0x424086, 0x3b528b, 0x33638d, 0x2c728e, 0x26828e, 0x21918c,
     0x1fa088, 0x28ae80, 0x3fbc73, 0x5ec962, 0x84d44b, 0xaddc30, 0xd8e219, 0xfde725],
    [0x053061, 0x175290, 0x2a71b2, 0x3f8ec0, 0x6bacd1, 0x9bc9e0, 0xc2ddec, 0xe0ecf3, 0xf7f6f6,
     0xfbe5d8, 0xfbccb4, 0xf5aa89, 0xe48066, 0xd05548, 0xba2832, 0x930e26, 0x67001f],
    [0x000080, 0x0000c8, 0x0000ff, 0x0040ff, 0x0080ff, 0x00c0ff, 0x16ffe1, 0x49ffad, 0x7dff7a,
     0xb1ff46, 0xe4ff13, 0xffd000, 0xff9400, 0xff5900, 0xff1e00, 0xc40000, 0x800000],
];

/// Each map's 16 segments between its stops, `[map][segment]`: the channels of the stop it
/// starts at and their steps to the next stop's, as floats (exactly: they are small integers).
const SEGMENTS: [[([f64; 3], [f64; 3]); 16]; 3] = {
    const fn channels(c: u32) -> [f64; 3] {
        [
            (c >> 16 & 0xff) as f64,
            (c >> 8 & 0xff) as f64,
            (c & 0xff) as f64,
        ]
    }
    let mut segments = [[([0.0; 3], [0.0; 3]); 16]; 3];
    let mut m = 0;
    while m < 3 {
        let mut i = 0;
        while i < 16 {
            let (a, b) = (channels(TABLES[m][i]), channels(TABLES[m][i + 1]));
            segments[m][i] = (a, [b[0] - a[0], b[1] - a[1], b[2] - a[2]]);
            i += 1;
        }
        m += 1;
    }
    segments
};

/// The colour of missing (NaN or infinite) cells in heatmaps: a mid grey that none of the
/// colour maps contains.
pub const MISSING: Rgb = Rgb(128, 128, 128);

impl Colormap {
    /// The colour at position `t` in `[0, 1]` (clamped; NaN gives [`MISSING`]).
    pub fn at(self, t: f64) -> Rgb {
        if t.is_nan() {
            return MISSING;
        }
        let x = t.clamp(0.0, 1.0) * 16.0;
        // `0 <= x <= 16`: truncation is its floor.
        let i = (x as i32).min(15) as usize;
        // `lerp(table[i], table[i + 1], x - i)`, its channels and their differences read as
        // floats once.
        let ((from, step), t) = (&SEGMENTS[self as usize][i], x - i as f64);
        let mix = |k: usize| round_u8(from[k] + step[k] * t);
        Rgb(mix(0), mix(1), mix(2))
    }

    /// The colour of `value` on the range `lo..=hi`: values below or above are clamped to the
    /// ends, NaN and infinities give [`MISSING`]. Requires `lo < hi`.
    pub fn map(self, value: f64, (lo, hi): (f64, f64)) -> Rgb {
        let t = (value - lo) / (hi - lo);
        if value.is_finite() {
            self.at(t)
        } else {
            MISSING
        }
    }

    /// A colour for lines drawn over the map (cluster boundaries) that stands out from it.
    pub(crate) fn overlay(self) -> Rgb {
        let light = self == Colormap::BlueWhiteRed;
        if light { BLACK } else { WHITE }
    }
}

/// Linear interpolation in sRGB between `a` (at `t = 0`) and `b` (at `t = 1`); `t` is clamped
/// to `[0, 1]`.
pub(crate) fn lerp(a: Rgb, b: Rgb, t: f64) -> Rgb {
    let t = t.clamp(0.0, 1.0);
    let mix = |a: u8, b: u8| round_u8(f64::from(a) + (f64::from(b) - f64::from(a)) * t);
    Rgb(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// `v.round() as u8` (half away from zero, saturating, NaN to 0) without libm's `round`, which
/// baseline x86-64 has no instruction for: `v as u8` truncates (saturating), and for
/// `0 <= v < 256` the fraction `v − ⌊v⌋` is exact, so comparing it with one half rounds as
/// `round` does.
pub(crate) fn round_u8(v: f64) -> u8 {
    let whole = v as u8;
    whole.saturating_add(u8::from(v - f64::from(whole) >= 0.5))
}

const fn hex(c: u32) -> Rgb {
    Rgb((c >> 16) as u8, (c >> 8) as u8, c as u8)
}

/// The `k`-th of distinct hues for series and objects, cycling after seven: the Okabe–Ito
/// palette (safe for colour-blind readers) without its black, which could not show an object's
/// values apart from the grey background: blue, orange, bluish green, vermilion, reddish
/// purple, sky blue, yellow.
pub(crate) fn palette(k: usize) -> Rgb {
    const PALETTE: [u32; 7] = [
        0x0072b2, 0xe69f00, 0x009e73, 0xd55e00, 0xcc79a7, 0x56b4e9, 0xf0e442,
    ];
    hex(PALETTE[k % 7])
}

#[cfg(test)]
mod tests {
    use super::round_u8;
    use proptest::prelude::*;

    #[test]
    fn round_u8_rounds_as_round_does_at_the_edges() {
        let edges = [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            -0.0,
            -0.5,
            -0.7,
            0.49999999999999994,
            0.5,
            1.5,
            2.5,
            254.5,
            254.49999999999997,
            255.0,
            255.4999,
            255.5,
            256.0,
            1e300,
            f64::MIN_POSITIVE,
        ];
        for v in edges {
            assert_eq!(round_u8(v), v.round() as u8, "{v}");
        }
        for k in 0..=2600 {
            let v = f64::from(k) / 10.0;
            assert_eq!(round_u8(v), v.round() as u8, "{v}");
        }
    }

    #[test]
    fn at_interpolates_between_the_tables_stops() {
        use super::{Colormap, TABLES, hex, lerp};
        for map in [Colormap::Viridis, Colormap::BlueWhiteRed, Colormap::Jet] {
            let table = &TABLES[map as usize];
            for k in 0..=16_000 {
                let t = f64::from(k) / 16_000.0;
                let x = t * 16.0;
                let i = (x.floor() as usize).min(15);
                let literal = lerp(hex(table[i]), hex(table[i + 1]), x - i as f64);
                assert_eq!(map.at(t), literal, "{map:?} at {t}");
            }
            assert_eq!(map.at(-1.0), hex(table[0]));
            assert_eq!(map.at(2.0), hex(table[16]));
        }
    }

    proptest! {
        #[test]
        fn round_u8_is_round_then_a_saturating_cast(v in prop::num::f64::ANY, w in -1.0..257.0f64) {
            prop_assert_eq!(round_u8(v), v.round() as u8);
            prop_assert_eq!(round_u8(w), w.round() as u8);
        }
    }
}
