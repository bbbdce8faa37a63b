//! The recorder: an MCAP log of one agent's run, written while it explores.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, BufWriter, Seek, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::sync::{Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::Duration;

use mcap::records::MessageHeader;
use prost::Message as _;
use thiserror::Error;
use umwelt_explore::{Agent, Counts, MemoryMode, Observation, TurnMatcher};
use umwelt_world::{Layout, Noise, NoiseKind, World};

use crate::foxglove;
use crate::schema::{self, MESSAGE_ENCODING, SCHEMA_ENCODING};

/// The zstd level of a log's chunks when [`Compression::Zstd`] is asked for:
/// level 1 compresses the outcome bit matrices as well as the default level 3
/// (within 2 %), about 1.7× faster; zstd's negative levels (which `mcap`
/// cannot express) saved 3–8 % for 20–35 % more bytes. Chunks of 256 KiB,
/// 1 MiB or 4 MiB cost the same, so the default 1 MiB stays, bounding what a
/// killed run loses.
const ZSTD_LEVEL: u32 = 1;

/// The message bytes an observer gathers before it hands its scenes to the
/// writer thread in one go (and at the end of its batch): one wake-up of the
/// writer per group rather than per scene. A sim2 scene with its images is
/// about 12 kB (some 20 scenes a group), without them about 200 bytes (a
/// whole batch): on two cores a wake-up that preempts a batch thread costs
/// more than encoding a lean scene.
pub const BYTES_PER_SEND: usize = 256 << 10;

/// The default target size of a chunk, before compression.
const DEFAULT_CHUNK_SIZE: u64 = mcap::WriteOptions::DEFAULT_CHUNK_SIZE;

/// Why a log could not be recorded.
#[derive(Debug, Error)]
pub enum RecordError {
    /// The log file could not be created.
    #[error("cannot create the log {}: {source}", path.display())]
    Create {
        /// The log's path.
        path: PathBuf,
        /// The I/O error.
        source: io::Error,
    },
    /// Writing the log failed (I/O or MCAP).
    #[error("cannot write the log {}: {source}", path.display())]
    Write {
        /// The log's path.
        path: PathBuf,
        /// The MCAP or I/O error.
        source: mcap::McapError,
    },
    /// The writer thread could not be started.
    #[error("cannot start the log's writer thread: {0}")]
    Thread(io::Error),
    /// The writer thread stopped before the recording was finished.
    #[error("the log's writer thread stopped before the recording was finished")]
    WriterStopped,
    /// The writer thread panicked.
    #[error("the log's writer thread panicked")]
    WriterPanicked,
    /// A JSON string given to the recorder is not JSON.
    #[error("the {what} to record is not valid JSON: {source}")]
    Json {
        /// `"config"` or `"summary"`.
        what: &'static str,
        /// The parse error.
        source: serde_json::Error,
    },
    /// What the recorder was given does not match the agent it records.
    #[error("recording does not match the agent: {0}")]
    Mismatch(String),
    /// The scene period is zero, or too long for the run's last scene to have a log time.
    #[error(
        "record.scene_period = {period:?} cannot time {scenes} scenes: it must be at least 1 ns \
         and the last scene's time must fit in 64-bit nanoseconds"
    )]
    ScenePeriod {
        /// The period asked for.
        period: Duration,
        /// Scenes planned.
        scenes: usize,
    },
    /// The agent has an option the log's schema does not hold (named
    /// here), so that `replay` could not rebuild its counts.
    #[error("{0} cannot be recorded yet: replay would not rebuild the counts")]
    Unrecordable(String),
    /// The finished log could not be moved from its temporary name to its path.
    #[error("cannot move the finished log {} to {}: {source}", from.display(), to.display())]
    Rename {
        /// The temporary name.
        from: PathBuf,
        /// The log's path.
        to: PathBuf,
        /// The I/O error.
        source: io::Error,
    },
}

impl RecordError {
    /// Whether the error lies in what the caller gave the recorder (JSON that
    /// is not JSON, a scene period that cannot time the run, counts or scenes
    /// of another agent), rather than in the machine (I/O, threads): a command
    /// line reports the first kind as bad input (exit code 2), the second as a
    /// failure at run time (exit code 1).
    pub fn is_bad_input(&self) -> bool {
        match self {
            RecordError::Json { .. }
            | RecordError::ScenePeriod { .. }
            | RecordError::Mismatch(_)
            | RecordError::Unrecordable(_) => true,
            RecordError::Create { .. }
            | RecordError::Write { .. }
            | RecordError::Thread(_)
            | RecordError::WriterStopped
            | RecordError::WriterPanicked
            | RecordError::Rename { .. } => false,
        }
    }
}

