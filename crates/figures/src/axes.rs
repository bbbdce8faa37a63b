//! Axes: tick choice and formatting, tick marks, titles and axis labels, and the layout of a
//! figure around one plot area.

use crate::canvas::{Canvas, Rect, Rgb};
use crate::font::{Align, Orientation, TextStyle, draw_text};

/// Length of a tick mark, in pixels.
pub(crate) const TICK_LEN: f64 = 6.0;
/// Gap between a tick mark and its label.
pub(crate) const TICK_GAP: f64 = 4.0;
/// Gap between tick labels and the axis label, or between a title and the plot.
pub(crate) const LABEL_GAP: f64 = 10.0;
/// Empty border around the whole figure.
pub(crate) const MARGIN: f64 = 18.0;
/// Colour of axis frames and tick marks.
pub(crate) const AXIS: Rgb = Rgb(30, 30, 30);
/// Colour of grid lines.
pub(crate) const GRID: Rgb = Rgb(228, 228, 228);

/// About `target` "nice" tick values (1, 2 or 5 times a power of ten apart) within `lo..=hi`,
/// with their spacing. Requires finite `lo < hi`.
pub(crate) fn nice_ticks(lo: f64, hi: f64, target: usize) -> (Vec<f64>, f64) {
    let raw = (hi - lo) / target.max(1) as f64;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * magnitude)
        .find(|&s| s >= raw * 0.999)
        .unwrap_or(10.0 * magnitude);
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    let ticks = (first..=last)
        .map(|k| {
            let v = k as f64 * step;
            if v.abs() < step * 1e-9 { 0.0 } else { v }
        })
        .collect();
    (ticks, step)
}

/// `(lo, hi)` itself when `lo < hi`; otherwise a range centred on `lo`, half as wide as
/// `|lo|` on each side (or ±0.5 around zero), so a constant still gets an axis.
pub(crate) fn widen_degenerate(lo: f64, hi: f64) -> (f64, f64) {
    if hi > lo {
        return (lo, hi);
    }
    let half = if lo == 0.0 { 0.5 } else { lo.abs() * 0.5 };
    (lo - half, lo + half)
}

/// Integer tick positions for an axis of `n` matrix entries drawn over `length` pixels:
/// multiples of a nice step, spaced at least about 60 pixels apart.
pub(crate) fn index_ticks(n: usize, length: f64) -> Vec<usize> {
    if n <= 1 {
        return vec![0];
    }
    let target = ((length / 60.0).floor() as usize).clamp(1, 10);
    let (_, step) = nice_ticks(0.0, (n - 1) as f64, target);
    let step = step.round().max(1.0) as usize;
    (0..n).step_by(step).collect()
}

/// `value` written with as many decimals as the tick spacing `step` needs, negative numbers
/// with a true minus sign.
pub(crate) fn format_tick(value: f64, step: f64) -> String {
    let magnitude = value.abs().max(step.abs());
    let text = if magnitude >= 1e6 || (step.abs() < 1e-4 && magnitude < 1e-3) {
        format!("{value:.1e}")
    } else {
        let decimals = (-(step.abs().log10() + 1e-9).floor()).max(0.0) as usize;
        format!("{value:.decimals$}")
    };
    text.replace('-', "\u{2212}")
}

/// Which side of a rectangle ticks are drawn on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Side {
    Left,
    Right,
    Bottom,
}

/// Draws tick marks outside `rect` on `side` at the given pixel positions (`y` for left and
/// right, `x` for bottom), each with its label.
pub(crate) fn draw_ticks(canvas: &mut Canvas, rect: Rect, side: Side, ticks: &[(f64, String)]) {
    let style = TextStyle::TICK;
    for (pos, label) in ticks {
        // Crisp one-pixel marks on the pixel that contains the position.
        let p = pixel_of(*pos);
        let (mark, at, align) = match side {
            Side::Left => (
                Rect {
                    x: rect.x - TICK_LEN,
                    y: p,
                    w: TICK_LEN,
                    h: 1.0,
                },
                (rect.x - TICK_LEN - TICK_GAP, p + 0.5),
                (Align::End, Align::Middle),
            ),
            Side::Right => (
                Rect {
                    x: rect.right(),
                    y: p,
                    w: TICK_LEN,
                    h: 1.0,
                },
                (rect.right() + TICK_LEN + TICK_GAP, p + 0.5),
                (Align::Start, Align::Middle),
            ),
            Side::Bottom => (
                Rect {
                    x: p,
                    y: rect.bottom(),
                    w: 1.0,
                    h: TICK_LEN,
                },
                (p + 0.5, rect.bottom() + TICK_LEN + TICK_GAP),
                (Align::Middle, Align::Start),
            ),
        };
        canvas.fill_rect(mark, AXIS, 1.0);
        draw_text(canvas, label, &style, at, align, Orientation::Horizontal);
    }
}

