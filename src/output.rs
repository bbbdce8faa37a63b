//! Output writers: `.npy` arrays, text and JSON, each written to a temporary
//! file in the same directory, synced and renamed into place, so that a file
//! that exists is complete; and [`StagedDir`], a directory written whole
//! beside its target and swapped in when complete, so that a directory holds
//! either the old complete outputs or the new ones, never a mix.
//!
//! ```
//! use umwelt::output::{StagedDir, write_npy};
//! let root = tempfile::tempdir().unwrap();
//! let out = root.path().join("run");
//! let staged = StagedDir::new(&out, |name| name == "C.npy").unwrap();
//! let a = ndarray::arr2(&[[1.0, 0.5], [0.5, 1.0]]);
//! write_npy(&staged.path().join("C.npy"), &a).unwrap();
//! assert!(!out.exists()); // nothing is at the target until the commit
//! staged.commit().unwrap();
//! let back: ndarray::Array2<f64> = ndarray_npy::read_npy(out.join("C.npy")).unwrap();
//! assert_eq!(a, back);
//! ```

use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use umwelt_explore::CountMatrix;

use anyhow::{Context, Result, bail};
use ndarray::{ArrayBase, Data, Dimension};
use ndarray_npy::{WritableElement, WriteNpyExt};
use serde::Serialize;

use crate::error::AtRunTime;

/// Writes through `write` into a temporary file beside `path`, syncs it, then
/// renames it to `path`. A failure leaves no temporary file and `path` as it was.
fn atomically(path: &Path, write: impl FnOnce(&mut dyn Write) -> Result<()>) -> Result<()> {
    let dir = parent(path);
    let name = path
        .file_name()
        .map_or("out".into(), |n| n.to_string_lossy());
    let result = (|| -> Result<()> {
        let tmp = with_mode(
            tempfile::Builder::new()
                .prefix(&format!(".{name}."))
                .suffix(".tmp"),
            0o666,
        )
        .tempfile_in(dir)?;
        let mut file = BufWriter::new(tmp);
        write(&mut file)?;
        let tmp = file.into_inner().map_err(|e| e.into_error())?;
        tmp.as_file().sync_all()?;
        tmp.persist(path).map_err(|e| e.error)?;
        Ok(())
    })();
    result
        .with_context(|| format!("cannot write {}", path.display()))
        .at_run_time()
}

/// A temporary file or directory created as an ordinary one would be (`mode`
/// less the umask), not private to its owner as temporary ones are.
fn with_mode<'a, 'b>(
    builder: &'b mut tempfile::Builder<'a, 'a>,
    mode: u32,
) -> &'b mut tempfile::Builder<'a, 'a> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(fs::Permissions::from_mode(mode))
    }
    #[cfg(not(unix))]
    {
        let _ = mode;
        builder
    }
}

/// The file that a temporary name `.NAME.XXXXXX.tmp` of [`write_text`] and
/// the other writers stands for (left behind by a killed process).
fn temporary_of(name: &str) -> Option<&str> {
    let inner = name.strip_prefix('.')?.strip_suffix(".tmp")?;
    Some(inner.rsplit_once('.')?.0)
}

/// The directory `path` lies in (`.` for a bare name).
fn parent(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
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

/// Writes counts as `.npy` in the type that holds them (`u1`, `u2` or `u4`).
pub fn write_counts(path: &Path, counts: &CountMatrix) -> Result<()> {
    match counts {
        CountMatrix::U8(a) => write_npy(path, a),
        CountMatrix::U16(a) => write_npy(path, a),
        CountMatrix::U32(a) => write_npy(path, a),
    }
}

/// Writes bytes, e.g. an encoded figure.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    atomically(path, |w| Ok(w.write_all(bytes)?))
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

/// Checks that `target` may be replaced whole by outputs of this kind: it does
/// not exist, or it is a directory whose every entry `owns` accepts (an earlier
/// output of the same kind). Anything else is refused, so that nothing the
/// outputs do not own is ever removed.
pub fn check_replaceable(target: &Path, owns: impl Fn(&str) -> bool) -> Result<()> {
    let entries = match fs::read_dir(target) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(_) if target.exists() && !target.is_dir() => {
            bail!("{} is a file, not an output directory", target.display())
        }
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", target.display())),
    };
    for entry in entries {
        let entry = entry.with_context(|| format!("cannot read {}", target.display()))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if !owns(&name) && !temporary_of(&name).is_some_and(&owns) {
            bail!(
                "{} holds {name}, which is not an output of this command: the outputs replace the directory whole, so choose another --out or move {name}",
                target.display()
            );
        }
    }
    Ok(())
}