/// Tuning of a recording (the defaults suit every run).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RecordOptions {
    /// Target uncompressed size of an MCAP chunk, in bytes (a message
    /// larger than it is a chunk of its own; [`replay`](crate::replay) takes a
    /// chunk of more than 256 MiB as corrupt, so keep it well below).
    pub chunk_size: u64,
    /// Groups of encoded scenes (of about [`BYTES_PER_SEND`] each, and one
    /// scene more) that may wait for the writer thread: the recorder's memory
    /// is bounded by this times the group's size, plus one group per thread,
    /// plus one chunk.
    pub capacity: usize,
    /// Log time between two scenes: scene `k` is logged at `k × scene_period`
    /// (the config's `record.scene_period`).
    pub scene_period: Duration,
    /// zstd worker threads that compress chunks beside the writer thread,
    /// with [`Compression::Zstd`] only (0: the writer thread compresses them
    /// itself; `mcap` compresses LZ4 on the writer thread). Workers move the
    /// compression off the writer thread, not its cost (12-15: a sim2 run
    /// recorded in 214.8 M instructions with 0 workers, 207.8 M with 1 and
    /// 208.5 M with 2, for 0.3 % more bytes); on 2 cores the batch threads
    /// compete with them either way.
    pub compression_threads: u32,
    /// How the chunks are compressed ([`Compression`] tells the choice).
    pub compression: Compression,
    /// Whether each scene is also logged for viewers, as `/scene/image` and
    /// `/scene/annotations` (the config's `record.images`, on by default).
    /// They are derived data, three quarters of a sim2 log's bytes before
    /// compression and most of what recording costs; without them the log
    /// still holds every element's value of every scene and every triplet's
    /// outcome, and replays the same.
    pub images: bool,
}

/// How a log's chunks are compressed: every MCAP reader reads all three.
///
/// The default is LZ4: compressing on the single writer thread is most of
/// what recording costs, and LZ4 halves it for 1.9× the bytes of zstd. A sim2
/// scene is about 11.4 kB before compression (7.0 kB of annotations, 2.5 kB
/// of image, 0.1 kB of outcomes as offset cliques, 1.6 kB as words before
/// 12-22; a lean log, [`RecordOptions::images`] off, about 0.2 kB);
/// whole-process instructions of the sim2
/// exploration on 2 threads, with the recorder (callgrind, 12-18), against
/// 45.8 M without it:
///
/// | chunks | instructions | writer thread | bytes per scene | bytes per triplet |
/// | --- | --- | --- | --- | --- |
/// | LZ4 (default) | 122.9 M (2.68×) | 51.6 M | 3 583 | 0.034 |
/// | zstd level 1 | 171.6 M (3.75×) | 100.7 M | 1 881 | 0.018 |
/// | none | 81.1 M (1.77×) | 10.0 M | 12 846 | 0.120 |
///
/// (the observers' encoding, 19.6 M, on the batch threads in each). A recorded
/// study pays the size for every agent: zstd stays available for logs kept
/// long, no compression for a recording that must cost least.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Compression {
    /// zstd at level 1 (as well as the default level 3 on these logs, within 2 %, and 1.7× faster).
    Zstd,
    /// LZ4 at its fastest level (the default).
    #[default]
    Lz4,
    /// Uncompressed chunks.
    None,
}

/// The default log time between two scenes: 100 ms.
pub const DEFAULT_SCENE_PERIOD: Duration = Duration::from_millis(100);

impl Default for RecordOptions {
    fn default() -> Self {
        Self {
            chunk_size: DEFAULT_CHUNK_SIZE,
            capacity: 8,
            scene_period: DEFAULT_SCENE_PERIOD,
            compression_threads: 0,
            compression: Compression::default(),
            images: true,
        }
    }
}

/// What a finished recording wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RecordStats {
    /// The log's path.
    pub path: PathBuf,
    /// Size of the log, in bytes.
    pub bytes: u64,
    /// Messages written.
    pub messages: u64,
    /// MCAP chunks written.
    pub chunks: u32,
    /// Scenes recorded.
    pub scenes: usize,
    /// Memory entries: each scene has `entries²` triplets.
    pub entries: usize,
}

impl RecordStats {
    /// Log bytes per scene.
    pub fn bytes_per_scene(&self) -> f64 {
        self.bytes as f64 / self.scenes.max(1) as f64
    }

    /// Log bytes per triplet outcome (scenes × entries²).
    pub fn bytes_per_triplet(&self) -> f64 {
        self.bytes as f64 / (self.scenes * self.entries * self.entries).max(1) as f64
    }
}

/// One encoded message on its way to the writer thread.
#[derive(Debug)]
struct Encoded {
    channel: u16,
    /// Log time and publish time.
    time: u64,
    /// Sequence number: the scene's index.
    sequence: u32,
    data: Vec<u8>,
}

#[derive(Debug)]
enum Command {
    /// Messages to write in order (a group of scenes' messages, a block of
    /// the final counts, or the summary).
    Write(Vec<Encoded>),
    Finish,
}

/// What the writer thread wrote when told to finish.
struct Written {
    bytes: u64,
    messages: u64,
    chunks: u32,
}

/// Channels written after [`Recorder::create`].
#[derive(Clone, Copy, Debug)]
struct Channels {
    environment: u16,
    scene: u16,
    stats: u16,
    outcomes: u16,
    /// `/scene/image` and `/scene/annotations`, unless [`RecordOptions::images`] is off.
    images: Option<(u16, u16)>,
    counts: u16,
    summary: u16,
}

/// Where the log is written until [`Recorder::finish`] moves it to its path:
/// `<path>.partial`, beside it (so that the move is a rename in one directory).
pub fn partial_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    path.with_file_name(name)
}

/// The file a log is written to, and what finishing it takes.
trait Sink: Write + Seek + Send + 'static {
    /// Makes what was written durable (called once the footer is written).
    fn commit(&mut self) -> io::Result<()>;
}

