//! Behaviour of the figures as seen in the PNGs they return.

use ndarray::{Array2, array};
use umwelt_figures::{
    BinaryMap, Colormap, FALSE_COLOR, FigureError, Heatmap, HeatmapPanel, Histogram, LineBand,
    MISSING, Matrix, Rgb, Scene, Series, TRUE_COLOR, binary_map, heatmap, histogram, line_band,
    scene, shade,
};

mod common;

use common::{Image, cell_center, one};

#[test]
fn heatmap_cells_have_the_colour_map_colours_with_row_0_on_top() {
    // Values rise in reading order; the last cell is missing.
    let mut m = Array2::from_shape_fn((3, 4), |(i, j)| (i * 4 + j) as f64 / 11.0);
    m[[2, 3]] = f64::NAN;
    let fig = Heatmap {
        title: "known",
        x_label: "j",
        y_label: "i",
        range: Some((0.0, 1.0)),
        ..Heatmap::default()
    };
    let img = Image::decode(one(&m, &[], fig));
    assert!(
        img.width >= 600 && img.width <= 1000,
        "about 800 px wide, got {}",
        img.width
    );
    let raster = img.raster(Colormap::Viridis.at(0.0));
    assert_eq!(
        raster.2 % 4,
        0,
        "pixel-exact cells: width {} is a multiple of 4",
        raster.2
    );
    assert_eq!(raster.2 / 4, raster.3 / 3, "square cells");
    for i in 0..3 {
        for j in 0..4 {
            let (x, y) = cell_center(raster, (3, 4), (i, j));
            let expected = Colormap::Viridis.map(m[[i, j]], (0.0, 1.0));
            assert_eq!(img.at(x, y), expected, "cell ({i}, {j})");
        }
    }
    assert_eq!(
        img.at(
            cell_center(raster, (3, 4), (2, 3)).0,
            cell_center(raster, (3, 4), (2, 3)).1
        ),
        MISSING
    );
}

#[test]
fn heatmap_clamps_to_the_range_and_maps_other_colour_maps() {
    let m = array![[-5.0, 0.0], [0.0, 5.0]];
    let fig = Heatmap {
        range: Some((-1.0, 1.0)),
        colormap: Colormap::BlueWhiteRed,
        ..Heatmap::default()
    };
    let img = Image::decode(one(&m, &[], fig));
    let raster = img.raster(Colormap::BlueWhiteRed.at(0.0));
    let (x, y) = cell_center(raster, (2, 2), (1, 1));
    assert_eq!(img.at(x, y), Colormap::BlueWhiteRed.at(1.0));
    let (x, y) = cell_center(raster, (2, 2), (0, 1));
    assert_eq!(img.at(x, y), Colormap::BlueWhiteRed.at(0.5));
}

#[test]
fn heatmap_without_finite_values_is_all_missing_and_huge_spans_are_errors() {
    let m = Array2::from_elem((3, 3), f64::NAN);
    let img = Image::decode(one(&m, &[], Heatmap::default()));
    assert!(img.count(MISSING) > 500 * 500);
    let wide = array![[-f64::MAX, f64::MAX]];
    let err = one(&wide, &[], Heatmap::default()).unwrap_err();
    assert!(matches!(err, FigureError::Invalid(..)), "{err}");
    let fig = Heatmap {
        range: Some((-f64::MAX, f64::MAX)),
        ..Heatmap::default()
    };
    assert!(matches!(one(&m, &[], fig), Err(FigureError::Invalid(..))));
}

#[test]
fn heatmap_draws_cluster_boundaries_between_blocks() {
    let m = Array2::zeros((4, 4));
    let fig = Heatmap {
        range: Some((0.0, 1.0)),
        ..Heatmap::default()
    };
    let img = Image::decode(one(&m, &[0, 2, 4], fig));
    let raster = img.raster(Colormap::Viridis.at(0.0));
    let (x0, y0, w, h) = raster;
    // Vertical line before column 2 and horizontal line before row 2, in white over viridis.
    assert_eq!(img.at(x0 + w / 2, y0 + h / 8), Rgb(255, 255, 255));
    assert_eq!(img.at(x0 + w / 8, y0 + h / 2), Rgb(255, 255, 255));
    assert_eq!(
        img.at(x0 + w / 2 - 2, y0 + h / 8),
        Colormap::Viridis.at(0.0)
    );
    let (x, y) = cell_center(raster, (4, 4), (1, 1));
    assert_eq!(img.at(x, y), Colormap::Viridis.at(0.0));
}