/// The pixel column or row holding a grid line or tick at position `pos`.
pub(crate) fn pixel_of(pos: f64) -> f64 {
    (pos - 0.5).round()
}

/// The width of the widest tick label.
pub(crate) fn max_label_width<'a>(labels: impl IntoIterator<Item = &'a String>) -> f64 {
    labels
        .into_iter()
        .map(|l| TextStyle::TICK.width(l))
        .fold(0.0, f64::max)
}

/// Height taken below a plot by bottom ticks and their labels.
pub(crate) fn bottom_ticks_height() -> f64 {
    TICK_LEN + TICK_GAP + TextStyle::TICK.height()
}

/// Width taken left of a plot by left ticks whose widest label is `label_width` wide.
pub(crate) fn left_ticks_width(label_width: f64) -> f64 {
    TICK_LEN + TICK_GAP + label_width
}

/// Height of a title line plus its gap, or 0 without a title.
pub(crate) fn title_height(title: &str, style: &TextStyle) -> f64 {
    if title.is_empty() {
        0.0
    } else {
        style.height() + LABEL_GAP
    }
}

/// Height of an axis label plus its gap, or 0 without a label.
pub(crate) fn axis_label_height(label: &str) -> f64 {
    if label.is_empty() {
        0.0
    } else {
        TextStyle::LABEL.height() + LABEL_GAP
    }
}

/// Draws `text` centred horizontally on `center_x` with its top at `top`.
pub(crate) fn draw_centered(
    canvas: &mut Canvas,
    text: &str,
    style: &TextStyle,
    center_x: f64,
    top: f64,
) {
    draw_text(
        canvas,
        text,
        style,
        (center_x, top),
        (Align::Middle, Align::Start),
        Orientation::Horizontal,
    );
}

/// Draws a vertical axis label reading upwards, centred on `center_y`, its letter tops at `left`.
pub(crate) fn draw_vertical_label(canvas: &mut Canvas, text: &str, left: f64, center_y: f64) {
    let style = TextStyle::LABEL;
    draw_text(
        canvas,
        text,
        &style,
        (left, center_y),
        (Align::Middle, Align::Start),
        Orientation::Vertical,
    );
}

/// The decorations around one plot area with left and bottom ticks: title on top, x label
/// below the bottom ticks,
/// y label left of the left ticks, and room for a legend on the right.
pub(crate) struct Frame<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    /// Size of the plot area in pixels.
    pub plot_size: (f64, f64),
    /// Width of the widest left tick label (0 without left ticks).
    pub y_tick_width: f64,
    /// Width reserved right of the plot.
    pub right: f64,
}

impl Frame<'_> {
    fn left(&self) -> f64 {
        let label = axis_label_height(self.y_label);
        let ticks = if self.y_tick_width > 0.0 {
            left_ticks_width(self.y_tick_width)
        } else {
            0.0
        };
        MARGIN + label + ticks
    }

    fn top(&self) -> f64 {
        MARGIN + title_height(self.title, &TextStyle::TITLE)
    }

    /// The canvas size and the plot rectangle on it.
    pub fn layout(&self) -> ((u32, u32), Rect) {
        let (w, h) = self.plot_size;
        let plot = Rect {
            x: self.left().round(),
            y: self.top().round(),
            w,
            h,
        };
        let width = plot.right() + self.right + MARGIN;
        let height =
            plot.bottom() + bottom_ticks_height() + axis_label_height(self.x_label) + MARGIN;
        let width = width.max(TextStyle::TITLE.width(self.title) + 2.0 * MARGIN);
        ((width.ceil() as u32, height.ceil() as u32), plot)
    }

    /// Draws the title and axis labels around `plot` (as returned by [`Frame::layout`]).
    pub fn draw_labels(&self, canvas: &mut Canvas, plot: Rect) {
        let title_x = plot
            .center_x()
            .max(TextStyle::TITLE.width(self.title) / 2.0 + MARGIN);
        draw_centered(canvas, self.title, &TextStyle::TITLE, title_x, MARGIN);
        let x_label_top = plot.bottom() + bottom_ticks_height() + LABEL_GAP;
        draw_centered(
            canvas,
            self.x_label,
            &TextStyle::LABEL,
            plot.center_x(),
            x_label_top,
        );
        draw_vertical_label(canvas, self.y_label, MARGIN, plot.center_y());
    }
}

