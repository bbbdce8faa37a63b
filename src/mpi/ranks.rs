//! The MPI engine behind [`crate::mpi`] (feature `mpi`): the session, the
//! study's distribution and gather, the run's shared exploration and
//! reduction, and what a rank does when the job ends early.
//!
//! MPI is called from the main thread only (`MPI_THREAD_FUNNELED`): each
//! rank computes on a scoped thread that feeds its rayon pool, and its main
//! thread sends (or, at rank 0, polls for and receives) the finished blocks.
//! Rank 0 polls rather than blocks in a receive, so that waiting does not spin
//! on a core its own agents need.
//!
//! Messages of a study, each to rank 0: [`BLOCK`] (the block's index as 8
//! bytes, little-endian, then the text of its file), [`DONE`] (empty: the
//! rank has sent all its blocks) and [`FAILED`] (the exit code as one byte,
//! then the error on one line).

use std::borrow::Cow;
use std::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, OnceLock, mpsc};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow, bail};
use mpi::Threading;
use mpi::collective::SystemOperation;
use mpi::point_to_point::Status;
use mpi::request::{Request, Scope};
use mpi::topology::SimpleCommunicator;
use mpi::traits::{
    Communicator, CommunicatorCollectives, Destination, MatchedReceiveVec, Root, Source,
};
use ndarray::Array2;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use signal_hook::consts::SIGTERM;
use signal_hook::iterator::Signals;
use umwelt_explore::{Algorithm, CountMatrix, Counts, Memory};

pub use mpi::environment::Universe;

use super::share;
use crate::agent::AgentRun;
use crate::config::ForDimension;
use crate::error::{classified, exit_code, one_line};
use crate::profile::{Stage, progress_bar};
use crate::run::{RunOptions, Summary, resolve};
use crate::study::{Done, Gathered, Plan, Setup, StudyOptions, compute, manifest, setup};

/// This process's place in an MPI job of more than one rank.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct World {
    /// This rank.
    pub rank: usize,
    /// The number of ranks.
    pub size: usize,
}

static WORLD: OnceLock<World> = OnceLock::new();

/// Variables that MPI launchers set in each rank's environment: Open MPI's
/// `mpirun`, MPICH's Hydra (`PMI_SIZE`) and PMIx launchers such as Slurm's
/// `srun --mpi=pmix`.
const LAUNCHED: [&str; 3] = ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"];

/// Starts MPI when a launcher started this process; with more than one rank,
/// records this process's [`World`] and sets what it does on `SIGTERM` (the
/// launcher's way to end the ranks that remain when one dies).
pub fn init() -> Result<Option<Universe>> {
    if !LAUNCHED.iter().any(|v| std::env::var_os(v).is_some()) {
        return Ok(None);
    }
    let (universe, threading) = mpi::initialize_with_threading(Threading::Funneled)
        .ok_or_else(|| anyhow!("MPI: initialised twice"))?;
    if threading == Threading::Single {
        bail!("MPI: the library gives no thread support (umwelt needs MPI_THREAD_FUNNELED)");
    }
    let comm = universe.world();
    let world = World {
        rank: usize::try_from(comm.rank()).context("MPI: a negative rank")?,
        size: usize::try_from(comm.size()).context("MPI: a negative size")?,
    };
    if world.size > 1 {
        let mut signals = Signals::new([SIGTERM]).context("MPI: cannot handle SIGTERM")?;
        std::thread::spawn(move || {
            for _ in signals.forever() {
                // A rank that has already said how it ends (its error being
                // printed) finishes on its own: the launcher ends the ranks
                // that remain once one has exited, and no second line is due.
                if ENDING.get().is_some() {
                    continue;
                }
                if world.rank == 0 {
                    let kept = ON_END.lock().map_or_else(|_| String::new(), |k| k.clone());
                    eprintln!(
                        "error: MPI: the job was ended before it finished (a rank died, or the job was cancelled); {kept}"
                    );
                }
                std::process::exit(1);
            }
        });
        WORLD.set(world).expect("MPI is initialised once");
    }
    Ok(Some(universe))
}