impl Sink for BufWriter<File> {
    fn commit(&mut self) -> io::Result<()> {
        self.flush()?;
        self.get_ref().sync_all()
    }
}

/// An MCAP recorder of one agent's run, written while it explores.
///
/// [`Recorder::create`] writes `/config`, `/world` and `/memory` at once; the
/// per-batch [`Recorder::observer`] encodes each scene's messages (`/scene`,
/// `/scene/stats`, `/outcomes`, the Foxglove image `/scene/image` and its
/// annotations `/scene/annotations` unless [`RecordOptions::images`] is off,
/// and `/environment` at the scene where an environment is drawn) on the batch's own thread and hands the bytes to a
/// single writer thread through a bounded channel; [`Recorder::finish`] adds
/// `/counts` (in blocks of rows, [`schema::Counts::blocks`], each encoded as
/// the writer takes the one before, so that neither a message nor the
/// recorder holds a large memory's `n²` counts at once) and `/summary`,
/// writes the MCAP summary and footer, and reports every error met on the way.
///
/// Nothing is serialised behind a lock: the batch threads only encode and send
/// (blocking only when the channel is full), and the writer thread writes,
/// compressing each chunk itself ([`Compression`]: LZ4 by default), or
/// handing it to [`RecordOptions::compression_threads`] zstd workers. Each
/// observer encodes its scenes' outcomes and images straight into their
/// message bytes, with no message built, and hands
/// over its scenes in groups of about [`BYTES_PER_SEND`], so the writer wakes
/// once per group. Memory stays bounded by the channel's capacity and one group per
/// thread, plus one chunk. A finished observer hands its buffers and the
/// scenes it has not handed over yet on to the next batch's, so that buffers
/// grow once per thread and a lean log's writer does not wake while the batch
/// threads explore: [`Recorder::finish`] hands over what is left.
///
/// The batch threads hand the writer as few bytes as the log's layout allows:
/// each scene's outcomes are its offset cliques
/// ([`schema::Outcomes::encode_cliques`]; on the literal path, which has
/// none, the non-zero words of the upper triangle of its symmetric validity
/// matrix, [`schema::Outcomes::of`]), and its element
/// values are not logged as such: a scene is its environment (logged once, on
/// `/environment`) with the objects of `/world` pasted at its placements. The
/// scene's image carries its values once more, for viewers.
///
/// Batches run in parallel, so scenes reach the writer out of order. They are
/// written as they arrive: MCAP allows it, and readers that sort by log time
/// (scene `k` is logged at `k ×` [`RecordOptions::scene_period`]) use the chunk
/// and message indexes of the summary. Reordering in the recorder would need
/// an unbounded buffer, or could stall the explorer.
///
/// The log is written to [`partial_path`] and renamed to its path only by
/// [`Recorder::finish`], after an fsync: a run that fails never destroys a log
/// already at that path. A recorder dropped without [`Recorder::finish`]
/// leaves its scenes in the partial file, which replay reports as cut, like
/// the log of a killed run. (A path that exists and is not a regular file,
/// such as a device, is written in place.)
///
/// ```
/// use umwelt_explore::{Agent, Algorithm, Counts, split};
/// use umwelt_record::Recorder;
/// use umwelt_world::{Appearance, Filter, Rational, Saliency, Scale, WorldSpec};
/// let filter = Filter::Paper1d.coefficients([3]).unwrap();
/// let spec = WorldSpec {
///     shape: [60], values: 10, objects: vec![[15]], sensor: [3],
///     saliency: Saliency::new(&filter, Rational::new(2, 5), Scale::MinMax, 10).unwrap(),
///     changes: 10, p_env: 0.0, placement_tries: 100,
///     appearance: Appearance::default(),
/// };
/// let agent = Agent::new(spec, 3, 0).unwrap();
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("run.mcap");
/// let recorder = Recorder::create(&path, r#"{"preset": "doc"}"#, 3, &agent).unwrap();
/// let scenes = agent.plan.len();
/// let batches = split(scenes, &[], 4);
/// let explorer = agent.explorer(Algorithm::Fast);
/// let explored = explorer.explore_with(&batches, &[scenes], &|_| {}, |r| recorder.observer(r));
/// let counts = &explored.counts[0];
/// assert!(!path.exists(), "the log is written under a temporary name");
/// let stats = recorder.finish(counts, "{}").unwrap();
/// assert!(path.exists());
/// assert_eq!(stats.scenes, 11);
/// // Config, world, memory; five messages per scene; one environment (p_env = 0); counts, summary.
/// assert_eq!(stats.messages, 3 + 5 * 11 + 1 + 2);
/// ```
#[derive(Debug)]
pub struct Recorder<const D: usize> {
    path: PathBuf,
    /// Where the log is written until it is finished, if not at `path`.
    partial: Option<PathBuf>,
    sender: Option<SyncSender<Command>>,
    writer: Option<JoinHandle<Result<Option<Written>, RecordError>>>,
    /// The first error met by an observer.
    failure: Mutex<Option<RecordError>>,
    failed: AtomicBool,
    recorded: AtomicUsize,
    /// What finished observers leave: their grown buffers and the scenes
    /// they encoded but did not hand over yet, which the next batches'
    /// observers take up (and [`Recorder::finish`] hands over).
    pending: Mutex<Vec<Pending>>,
    plan: Vec<Layout<D>>,
    world: World<D>,
    /// The encoded image point of each sensor position ([`foxglove::centre_bytes`]).
    centres: Vec<foxglove::PointBytes>,
    /// The image pixel of each element value ([`foxglove::pixels`]).
    pixels: [u8; 256],
    entries: usize,
    /// Scene period in nanoseconds.
    period: u64,
    channels: Channels,
}

