//! PNG figures for umwelt, drawn from plain arrays and labels.
//!
//! This crate knows nothing of worlds or agents: every figure takes `ndarray` views or slices,
//! a title and axis labels, and writes one PNG. Figures:
//!
//! - [`heatmap`]: a matrix (e.g. the transition probabilities C) with a colour bar, row 0 on
//!   top, optional cluster boundaries; [`panel_grid`]: several matrices side by side sharing
//!   one colour bar (e.g. C after scenes 1, 5, 50 and 351).
//! - [`scene`]: a 1D or 2D world, objects tinted by hue with their values kept visible, with
//!   optional markers (e.g. salient sensor positions).
//! - [`binary_map`]: a boolean grid such as the saliency map, counted in its legend.
//! - [`line_band`]: mean lines with 95 % interval bands, for Monte Carlo studies.
//! - [`histogram`]: values binned by Freedman–Diaconis or given bins.
//!
//! Matrices larger than [`MAX_BLOCKS`] entries a side are drawn from their [`block_means`], so
//! drawing one costs a pass over its entries plus the pixels.
//!
//! Figures are laid out by this crate and drawn with plotters (its bitmap backend: axes, tick
//! marks, grid lines, shapes) into an RGB buffer, then encoded as PNG. Text is set in the
//! DejaVu Sans fonts bundled in the crate (licence in `fonts/LICENSE-DejaVu.txt`) with
//! `ab_glyph`; the regular face is also registered with plotters' `ab_glyph` text, so no
//! fontconfig or system library is needed. A title too wide for its figure is set smaller.
//! Every figure is written atomically: into a temporary file in the same directory (tempfile),
//! then persisted over the path, so a PNG at the path is always complete. Bad input (empty
//! arrays, mismatched shapes, NaN where a value is needed, an empty range) is a one-line
//! [`FigureError`] naming the file, never a panic; in heatmaps NaN and infinite cells are drawn
//! in [`MISSING`] grey instead.
//!
//! # Example
//!
//! ```
//! use ndarray::Array2;
//! use umwelt_figures::{Colormap, Heatmap, heatmap};
//!
//! let dir = std::env::temp_dir().join(format!("umwelt-figures-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! // A 27 × 27 matrix: one block of 7 entries at 1, the rest at 0.55.
//! let c = Array2::from_shape_fn((27, 27), |(i, j)| if i < 7 && j < 7 { 1.0 } else { 0.55 });
//! let path = dir.join("C.png");
//! heatmap(
//!     &path,
//!     &Heatmap {
//!         title: "Transition probabilities C",
//!         x_label: "entry j",
//!         y_label: "entry i",
//!         value_label: "P(stable transition)",
//!         range: Some((0.0, 1.0)),
//!         colormap: Colormap::Viridis,
//!         boundaries: &[7],
//!         ..Heatmap::new(c.view())
//!     },
//! )?;
//! assert!(path.exists());
//! # std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

mod binary;
mod chart;
mod colormap;
mod draw;
mod error;
mod grid;
mod heatmap;
mod plots;
mod scene;
mod validate;

pub use binary::{BinaryMap, FALSE_COLOR, TRUE_COLOR, binary_map};
pub use colormap::{Colormap, MISSING, Rgb};
pub use error::FigureError;
pub use heatmap::{Heatmap, HeatmapPanel, MAX_BLOCKS, PanelGrid, block_means, heatmap, panel_grid};
pub use plots::{Bins, Histogram, LineBand, Series, histogram, line_band};
pub use scene::{Scene, scene, shade};