/// The exit code this rank has decided on, once it has.
static ENDING: OnceLock<u8> = OnceLock::new();

/// Notes that this rank ends with `code` and is saying why.
pub fn ending(code: u8) {
    let _ = ENDING.set(code);
}

/// What rank 0 says is kept when the job is ended early.
static ON_END: Mutex<String> = Mutex::new(String::new());

fn on_end(text: String) {
    if let Ok(mut kept) = ON_END.lock() {
        *kept = text;
    }
}

/// The job, when it has more than one rank.
pub fn world() -> Option<World> {
    WORLD.get().copied()
}

fn comm() -> SimpleCommunicator {
    SimpleCommunicator::world()
}

/// Prints `error` (as `main` prints errors) and ends every rank with its exit code.
fn abort(error: &anyhow::Error) -> ! {
    eprintln!("error: {}", one_line(error));
    comm().abort(i32::from(exit_code(error)))
}

/// Rank 0's `bytes` at every rank (`None` at the others).
fn broadcast(bytes: Option<Vec<u8>>) -> Vec<u8> {
    let comm = comm();
    let root = comm.process_at_rank(0);
    let mut len = bytes.as_ref().map_or(0, |b| b.len() as u64);
    mpi::request::scope(|scope| wait(root.immediate_broadcast_into(scope, &mut len)));
    let mut bytes = bytes.unwrap_or_else(|| vec![0; len as usize]);
    root.broadcast_into(&mut bytes[..]);
    bytes
}

/// Waits for `request` without spinning on a core: tests it, and sleeps
/// [`POLL`] between tests (a blocking MPI call busy-polls, which would take
/// the core from this node's other ranks while, say, rank 0 draws figures).
/// For small messages only: a large collective progresses a segment per test.
fn wait<'a, D: ?Sized, S: Scope<'a>>(mut request: Request<'a, D, S>) {
    loop {
        match request.test() {
            Ok(_) => return,
            Err(pending) => {
                request = pending;
                std::thread::sleep(POLL);
            }
        }
    }
}

/// Waits, without spinning, until every rank is here.
fn barrier() {
    wait(comm().immediate_barrier());
}

/// Rank 0 sends `value` to every rank (each takes it with [`receive_json`]).
fn send_json<T: Serialize>(value: &T) -> Result<()> {
    broadcast(Some(serde_json::to_vec(value)?));
    Ok(())
}

/// What rank 0 sent with [`send_json`].
fn receive_json<T: DeserializeOwned>() -> Result<T> {
    serde_json::from_slice(&broadcast(None)).context("MPI: a broadcast from rank 0")
}

/// The error that a rank other than 0 returns when rank 0 failed: silent (rank
/// 0 prints the error), with rank 0's exit code.
fn failed_at_root(code: u8) -> anyhow::Error {
    classified(anyhow!("rank 0 failed"), code == 2)
}

/// Tag of a finished block.
const BLOCK: i32 = 1;
/// Tag of a rank's last message: it has sent all its blocks.
const DONE: i32 = 2;
/// Tag of a rank's error.
const FAILED: i32 = 3;

/// How long rank 0 sleeps when no message waits.
const POLL: Duration = Duration::from_millis(2);

/// A study over the ranks (see [`crate::mpi`]).
pub fn study(world: World, options: &StudyOptions) -> Result<Option<Done>> {
    if world.rank != 0 {
        study_share(world, options)?;
        barrier();
        return Ok(None);
    }
    let setup = setup(options);
    let todo: Result<&Vec<usize>, u8> = setup.as_ref().map(|s| &s.plan.todo).map_err(exit_code);
    send_json(&todo)?;
    let setup = setup?;
    on_end(format!(
        "the blocks already written are kept in {}: run the same command with --resume (under mpirun or not) to continue",
        setup.out.display()
    ));
    let gathered = gather(world, &setup, options);
    let agents = setup.plan.agents(&setup.plan.todo);
    let done = setup.finish(agents);
    barrier();
    Ok(Some(Done {
        gathered: Some(gathered),
        ..done?
    }))
}

