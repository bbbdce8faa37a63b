//! Many processes, one result: `mpirun -n N umwelt study|run` shares the work
//! among N MPI ranks and gives the same bits as one process.
//!
//! Built with the `mpi` cargo feature (rsmpi on the system's Open MPI or
//! MPICH); without it, or when the process was not started by an MPI launcher,
//! every function here runs the work in this process alone, and the default
//! build links no MPI library.
//!
//! - **Study** ([`study`]): rank 0 sets up the directory (lock, `study.json`,
//!   the blocks not on disk) and broadcasts the blocks to compute; rank `r` of
//!   `N` computes the blocks `todo[i]` with `i ≡ r (mod N)` on its own rayon
//!   threads and sends each finished block's text to rank 0, which writes it
//!   as it arrives (so `--resume` works, with or without MPI) and finally
//!   writes `runs.csv`, `summary.csv` and `figures/` as one process does. Rows
//!   depend only on `(seed, point, agent)`, so the files are the same bytes.
//! - **Run** ([`run`] and the hook [`explore`]): rank 0 broadcasts the scene
//!   batches of its run; rank `r` explores the batches `i ≡ r (mod N)` of the
//!   same agent, and the counts after each snapshot are summed at rank 0 by
//!   an MPI reduction of integers, exact and in any order, so C and
//!   everything after it are the bits of one process. `--record` is refused
//!   under MPI by the command line (a log is one process's).
//! - **Failures**: bad input is one line, from rank 0 (the other ranks print
//!   nothing and exit with its code). A study's rank that fails sends its error
//!   to rank 0, which prints it and aborts the job; a run's rank that fails
//!   prints its error and aborts. A rank that dies makes the launcher end the
//!   others, and rank 0 says so (what is kept, and how to resume) before it
//!   exits.
//!
//! ```
//! use umwelt::study::StudyOptions;
//! // Not started by mpirun: one process, rank 0 of 1, the study as `study` runs it.
//! let _session = umwelt::mpi::init().unwrap();
//! assert_eq!((umwelt::mpi::rank(), umwelt::mpi::size()), (0, 1));
//! let dir = std::env::temp_dir().join(format!("umwelt-mpi-doc-{}", std::process::id()));
//! let _ = std::fs::remove_dir_all(&dir);
//! let done = umwelt::mpi::study(&StudyOptions {
//!     source: "sim1".into(),
//!     agents: 2,
//!     sets: vec!["scenes.changes=10".into()],
//!     out: Some(dir.clone()),
//!     ..StudyOptions::default()
//! })
//! .unwrap()
//! .expect("rank 0 reports");
//! assert_eq!((done.rows, done.gathered), (2, None));
//! ```

#[cfg(feature = "mpi")]
mod ranks;

use std::ops::Range;

use anyhow::Result;
use umwelt_explore::{Algorithm, Counts};
use umwelt_record::Recorder;

use crate::agent::AgentRun;
use crate::run::{RunOptions, Summary};
use crate::study::{Done, StudyOptions};

/// The MPI session of this process: MPI is finalised when it drops. Without
/// the `mpi` feature, or outside an MPI launcher, it holds nothing.
pub struct Session {
    #[cfg(feature = "mpi")]
    _universe: Option<ranks::Universe>,
}

/// Starts MPI if this process was started by an MPI launcher (`mpirun`,
/// `mpiexec`, `srun`) and the `mpi` feature is built; otherwise does nothing,
/// except that a build without the feature refuses to be one of several
/// ranks (each would run the whole command, into the same outputs).
pub fn init() -> Result<Session> {
    #[cfg(not(feature = "mpi"))]
    if let Some(size) = launched_size().filter(|&size| size > 1) {
        anyhow::bail!(
            "started as one of {size} MPI ranks, but this umwelt was built without MPI: build it with --features mpi, or run it without mpirun"
        );
    }
    Ok(Session {
        #[cfg(feature = "mpi")]
        _universe: ranks::init()?,
    })
}