#[test]
fn heatmap_sizes_from_one_to_two_thousand() {
    for n in [1, 2, 27, 350, 2000] {
        let m = Array2::from_shape_fn((n, n), |(i, j)| ((i + j) % 7) as f64);
        let fig = Heatmap {
            title: "size",
            x_label: "j",
            y_label: "i",
            ..Heatmap::default()
        };
        let img = Image::decode(one(&m, &[], fig));
        assert!(
            img.width <= 1000 && img.height <= 1000,
            "n = {n}: {}x{}",
            img.width,
            img.height
        );
        assert!(img.width >= 600, "n = {n}: {} px wide", img.width);
    }
}

#[test]
fn heatmap_of_a_single_row_is_a_strip_with_its_colour_bar_beside_it() {
    let m = Array2::from_shape_fn((1, 148), |(_, j)| j as f64);
    let fig = Heatmap {
        x_label: "position",
        value_label: "value",
        ..Heatmap::default()
    };
    let img = Image::decode(one(&m, &[], fig));
    assert!(
        img.height * 2 < img.width,
        "{}x{} is a strip",
        img.width,
        img.height
    );
    // The colour bar starts level with the strip, right of it, and runs on below it: it is at
    // least 160 pixels long, the strip 56 pixels thick.
    let (x, y) = img
        .find(Colormap::Viridis.at(1.0))
        .expect("the strip's last cell");
    let viridis: Vec<Rgb> = (0..=1000)
        .map(|t| Colormap::Viridis.at(f64::from(t) / 1000.0))
        .collect();
    let bar: Vec<usize> = (0..img.width)
        .filter(|&c| viridis.contains(&img.at(c, y + 120)))
        .collect();
    assert!(
        bar.len() > 15 && bar[0] > x,
        "bar columns {bar:?}, strip ends at {x}"
    );
}

#[test]
fn several_panels_share_one_colour_bar_over_panels_of_different_sizes() {
    let a = Array2::from_elem((27, 27), 1.0);
    let b = Array2::from_elem((30, 30), 0.0);
    let panels = [
        HeatmapPanel {
            subtitle: "after scene 1",
            ..HeatmapPanel::new(a.view())
        },
        HeatmapPanel {
            subtitle: "after scene 351",
            boundaries: &[7],
            ..HeatmapPanel::new(b.view())
        },
    ];
    let fig = Heatmap {
        panels: &panels,
        title: "C",
        x_label: "entry j",
        y_label: "entry i",
        value_label: "P",
        ..Heatmap::default()
    };
    let img = Image::decode(heatmap(&fig));
    assert!(img.width > img.height, "panels side by side");
    assert!(
        img.count(Colormap::Viridis.at(1.0)) > 200 * 200,
        "first panel at the top of the shared range"
    );
    assert!(
        img.count(Colormap::Viridis.at(0.0)) > 200 * 200,
        "second panel at the bottom"
    );
    let empty = Heatmap { panels: &[], ..fig };
    assert!(matches!(heatmap(&empty), Err(FigureError::Empty(_))));
}

#[test]
fn scene_1d_is_a_bar_chart_with_coloured_object() {
    let values = Array2::from_elem((1, 150), 0.8);
    let mut labels = Array2::from_elem((1, 150), -1);
    labels.slice_mut(ndarray::s![.., 60..100]).fill(0);
    let points = [(0.0, 10.0), (0.0, 70.0)];
    let fig = Scene {
        title: "1D",
        x_label: "element",
        y_label: "value",
        points: &points,
        ..Scene::new(values.view(), labels.view())
    };
    let img = Image::decode(scene(&fig));
    assert!(img.width > img.height);
    let object = img.count(Rgb(0, 114, 178));
    let background = img.count(Rgb(165, 165, 165));
    assert!(
        object > 1000 && background > object,
        "object {object} px, background {background} px"
    );
}

#[test]
fn scene_2d_tints_objects_while_keeping_values() {
    let values = Array2::from_shape_fn((20, 20), |(i, _)| if i < 10 { 0.5 } else { 1.0 });
    let mut labels = Array2::from_elem((20, 20), -1);
    labels.slice_mut(ndarray::s![5..15, 5..15]).fill(1);
    let img = Image::decode(scene(&Scene {
        title: "2D",
        ..Scene::new(values.view(), labels.view())
    }));
    let orange = Rgb(230, 159, 0);
    let grey = Rgb(128, 128, 128);
    assert_ne!(
        shade(orange, 0.5),
        shade(grey, 0.5),
        "same value, different hue"
    );
    assert_ne!(
        shade(orange, 0.5),
        shade(orange, 1.0),
        "same hue, different value"
    );
    for c in [
        shade(grey, 0.5),
        shade(grey, 1.0),
        shade(orange, 0.5),
        shade(orange, 1.0),
    ] {
        assert!(img.count(c) > 1000, "{c:?} drawn");
    }
}