/// Rank 0 of a study: computes its share of the blocks while it receives and
/// writes the other ranks'. Any error ends the job.
fn gather(world: World, setup: &Setup, options: &StudyOptions) -> Gathered {
    let plan = &setup.plan;
    let size = |block: usize| plan.agents(&[block]) as u64;
    let bar = progress_bar(plan.agents(&plan.todo) as u64, "agents", options.progress);
    let mine = share(&plan.todo, 0, world.size);
    let comm = comm();
    let mut gathered = Gathered {
        ranks: world.size,
        bytes: 0,
        seconds: 0.0,
    };
    std::thread::scope(|scope| {
        let computing = scope.spawn(|| {
            compute(plan, &mine, options, &|block, text| {
                setup.write_block(block, &text)?;
                bar.inc(size(block));
                Ok(())
            })
        });
        let mut running = world.size - 1;
        while running > 0 || !computing.is_finished() {
            let Some((message, status)) = comm.any_process().immediate_matched_probe() else {
                std::thread::sleep(POLL);
                continue;
            };
            let start = Instant::now();
            let (bytes, status) = (message, status).matched_receive_vec::<u8>();
            gathered.seconds += start.elapsed().as_secs_f64();
            gathered.bytes += bytes.len() as u64;
            match received(&status, &bytes) {
                Ok(Some((block, text))) => {
                    if let Err(e) = setup.write_block(block, text) {
                        abort(&e);
                    }
                    bar.inc(size(block));
                }
                Ok(None) => running -= 1,
                Err(e) => abort(&e),
            }
        }
        match computing.join() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => abort(&e),
            Err(panic) => std::panic::resume_unwind(panic),
        }
    });
    bar.finish_and_clear();
    gathered
}

/// A message to rank 0: a block and its text, `None` for [`DONE`], or the
/// error of a rank that failed.
fn received<'a>(status: &Status, bytes: &'a [u8]) -> Result<Option<(usize, &'a str)>> {
    let rank = status.source_rank();
    match status.tag() {
        BLOCK => {
            let (index, text) = bytes
                .split_first_chunk::<8>()
                .ok_or_else(|| anyhow!("MPI: rank {rank} sent a block without its index"))?;
            let block = usize::try_from(u64::from_le_bytes(*index))?;
            let text = std::str::from_utf8(text)
                .with_context(|| format!("MPI: rank {rank} sent block {block} not as UTF-8"))?;
            Ok(Some((block, text)))
        }
        DONE => Ok(None),
        FAILED => {
            let (code, text) = bytes.split_first().unwrap_or((&1, &[]));
            let text = String::from_utf8_lossy(text);
            Err(classified(anyhow!("rank {rank}: {text}"), *code == 2))
        }
        tag => Err(anyhow!(
            "MPI: rank {rank} sent a message of unknown tag {tag}"
        )),
    }
}

/// A rank other than 0 in a study: computes its share of the blocks rank 0
/// broadcast and sends each to rank 0, then [`DONE`] (or [`FAILED`]).
fn study_share(world: World, options: &StudyOptions) -> Result<()> {
    let todo = receive_json::<Result<Vec<usize>, u8>>()?.map_err(failed_at_root)?;
    let comm = comm();
    let root = comm.process_at_rank(0);
    let (sender, blocks) = mpsc::channel::<(usize, String)>();
    let result = std::thread::scope(|scope| {
        let computing = scope.spawn(move || -> Result<()> {
            let plan = Plan {
                manifest: manifest(options)?,
                todo,
            };
            let mine = share(&plan.todo, world.rank, world.size);
            compute(&plan, &mine, options, &|block, text| {
                sender
                    .send((block, text))
                    .map_err(|_| anyhow!("MPI: the sending thread has stopped"))
            })
        });
        for (block, text) in blocks {
            let mut message = (block as u64).to_le_bytes().to_vec();
            message.extend_from_slice(text.as_bytes());
            root.send_with_tag(&message[..], BLOCK);
        }
        computing
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
    });
    match result {
        Ok(()) => root.send_with_tag(&[0u8; 0][..], DONE),
        Err(e) => {
            let mut message = vec![exit_code(&e)];
            message.extend_from_slice(one_line(&e).as_bytes());
            root.send_with_tag(&message[..], FAILED);
        }
    }
    Ok(())
}