/// What an observer works with, kept from one batch to the next: the
/// outcomes' buffers on their way (grown once per thread), and the
/// scenes encoded but not yet handed to the writer thread, which go once
/// they hold [`BYTES_PER_SEND`] (a lean log's scenes stay until
/// [`Recorder::finish`], so that the writer does not wake while the batch
/// threads explore).
#[derive(Debug, Default)]
struct Pending {
    scratch: Scratch,
    group: Vec<Encoded>,
    scenes: usize,
    bytes: usize,
}

/// The outcomes' buffers on their way: the words of a scene without
/// cliques, one bit per entry for the cliques' overlap test.
#[derive(Debug, Default)]
struct Scratch {
    words: Vec<(u32, u64)>,
    seen: Vec<u64>,
}

/// An item of a pool, which it goes back to when dropped.
struct Pooled<'a, T: Default> {
    pool: &'a Mutex<Vec<T>>,
    item: T,
}

impl<T: Default> Drop for Pooled<'_, T> {
    fn drop(&mut self) {
        let item = std::mem::take(&mut self.item);
        self.pool
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .push(item);
    }
}

fn check_json(what: &'static str, text: &str) -> Result<(), RecordError> {
    serde_json::from_str::<serde::de::IgnoredAny>(text)
        .map(drop)
        .map_err(|source| RecordError::Json { what, source })
}

fn numbers(values: impl IntoIterator<Item = usize>) -> Vec<u32> {
    values.into_iter().map(|v| v as u32).collect()
}

fn add_channel<W: Write + Seek>(
    writer: &mut mcap::Writer<W>,
    (schema_name, topic): (&str, &str),
    descriptor: &[u8],
) -> mcap::McapResult<u16> {
    let schema = writer.add_schema(schema_name, SCHEMA_ENCODING, descriptor)?;
    writer.add_channel(schema, topic, MESSAGE_ENCODING, &BTreeMap::new())
}

/// The schema name and topic of umwelt message `name`.
fn umwelt(name: &str) -> (String, &'static str) {
    let message = schema::message(name).expect("every topic has a schema");
    (message.full_name(), message.topic)
}

fn write_message<W: Write + Seek>(
    writer: &mut mcap::Writer<W>,
    message: &Encoded,
) -> mcap::McapResult<()> {
    let header = MessageHeader {
        channel_id: message.channel,
        sequence: message.sequence,
        log_time: message.time,
        publish_time: message.time,
    };
    writer.write_to_known_channel(&header, &message.data)
}

/// Refuses an agent with an option the log does not carry. The log carries
/// the sensor's noise as its spec and agent id, under the run's `seed` and
/// the world's values (what [`Agent::sensing`] builds it from), and the
/// matching tolerance.
fn recordable<const D: usize>(agent: &Agent<D>, seed: u64) -> Result<(), RecordError> {
    let world = &agent.world;
    let (sensor, values) = (world.sensor(), world.spec().values);
    let noise = &agent.noise;
    if Noise::new(noise.spec(), sensor, values, seed, noise.agent())
        .ok()
        .as_ref()
        != Some(noise)
    {
        return Err(RecordError::Unrecordable(format!(
            "a sensor noise not keyed by the run's seed {seed} and the world's {values} values"
        )));
    }
    Ok(())
}

/// `/world`'s name of a noise kind.
pub(crate) fn noise_kind_name(kind: NoiseKind) -> &'static str {
    match kind {
        NoiseKind::Uniform => "uniform",
        NoiseKind::Jitter => "jitter",
    }
}

/// The `/world` message of an agent.
fn world_message<const D: usize>(agent: &Agent<D>) -> schema::World {
    let world = &agent.world;
    let spec = world.spec();
    let (noise, tolerance) = (&agent.noise, agent.tolerance);
    schema::World {
        dimension: D as u32,
        shape: numbers(spec.shape),
        sensor: numbers(spec.sensor),
        motor_shape: numbers(world.sensor().motor_shape()),
        values: u32::from(spec.values),
        weights: world.saliency().weights().to_vec(),
        bound: world.saliency().bound(),
        object_shapes: numbers(spec.objects.iter().flatten().copied()),
        object_values: world
            .objects()
            .iter()
            .flat_map(|o| o.values())
            .copied()
            .collect(),
        scenes: agent.plan.len() as u32,
        noise_p: noise.spec().p,
        noise_kind: if noise.is_none() {
            String::new()
        } else {
            noise_kind_name(noise.spec().kind).into()
        },
        noise_agent: noise.agent(),
        matching_cells: tolerance.cells as u32,
        matching_delta: u32::from(tolerance.delta),
        matching_rotations: u32::from(agent.rotations),
    }
}