#[test]
fn scene_with_many_objects_keeps_a_short_legend() {
    let values = Array2::from_elem((10, 10), 0.5);
    let labels = Array2::from_shape_fn((10, 10), |(i, j)| (i * 10 + j) as i32 * 1000);
    let img = Image::decode(scene(&Scene::new(values.view(), labels.view())));
    assert!(img.height < 1000, "legend capped: {} px tall", img.height);
}

#[test]
fn binary_map_of_a_1d_world_is_a_strip() {
    let data = Array2::from_shape_fn((1, 148), |(_, j)| j % 5 == 0);
    let fig = BinaryMap {
        data: data.view(),
        title: "salient",
        x_label: "m",
        y_label: "",
        true_label: "salient",
        false_label: "not",
    };
    let img = Image::decode(binary_map(&fig));
    assert!(img.height * 2 < img.width);
    assert!(img.count(TRUE_COLOR) > 0 && img.count(FALSE_COLOR) > img.count(TRUE_COLOR));
}

#[test]
fn line_band_and_histogram_draw_their_data() {
    let x = [0.0, 0.01, 0.05, 0.1, 0.2];
    let mean = [0.9, 0.85, 0.7, 0.6, 0.4];
    let lower = mean.map(|m| m - 0.05);
    let upper = mean.map(|m| m + 0.05);
    let series = [Series {
        label: "sim 1",
        x: &x,
        mean: &mean,
        lower: &lower,
        upper: &upper,
    }];
    let fig = LineBand {
        series: &series,
        title: "t",
        x_label: "p_env",
        y_label: "ARI",
    };
    let img = Image::decode(line_band(&fig));
    assert!(
        img.count(Rgb(0, 114, 178)) > 500,
        "line and markers in the first palette colour"
    );

    let values: Vec<f64> = (0..500).map(|i| f64::from(i % 37)).collect();
    let fig = Histogram {
        values: &values,
        title: "h",
        x_label: "v",
        y_label: "count",
    };
    assert!(Image::decode(histogram(&fig)).count(Rgb(0, 114, 178)) > 10_000);
    let constant = Histogram {
        values: &[3.0; 20],
        ..fig.clone()
    };
    Image::decode(histogram(&constant));
}

/// The bins of a histogram: the runs of bar colour along its lowest row.
fn bars(fig: &Histogram) -> usize {
    let img = Image::decode(histogram(fig));
    let bar = Rgb(0, 114, 178);
    let bottom = (0..img.height)
        .rev()
        .find(|&y| img.count_row(y, bar) > 0)
        .unwrap();
    let row: Vec<bool> = (0..img.width).map(|x| img.at(x, bottom) == bar).collect();
    row.windows(2).filter(|w| w[1] && !w[0]).count() + usize::from(row[0])
}

#[test]
fn histogram_bins_follow_freedman_diaconis_sturges_or_whole_numbers() {
    let fig = |values| Histogram {
        values,
        title: "",
        x_label: "",
        y_label: "",
    };
    // IQR = 0.4995 over 1000 values, width = 2 IQR / 10 ≈ 0.0999: 10 bins, all filled.
    let uniform: Vec<f64> = (0..1000).map(|i| f64::from(i) / 1000.0).collect();
    assert_eq!(bars(&fig(&uniform)), 10);
    // Zero IQR: Sturges' 5 bins over [1.5, 2.5] (an empty bin still draws its baseline).
    let mut tied = vec![1.5; 15];
    tied.push(2.5);
    assert_eq!(bars(&fig(&tied)), 5);
    // Equal values: one bin. Whole numbers 15..=38: Freedman–Diaconis' 2.4 rounded to bins
    // of width 2 from 14.5, 12 of them.
    assert_eq!(bars(&fig(&[2.5; 10])), 1);
    let whole: Vec<f64> = (0..1000).map(|i| f64::from(15 + i % 24)).collect();
    assert_eq!(bars(&fig(&whole)), 12);
}

fn assert_one_line(err: &FigureError) {
    let message = err.to_string();
    assert!(!message.contains('\n'), "{message:?} is one line");
}