/// Whether rank 0's run reached its exploration (and broadcast its [`Job`]).
static SENT: AtomicBool = AtomicBool::new(false);

/// What the ranks of a run explore: rank 0's batches and snapshot ends, and
/// the size of the memory they count over.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Job {
    batches: Vec<Range<usize>>,
    ends: Vec<usize>,
    entries: usize,
}

/// A run over the ranks (see [`crate::mpi`]). Rank 0 broadcasts its [`Job`]
/// when its pipeline reaches the exploration (or that there is none, if it
/// failed before), and its exit code when the run ends, so that the other
/// ranks stay in step over several configs.
pub fn run(world: World, options: &RunOptions) -> Result<Option<Summary>> {
    if world.rank != 0 {
        return run_share(world, options).map(|()| None);
    }
    on_end("the run's outputs were not written".into());
    SENT.store(false, Ordering::SeqCst);
    let result = crate::run::run(options);
    if !SENT.swap(false, Ordering::SeqCst) {
        send_json(&None::<Job>)?;
    }
    let code = result.as_ref().map_or_else(exit_code, |_| 0);
    send_json(&code)?;
    result.map(Some)
}

/// Rank 0's exploration in a run over the ranks: broadcasts the [`Job`],
/// explores its share, and returns what `snapshot` makes of the counts of
/// every rank after each end but the last, and those counts after the last.
pub fn explore_at_root<const D: usize, S>(
    world: World,
    run: &mut AgentRun<D>,
    (batches, ends): (&[Range<usize>], &[usize]),
    (algorithm, progress): (Algorithm, &(dyn Fn(usize) + Sync)),
    snapshot: impl FnMut(&Counts) -> S,
) -> (Vec<(usize, S)>, Counts) {
    let job = Job {
        batches: batches.to_vec(),
        ends: ends.to_vec(),
        entries: run.agent.memory.len(),
    };
    SENT.store(true, Ordering::SeqCst);
    send_json(&Some(&job)).unwrap_or_else(|e| abort(&e));
    explore_share(world, run, &job, (algorithm, progress), snapshot)
        .expect("rank 0 receives the sum")
}

/// A rank other than 0 in a run: explores its share of rank 0's [`Job`].
fn run_share(world: World, options: &RunOptions) -> Result<()> {
    if let Some(job) = receive_json::<Option<Job>>()? {
        let share = || -> Result<()> {
            let (_, config) = resolve(options)?;
            config.dispatch(Share {
                config: &config,
                world,
                job: &job,
                algorithm: options.algorithm,
            })
        };
        if let Err(e) = share() {
            abort(&e.context(format!("rank {}", world.rank)));
        }
    }
    match receive_json::<u8>()? {
        0 => Ok(()),
        code => Err(failed_at_root(code)),
    }
}

/// A rank's share of a run, once its dimension is known.
struct Share<'a> {
    config: &'a crate::config::Config,
    world: World,
    job: &'a Job,
    algorithm: Algorithm,
}

impl ForDimension for Share<'_> {
    type Output = Result<()>;
    fn call<const D: usize>(self) -> Result<()> {
        let mut run = AgentRun::<D>::new(self.config, 0)?;
        if run.agent.memory.len() != self.job.entries {
            bail!(
                "MPI: this rank's memory has {} entries, rank 0's {}: the ranks read different configs",
                run.agent.memory.len(),
                self.job.entries
            );
        }
        explore_share(
            self.world,
            &mut run,
            self.job,
            (self.algorithm, &|_| {}),
            |_| (),
        );
        Ok(())
    }
}

