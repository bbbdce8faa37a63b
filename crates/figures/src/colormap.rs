//! Colour maps for heatmaps and the qualitative palette for series and objects.
//!
//! Each map is a table of 17 colours sampled at `t = 0, 1/16, …, 1` from matplotlib's
//! definition and linearly interpolated in sRGB in between.

/// A colour in sRGB, 8 bits per channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    /// Pure white.
    pub const WHITE: Rgb = Rgb(255, 255, 255);
    /// Pure black.
    pub const BLACK: Rgb = Rgb(0, 0, 0);

    /// A neutral grey of the given level.
    pub const fn grey(level: u8) -> Rgb {
        Rgb(level, level, level)
    }

    /// Linear interpolation in sRGB between `self` (at `t = 0`) and `other` (at `t = 1`);
    /// `t` is clamped to `[0, 1]`.
    pub fn lerp(self, other: Rgb, t: f64) -> Rgb {
        let t = t.clamp(0.0, 1.0);
        let mix = |a: u8, b: u8| (f64::from(a) + (f64::from(b) - f64::from(a)) * t).round() as u8;
        Rgb(
            mix(self.0, other.0),
            mix(self.1, other.1),
            mix(self.2, other.2),
        )
    }
}

impl Rgb {
    /// The colour as plotters draws it.
    pub(crate) fn rgb(self) -> plotters::style::RGBColor {
        plotters::style::RGBColor(self.0, self.1, self.2)
    }
}

/// How values are turned into colours in a heatmap; low values at `t = 0`, high at `t = 1`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Colormap {
    /// Perceptually uniform sequential map, dark purple → blue → green → yellow
    /// (matplotlib's `viridis`). The default: readable in greyscale and by colour-blind readers.
    #[default]
    Viridis,
    /// Diverging map for signed values, dark blue → white → dark red (ColorBrewer `RdBu`,
    /// reversed as matplotlib's `RdBu_r`). Use a range symmetric about zero, e.g. `(-m, m)`,
    /// so that white means zero.
    BlueWhiteRed,
    /// The rainbow map of the paper's era, dark blue → cyan → yellow → dark red (matplotlib's
    /// `jet`): high values red, low values blue, as in the paper's figures. Not perceptually
    /// uniform; use it to compare with the paper side by side.
    Jet,
}

const VIRIDIS: [Rgb; 17] = [
    Rgb(68, 1, 84),
    Rgb(72, 24, 106),
    Rgb(71, 45, 123),
    Rgb(66, 64, 134),
    Rgb(59, 82, 139),
    Rgb(51, 99, 141),
    Rgb(44, 114, 142),
    Rgb(38, 130, 142),
    Rgb(33, 145, 140),
    Rgb(31, 160, 136),
    Rgb(40, 174, 128),
    Rgb(63, 188, 115),
    Rgb(94, 201, 98),
    Rgb(132, 212, 75),
    Rgb(173, 220, 48),
    Rgb(216, 226, 25),
    Rgb(253, 231, 37),
];

const BLUE_WHITE_RED: [Rgb; 17] = [
    Rgb(5, 48, 97),
    Rgb(23, 82, 144),
    Rgb(42, 113, 178),
    Rgb(63, 142, 192),
    Rgb(107, 172, 209),
    Rgb(155, 201, 224),
    Rgb(194, 221, 236),
    Rgb(224, 236, 243),
    Rgb(247, 246, 246),
    Rgb(251, 229, 216),
    Rgb(251, 204, 180),
    Rgb(245, 170, 137),
    Rgb(228, 128, 102),
    Rgb(208, 85, 72),
    Rgb(186, 40, 50),
    Rgb(147, 14, 38),
    Rgb(103, 0, 31),
];

const JET: [Rgb; 17] = [
    Rgb(0, 0, 128),
    Rgb(0, 0, 200),
    Rgb(0, 0, 255),
    Rgb(0, 64, 255),
    Rgb(0, 128, 255),
    Rgb(0, 192, 255),
    Rgb(22, 255, 225),
    Rgb(73, 255, 173),
    Rgb(125, 255, 122),
    Rgb(177, 255, 70),
    Rgb(228, 255, 19),
    Rgb(255, 208, 0),
    Rgb(255, 148, 0),
    Rgb(255, 89, 0),
    Rgb(255, 30, 0),
    Rgb(196, 0, 0),
    Rgb(128, 0, 0),
];

/// The colour of missing (NaN or infinite) cells in heatmaps: a mid grey that none of the
/// colour maps contains.
pub const MISSING: Rgb = Rgb(128, 128, 128);

impl Colormap {
    fn table(self) -> &'static [Rgb; 17] {
        match self {
            Colormap::Viridis => &VIRIDIS,
            Colormap::BlueWhiteRed => &BLUE_WHITE_RED,
            Colormap::Jet => &JET,
        }
    }

    /// The colour at position `t` in `[0, 1]` (clamped; NaN gives [`MISSING`]).
    pub fn at(self, t: f64) -> Rgb {
        if t.is_nan() {
            return MISSING;
        }
        let table = self.table();
        let x = t.clamp(0.0, 1.0) * (table.len() - 1) as f64;
        let i = (x.floor() as usize).min(table.len() - 2);
        table[i].lerp(table[i + 1], x - i as f64)
    }

    /// The colour of `value` on the range `lo..=hi`: values below or above are clamped to the
    /// ends, NaN and infinities give [`MISSING`]. Requires `lo < hi`.
    pub fn map(self, value: f64, (lo, hi): (f64, f64)) -> Rgb {
        if value.is_finite() {
            self.at((value - lo) / (hi - lo))
        } else {
            MISSING
        }
    }

    /// A colour for lines drawn over the map (cluster boundaries) that stands out from it.
    pub(crate) fn overlay(self) -> Rgb {
        match self {
            Colormap::Viridis | Colormap::Jet => Rgb::WHITE,
            Colormap::BlueWhiteRed => Rgb::BLACK,
        }
    }
}

/// Distinct hues for series and objects (the Okabe–Ito palette, safe for colour-blind
/// readers, without its black, which could not show an object's values apart from the grey
/// background): blue, orange, bluish green, vermilion, reddish purple, sky blue, yellow.
pub(crate) const PALETTE: [Rgb; 7] = [
    Rgb(0, 114, 178),
    Rgb(230, 159, 0),
    Rgb(0, 158, 115),
    Rgb(213, 94, 0),
    Rgb(204, 121, 167),
    Rgb(86, 180, 233),
    Rgb(240, 228, 66),
];

/// The `k`-th palette colour, cycling after seven.
pub(crate) fn palette(k: usize) -> Rgb {
    PALETTE[k % PALETTE.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn palette_colours_are_distinct_clear_hues_and_cycle() {
        for (i, a) in PALETTE.iter().enumerate() {
            assert!(PALETTE[i + 1..].iter().all(|b| b != a));
            let (lo, hi) = (a.0.min(a.1).min(a.2), a.0.max(a.1).max(a.2));
            assert!(hi - lo > 60, "{a:?} is a clear hue, not a grey");
        }
        assert_eq!(palette(8), palette(1));
    }
}