/// The `/memory` message of an agent.
fn memory_message<const D: usize>(agent: &Agent<D>) -> schema::Memory {
    let sensor = agent.world.sensor();
    let entries = agent.memory.entries();
    schema::Memory {
        entries: entries.len() as u32,
        cells: sensor.cell_count() as u32,
        motors: entries.iter().flat_map(|e| e.motor).collect(),
        positions: numbers(entries.iter().map(|e| e.position)),
        states: entries.iter().flat_map(|e| sensor.cells(e.state)).collect(),
        acquired: match agent.memory.is_first_scene() {
            true => Vec::new(),
            false => agent.memory.acquisitions(),
        },
        max_entries: match agent.mode {
            MemoryMode::FirstScene => 0,
            // A memory of 2^32 entries would not fit any machine's counts.
            MemoryMode::Continuous { max_entries } => max_entries.min(u32::MAX as usize) as u32,
        },
    }
}

/// Objects of `layout` placed elsewhere than in `before`.
fn moved<const D: usize>(layout: &Layout<D>, before: Option<&Layout<D>>) -> usize {
    before.map_or(0, |b| {
        layout
            .placements
            .iter()
            .zip(&b.placements)
            .filter(|(now, then)| now != then)
            .count()
    })
}

/// Writes what the writer thread receives until told to finish; returns
/// `None` if the channel closed first (the recorder was dropped), leaving the
/// data section without a summary.
fn write_all<W: Sink>(
    mut writer: mcap::Writer<W>,
    commands: Receiver<Command>,
    path: &Path,
) -> Result<Option<Written>, RecordError> {
    let failed = |source| RecordError::Write {
        path: path.to_path_buf(),
        source,
    };
    for command in commands {
        match command {
            Command::Write(messages) => {
                for message in &messages {
                    write_message(&mut writer, message).map_err(failed)?;
                }
            }
            Command::Finish => {
                let stats = writer.finish().map_err(failed)?.stats.unwrap_or_default();
                let mut sink = writer.into_inner();
                sink.commit().map_err(|e| failed(e.into()))?;
                return Ok(Some(Written {
                    bytes: sink.stream_position().map_err(|e| failed(e.into()))?,
                    messages: stats.message_count,
                    chunks: stats.chunk_count,
                }));
            }
        }
    }
    writer.flush().map_err(failed)?;
    writer.into_inner().flush().map_err(|e| failed(e.into()))?;
    Ok(None)
}

impl<const D: usize> Recorder<D> {
    /// Creates the log at `path` for `agent`, with the run's configuration
    /// (a JSON document) and seed, and writes `/config`, `/world` and `/memory`.
    pub fn create(
        path: &Path,
        config_json: &str,
        seed: u64,
        agent: &Agent<D>,
    ) -> Result<Self, RecordError> {
        Self::with_options(path, config_json, seed, agent, RecordOptions::default())
    }

    /// [`Recorder::create`] with explicit [`RecordOptions`].
    pub fn with_options(
        path: &Path,
        config_json: &str,
        seed: u64,
        agent: &Agent<D>,
        options: RecordOptions,
    ) -> Result<Self, RecordError> {
        recordable(agent, seed)?;
        check_json("config", config_json)?;
        // A device (or any path that is not a regular file) cannot be replaced by a rename.
        let in_place = std::fs::metadata(path).is_ok_and(|m| !m.is_file());
        let partial = (!in_place).then(|| partial_path(path));
        let target = partial.as_deref().unwrap_or(path);
        let file = File::create(target).map_err(|source| RecordError::Create {
            path: path.to_path_buf(),
            source,
        })?;
        let mut recorder = Self::start(
            BufWriter::new(file),
            path,
            config_json,
            seed,
            agent,
            options,
        );
        if let Ok(recorder) = &mut recorder {
            recorder.partial = partial;
        } else if let Some(partial) = &partial {
            // Nothing of this run is worth keeping yet.
            let _ = std::fs::remove_file(partial);
        }
        recorder
    }

