//! The one place where a world's dimension read at run time becomes the
//! const generic `D` of every world type: [`with_dimension`] calls a
//! [`ForDimension`] visitor with `D` = 1, 2 or 3. The command line, studies and
//! replay all dispatch through it, so a fourth dimension is added here.
//!
//! ```
//! use umwelt_world::{ForDimension, with_dimension};
//! struct Cells(usize);
//! impl ForDimension for Cells {
//!     type Output = usize;
//!     fn call<const D: usize>(self) -> usize {
//!         self.0.pow(D as u32)
//!     }
//! }
//! assert_eq!(with_dimension(2, Cells(10)), Some(100));
//! assert_eq!(with_dimension(4, Cells(10)), None);
//! ```

/// The dimensions a world may have.
pub const DIMENSIONS: std::ops::RangeInclusive<usize> = 1..=3;

/// Code generic over the world's dimension.
pub trait ForDimension {
    /// What the call returns.
    type Output;
    /// Runs with the world's dimension `D`.
    fn call<const D: usize>(self) -> Self::Output;
}

/// Calls `f` with `D = dimension`, or returns `None` for a dimension outside
/// [`DIMENSIONS`].
pub fn with_dimension<F: ForDimension>(dimension: usize, f: F) -> Option<F::Output> {
    match dimension {
        1 => Some(f.call::<1>()),
        2 => Some(f.call::<2>()),
        3 => Some(f.call::<3>()),
        _ => None,
    }
}
