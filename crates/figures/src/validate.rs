//! Input checks shared by the figures, each giving a [`FigureError`] that names the file.

use std::path::Path;

use ndarray::ArrayView2;

use crate::draw;
use crate::error::FigureError;

/// Fails with [`FigureError::Empty`] when `view` has no rows or no columns.
pub(crate) fn non_empty<T>(
    path: &Path,
    what: &str,
    view: &ArrayView2<T>,
) -> Result<(), FigureError> {
    if view.is_empty() {
        return Err(FigureError::Empty {
            path: path.to_owned(),
            what: format!("{what} (shape {:?})", view.shape()),
        });
    }
    Ok(())
}

/// Fails with [`FigureError::ShapeMismatch`] unless `got == expected`.
pub(crate) fn same_shape(
    path: &Path,
    what: &str,
    expected: &[usize],
    got: &[usize],
) -> Result<(), FigureError> {
    if expected != got {
        return Err(FigureError::ShapeMismatch {
            path: path.to_owned(),
            what: what.to_owned(),
            expected: format!("{expected:?}"),
            got: format!("{got:?}"),
        });
    }
    Ok(())
}

/// Fails with [`FigureError::NonFinite`] when any value is NaN or infinite.
pub(crate) fn finite<'a>(
    path: &Path,
    what: &str,
    values: impl IntoIterator<Item = &'a f64>,
) -> Result<(), FigureError> {
    if values.into_iter().any(|v| !v.is_finite()) {
        return Err(FigureError::NonFinite {
            path: path.to_owned(),
            what: what.to_owned(),
        });
    }
    Ok(())
}

/// A [`FigureError::Invalid`] for argument `what`.
pub(crate) fn invalid(path: &Path, what: &str, detail: impl Into<String>) -> FigureError {
    FigureError::Invalid {
        path: path.to_owned(),
        what: what.to_owned(),
        detail: detail.into(),
    }
}

/// Checks a caller-given range: finite with `lo < hi` (and a finite width).
pub(crate) fn given_range(
    path: &Path,
    what: &str,
    (lo, hi): (f64, f64),
) -> Result<(f64, f64), FigureError> {
    if !(lo < hi && (hi - lo).is_finite()) {
        return Err(invalid(
            path,
            what,
            format!("({lo}, {hi}) must be finite with low < high"),
        ));
    }
    Ok((lo, hi))
}

/// The given range (checked), or the finite values' minimum and maximum, widened when they are
/// equal; `(0, 1)` when no value is finite.
pub(crate) fn value_range<'a>(
    path: &Path,
    what: &str,
    given: Option<(f64, f64)>,
    values: impl IntoIterator<Item = &'a f64>,
) -> Result<(f64, f64), FigureError> {
    if let Some(range) = given {
        return given_range(path, what, range);
    }
    let (lo, hi) = values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    if lo <= hi && (hi - lo).is_infinite() {
        return Err(invalid(
            path,
            what,
            format!("values span ({lo}, {hi}), wider than a float can hold"),
        ));
    }
    Ok(if lo <= hi {
        draw::widen_degenerate(lo, hi)
    } else {
        (0.0, 1.0)
    })
}
