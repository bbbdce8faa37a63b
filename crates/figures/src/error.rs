//! The error type of every figure function.

use std::path::PathBuf;

/// Why a figure could not be written. Every message is one line and names the PNG file.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// Writing the file (or its temporary sibling) failed; nothing was left at `path`.
    #[error("{}: cannot write figure: {source}", path.display())]
    Io {
        /// The figure's path.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The PNG encoder failed.
    #[error("{}: cannot encode PNG: {source}", path.display())]
    Encode {
        /// The figure's path.
        path: PathBuf,
        /// The underlying error.
        source: png::EncodingError,
    },
    /// Drawing failed (in plotters, e.g. a font it could not load).
    #[error("{}: cannot draw figure: {detail}", path.display())]
    Draw {
        /// The figure's path.
        path: PathBuf,
        /// What plotters reported.
        detail: String,
    },
    /// An input that must hold data holds none.
    #[error("{}: {what} is empty", path.display())]
    Empty {
        /// The figure's path.
        path: PathBuf,
        /// Which input is empty.
        what: String,
    },
    /// Two inputs that must have the same shape or length do not.
    #[error("{}: {what}: expected {expected}, got {got}", path.display())]
    ShapeMismatch {
        /// The figure's path.
        path: PathBuf,
        /// Which input has the wrong shape.
        what: String,
        /// The shape it must have.
        expected: String,
        /// The shape it has.
        got: String,
    },
    /// An input that must be finite holds NaN or an infinity.
    #[error("{}: {what} contains NaN or infinity", path.display())]
    NonFinite {
        /// The figure's path.
        path: PathBuf,
        /// Which input.
        what: String,
    },
    /// An argument is outside its domain (an empty range, a boundary past the matrix, ...).
    #[error("{}: invalid {what}: {detail}", path.display())]
    Invalid {
        /// The figure's path.
        path: PathBuf,
        /// Which argument.
        what: String,
        /// What is wrong with it.
        detail: String,
    },
}
