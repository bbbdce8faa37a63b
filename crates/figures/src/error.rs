//! The error type of every figure function, and the input checks that give it.

/// Why a figure could not be drawn. Every message is one line; the caller, which knows where
/// the figure goes, adds the file's name.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// An input that must hold data holds none (which input).
    #[error("{0} is empty")]
    Empty(String),
    /// Two inputs that must have the same shape or length do not (which, expected, got).
    #[error("{0}: expected {1}, got {2}")]
    ShapeMismatch(String, String, String),
    /// An input that must be finite holds NaN or an infinity (which input).
    #[error("{0} contains NaN or infinity")]
    NonFinite(String),
    /// An argument is outside its domain: an empty range, a boundary past the matrix, ...
    /// (which argument, what is wrong with it).
    #[error("invalid {0}: {1}")]
    Invalid(String, String),
    /// Drawing or encoding failed (what plotters or the PNG encoder reported).
    #[error("cannot draw figure: {0}")]
    Draw(String),
}

/// The outcome of a check.
type Check = Result<(), FigureError>;

/// A [`FigureError::Invalid`] for argument `what`.
pub(crate) fn invalid(what: &str, detail: impl Into<String>) -> FigureError {
    FigureError::Invalid(what.into(), detail.into())
}

/// Fails with [`FigureError::Empty`] when `len` is 0.
pub(crate) fn non_empty(what: &str, len: usize) -> Check {
    match len {
        0 => Err(FigureError::Empty(what.into())),
        _ => Ok(()),
    }
}

/// Fails with [`FigureError::ShapeMismatch`] unless `got == expected`.
pub(crate) fn same_shape(what: &str, expected: &[usize], got: &[usize]) -> Check {
    let (e, g) = (format!("{expected:?}"), format!("{got:?}"));
    match expected == got {
        true => Ok(()),
        false => Err(FigureError::ShapeMismatch(what.into(), e, g)),
    }
}

/// Fails with [`FigureError::NonFinite`] when any value is NaN or infinite.
pub(crate) fn finite<'a>(what: &str, values: impl IntoIterator<Item = &'a f64>) -> Check {
    match values.into_iter().all(|v| v.is_finite()) {
        true => Ok(()),
        false => Err(FigureError::NonFinite(what.into())),
    }
}

/// The given range, checked (finite with `lo < hi`), or else the finite values' minimum and
/// maximum, widened when they are equal (see [`widen`]); `(0, 1)` when no value is finite.
pub(crate) fn range<'a>(
    what: &str,
    given: Option<(f64, f64)>,
    values: impl IntoIterator<Item = &'a f64>,
) -> Result<(f64, f64), FigureError> {
    let (lo, hi) = given.unwrap_or_else(|| {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &v in values.into_iter().filter(|v| v.is_finite()) {
            (lo, hi) = (lo.min(v), hi.max(v));
        }
        if lo > hi { (0.0, 1.0) } else { widen(lo, hi) }
    });
    if !(lo < hi && (hi - lo).is_finite()) {
        let detail = format!("({lo}, {hi}) must be finite with low < high");
        return Err(invalid(what, detail));
    }
    Ok((lo, hi))
}

/// `(lo, hi)` itself when `lo < hi`; otherwise a range centred on `lo`, half as wide as `|lo|`
/// on each side (or ±0.5 around zero), so a constant still gets an axis.
pub(crate) fn widen(lo: f64, hi: f64) -> (f64, f64) {
    let h = if lo == 0.0 { 0.5 } else { lo.abs() * 0.5 };
    if lo < hi { (lo, hi) } else { (lo - h, lo + h) }
}