/// The job's size that an MPI launcher gave this process, if one started it
/// (Open MPI's `mpirun`, and the PMI of MPICH's Hydra and of Slurm).
#[cfg(not(feature = "mpi"))]
fn launched_size() -> Option<usize> {
    ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE"]
        .iter()
        .find_map(|v| std::env::var(v).ok()?.parse().ok())
}

/// This process's rank (0 without MPI).
pub fn rank() -> usize {
    #[cfg(feature = "mpi")]
    if let Some(world) = ranks::world() {
        return world.rank;
    }
    0
}

/// Notes that this process ends with `code` and is printing why: a
/// launcher's `SIGTERM` that comes after (it ends the ranks that remain once
/// one has exited) is then ignored, and the process exits on its own with
/// its code and its one line.
pub fn ending(code: u8) {
    #[cfg(feature = "mpi")]
    ranks::ending(code);
    #[cfg(not(feature = "mpi"))]
    let _ = code;
}

/// The number of ranks (1 without MPI).
pub fn size() -> usize {
    #[cfg(feature = "mpi")]
    if let Some(world) = ranks::world() {
        return world.size;
    }
    1
}

/// Whether a run's exploration is shared by the ranks: in an MPI job of more
/// than one rank, unless the run is `recorded` (its log is one process's).
pub fn shares_exploration(recorded: bool) -> bool {
    size() > 1 && !recorded
}

/// Runs a study on every rank; rank 0 returns what was done (the other ranks
/// `None`). Without MPI, [`crate::study::study`].
pub fn study(options: &StudyOptions) -> Result<Option<Done>> {
    #[cfg(feature = "mpi")]
    if let Some(world) = ranks::world() {
        return ranks::study(world, options);
    }
    crate::study::study(options).map(Some)
}

/// Runs one configuration on every rank: rank 0 runs it and writes its
/// outputs, the other ranks explore their share of its scenes; rank 0 returns
/// the summary (the other ranks `None`). Without MPI, [`crate::run::run`].
pub fn run(options: &RunOptions) -> Result<Option<Summary>> {
    #[cfg(feature = "mpi")]
    if let Some(world) = ranks::world() {
        return ranks::run(world, options);
    }
    crate::run::run(options).map(Some)
}

/// [`AgentRun::explore_snapshots`], over the ranks of an MPI run: rank 0 (the
/// run's pipeline) explores its share of `batches` and receives the summed
/// counts of every rank, of which it keeps what `snapshot` makes after each
/// end but the last. Alone, or with a recorder (whose log is one process's),
/// it is [`AgentRun::explore_snapshots`].
pub fn explore<const D: usize, S>(
    run: &mut AgentRun<D>,
    (batches, ends): (&[Range<usize>], &[usize]),
    algorithm: Algorithm,
    progress: &(dyn Fn(usize) + Sync),
    recorder: Option<&Recorder<D>>,
    mut snapshot: impl FnMut(&Counts) -> S,
) -> (Vec<(usize, S)>, Counts) {
    #[cfg(feature = "mpi")]
    if let Some(world) = ranks::world().filter(|_| shares_exploration(recorder.is_some())) {
        let reading = (algorithm, progress);
        return ranks::explore_at_root(world, run, (batches, ends), reading, snapshot);
    }
    let reading = (algorithm, progress);
    run.explore_snapshots(batches, ends, reading, recorder, |total, _| snapshot(total))
}

/// The items of `all` that rank `rank` of `size` takes: `all[i]` for
/// `i ≡ rank (mod size)`.
pub fn share<T: Clone>(all: &[T], rank: usize, size: usize) -> Vec<T> {
    all.iter().skip(rank).step_by(size).cloned().collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn the_shares_of_the_ranks_are_the_items_each_once(
            items in proptest::collection::vec(0usize..1000, 0..200),
            size in 1usize..9,
        ) {
            let shares: Vec<Vec<usize>> = (0..size).map(|r| share(&items, r, size)).collect();
            let mut merged = Vec::new();
            for i in 0..items.len() {
                merged.push(shares[i % size][i / size]);
            }
            prop_assert_eq!(&merged, &items);
            prop_assert_eq!(shares.iter().map(Vec::len).sum::<usize>(), items.len());
        }
    }
}
