//! The colour maps, through the public API.

use umwelt_figures::{Colormap, MISSING, Rgb};

const ALL: [Colormap; 3] = [Colormap::Viridis, Colormap::BlueWhiteRed, Colormap::Jet];

fn luminance(c: Rgb) -> f64 {
    0.2126 * f64::from(c.0) + 0.7152 * f64::from(c.1) + 0.0722 * f64::from(c.2)
}

#[test]
fn endpoints_match_the_tables() {
    assert_eq!(Colormap::Viridis.at(0.0), Rgb(68, 1, 84));
    assert_eq!(Colormap::Viridis.at(1.0), Rgb(253, 231, 37));
    assert_eq!(Colormap::BlueWhiteRed.at(0.0), Rgb(5, 48, 97));
    assert_eq!(Colormap::BlueWhiteRed.at(0.5), Rgb(247, 246, 246));
    assert_eq!(Colormap::BlueWhiteRed.at(1.0), Rgb(103, 0, 31));
    assert_eq!(Colormap::Jet.at(0.0), Rgb(0, 0, 128));
    assert_eq!(Colormap::Jet.at(1.0), Rgb(128, 0, 0));
}

#[test]
fn out_of_range_clamps_and_nan_is_missing() {
    for cmap in ALL {
        assert_eq!(cmap.at(-1.0), cmap.at(0.0));
        assert_eq!(cmap.at(2.0), cmap.at(1.0));
        assert_eq!(cmap.at(f64::NAN), MISSING);
        assert_eq!(cmap.map(f64::INFINITY, (0.0, 1.0)), MISSING);
        assert_eq!(cmap.map(f64::NEG_INFINITY, (0.0, 1.0)), MISSING);
        assert_eq!(cmap.map(5.0, (0.0, 10.0)), cmap.at(0.5));
    }
}

#[test]
fn viridis_lightness_increases_monotonically() {
    let mut previous = -1.0;
    for i in 0..=200 {
        let l = luminance(Colormap::Viridis.at(f64::from(i) / 200.0));
        assert!(
            l >= previous - 0.5,
            "luminance drops at t = {}",
            f64::from(i) / 200.0
        );
        previous = l;
    }
}

#[test]
fn diverging_map_is_lightest_in_the_middle() {
    let l = |t| luminance(Colormap::BlueWhiteRed.at(t));
    for i in 0..100 {
        let t = f64::from(i) / 200.0;
        assert!(
            l(t) <= l(t + 0.005) + 0.5,
            "lightness rises towards the middle"
        );
        assert!(l(1.0 - t) <= l(1.0 - t - 0.005) + 0.5, "and falls after it");
    }
}

#[test]
fn blue_means_low_and_red_means_high() {
    for cmap in [Colormap::BlueWhiteRed, Colormap::Jet] {
        let (lo, hi) = (cmap.at(0.0), cmap.at(1.0));
        assert!(lo.2 > lo.0, "{cmap:?} low end is blue");
        assert!(hi.0 > hi.2, "{cmap:?} high end is red");
    }
}

#[test]
fn missing_colour_is_not_in_any_map() {
    for cmap in ALL {
        for i in 0..=1000 {
            assert_ne!(cmap.at(f64::from(i) / 1000.0), MISSING);
        }
    }
}