    /// Starts recording into `sink`, which `path` names in errors.
    fn start<W: Sink>(
        sink: W,
        path: &Path,
        config_json: &str,
        seed: u64,
        agent: &Agent<D>,
        options: RecordOptions,
    ) -> Result<Self, RecordError> {
        let failed = |source| RecordError::Write {
            path: path.to_path_buf(),
            source,
        };
        let scenes = agent.plan.len();
        let period = u64::try_from(options.scene_period.as_nanos())
            .ok()
            .filter(|&p| p > 0 && p.checked_mul(scenes as u64).is_some())
            .ok_or(RecordError::ScenePeriod {
                period: options.scene_period,
                scenes,
            })?;
        let (compression, level) = match options.compression {
            Compression::Zstd => (Some(mcap::Compression::Zstd), ZSTD_LEVEL),
            Compression::Lz4 => (Some(mcap::Compression::Lz4), 0),
            Compression::None => (None, 0),
        };
        let mut writer = mcap::WriteOptions::new()
            .compression(compression)
            .compression_level(level)
            .compression_threads(options.compression_threads)
            .chunk_size(Some(options.chunk_size))
            .library(format!(
                "umwelt-record/{} ({})",
                env!("CARGO_PKG_VERSION"),
                mcap::LIBRARY_IDENTIFIER
            ))
            .create(sink)
            .map_err(failed)?;
        let descriptor = schema::descriptor_set();
        let mut channel = |name| {
            let (schema_name, topic) = umwelt(name);
            add_channel(&mut writer, (&schema_name, topic), &descriptor).map_err(failed)
        };
        let (config, world, memory) = (channel("Config")?, channel("World")?, channel("Memory")?);
        let (environment, scene, stats) = (
            channel("Environment")?,
            channel("Scene")?,
            channel("SceneStats")?,
        );
        let outcomes = channel("Outcomes")?;
        let (counts, summary) = (channel("Counts")?, channel("Summary")?);
        let channels = Channels {
            environment,
            scene,
            stats,
            outcomes,
            images: match options.images {
                false => None,
                true => Some((
                    add_channel(
                        &mut writer,
                        ("foxglove.RawImage", foxglove::IMAGE_TOPIC),
                        foxglove::RAW_IMAGE_DESCRIPTOR,
                    )
                    .map_err(failed)?,
                    add_channel(
                        &mut writer,
                        ("foxglove.ImageAnnotations", foxglove::ANNOTATIONS_TOPIC),
                        foxglove::IMAGE_ANNOTATIONS_DESCRIPTOR,
                    )
                    .map_err(failed)?,
                )),
            },
            counts,
            summary,
        };
        let config_message = schema::Config {
            config_json: config_json.to_string(),
            seed,
            version: env!("CARGO_PKG_VERSION").to_string(),
            scene_period_ns: period,
        };
        for (channel, data) in [
            (config, config_message.encode_to_vec()),
            (world, world_message(agent).encode_to_vec()),
            (memory, memory_message(agent).encode_to_vec()),
        ] {
            let message = Encoded {
                channel,
                time: 0,
                sequence: 0,
                data,
            };
            write_message(&mut writer, &message).map_err(failed)?;
        }
        let (sender, receiver) = sync_channel(options.capacity.max(1));
        let thread_path = path.to_path_buf();
        let writer = std::thread::Builder::new()
            .name("umwelt-record".into())
            .spawn(move || write_all(writer, receiver, &thread_path))
            .map_err(RecordError::Thread)?;
        Ok(Self {
            path: path.to_path_buf(),
            partial: None,
            sender: Some(sender),
            writer: Some(writer),
            failure: Mutex::new(None),
            failed: AtomicBool::new(false),
            recorded: AtomicUsize::new(0),
            pending: Mutex::new(Vec::new()),
            plan: agent.plan.clone(),
            world: agent.world.clone(),
            centres: foxglove::centre_bytes(agent.world.sensor()),
            pixels: foxglove::pixels(agent.world.spec().values),
            entries: agent.memory.len(),
            period,
            channels,
        })
    }