/// Explores this rank's share of `job`, summing the counts of every rank at
/// rank 0 as each end is reached: at rank 0, what `snapshot` makes of the sum
/// after each end but the last, and the sum after the last; `None` elsewhere.
/// A rank holds its running counts and, at rank 0, one sum at a time, never
/// a history of `n²` copies. The reductions are timed as the stage `merge`.
fn explore_share<const D: usize, S>(
    world: World,
    run: &mut AgentRun<D>,
    job: &Job,
    reading: (Algorithm, &(dyn Fn(usize) + Sync)),
    mut snapshot: impl FnMut(&Counts) -> S,
) -> Option<(Vec<(usize, S)>, Counts)> {
    let mine = share(&job.batches, world.rank, world.size);
    let memory = run.agent.memory.clone();
    let mut ends = job.ends.iter();
    let (snapshots, last) = run.explore_snapshots(&mine, &job.ends, reading, None, |local, _| {
        let end = *ends.next().expect("an end per snapshot");
        sum_at_root(world, job, end, local, &memory).map(|sum| snapshot(&sum))
    });
    let end = *job.ends.last().expect("a run has an end");
    let counts = run.timing.time(Stage::Merge, || {
        sum_at_root(world, job, end, &last, &memory)
    })?;
    let others = job
        .batches
        .iter()
        .map(ExactSizeIterator::len)
        .sum::<usize>()
        - mine.iter().map(ExactSizeIterator::len).sum::<usize>();
    (reading.1)(others);
    let snapshots = snapshots
        .into_iter()
        .map(|(end, s)| (end, s.expect("rank 0 receives every sum")))
        .collect();
    Some((snapshots, counts))
}

/// Sums `local`, a rank's counts of its scenes up to `end`, over the ranks at
/// rank 0 (an MPI reduction of integers, exact), in the type that holds every
/// rank's scenes up to `end` (the same type at every rank): the counts of all
/// those scenes at rank 0, `None` elsewhere.
fn sum_at_root<const D: usize>(
    world: World,
    job: &Job,
    end: usize,
    local: &Counts,
    memory: &Memory<D>,
) -> Option<Counts> {
    let explored: Vec<_> = job
        .batches
        .iter()
        .filter(|b| b.end <= end)
        .cloned()
        .collect();
    let scenes: usize = explored.iter().map(ExactSizeIterator::len).sum();
    let scenes = u32::try_from(scenes).expect("at most u32::MAX scenes");
    let local = local.valid();
    let local = match CountMatrix::element_bytes_for(scenes) == local.element_bytes() {
        true => Cow::Borrowed(local),
        false => Cow::Owned(local.with_capacity(scenes)),
    };
    let comm = comm();
    // Every rank is here before the (blocking) reduction moves the data.
    tracing::info_span!("barrier").in_scope(barrier);
    let _span = tracing::info_span!(
        "reduce",
        end,
        bytes = local.len() * local.len() * local.element_bytes()
    )
    .entered();
    let sum = reduce_at_root(&comm.process_at_rank(0), world.rank, &local)?;
    Some(Counts::from_matrix(scenes, sum).since(&explored, memory))
}

/// Sums `local` over the ranks at rank 0 (an MPI reduction, exact in
/// integers): the sum at rank 0, `None` elsewhere.
fn reduce_at_root(
    root: &mpi::topology::Process<'_>,
    rank: usize,
    local: &CountMatrix,
) -> Option<CountMatrix> {
    fn sum<T: mpi::datatype::Equivalence + Copy + Default>(
        root: &mpi::topology::Process<'_>,
        rank: usize,
        local: &Array2<T>,
    ) -> Option<Array2<T>> {
        let data = local.as_slice().expect("standard layout");
        if rank != 0 {
            root.reduce_into(data, SystemOperation::sum());
            return None;
        }
        let mut total = Array2::<T>::default(local.raw_dim());
        let out = total.as_slice_mut().expect("standard layout");
        root.reduce_into_root(data, out, SystemOperation::sum());
        Some(total)
    }
    match local {
        CountMatrix::U8(a) => sum(root, rank, a).map(CountMatrix::U8),
        CountMatrix::U16(a) => sum(root, rank, a).map(CountMatrix::U16),
        CountMatrix::U32(a) => sum(root, rank, a).map(CountMatrix::U32),
    }
}
