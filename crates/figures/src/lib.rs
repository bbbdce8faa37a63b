//! PNG figures for umwelt, drawn from plain arrays and labels.
//!
//! This crate knows nothing of worlds or agents, nor of files: every figure takes `ndarray`
//! views, slices or a row source, a title and axis labels, and returns the encoded PNG for the
//! caller to write where it likes. Figures:
//!
//! - [`heatmap`]: one matrix (e.g. the transition probabilities C) or several side by side
//!   (e.g. C after scenes 1, 5, 50 and 351) sharing one colour bar, row 0 on top, optional
//!   cluster boundaries. A matrix is a view, a [`Matrix::Rows`] source or a
//!   [`Matrix::Integers`] one (integers over a divisor, summed exactly), reduced to at most
//!   [`MAX_BLOCKS`] [`block_means`] a side in one pass, so a large one is never held whole; or
//!   the exact [`Matrix::BlockSums`] of such integers, already reduced.
//! - [`scene`]: a 1D or 2D world, objects tinted by hue with their values kept visible, with
//!   optional markers (e.g. salient sensor positions).
//! - [`binary_map`]: a boolean grid such as the saliency map, counted in its legend.
//! - [`line_band`]: mean lines with 95 % interval bands, for Monte Carlo studies.
//! - [`histogram`]: values binned by Freedman–Diaconis.
//!
//! Every figure has one layout (a title, plots in a grid, axis labels, a colour bar or legend
//! on the right), drawn by plotters' chart builder into an RGB buffer encoded as PNG. Text is
//! set in the bundled DejaVu Sans (licence in `fonts/LICENSE-DejaVu.txt`) with `ab_glyph`: no
//! system font is needed; a title too wide for its figure is set smaller. Bad input is a
//! one-line [`FigureError`], never a panic.
//!
//! # Example
//!
//! ```
//! use ndarray::Array2;
//! use umwelt_figures::{Colormap, Heatmap, HeatmapPanel, heatmap};
//!
//! // A 27 × 27 matrix: one block of 7 entries at 1, the rest at 0.55.
//! let c = Array2::from_shape_fn((27, 27), |(i, j)| if i < 7 && j < 7 { 1.0 } else { 0.55 });
//! let png = heatmap(&Heatmap {
//!     panels: &[HeatmapPanel { boundaries: &[7], ..HeatmapPanel::new(c.view()) }],
//!     title: "Transition probabilities C",
//!     x_label: "entry j",
//!     y_label: "entry i",
//!     value_label: "P(stable transition)",
//!     range: Some((0.0, 1.0)),
//!     colormap: Colormap::Viridis,
//!     ..Heatmap::default()
//! })?;
//! assert!(png.starts_with(b"\x89PNG"));
//! # Ok::<(), umwelt_figures::FigureError>(())
//! ```

#![warn(missing_docs)]

mod colormap;
mod error;
mod figure;
mod matrix;
mod plots;
mod scene;

pub use colormap::{Colormap, MISSING, Rgb};
pub use error::FigureError;
pub use matrix::{Heatmap, HeatmapPanel, MAX_BLOCKS, Matrix, block_means, block_starts, heatmap};
pub use plots::{Histogram, LineBand, Series, histogram, line_band};
pub use scene::{BinaryMap, FALSE_COLOR, Scene, TRUE_COLOR, binary_map, scene, shade};