    /// The observer of one batch, for [`Explorer::explore_with`](umwelt_explore::Explorer::explore_with):
    /// it encodes each scene of `range` and its validity on the batch's thread.
    ///
    /// It cannot return errors: the first one is kept for [`Recorder::finish`],
    /// and every observer stops working once one has failed.
    pub fn observer<'a>(
        &'a self,
        range: &Range<usize>,
    ) -> impl FnMut(Observation<'_, D>) + use<'a, D> {
        let range = range.clone();
        let taken = self
            .pending
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .pop();
        let mut pending = Pooled {
            pool: &self.pending,
            item: taken.unwrap_or_default(),
        };
        move |seen| {
            if self.failed.load(Ordering::Acquire) {
                return;
            }
            let pending = &mut pending.item;
            let first = pending.group.len();
            let encoded = self.encode(&range, seen, &mut pending.scratch, &mut pending.group);
            let recorded = encoded.and_then(|()| {
                pending.scenes += 1;
                let group = &pending.group[first..];
                pending.bytes += group.iter().map(|m| m.data.len()).sum::<usize>();
                match pending.bytes < BYTES_PER_SEND {
                    true => Ok(()),
                    false => self.hand_over(pending),
                }
            });
            if let Err(error) = recorded {
                self.fail(error);
            }
        }
    }

    /// Hands the scenes of `pending` to the writer thread.
    fn hand_over(&self, pending: &mut Pending) -> Result<(), RecordError> {
        let capacity = pending.group.len();
        let group = std::mem::replace(&mut pending.group, Vec::with_capacity(capacity));
        pending.bytes = 0;
        self.send(Command::Write(group))?;
        self.recorded
            .fetch_add(std::mem::take(&mut pending.scenes), Ordering::Relaxed);
        Ok(())
    }

    /// Hands to the writer thread every scene that finished observers left.
    fn hand_over_pending(&self) -> Result<(), RecordError> {
        let mut pool = self.pending.lock().unwrap_or_else(PoisonError::into_inner);
        for pending in pool.iter_mut().filter(|p| p.scenes > 0) {
            self.hand_over(pending)?;
        }
        Ok(())
    }

    fn fail(&self, error: RecordError) {
        let mut first = self.failure.lock().unwrap_or_else(PoisonError::into_inner);
        first.get_or_insert(error);
        self.failed.store(true, Ordering::Release);
    }

    fn send(&self, command: Command) -> Result<(), RecordError> {
        self.sender
            .as_ref()
            .ok_or(RecordError::WriterStopped)?
            .send(command)
            .map_err(|_| RecordError::WriterStopped)
    }

    /// Appends to `out` the messages of scene `index` of batch `range`
    /// (`scratch` holds the outcomes' buffers on the way).
    fn encode(
        &self,
        range: &Range<usize>,
        seen: Observation<'_, D>,
        scratch: &mut Scratch,
        out: &mut Vec<Encoded>,
    ) -> Result<(), RecordError> {
        let Observation {
            index,
            scene,
            validity,
            sensed,
            matcher,
        } = seen;
        let layout = self
            .plan
            .get(index)
            .filter(|_| range.contains(&index))
            .ok_or_else(|| {
                RecordError::Mismatch(format!(
                    "scene {index} lies outside its batch {range:?} or the plan of {} scenes",
                    self.plan.len()
                ))
            })?;
        let shape = self.world.spec().shape;
        if scene.shape() != shape || validity.len() != self.entries {
            return Err(RecordError::Mismatch(format!(
                "scene {index} has shape {:?} and {} entries, the agent {shape:?} and {}",
                scene.shape(),
                validity.len(),
                self.entries
            )));
        }
        let (time, channels) = (index as u64 * self.period, self.channels);
        let mut push = |channel, data| {
            out.push(Encoded {
                channel,
                time,
                sequence: index as u32,
                data,
            });
        };
        if layout.environment == index {
            let environment = schema::Environment {
                id: index as u32,
                values: self.world.environment(index).values().to_vec(),
            };
            push(channels.environment, environment.encode_to_vec());
        }
        let (sensor, spec) = (self.world.sensor(), self.world.spec());
        let mut outcomes = Vec::new();
        // The offset cliques, unless they would hold more entries than the
        // matrix has words (many cliques of many entries: words are shorter).
        let members = |m: &TurnMatcher<D>| m.cliques().map(<[u32]>::len).sum::<usize>();
        let valid_triplets = match matcher {
            Some(m) if members(m) <= validity.len() * validity.words() => {
                let cliques = m.cliques();
                schema::Outcomes::encode_cliques(
                    index,
                    validity,
                    cliques,
                    &mut scratch.seen,
                    &mut outcomes,
                )
            }
            _ => schema::Outcomes::encode_of(index, validity, &mut scratch.words, &mut outcomes),
        };
        let stats = schema::SceneStats {
            index: index as u32,
            valid_triplets,
            salient_readings: sensed.len() as u32,
            objects_moved: moved(layout, index.checked_sub(1).map(|i| &self.plan[i])) as u32,
        };
        let layout_message = schema::Scene {
            index: index as u32,
            environment: layout.environment as u32,
            placements: numbers(layout.placements.iter().flatten().copied()),
            paste_order: numbers(layout.paste_order.iter().copied()),
            turns: match layout.turns.iter().all(|t| t.is_none()) {
                true => Vec::new(),
                false => layout
                    .turns
                    .iter()
                    .map(|t| u32::from(t.quarters()))
                    .collect(),
            },
        };
        push(channels.scene, layout_message.encode_to_vec());
        push(channels.stats, stats.encode_to_vec());
        push(channels.outcomes, outcomes);
        let Some((image_channel, annotations_channel)) = channels.images else {
            return Ok(());
        };
        let mut image = Vec::new();
        foxglove::encode_raw_image(scene, &self.pixels, time, &mut image);
        push(image_channel, image);
        let mut annotations = Vec::new();
        let (centres, world) = (&self.centres, foxglove::sensor_world(sensor));
        let objects = &spec.objects;
        foxglove::encode_annotations(
            centres,
            sensed.iter().map(|&(p, _)| p as usize),
            layout,
            objects,
            world,
            time,
            &mut annotations,
        );
        push(annotations_channel, annotations);
        Ok(())
    }

    /// Writes the final `/counts` and the caller's `/summary` (a JSON
    /// document), closes the log, moves it from its temporary name to its
    /// path, and reports what was written, or the first error met since
    /// [`Recorder::create`].
    ///
    /// `/counts` and `/summary` are logged after the last scene, at the time a
    /// scene `counts.scenes()` would have. `counts` must cover exactly the
    /// scenes recorded: otherwise the log is left without a summary under its
    /// temporary name, and an error returned.
    pub fn finish(
        mut self,
        counts: &Counts,
        summary_json: &str,
    ) -> Result<RecordStats, RecordError> {
        let sent = self.send_final(counts, summary_json);
        self.sender = None;
        let written = match self.writer.take().map(JoinHandle::join) {
            Some(Ok(written)) => written,
            Some(Err(_)) => Err(RecordError::WriterPanicked),
            None => Err(RecordError::WriterStopped),
        };
        // The writer's own error is the cause of any failure to send to it.
        let written = match (sent, written) {
            (_, Err(error)) | (Err(error), Ok(_)) => return Err(error),
            (Ok(()), Ok(None)) => return Err(RecordError::WriterStopped),
            (Ok(()), Ok(Some(written))) => written,
        };
        if let Some(partial) = self.partial.take() {
            std::fs::rename(&partial, &self.path).map_err(|source| RecordError::Rename {
                from: partial,
                to: self.path.clone(),
                source,
            })?;
        }
        Ok(RecordStats {
            path: self.path.clone(),
            bytes: written.bytes,
            messages: written.messages,
            chunks: written.chunks,
            scenes: counts.scenes() as usize,
            entries: self.entries,
        })
    }

    fn send_final(&self, counts: &Counts, summary_json: &str) -> Result<(), RecordError> {
        if let Some(error) = self
            .failure
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take()
        {
            return Err(error);
        }
        check_json("summary", summary_json)?;
        self.hand_over_pending()?;
        let recorded = self.recorded.load(Ordering::Acquire);
        if counts.len() != self.entries || counts.scenes() as usize != recorded {
            return Err(RecordError::Mismatch(format!(
                "the final counts cover {} scenes of {} entries, but {recorded} scenes of {} \
                 entries were recorded",
                counts.scenes(),
                counts.len(),
                self.entries
            )));
        }
        let summary = schema::Summary {
            summary_json: summary_json.to_string(),
        };
        // The period times every planned scene, and no more scenes than planned were recorded.
        let time = recorded as u64 * self.period;
        let encoded = |channel, data| Encoded {
            channel,
            time,
            sequence: recorded as u32,
            data,
        };
        // One message per block of rows, each encoded as the writer takes
        // the last: a large memory's counts are never all encoded at once.
        for rows in schema::Counts::blocks(counts.len()) {
            let mut block = Vec::new();
            schema::Counts::encode_rows(counts, rows, &mut block);
            self.send(Command::Write(vec![encoded(self.channels.counts, block)]))?;
        }
        self.send(Command::Write(vec![encoded(
            self.channels.summary,
            summary.encode_to_vec(),
        )]))?;
        self.send(Command::Finish)
    }
}