/// A linear map from data values to pixels.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Scale {
    pub lo: f64,
    pub hi: f64,
    pub px_lo: f64,
    pub px_hi: f64,
}

impl Scale {
    pub fn px(&self, v: f64) -> f64 {
        self.px_lo + (v - self.lo) / (self.hi - self.lo) * (self.px_hi - self.px_lo)
    }

    /// Nice ticks in the range with their pixel positions and labels.
    pub fn ticks(&self, target: usize) -> Vec<(f64, String)> {
        let (values, step) = nice_ticks(self.lo, self.hi, target);
        values
            .into_iter()
            .map(|v| (self.px(v), format_tick(v, step)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_ticks_cover_the_range_with_round_steps() {
        let (t, step) = nice_ticks(0.0, 1.0, 5);
        assert_eq!(step, 0.2);
        assert_eq!(t.len(), 6);
        assert_eq!(t[0], 0.0);
        assert!((t[5] - 1.0).abs() < 1e-12);
        let (t, step) = nice_ticks(-0.013, 0.213, 5);
        assert_eq!(step, 0.05);
        assert!(t[0] >= -0.013 && *t.last().unwrap() <= 0.213);
        let (t, _) = nice_ticks(3.0, 1234.0, 6);
        assert!(t.iter().all(|v| v.fract() == 0.0));
    }

    #[test]
    fn index_ticks_are_integers_inside_the_axis() {
        assert_eq!(index_ticks(1, 600.0), vec![0]);
        let t = index_ticks(27, 600.0);
        assert_eq!(t[0], 0);
        assert!(t.len() >= 3 && t.len() <= 11);
        assert!(t.iter().all(|&i| i < 27));
        let t = index_ticks(2000, 600.0);
        assert!(t.len() <= 11 && t.iter().all(|&i| i < 2000));
    }

    #[test]
    fn tick_labels_use_the_needed_decimals() {
        assert_eq!(format_tick(0.5, 0.1), "0.5");
        assert_eq!(format_tick(0.05, 0.05), "0.05");
        assert_eq!(format_tick(20.0, 5.0), "20");
        assert_eq!(format_tick(0.0, 0.2), "0.0");
        assert_eq!(format_tick(2.5e7, 5e6), "2.5e7");
        assert_eq!(format_tick(2.0, 1.0), "2");
        assert_eq!(format_tick(-50.0, 50.0), "\u{2212}50");
        assert_eq!(format_tick(3e-6, 1e-6), "3.0e\u{2212}6");
    }

    #[test]
    fn degenerate_ranges_are_widened() {
        assert_eq!(widen_degenerate(0.0, 1.0), (0.0, 1.0));
        assert_eq!(widen_degenerate(0.0, 0.0), (-0.5, 0.5));
        assert_eq!(widen_degenerate(2.0, 2.0), (1.0, 3.0));
        assert_eq!(widen_degenerate(-4.0, -4.0), (-6.0, -2.0));
    }

    #[test]
    fn scale_maps_ends_to_pixels() {
        let s = Scale {
            lo: 0.0,
            hi: 2.0,
            px_lo: 100.0,
            px_hi: 0.0,
        };
        assert_eq!(s.px(0.0), 100.0);
        assert_eq!(s.px(2.0), 0.0);
        assert_eq!(s.px(1.0), 50.0);
    }
}
