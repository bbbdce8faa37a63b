//! Keys that explain a figure's colours: colour bars with ticks and legends with swatches.
//!
//! A key is measured first ([`Key::size`]) so the figure layout can reserve room for it, then
//! drawn at a given top-left corner ([`Key::draw`]). It is laid out either down the right side
//! of the plot ([`Placement::Right`]) or in a row below it ([`Placement::Below`]); `length` is
//! the plot side the key runs along (the colour bar's length).

use crate::axes::{self, AXIS, LABEL_GAP, Scale, Side, TICK_GAP, TICK_LEN};
use crate::canvas::{Canvas, Rect, Rgb};
use crate::colormap::{Colormap, MISSING};
use crate::font::{Align, Orientation, TextStyle, draw_text};

/// Thickness of a colour bar.
const BAR: f64 = 22.0;
/// Longest horizontal colour bar.
const MAX_BAR_LENGTH: f64 = 400.0;
/// Size of a legend swatch.
const SWATCH: (f64, f64) = (30.0, 16.0);
/// Gap between a swatch and its label, and between entries laid out in a row.
const ENTRY_GAP: f64 = 8.0;

/// What a legend entry's swatch shows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Swatch {
    /// A filled box.
    Solid(Rgb),
    /// A box shading from the first colour (left) to the second (right).
    Ramp(Rgb, Rgb),
    /// A line with a point marker over a light band of the same colour.
    LineBand(Rgb),
    /// A point marker as drawn by [`draw_marker`].
    Marker,
    /// Nothing: a text-only entry.
    Empty,
}

/// One legend entry.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Entry {
    pub swatch: Swatch,
    pub label: String,
}

/// Where a key goes relative to the plot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Placement {
    Right,
    Below,
}

/// A colour bar or a legend.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Key {
    ColorBar {
        colormap: Colormap,
        range: (f64, f64),
        label: String,
        /// Whether to add a swatch for the missing-value colour.
        missing: bool,
    },
    Legend(Vec<Entry>),
}

/// Opacity of the interval band in line plots and their legend swatches.
pub(crate) const BAND_ALPHA: f64 = 0.22;

/// Draws the point marker used for overlays: a white disc with a dark ring.
pub(crate) fn draw_marker(canvas: &mut Canvas, center: (f64, f64), radius: f64) {
    canvas.disc(center, radius + 1.5, Rgb(20, 20, 20));
    canvas.disc(center, radius, Rgb::WHITE);
}

fn missing_entry() -> Entry {
    Entry {
        swatch: Swatch::Solid(MISSING),
        label: "missing (NaN)".into(),
    }
}

fn entry_width(entry: &Entry) -> f64 {
    SWATCH.0 + ENTRY_GAP + TextStyle::TICK.width(&entry.label)
}

fn entry_height() -> f64 {
    TextStyle::TICK.height().max(SWATCH.1) + 6.0
}

fn bar_length(placement: Placement, length: f64) -> f64 {
    match placement {
        Placement::Right => length,
        Placement::Below => length.min(MAX_BAR_LENGTH),
    }
}

impl Key {
    fn bar_ticks(scale: Scale, length: f64) -> Vec<(f64, String)> {
        scale.ticks(((length / 55.0).floor() as usize).clamp(2, 8))
    }

    /// The width and height of the key.
    pub fn size(&self, placement: Placement, length: f64) -> (f64, f64) {
        match self {
            Key::ColorBar {
                range,
                label,
                missing,
                ..
            } => {
                let len = bar_length(placement, length);
                let scale = Scale {
                    lo: range.0,
                    hi: range.1,
                    px_lo: 0.0,
                    px_hi: len,
                };
                let ticks = Self::bar_ticks(scale, len);
                let label_h = axes::axis_label_height(label);
                match placement {
                    Placement::Right => {
                        let labels = axes::max_label_width(ticks.iter().map(|t| &t.1));
                        let width = BAR + TICK_LEN + TICK_GAP + labels + label_h;
                        let width = if *missing {
                            width.max(entry_width(&missing_entry()))
                        } else {
                            width
                        };
                        let height = len
                            + if *missing {
                                LABEL_GAP + entry_height()
                            } else {
                                0.0
                            };
                        (width, height)
                    }
                    Placement::Below => {
                        let missing_w = if *missing {
                            2.0 * LABEL_GAP + entry_width(&missing_entry())
                        } else {
                            0.0
                        };
                        (len + missing_w, BAR + axes::bottom_ticks_height() + label_h)
                    }
                }
            }
            Key::Legend(entries) => match placement {
                Placement::Right => {
                    let width = entries.iter().map(entry_width).fold(0.0, f64::max);
                    (width, entries.len() as f64 * entry_height())
                }
                Placement::Below => {
                    let widths: f64 = entries.iter().map(entry_width).sum();
                    let gaps = entries.len().saturating_sub(1) as f64 * 3.0 * ENTRY_GAP;
                    (widths + gaps, entry_height())
                }
            },
        }
    }

