//! Encoding a canvas as PNG and writing it atomically.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::canvas::Canvas;
use crate::error::FigureError;

/// Encodes `canvas` as an 8-bit RGB PNG in memory.
fn encode(canvas: &Canvas, path: &Path) -> Result<Vec<u8>, FigureError> {
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, canvas.width(), canvas.height());
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    // fdeflate's PNG-tuned encoder: figures are flat colours, which it packs
    // nearly as well as the default in a fraction of the time.
    encoder.set_compression(png::Compression::Fast);
    let encode_error = |source| FigureError::Encode {
        path: path.to_owned(),
        source,
    };
    let mut writer = encoder.write_header().map_err(encode_error)?;
    writer
        .write_image_data(canvas.pixels())
        .map_err(encode_error)?;
    writer.finish().map_err(encode_error)?;
    Ok(bytes)
}

/// A fresh name for a temporary file next to `path`, hidden and unique to this process.
fn temporary_sibling(path: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .map_or_else(|| "figure".into(), |n| n.to_string_lossy());
    let unique = COUNTER.fetch_add(1, Ordering::Relaxed);
    path.with_file_name(format!(".{name}.{}.{unique}.tmp", std::process::id()))
}

/// Writes `canvas` to `path` as PNG: first to a temporary file in the same directory, which is
/// flushed to disk and then renamed over `path`, so `path` is either the complete new figure or
/// left as it was. The directory must exist.
pub(crate) fn write_png(canvas: &Canvas, path: &Path) -> Result<(), FigureError> {
    let bytes = encode(canvas, path)?;
    let temporary = temporary_sibling(path);
    let written = (|| {
        let mut file = fs::File::create(&temporary)?;
        file.write_all(&bytes)?;
        file.sync_all()?;
        fs::rename(&temporary, path)
    })();
    written.map_err(|source| {
        // Best effort: the temporary file may not even exist.
        let _ = fs::remove_file(&temporary);
        FigureError::Io {
            path: path.to_owned(),
            source,
        }
    })
}
