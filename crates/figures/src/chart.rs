//! A chart with continuous axes: the plot area with grid lines, ticks, labels and a key on the
//! right, shared by the line, histogram and 1D scene figures.

use crate::axes::{self, AXIS, Frame, GRID, Scale, Side};
use crate::canvas::{Canvas, Rect, Rgb};
use crate::key::{Key, Placement, expand};

/// Size of the plot area of a chart.
pub(crate) const PLOT_SIZE: (f64, f64) = (640.0, 420.0);
/// Gap between the plot and a key on its right.
const KEY_GAP: f64 = 24.0;

/// How the x axis is ticked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum XTicks {
    /// Nice values of the x scale.
    Values,
    /// Integer element indices `0..n`, element `i` spanning `[i, i + 1)` in scale units.
    Indices(usize),
}

/// What a chart shows apart from its data.
pub(crate) struct ChartSpec<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub plot_size: (f64, f64),
    /// Data range of each axis; must be finite with `lo < hi`.
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
    pub x_ticks: XTicks,
    pub key: Option<Key>,
}

/// A chart being drawn: draw the data on `canvas` (clipped to `plot`) through the scales `x`
/// and `y`, then call [`Chart::finish`].
pub(crate) struct Chart {
    pub canvas: Canvas,
    pub plot: Rect,
    pub x: Scale,
    pub y: Scale,
    x_ticks: Vec<(f64, String)>,
    y_ticks: Vec<(f64, String)>,
    key: Option<Key>,
}

impl Chart {
    /// Lays the chart out, draws the background grid and clips drawing to the plot area.
    pub fn new(spec: ChartSpec) -> Chart {
        let (w, h) = spec.plot_size;
        // Tick labels depend only on the ranges and lengths, not on where the plot lands.
        let y_probe = Scale {
            lo: spec.y_range.0,
            hi: spec.y_range.1,
            px_lo: h,
            px_hi: 0.0,
        };
        let y_target = ((h / 50.0) as usize).clamp(2, 10);
        let y_tick_width = axes::max_label_width(y_probe.ticks(y_target).iter().map(|t| &t.1));
        let key_width = spec
            .key
            .as_ref()
            .map_or(0.0, |k| KEY_GAP + k.size(Placement::Right, h).0);
        let frame = Frame {
            title: spec.title,
            x_label: spec.x_label,
            y_label: spec.y_label,
            plot_size: (w, h),
            y_tick_width,
            right: key_width,
        };
        let ((width, height), plot) = frame.layout();
        let key_height = spec
            .key
            .as_ref()
            .map_or(0.0, |k| k.size(Placement::Right, h).1);
        let height = height.max((plot.y + key_height + axes::MARGIN).ceil() as u32);
        let mut canvas = Canvas::new(width, height, Rgb::WHITE);
        frame.draw_labels(&mut canvas, plot);

        let x = Scale {
            lo: spec.x_range.0,
            hi: spec.x_range.1,
            px_lo: plot.x,
            px_hi: plot.right(),
        };
        let y = Scale {
            lo: spec.y_range.0,
            hi: spec.y_range.1,
            px_lo: plot.bottom(),
            px_hi: plot.y,
        };
        let x_ticks = match spec.x_ticks {
            XTicks::Values => x.ticks(((w / 90.0) as usize).clamp(2, 10)),
            XTicks::Indices(n) => axes::index_ticks(n, w)
                .into_iter()
                .map(|i| (x.px(i as f64 + 0.5), i.to_string()))
                .collect(),
        };
        let y_ticks = y.ticks(y_target);
        for (px, _) in &x_ticks {
            canvas.fill_rect(
                Rect {
                    x: axes::pixel_of(*px),
                    y: plot.y,
                    w: 1.0,
                    h: plot.h,
                },
                GRID,
                1.0,
            );
        }
        for (py, _) in &y_ticks {
            canvas.fill_rect(
                Rect {
                    x: plot.x,
                    y: axes::pixel_of(*py),
                    w: plot.w,
                    h: 1.0,
                },
                GRID,
                1.0,
            );
        }
        canvas.set_clip(Some(plot));
        Chart {
            canvas,
            plot,
            x,
            y,
            x_ticks,
            y_ticks,
            key: spec.key,
        }
    }

    /// Draws the frame, ticks and key over the data and returns the finished canvas.
    pub fn finish(mut self) -> Canvas {
        self.canvas.set_clip(None);
        let frame = expand(self.plot);
        self.canvas.stroke_rect(frame, AXIS, 1.0);
        axes::draw_ticks(&mut self.canvas, frame, Side::Left, &self.y_ticks);
        axes::draw_ticks(&mut self.canvas, frame, Side::Bottom, &self.x_ticks);
        if let Some(key) = &self.key {
            let origin = (frame.right() + KEY_GAP, self.plot.y);
            key.draw(&mut self.canvas, origin, Placement::Right, self.plot.h);
        }
        self.canvas
    }
}
