//! Behaviour of the figures as seen in the PNG files they write.

use std::fs;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use ndarray::{Array2, array};
use umwelt_figures::{
    BinaryMap, Bins, Colormap, FALSE_COLOR, FigureError, Heatmap, HeatmapPanel, Histogram,
    LineBand, MISSING, PanelGrid, Rgb, Scene, Series, TRUE_COLOR, binary_map, heatmap, histogram,
    line_band, panel_grid, scene, shade,
};

/// A fresh directory for one test, removed when dropped.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> TempDir {
        let dir =
            std::env::temp_dir().join(format!("umwelt-figures-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }
    fn file(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
    fn entries(&self) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(&self.0)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

/// A decoded RGB image.
struct Image {
    width: usize,
    height: usize,
    pixels: Vec<u8>,
}

impl Image {
    fn read(path: &Path) -> Image {
        let decoder = png::Decoder::new(BufReader::new(fs::File::open(path).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut pixels).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        assert_eq!(info.bit_depth, png::BitDepth::Eight);
        pixels.truncate(info.buffer_size());
        Image {
            width: info.width as usize,
            height: info.height as usize,
            pixels,
        }
    }
    fn at(&self, x: usize, y: usize) -> Rgb {
        let i = (y * self.width + x) * 3;
        Rgb(self.pixels[i], self.pixels[i + 1], self.pixels[i + 2])
    }
    fn count(&self, color: Rgb) -> usize {
        self.pixels
            .chunks(3)
            .filter(|p| Rgb(p[0], p[1], p[2]) == color)
            .count()
    }
    /// The first pixel of `color` in reading order.
    fn find(&self, color: Rgb) -> Option<(usize, usize)> {
        let i = self
            .pixels
            .chunks(3)
            .position(|p| Rgb(p[0], p[1], p[2]) == color)?;
        Some((i % self.width, i / self.width))
    }
    /// The cell area of a single-panel matrix figure whose top-left cell has colour `first`:
    /// from that cell's first pixel right and down to the frame.
    fn raster(&self, first: Rgb) -> (usize, usize, usize, usize) {
        const FRAME: Rgb = Rgb(30, 30, 30);
        let (x0, y0) = self.find(first).expect("top-left cell colour present");
        let w = (x0..self.width)
            .take_while(|&x| self.at(x, y0) != FRAME)
            .count();
        let h = (y0..self.height)
            .take_while(|&y| self.at(x0, y) != FRAME)
            .count();
        (x0, y0, w, h)
    }
}

fn cell_center(
    (x0, y0, w, h): (usize, usize, usize, usize),
    (rows, cols): (usize, usize),
    (i, j): (usize, usize),
) -> (usize, usize) {
    (
        x0 + (2 * j + 1) * w / (2 * cols),
        y0 + (2 * i + 1) * h / (2 * rows),
    )
}

#[test]
fn heatmap_cells_have_the_colour_map_colours_with_row_0_on_top() {
    let dir = TempDir::new("heatmap-cells");
    let path = dir.file("m.png");
    // Values rise in reading order; the last cell is missing.
    let mut m = Array2::from_shape_fn((3, 4), |(i, j)| (i * 4 + j) as f64 / 11.0);
    m[[2, 3]] = f64::NAN;
    let fig = Heatmap {
        title: "known",
        x_label: "j",
        y_label: "i",
        range: Some((0.0, 1.0)),
        ..Heatmap::new(m.view())
    };
    heatmap(&path, &fig).unwrap();
    let img = Image::read(&path);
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
    let dir = TempDir::new("heatmap-clamp");
    let path = dir.file("m.png");
    let m = array![[-5.0, 0.0], [0.0, 5.0]];
    let fig = Heatmap {
        range: Some((-1.0, 1.0)),
        colormap: Colormap::BlueWhiteRed,
        ..Heatmap::new(m.view())
    };
    heatmap(&path, &fig).unwrap();
    let img = Image::read(&path);
    let raster = img.raster(Colormap::BlueWhiteRed.at(0.0));
    let (x, y) = cell_center(raster, (2, 2), (1, 1));
    assert_eq!(img.at(x, y), Colormap::BlueWhiteRed.at(1.0));
    let (x, y) = cell_center(raster, (2, 2), (0, 1));
    assert_eq!(img.at(x, y), Colormap::BlueWhiteRed.at(0.5));
}

#[test]
fn heatmap_without_finite_values_is_all_missing_and_huge_spans_are_errors() {
    let dir = TempDir::new("heatmap-nan");
    let path = dir.file("nan.png");
    let m = Array2::from_elem((3, 3), f64::NAN);
    heatmap(&path, &Heatmap::new(m.view())).unwrap();
    assert!(Image::read(&path).count(MISSING) > 500 * 500);
    let wide = array![[-f64::MAX, f64::MAX]];
    let err = heatmap(&dir.file("wide.png"), &Heatmap::new(wide.view())).unwrap_err();
    assert!(matches!(err, FigureError::Invalid { .. }), "{err}");
    let err = heatmap(
        &dir.file("wide.png"),
        &Heatmap {
            range: Some((-f64::MAX, f64::MAX)),
            ..Heatmap::new(m.view())
        },
    );
    assert!(matches!(err, Err(FigureError::Invalid { .. })));
}

#[test]
fn heatmap_draws_cluster_boundaries_between_blocks() {
    let dir = TempDir::new("heatmap-boundaries");
    let path = dir.file("m.png");
    let m = Array2::zeros((4, 4));
    heatmap(
        &path,
        &Heatmap {
            range: Some((0.0, 1.0)),
            boundaries: &[0, 2, 4],
            ..Heatmap::new(m.view())
        },
    )
    .unwrap();
    let img = Image::read(&path);
    let raster = img.raster(Colormap::Viridis.at(0.0));
    let (x0, y0, w, h) = raster;
    // Vertical line before column 2 and horizontal line before row 2, in white over viridis.
    assert_eq!(img.at(x0 + w / 2, y0 + h / 8), Rgb::WHITE);
    assert_eq!(img.at(x0 + w / 8, y0 + h / 2), Rgb::WHITE);
    assert_eq!(
        img.at(x0 + w / 2 - 2, y0 + h / 8),
        Colormap::Viridis.at(0.0)
    );
    let (x, y) = cell_center(raster, (4, 4), (1, 1));
    assert_eq!(img.at(x, y), Colormap::Viridis.at(0.0));
}

#[test]
fn heatmap_sizes_from_one_to_two_thousand() {
    let dir = TempDir::new("heatmap-sizes");
    for n in [1, 2, 27, 350, 2000] {
        let path = dir.file(&format!("n{n}.png"));
        let m = Array2::from_shape_fn((n, n), |(i, j)| ((i + j) % 7) as f64);
        heatmap(
            &path,
            &Heatmap {
                title: "size",
                x_label: "j",
                y_label: "i",
                ..Heatmap::new(m.view())
            },
        )
        .unwrap();
        let img = Image::read(&path);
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
fn heatmap_of_a_single_row_is_a_strip_with_a_colour_bar_below() {
    let dir = TempDir::new("heatmap-strip");
    let path = dir.file("strip.png");
    let m = Array2::from_shape_fn((1, 148), |(_, j)| j as f64);
    heatmap(
        &path,
        &Heatmap {
            x_label: "position",
            value_label: "value",
            ..Heatmap::new(m.view())
        },
    )
    .unwrap();
    let img = Image::read(&path);
    assert!(
        img.height * 2 < img.width,
        "{}x{} is a strip",
        img.width,
        img.height
    );
    assert!(img.count(Colormap::Viridis.at(1.0)) > 0);
}

#[test]
fn panel_grid_shares_one_colour_bar_over_panels_of_different_sizes() {
    let dir = TempDir::new("panel-grid");
    let path = dir.file("grid.png");
    let a = Array2::from_elem((27, 27), 1.0);
    let b = Array2::from_elem((30, 30), 0.0);
    let panels = [
        HeatmapPanel {
            data: a.view(),
            subtitle: "after scene 1",
            boundaries: &[],
        },
        HeatmapPanel {
            data: b.view(),
            subtitle: "after scene 351",
            boundaries: &[7],
        },
    ];
    let fig = PanelGrid {
        panels: &panels,
        columns: 0,
        title: "C",
        x_label: "entry j",
        y_label: "entry i",
        value_label: "P",
        range: None,
        colormap: Colormap::Viridis,
    };
    panel_grid(&path, &fig).unwrap();
    let img = Image::read(&path);
    assert!(img.width > img.height, "panels side by side");
    assert!(
        img.count(Colormap::Viridis.at(1.0)) > 200 * 200,
        "first panel at the top of the shared range"
    );
    assert!(
        img.count(Colormap::Viridis.at(0.0)) > 200 * 200,
        "second panel at the bottom"
    );
    let empty = PanelGrid { panels: &[], ..fig };
    assert!(matches!(
        panel_grid(&dir.file("none.png"), &empty),
        Err(FigureError::Empty { .. })
    ));
}

#[test]
fn scene_1d_is_a_bar_chart_with_coloured_object() {
    let dir = TempDir::new("scene-1d");
    let path = dir.file("scene.png");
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
    scene(&path, &fig).unwrap();
    let img = Image::read(&path);
    assert!(img.width > img.height);
    let object = img.count(Rgb(0, 114, 178));
    let background = img.count(Rgb::grey(165));
    assert!(
        object > 1000 && background > object,
        "object {object} px, background {background} px"
    );
}

#[test]
fn scene_2d_tints_objects_while_keeping_values() {
    let dir = TempDir::new("scene-2d");
    let path = dir.file("scene.png");
    let values = Array2::from_shape_fn((20, 20), |(i, _)| if i < 10 { 0.5 } else { 1.0 });
    let mut labels = Array2::from_elem((20, 20), -1);
    labels.slice_mut(ndarray::s![5..15, 5..15]).fill(1);
    scene(
        &path,
        &Scene {
            title: "2D",
            ..Scene::new(values.view(), labels.view())
        },
    )
    .unwrap();
    let img = Image::read(&path);
    let orange = Rgb(230, 159, 0);
    let grey = Rgb::grey(128);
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
    let dir = TempDir::new("scene-many");
    let path = dir.file("scene.png");
    let values = Array2::from_elem((10, 10), 0.5);
    let labels = Array2::from_shape_fn((10, 10), |(i, j)| (i * 10 + j) as i32 * 1000);
    scene(&path, &Scene::new(values.view(), labels.view())).unwrap();
    let img = Image::read(&path);
    assert!(img.height < 1000, "legend capped: {} px tall", img.height);
}

#[test]
fn binary_map_of_a_1d_world_is_a_strip() {
    let dir = TempDir::new("binary");
    let path = dir.file("saliency.png");
    let data = Array2::from_shape_fn((1, 148), |(_, j)| j % 5 == 0);
    let fig = BinaryMap {
        data: data.view(),
        title: "salient",
        x_label: "m",
        y_label: "",
        true_label: "salient",
        false_label: "not",
    };
    binary_map(&path, &fig).unwrap();
    let img = Image::read(&path);
    assert!(img.height * 2 < img.width);
    assert!(img.count(TRUE_COLOR) > 0 && img.count(FALSE_COLOR) > img.count(TRUE_COLOR));
}

#[test]
fn line_band_and_histogram_draw_their_data() {
    let dir = TempDir::new("plots");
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
        y_range: None,
    };
    line_band(&dir.file("band.png"), &fig).unwrap();
    let img = Image::read(&dir.file("band.png"));
    assert!(
        img.count(Rgb(0, 114, 178)) > 500,
        "line and markers in the first palette colour"
    );

    let values: Vec<f64> = (0..500).map(|i| f64::from(i % 37)).collect();
    let fig = Histogram {
        values: &values,
        bins: Bins::Auto,
        title: "h",
        x_label: "v",
        y_label: "count",
    };
    histogram(&dir.file("hist.png"), &fig).unwrap();
    assert!(Image::read(&dir.file("hist.png")).count(Rgb(0, 114, 178)) > 10_000);
    let constant = Histogram {
        values: &[3.0; 20],
        ..fig.clone()
    };
    histogram(&dir.file("constant.png"), &constant).unwrap();
    let given = Histogram {
        bins: Bins::Edges(&[0.0, 10.0, 20.0]),
        ..fig
    };
    histogram(&dir.file("edges.png"), &given).unwrap();
}

fn assert_one_line_naming(err: &FigureError, file: &str) {
    let message = err.to_string();
    assert!(message.contains(file), "{message:?} names {file}");
    assert!(!message.contains('\n'), "{message:?} is one line");
}

#[test]
fn bad_input_gives_errors_naming_the_file() {
    let dir = TempDir::new("errors");
    let p = dir.file("bad.png");
    let empty = Array2::<f64>::zeros((0, 3));
    let err = heatmap(&p, &Heatmap::new(empty.view())).unwrap_err();
    assert!(matches!(err, FigureError::Empty { .. }));
    assert_one_line_naming(&err, "bad.png");

    let m = Array2::<f64>::zeros((3, 3));
    for range in [(1.0, 1.0), (2.0, 1.0), (0.0, f64::NAN)] {
        let err = heatmap(
            &p,
            &Heatmap {
                range: Some(range),
                ..Heatmap::new(m.view())
            },
        )
        .unwrap_err();
        assert!(
            matches!(err, FigureError::Invalid { .. }),
            "{range:?}: {err}"
        );
    }
    let err = heatmap(
        &p,
        &Heatmap {
            boundaries: &[4],
            ..Heatmap::new(m.view())
        },
    )
    .unwrap_err();
    assert!(matches!(err, FigureError::Invalid { .. }));

    let values = Array2::from_elem((4, 4), 0.5);
    let labels = Array2::from_elem((4, 5), -1);
    let err = scene(&p, &Scene::new(values.view(), labels.view())).unwrap_err();
    assert!(matches!(err, FigureError::ShapeMismatch { .. }));
    assert_one_line_naming(&err, "bad.png");
    let mut nan = values.clone();
    nan[[1, 1]] = f64::NAN;
    let labels = Array2::from_elem((4, 4), -1);
    let err = scene(&p, &Scene::new(nan.view(), labels.view())).unwrap_err();
    assert!(matches!(err, FigureError::NonFinite { .. }));
    let bad_labels = Array2::from_elem((4, 4), -2);
    assert!(matches!(
        scene(&p, &Scene::new(values.view(), bad_labels.view())),
        Err(FigureError::Invalid { .. })
    ));
    let object_1 = Array2::from_elem((4, 4), 1);
    let named = Scene {
        object_names: &["only one"],
        ..Scene::new(values.view(), object_1.view())
    };
    assert!(matches!(
        scene(&p, &named),
        Err(FigureError::Invalid { .. })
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
        y_range: None,
    };
    assert!(matches!(
        line_band(&p, &fig),
        Err(FigureError::ShapeMismatch { .. })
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
        line_band(
            &p,
            &LineBand {
                series: &series,
                ..fig.clone()
            }
        ),
        Err(FigureError::NonFinite { .. })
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
        line_band(
            &p,
            &LineBand {
                series: &series,
                ..fig.clone()
            }
        ),
        Err(FigureError::Invalid { .. })
    ));
    assert!(matches!(
        line_band(&p, &LineBand { series: &[], ..fig }),
        Err(FigureError::Empty { .. })
    ));

    let hist = Histogram {
        values: &[],
        bins: Bins::Auto,
        title: "",
        x_label: "",
        y_label: "",
    };
    assert!(matches!(
        histogram(&p, &hist),
        Err(FigureError::Empty { .. })
    ));
    let hist = Histogram {
        values: &[1.0, f64::INFINITY],
        ..hist
    };
    assert!(matches!(
        histogram(&p, &hist),
        Err(FigureError::NonFinite { .. })
    ));

    let no_cells = Array2::from_elem((0, 0), false);
    let fig = BinaryMap {
        data: no_cells.view(),
        title: "",
        x_label: "",
        y_label: "",
        true_label: "",
        false_label: "",
    };
    assert!(matches!(
        binary_map(&p, &fig),
        Err(FigureError::Empty { .. })
    ));

    assert_eq!(
        dir.entries(),
        Vec::<String>::new(),
        "no file written on bad input"
    );
}

#[test]
fn writes_are_atomic_and_leave_no_temporary_file() {
    let dir = TempDir::new("atomic");
    let path = dir.file("C.png");
    let m = Array2::from_elem((5, 5), 0.5);
    heatmap(&path, &Heatmap::new(m.view())).unwrap();
    let first = fs::read(&path).unwrap();
    // Overwriting replaces the file whole.
    let other = Array2::from_elem((9, 9), 0.1);
    heatmap(
        &path,
        &Heatmap {
            title: "again",
            ..Heatmap::new(other.view())
        },
    )
    .unwrap();
    assert_ne!(fs::read(&path).unwrap(), first);
    Image::read(&path);
    assert_eq!(dir.entries(), vec!["C.png".to_owned()]);

    let missing = dir.file("no/such/dir/C.png");
    let err = heatmap(&missing, &Heatmap::new(m.view())).unwrap_err();
    assert!(matches!(err, FigureError::Io { .. }));
    assert_one_line_naming(&err, "no/such/dir/C.png");
    assert_eq!(dir.entries(), vec!["C.png".to_owned()]);
}

#[test]
fn line_band_clips_lines_and_bands_to_a_given_y_range() {
    let dir = TempDir::new("clip");
    let path = dir.file("clipped.png");
    // Data from -1 to 2, drawn over (0, 1): the line leaves the plot at both ends.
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
        y_range: Some((0.0, 1.0)),
    };
    line_band(&path, &fig).unwrap();
    let img = Image::read(&path);
    // The plot frame: the rows holding a long run of the frame colour.
    let frame_rows: Vec<usize> = (0..img.height)
        .filter(|&y| {
            (0..img.width)
                .filter(|&x| img.at(x, y) == Rgb(30, 30, 30))
                .count()
                > 500
        })
        .collect();
    let (top, bottom) = (frame_rows[0], frame_rows[frame_rows.len() - 1]);
    let line = Rgb(0, 114, 178);
    let rows: Vec<usize> = (0..img.height)
        .filter(|&y| (0..img.width).any(|x| img.at(x, y) == line))
        .collect();
    assert!(rows.len() > 100, "the line is drawn");
    assert!(
        rows[0] + 1 >= top && rows[rows.len() - 1] <= bottom + 1,
        "line rows {:?} inside the frame {top}..{bottom} (its 3 px stroke may lap it by one)",
        (rows[0], rows[rows.len() - 1])
    );
    // The band is clipped, not pressed onto the plot's edge: around x = 2 it lies wholly
    // above the range (1.7 to 2.3), so the plot's column at x = 2 shows none of it.
    let frame_cols: Vec<usize> = (0..img.width)
        .filter(|&x| {
            (0..img.height)
                .filter(|&y| img.at(x, y) == Rgb(30, 30, 30))
                .count()
                > 300
        })
        .collect();
    let (left, right) = (frame_cols[0], frame_cols[frame_cols.len() - 1]);
    let at_2 = left + ((2.0 + 0.12) / 3.24 * (right - left) as f64).round() as usize;
    let tinted = |c: Rgb| i32::from(c.2) > i32::from(c.0) + 20;
    let band_at_2: Vec<usize> = (top + 1..bottom)
        .filter(|&y| tinted(img.at(at_2, y)))
        .collect();
    assert!(
        band_at_2.is_empty(),
        "band at x = 2 (column {at_2} of {left}..{right}): {band_at_2:?}"
    );
    assert!(
        (0..top).all(|y| (0..img.width).all(|x| !tinted(img.at(x, y)))),
        "nor above the plot"
    );
}
