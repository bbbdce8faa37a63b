//! Output writers: `.npy` arrays and JSON, each written to a temporary file and
//! renamed into place, so that a file that exists is complete.
//!
//! ```
//! let dir = std::env::temp_dir().join("umwelt-output-doc");
//! std::fs::create_dir_all(&dir).unwrap();
//! let a = ndarray::arr2(&[[1.0, 0.5], [0.5, 1.0]]);
//! umwelt::output::write_npy(&dir.join("C.npy"), &a).unwrap();
//! let back: ndarray::Array2<f64> = ndarray_npy::read_npy(dir.join("C.npy")).unwrap();
//! assert_eq!(a, back);
//! ```

use std::fs;
use std::io::{BufWriter, Write};
use std::path::Path;

use anyhow::{Context, Result};
use ndarray::{ArrayBase, Data, Dimension};
use ndarray_npy::{WritableElement, WriteNpyExt};
use serde::Serialize;

/// Writes through `write` into `path.tmp`, then renames it to `path`.
fn atomically(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<fs::File>) -> Result<()>,
) -> Result<()> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().map_or("".into(), |e| e.to_string_lossy())
    ));
    let result = (|| -> Result<()> {
        let mut file = BufWriter::new(fs::File::create(&tmp)?);
        write(&mut file)?;
        file.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        fs::rename(&tmp, path)?;
        Ok(())
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result.with_context(|| format!("cannot write {}", path.display()))
}

/// Writes an array as `.npy`.
pub fn write_npy<A, S, D>(path: &Path, array: &ArrayBase<S, D>) -> Result<()>
where
    A: WritableElement,
    S: Data<Elem = A>,
    D: Dimension,
{
    atomically(path, |w| Ok(array.write_npy(w)?))
}

/// Writes a text file.
pub fn write_text(path: &Path, text: &str) -> Result<()> {
    atomically(path, |w| Ok(w.write_all(text.as_bytes())?))
}

/// Writes a value as pretty JSON.
pub fn write_json(path: &Path, value: &impl Serialize) -> Result<()> {
    atomically(path, |w| {
        serde_json::to_writer_pretty(&mut *w, value)?;
        Ok(w.write_all(b"\n")?)
    })
}