#[test]
fn bad_input_gives_one_line_errors() {
    let empty = Array2::<f64>::zeros((0, 3));
    let err = one(&empty, &[], Heatmap::default()).unwrap_err();
    assert!(matches!(err, FigureError::Empty(_)));
    assert_one_line(&err);

    let m = Array2::<f64>::zeros((3, 3));
    for range in [(1.0, 1.0), (2.0, 1.0), (0.0, f64::NAN)] {
        let fig = Heatmap {
            range: Some(range),
            ..Heatmap::default()
        };
        let err = one(&m, &[], fig).unwrap_err();
        assert!(matches!(err, FigureError::Invalid(..)), "{range:?}: {err}");
    }
    let err = one(&m, &[4], Heatmap::default()).unwrap_err();
    assert!(matches!(err, FigureError::Invalid(..)));

    // Block sums: one per block, 1 ..= min(n, MAX_BLOCKS) blocks a side, a positive divisor.
    let sums = [1, 2, 3, 4];
    let block_sums = |blocks, divisor, sums| {
        let panel = HeatmapPanel::new(Matrix::BlockSums {
            rows: 3,
            cols: 3,
            blocks,
            divisor,
            sums,
        });
        let panels = [panel];
        heatmap(&Heatmap {
            panels: &panels,
            ..Heatmap::default()
        })
    };
    assert!(block_sums((2, 2), 1.0, &sums).is_ok());
    for (blocks, divisor, sums) in [
        ((2, 2), 1.0, &sums[..3]),
        ((4, 1), 1.0, &sums[..]),
        ((0, 2), 1.0, &sums[..0]),
        ((2, 2), 0.0, &sums[..]),
    ] {
        let err = block_sums(blocks, divisor, sums).unwrap_err();
        assert!(matches!(err, FigureError::Invalid(..)), "{blocks:?}: {err}");
        assert_one_line(&err);
    }

    let values = Array2::from_elem((4, 4), 0.5);
    let labels = Array2::from_elem((4, 5), -1);
    let err = scene(&Scene::new(values.view(), labels.view())).unwrap_err();
    assert!(matches!(err, FigureError::ShapeMismatch(..)));
    assert_one_line(&err);
    let mut nan = values.clone();
    nan[[1, 1]] = f64::NAN;
    let labels = Array2::from_elem((4, 4), -1);
    let err = scene(&Scene::new(nan.view(), labels.view())).unwrap_err();
    assert!(matches!(err, FigureError::NonFinite(..)));
    let bad_labels = Array2::from_elem((4, 4), -2);
    assert!(matches!(
        scene(&Scene::new(values.view(), bad_labels.view())),
        Err(FigureError::Invalid(..))
    ));

    let x = [0.0, 1.0];
    let short = [0.5];
    let ok = [0.5, 0.5];
    let series = [Series {
        label: "s",
        x: &x,
        mean: &short,
        lower: &ok,
        upper: &ok,
    }];
    let fig = LineBand {
        series: &series,
        title: "",
        x_label: "",
        y_label: "",
    };
    assert!(matches!(
        line_band(&fig),
        Err(FigureError::ShapeMismatch(..))
    ));
    let with_nan = [0.5, f64::NAN];
    let series = [Series {
        label: "s",
        x: &x,
        mean: &with_nan,
        lower: &ok,
        upper: &ok,
    }];
    assert!(matches!(
        line_band(&LineBand {
            series: &series,
            ..fig.clone()
        }),
        Err(FigureError::NonFinite(..))
    ));
    let backwards = [1.0, 0.0];
    let series = [Series {
        label: "s",
        x: &backwards,
        mean: &ok,
        lower: &ok,
        upper: &ok,
    }];
    assert!(matches!(
        line_band(&LineBand {
            series: &series,
            ..fig.clone()
        }),
        Err(FigureError::Invalid(..))
    ));
    assert!(matches!(
        line_band(&LineBand { series: &[], ..fig }),
        Err(FigureError::Empty(..))
    ));

    let hist = Histogram {
        values: &[],
        title: "",
        x_label: "",
        y_label: "",
    };
    assert!(matches!(histogram(&hist), Err(FigureError::Empty(..))));
    let hist = Histogram {
        values: &[1.0, f64::INFINITY],
        ..hist
    };
    assert!(matches!(histogram(&hist), Err(FigureError::NonFinite(..))));

    let no_cells = Array2::from_elem((0, 0), false);
    let fig = BinaryMap {
        data: no_cells.view(),
        title: "",
        x_label: "",
        y_label: "",
        true_label: "",
        false_label: "",
    };
    assert!(matches!(binary_map(&fig), Err(FigureError::Empty(..))));
}