/// A directory written beside its target and swapped in whole by
/// [`StagedDir::commit`]: until then the target keeps what it held; after, it
/// holds exactly the new files. Dropped without a commit (an error), the
/// staging directory is removed; a killed process leaves it behind, hidden
/// (`.NAME.partial-PID-…`), and the next `StagedDir` for the same target removes
/// it once that process is gone.
pub struct StagedDir {
    target: PathBuf,
    staging: tempfile::TempDir,
}

impl StagedDir {
    /// Starts staging outputs for `target` (see [`check_replaceable`]).
    pub fn new(target: &Path, owns: impl Fn(&str) -> bool) -> Result<Self> {
        check_replaceable(target, owns)?;
        let dir = parent(target);
        fs::create_dir_all(dir)
            .with_context(|| format!("cannot create {}", dir.display()))
            .at_run_time()?;
        let name = target
            .file_name()
            .map_or("out".into(), |n| n.to_string_lossy().into_owned());
        let prefix = format!(".{name}.partial-");
        remove_stale(dir, &prefix);
        let staging = with_mode(
            tempfile::Builder::new().prefix(&format!("{prefix}{}-", std::process::id())),
            0o777,
        )
        .tempdir_in(dir)
        .with_context(|| format!("cannot create a directory in {}", dir.display()))
        .at_run_time()?;
        Ok(Self {
            target: target.to_path_buf(),
            staging,
        })
    }

    /// Where the outputs are written until the commit.
    pub fn path(&self) -> &Path {
        self.staging.path()
    }

    /// Swaps the staged directory in for the target, atomically where the
    /// system can exchange two paths (Linux), and removes the old outputs.
    pub fn commit(self) -> Result<()> {
        let target = self.target;
        let staged = self.staging.keep();
        let swap = || -> Result<()> {
            sync_dir(&staged)?;
            replace_dir(&staged, &target)?;
            sync_dir(parent(&target))?;
            Ok(())
        };
        let result = swap()
            .with_context(|| format!("cannot move the outputs into {}", target.display()))
            .at_run_time();
        // Whatever happened, the staging directory is not left behind: either
        // it became the target, or it holds the old outputs or unused new ones.
        if staged.exists() {
            let _ = fs::remove_dir_all(&staged);
        }
        result
    }
}

/// Puts the directory `new` at `target`: a rename where `target` does not
/// exist (or is empty), else an exchange, after which `new` holds the old
/// directory.
pub fn replace_dir(new: &Path, target: &Path) -> std::io::Result<()> {
    match fs::rename(new, target) {
        Err(_) if target.is_dir() => exchange(new, target),
        result => result,
    }
}

/// Syncs a directory, so that the renames in it are durable.
pub fn sync_dir(dir: &Path) -> std::io::Result<()> {
    fs::File::open(dir)?.sync_all()
}

/// Exchanges two paths atomically (`renameat2(RENAME_EXCHANGE)`).
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    use rustix::fs::{CWD, RenameFlags, renameat_with};
    renameat_with(CWD, a, CWD, b, RenameFlags::EXCHANGE).map_err(std::io::Error::from)
}

/// Exchanges two paths by three renames (no atomic exchange on this system):
/// a kill in between leaves the old outputs at `b`'s sibling `.old`.
#[cfg(not(target_os = "linux"))]
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    let old = b.with_extension("old");
    fs::rename(b, &old)?;
    fs::rename(a, b)?;
    fs::rename(&old, a)
}

/// Removes staging directories `PREFIX<pid>-…` in `dir` whose process is gone.
fn remove_stale(dir: &Path, prefix: &str) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let pid = name
            .strip_prefix(prefix)
            .and_then(|rest| rest.split('-').next())
            .and_then(|pid| pid.parse::<u32>().ok());
        if let Some(pid) = pid
            && pid != std::process::id()
            && !Path::new(&format!("/proc/{pid}")).exists()
            && Path::new("/proc/self").exists()
        {
            let _ = fs::remove_dir_all(entry.path());
        }
    }
}