    /// Draws the key with its top-left corner at `origin`.
    pub fn draw(&self, canvas: &mut Canvas, origin: (f64, f64), placement: Placement, length: f64) {
        match self {
            Key::ColorBar {
                colormap,
                range,
                label,
                missing,
            } => {
                let len = bar_length(placement, length);
                let (x0, y0) = (origin.0.round(), origin.1.round());
                match placement {
                    Placement::Right => {
                        // High values on top.
                        let bar = Rect {
                            x: x0,
                            y: y0,
                            w: BAR,
                            h: len,
                        };
                        let n = len.round() as u32;
                        canvas.paint_block(x0 as i64, y0 as i64, BAR as u32, n, |_, row| {
                            colormap.at(1.0 - (f64::from(row) + 0.5) / f64::from(n))
                        });
                        canvas.stroke_rect(expand(bar), AXIS, 1.0);
                        let scale = Scale {
                            lo: range.0,
                            hi: range.1,
                            px_lo: bar.bottom(),
                            px_hi: bar.y,
                        };
                        let ticks = Self::bar_ticks(scale, len);
                        axes::draw_ticks(canvas, bar, Side::Right, &ticks);
                        let labels = axes::max_label_width(ticks.iter().map(|t| &t.1));
                        let label_left = bar.right() + TICK_LEN + TICK_GAP + labels + LABEL_GAP;
                        draw_text(
                            canvas,
                            label,
                            &TextStyle::LABEL,
                            (label_left, bar.center_y()),
                            (Align::Middle, Align::Start),
                            Orientation::Vertical,
                        );
                        if *missing {
                            draw_entry(canvas, &missing_entry(), (x0, bar.bottom() + LABEL_GAP));
                        }
                    }
                    Placement::Below => {
                        let bar = Rect {
                            x: x0,
                            y: y0,
                            w: len,
                            h: BAR,
                        };
                        let n = len.round() as u32;
                        canvas.paint_block(x0 as i64, y0 as i64, n, BAR as u32, |col, _| {
                            colormap.at((f64::from(col) + 0.5) / f64::from(n))
                        });
                        canvas.stroke_rect(expand(bar), AXIS, 1.0);
                        let scale = Scale {
                            lo: range.0,
                            hi: range.1,
                            px_lo: bar.x,
                            px_hi: bar.right(),
                        };
                        let ticks = Self::bar_ticks(scale, len);
                        axes::draw_ticks(canvas, bar, Side::Bottom, &ticks);
                        let label_top = bar.bottom() + axes::bottom_ticks_height() + LABEL_GAP;
                        axes::draw_centered(
                            canvas,
                            label,
                            &TextStyle::LABEL,
                            bar.center_x(),
                            label_top,
                        );
                        if *missing {
                            let at = (
                                bar.right() + 2.0 * LABEL_GAP,
                                bar.center_y() - entry_height() / 2.0,
                            );
                            draw_entry(canvas, &missing_entry(), at);
                        }
                    }
                }
            }
            Key::Legend(entries) => {
                let mut at = origin;
                for entry in entries {
                    draw_entry(canvas, entry, at);
                    match placement {
                        Placement::Right => at.1 += entry_height(),
                        Placement::Below => at.0 += entry_width(entry) + 3.0 * ENTRY_GAP,
                    }
                }
            }
        }
    }
}

/// `rect` grown by one pixel on every side, for a frame drawn just outside it.
pub(crate) fn expand(rect: Rect) -> Rect {
    Rect {
        x: rect.x - 1.0,
        y: rect.y - 1.0,
        w: rect.w + 2.0,
        h: rect.h + 2.0,
    }
}

fn draw_entry(canvas: &mut Canvas, entry: &Entry, (x, y): (f64, f64)) {
    let (x, y) = (x.round(), y.round());
    let row_h = entry_height() - 6.0;
    let sw = Rect {
        x,
        y: y + ((row_h - SWATCH.1) / 2.0).round(),
        w: SWATCH.0,
        h: SWATCH.1,
    };
    match entry.swatch {
        Swatch::Solid(c) => {
            canvas.fill_rect(sw, c, 1.0);
            canvas.stroke_rect(sw, Rgb(90, 90, 90), 1.0);
        }
        Swatch::Ramp(a, b) => {
            canvas.paint_block(
                sw.x as i64,
                sw.y as i64,
                sw.w as u32,
                sw.h as u32,
                |col, _| a.lerp(b, (f64::from(col) + 0.5) / sw.w),
            );
            canvas.stroke_rect(sw, Rgb(90, 90, 90), 1.0);
        }
        Swatch::LineBand(c) => {
            canvas.fill_rect(sw, c, BAND_ALPHA);
            canvas.line((sw.x, sw.center_y()), (sw.right(), sw.center_y()), 2.5, c);
            canvas.disc((sw.center_x(), sw.center_y()), 4.0, c);
        }
        Swatch::Marker => draw_marker(canvas, (sw.center_x(), sw.center_y()), 4.0),
        Swatch::Empty => {}
    }
    let at = (sw.right() + ENTRY_GAP, y + row_h / 2.0);
    draw_text(
        canvas,
        &entry.label,
        &TextStyle::TICK,
        at,
        (Align::Start, Align::Middle),
        Orientation::Horizontal,
    );
}