#[test]
fn line_band_axes_fit_the_lines_and_bands() {
    let x = [0.0, 1.0, 2.0, 3.0];
    let mean = [-1.0, 0.5, 2.0, 0.5];
    let lower = mean.map(|m| m - 0.3);
    let upper = mean.map(|m| m + 0.3);
    let series = [Series {
        label: "",
        x: &x,
        mean: &mean,
        lower: &lower,
        upper: &upper,
    }];
    let fig = LineBand {
        series: &series,
        title: "",
        x_label: "",
        y_label: "",
    };
    let img = Image::decode(line_band(&fig));
    // The plot frame: the rows holding a long run of the frame colour.
    let frame = Rgb(30, 30, 30);
    let frame_rows: Vec<usize> = (0..img.height)
        .filter(|&y| img.count_row(y, frame) > 500)
        .collect();
    let (top, bottom) = (frame_rows[0], frame_rows[frame_rows.len() - 1]);
    let line = Rgb(0, 114, 178);
    let rows: Vec<usize> = (0..img.height)
        .filter(|&y| img.count_row(y, line) > 0)
        .collect();
    assert!(rows.len() > 100, "the line is drawn");
    assert!(
        rows[0] > top + 5 && rows[rows.len() - 1] + 5 < bottom,
        "line rows {:?} inside the frame {top}..{bottom}, off its edges",
        (rows[0], rows[rows.len() - 1])
    );
    // No band or line is legend: nothing is tinted right of the plot.
    let tinted = |c: Rgb| i32::from(c.2) > i32::from(c.0) + 20;
    let right = (0..img.width)
        .rev()
        .find(|&x| (0..img.height).filter(|&y| img.at(x, y) == frame).count() > 300)
        .unwrap();
    assert!((right + 1..img.width).all(|x| (0..img.height).all(|y| !tinted(img.at(x, y)))));
}

#[test]
fn a_long_title_is_set_smaller_and_never_widens_the_figure() {
    let m = Array2::from_elem((5, 5), 0.5);
    let short = Image::decode(one(
        &m,
        &[],
        Heatmap {
            title: "C",
            ..Heatmap::default()
        },
    ));
    let title = "a title far too long for its figure, ".repeat(3);
    let long = Image::decode(one(
        &m,
        &[],
        Heatmap {
            title: &title,
            ..Heatmap::default()
        },
    ));
    assert_eq!((long.width, long.height), (short.width, short.height));
    // The title is drawn: its dark pixels run across most of the width, inside the margins.
    let inked = |x: usize| (0..40).any(|y| long.at(x, y).0 < 100);
    let columns: Vec<usize> = (0..long.width).filter(|&x| inked(x)).collect();
    assert!(
        columns.len() > long.width / 2,
        "{} inked columns",
        columns.len()
    );
    assert!(columns[0] >= 18 && *columns.last().unwrap() < long.width - 18);
}

#[test]
fn small_matrices_get_exact_integer_cells_and_pixels_show_the_cell_under_their_centre() {
    // (rows, cols) -> the panel's pixels: 27 cells of 23 pixels (640 / 27 = 23.7 rounds down),
    // 20 × 10 cells of 32, and 350 cells over 640 pixels (1.83 each, not rounded).
    for ((rows, cols), size) in [
        ((27, 27), (621, 621)),
        ((10, 20), (640, 320)),
        ((350, 350), (640, 640)),
    ] {
        let m = Array2::from_shape_fn(
            (rows, cols),
            |(i, j)| if i == 0 && j == 0 { 0.0 } else { 1.0 },
        );
        let img = Image::decode(one(
            &m,
            &[],
            Heatmap {
                range: Some((0.0, 1.0)),
                ..Heatmap::default()
            },
        ));
        let (x0, y0, w, h) = img.raster(Colormap::Viridis.at(0.0));
        assert_eq!((w, h), size, "{rows} x {cols}");
        // The pixel at (x, y) shows cell ((y + 0.5) rows / h, (x + 0.5) cols / w).
        let low = (0..w)
            .filter(|&x| img.at(x0 + x, y0) == Colormap::Viridis.at(0.0))
            .count();
        assert_eq!(low, (0..w).filter(|&x| (2 * x + 1) * cols < 2 * w).count());
    }
}