impl<const D: usize> Drop for Recorder<D> {
    /// Closes the log without a summary, under its temporary name, if
    /// [`Recorder::finish`] was not called.
    fn drop(&mut self) {
        // The scenes encoded go to the partial log: nobody is left to report an error to.
        if !self.failed.load(Ordering::Acquire) {
            let _ = self.hand_over_pending();
        }
        self.sender = None;
        if let Some(writer) = self.writer.take() {
            // Nobody is left to report an error to.
            let _ = writer.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use std::io::Cursor;

    use umwelt_explore::Algorithm;
    use umwelt_world::{Appearance, Filter, Rational, Saliency, Scale, WorldSpec};

    use super::*;

    /// A sink that fails every write past its first `limit` bytes.
    struct Full {
        data: Cursor<Vec<u8>>,
        limit: u64,
    }

    impl Write for Full {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            if self.data.position() + buf.len() as u64 > self.limit {
                return Err(io::Error::new(io::ErrorKind::StorageFull, "disk full"));
            }
            self.data.write(buf)
        }

        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    impl Seek for Full {
        fn seek(&mut self, pos: io::SeekFrom) -> io::Result<u64> {
            self.data.seek(pos)
        }
    }

    impl Sink for Full {
        fn commit(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    fn agent() -> Agent<2> {
        let filter = Filter::Paper2d.coefficients([3, 3]).unwrap();
        let spec = WorldSpec {
            shape: [30, 30],
            values: 10,
            objects: vec![[8, 8]; 2],
            sensor: [3, 3],
            saliency: Saliency::new(&filter, Rational::new(2, 5), Scale::MinMax, 10).unwrap(),
            changes: 200,
            p_env: 0.5,
            placement_tries: 1000,
            appearance: Appearance::default(),
        };
        Agent::new(spec, 1, 0).unwrap()
    }

    #[test]
    fn a_write_error_on_the_writer_thread_stops_the_observers_and_surfaces_in_finish() {
        let agent = agent();
        let sink = Full {
            data: Cursor::new(Vec::new()),
            limit: 4096,
        };
        let options = RecordOptions {
            chunk_size: 1024,
            capacity: 2,
            ..RecordOptions::default()
        };
        let path = Path::new("full.mcap");
        let recorder = Recorder::start(sink, path, "{}", 1, &agent, options).unwrap();
        let scenes = agent.plan.len();
        let counts = agent
            .explorer(Algorithm::Fast)
            .batch(0..scenes, recorder.observer(&(0..scenes)));
        assert!(recorder.failed.load(Ordering::Acquire));
        assert!(recorder.recorded.load(Ordering::Acquire) < scenes);
        let error = recorder.finish(&counts, "{}").unwrap_err();
        assert!(
            matches!(&error, RecordError::Write { source: mcap::McapError::Io(e), .. }
                if e.kind() == io::ErrorKind::StorageFull),
            "{error:?}"
        );
        assert!(
            error
                .to_string()
                .starts_with("cannot write the log full.mcap")
        );
    }

    #[test]
    fn an_observer_refuses_scenes_outside_its_batch() {
        let agent = agent();
        let sink = Full {
            data: Cursor::new(Vec::new()),
            limit: u64::MAX,
        };
        let recorder = Recorder::start(
            sink,
            Path::new("x"),
            "{}",
            1,
            &agent,
            RecordOptions::default(),
        )
        .unwrap();
        let counts = agent
            .explorer(Algorithm::Fast)
            .batch(0..3, recorder.observer(&(5..8)));
        let error = recorder.finish(&counts, "{}").unwrap_err();
        assert!(
            error.to_string().contains("outside its batch 5..8"),
            "{error}"
        );
    }
}
