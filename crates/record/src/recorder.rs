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

use mcap::records::MessageHeader;
use prost::Message as _;
use thiserror::Error;
use umwelt_explore::{Agent, Counts, Validity};
use umwelt_world::{Grid, Layout};

use crate::schema::{self, MESSAGE_ENCODING, SCHEMA_ENCODING};

/// The zstd level of the log's chunks: level 1 compresses the outcome bit
/// matrices as well as the default level 3 (within 2 %), about 1.7× faster, and
/// the single writer thread's compression is what recording costs.
///
/// Measured alternatives on a sim2 run, when the log still held the whole upper
/// triangle of each scene's bits (instructions per scene on the writer thread,
/// callgrind): LZ4 costs about 10 % less than zstd level 1 but writes
/// twice the bytes (1 065 against 532 bytes per scene); zstd's negative levels
/// (which `mcap` cannot express) save 3–8 % for 20–35 % more bytes; chunks of
/// 256 KiB, 1 MiB or 4 MiB cost the same (594, 532, 507 bytes per scene), so
/// the default 1 MiB stays, bounding what a killed run loses.
const ZSTD_LEVEL: u32 = 1;

/// Scenes an observer encodes before it hands them to the writer thread in one
/// go (and at the end of its batch): one wake-up of the writer per group
/// rather than per scene.
pub const SCENES_PER_SEND: usize = 8;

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
}

/// Tuning of a recording (the defaults suit every run).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RecordOptions {
    /// Target uncompressed size of an MCAP chunk, in bytes.
    pub chunk_size: u64,
    /// Groups of up to [`SCENES_PER_SEND`] encoded scenes (a `/scene` and an
    /// `/outcomes` message each) that may wait for the writer thread: the
    /// recorder's memory is bounded by this times the group's encoded size,
    /// plus one group per batch being explored, plus one chunk.
    pub capacity: usize,
}

impl Default for RecordOptions {
    fn default() -> Self {
        Self {
            chunk_size: mcap::WriteOptions::DEFAULT_CHUNK_SIZE,
            capacity: 8,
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
    /// Log time, publish time and sequence number.
    time: u64,
    data: Vec<u8>,
}

#[derive(Debug)]
enum Command {
    /// Messages to write in order (a group of scenes' pairs, or the final two).
    Write(Vec<Encoded>),
    Finish,
}

/// Both messages of one time.
fn pair(time: usize, (first, second): ((u16, Vec<u8>), (u16, Vec<u8>))) -> [Encoded; 2] {
    let encoded = |(channel, data)| Encoded {
        channel,
        time: time as u64,
        data,
    };
    [encoded(first), encoded(second)]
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
    scene: u16,
    outcomes: u16,
    counts: u16,
    summary: u16,
}

/// An MCAP recorder of one agent's run, written while it explores.
///
/// [`Recorder::create`] writes `/config`, `/world` and `/memory` at once; the
/// per-batch [`Recorder::observer`] encodes each scene's `/scene` and
/// `/outcomes` messages on the batch's own thread and hands the bytes to a
/// single writer thread through a bounded channel; [`Recorder::finish`] adds
/// `/counts` and `/summary`, writes the MCAP summary and footer, and reports
/// every error met on the way.
///
/// Nothing is serialised behind a lock: the batch threads only encode and send
/// (blocking only when the channel is full), and the writer thread alone
/// compresses (zstd, no extra compression threads) and writes. Each observer
/// hands over its scenes [`SCENES_PER_SEND`] at a time, so the writer wakes
/// once per group. Memory stays bounded by the channel's capacity and one
/// group per batch, plus one chunk.
///
/// The writer thread's compression is what bounds a recorded exploration: with
/// the explorer on every core, scenes cannot be compressed faster than that
/// one thread gets through them (`mcap`'s writer compresses each chunk on the
/// thread that writes it). So the batch threads hand it as few bytes as the
/// log's layout allows: each scene's outcomes are only the non-zero words of
/// the upper triangle of its symmetric validity matrix ([`schema::Outcomes::of`]),
/// about 1.4 kB in sim2 where the whole triangle is 6.7 kB. What is left to
/// compress is mostly the scene's element values (2 500 bytes in sim2, about
/// 300 once compressed), which the log keeps one byte per element.
///
/// Batches run in parallel, so scenes reach the writer out of order. They are
/// written as they arrive: MCAP allows it, and readers that sort by log time
/// (the log time of a scene's messages is its index) use the chunk and message
/// indexes of the summary. Reordering in the recorder would need an unbounded
/// buffer, or could stall the explorer.
///
/// A recorder dropped without [`Recorder::finish`] closes its log without a
/// summary: replay then reports it as cut, like the log of a killed run.
///
/// ```
/// use umwelt_explore::{Agent, Algorithm, Counts, split};
/// use umwelt_record::Recorder;
/// use umwelt_world::{Filter, Rational, Saliency, Scale, WorldSpec};
/// let filter = Filter::Paper1d.coefficients([3]).unwrap();
/// let spec = WorldSpec {
///     shape: [60], values: 10, objects: vec![[15]], sensor: [3],
///     saliency: Saliency::new(&filter, Rational::new(2, 5), Scale::MinMax, 10).unwrap(),
///     changes: 10, p_env: 0.0, placement_tries: 100,
/// };
/// let agent = Agent::new(spec, 3, 0).unwrap();
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("run.mcap");
/// let recorder = Recorder::create(&path, r#"{"preset": "doc"}"#, 3, &agent).unwrap();
/// let batches = split(agent.plan.len(), &[], 4);
/// let explorer = agent.explorer(Algorithm::Fast);
/// let mut counts = Counts::zeros(agent.memory.len());
/// for c in &explorer.explore_with(&batches, &|_| {}, |r| recorder.observer(r)).counts {
///     counts.merge(c);
/// }
/// let stats = recorder.finish(&counts, "{}").unwrap();
/// assert_eq!(stats.scenes, 11);
/// assert_eq!(stats.messages, 3 + 2 * 11 + 2);
/// ```
#[derive(Debug)]
pub struct Recorder<const D: usize> {
    path: PathBuf,
    sender: Option<SyncSender<Command>>,
    writer: Option<JoinHandle<Result<Option<Written>, RecordError>>>,
    /// The first error met by an observer.
    failure: Mutex<Option<RecordError>>,
    failed: AtomicBool,
    recorded: AtomicUsize,
    plan: Vec<Layout<D>>,
    shape: [usize; D],
    entries: usize,
    channels: Channels,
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
    name: &str,
    descriptor: &[u8],
) -> mcap::McapResult<u16> {
    let message = schema::message(name).expect("every topic has a schema");
    let schema = writer.add_schema(&message.full_name(), SCHEMA_ENCODING, descriptor)?;
    writer.add_channel(schema, message.topic, MESSAGE_ENCODING, &BTreeMap::new())
}

fn write_message<W: Write + Seek>(
    writer: &mut mcap::Writer<W>,
    message: &Encoded,
) -> mcap::McapResult<()> {
    let header = MessageHeader {
        channel_id: message.channel,
        sequence: message.time as u32,
        log_time: message.time,
        publish_time: message.time,
    };
    writer.write_to_known_channel(&header, &message.data)
}

/// The `/world` message of an agent.
fn world_message<const D: usize>(agent: &Agent<D>) -> schema::World {
    let world = &agent.world;
    let spec = world.spec();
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
    }
}

/// Writes what the writer thread receives until told to finish; returns
/// `None` if the channel closed first (the recorder was dropped), leaving the
/// data section without a summary.
fn write_all<W: Write + Seek>(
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
                sink.flush().map_err(|e| failed(e.into()))?;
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
        check_json("config", config_json)?;
        let file = File::create(path).map_err(|source| RecordError::Create {
            path: path.to_path_buf(),
            source,
        })?;
        Self::start(
            BufWriter::new(file),
            path,
            config_json,
            seed,
            agent,
            options,
        )
    }

    /// Starts recording into `sink`, which `path` names in errors.
    fn start<W: Write + Seek + Send + 'static>(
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
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(ZSTD_LEVEL)
            .compression_threads(0)
            .chunk_size(Some(options.chunk_size))
            .library(format!(
                "umwelt-record/{} ({})",
                env!("CARGO_PKG_VERSION"),
                mcap::LIBRARY_IDENTIFIER
            ))
            .create(sink)
            .map_err(failed)?;
        let descriptor = schema::descriptor_set();
        let mut channel = |name| add_channel(&mut writer, name, &descriptor).map_err(failed);
        let (config, world, memory) = (channel("Config")?, channel("World")?, channel("Memory")?);
        let channels = Channels {
            scene: channel("Scene")?,
            outcomes: channel("Outcomes")?,
            counts: channel("Counts")?,
            summary: channel("Summary")?,
        };
        let config_message = schema::Config {
            config_json: config_json.to_string(),
            seed,
            version: env!("CARGO_PKG_VERSION").to_string(),
        };
        for (channel, data) in [
            (config, config_message.encode_to_vec()),
            (world, world_message(agent).encode_to_vec()),
            (memory, memory_message(agent).encode_to_vec()),
        ] {
            let message = Encoded {
                channel,
                time: 0,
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
            sender: Some(sender),
            writer: Some(writer),
            failure: Mutex::new(None),
            failed: AtomicBool::new(false),
            recorded: AtomicUsize::new(0),
            plan: agent.plan.clone(),
            shape: agent.world.spec().shape,
            entries: agent.memory.len(),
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
    ) -> impl FnMut(usize, &Grid<D>, &Validity) + use<'a, D> {
        let range = range.clone();
        let mut group = Vec::with_capacity(2 * SCENES_PER_SEND);
        move |index, scene, validity| {
            if self.failed.load(Ordering::Acquire) {
                return;
            }
            let recorded = self
                .encode(&range, index, scene, validity)
                .and_then(|pair| {
                    group.extend(pair);
                    if group.len() < 2 * SCENES_PER_SEND && index + 1 < range.end {
                        return Ok(());
                    }
                    let scenes = group.len() / 2;
                    let full =
                        std::mem::replace(&mut group, Vec::with_capacity(2 * SCENES_PER_SEND));
                    self.send(Command::Write(full))?;
                    self.recorded.fetch_add(scenes, Ordering::Relaxed);
                    Ok(())
                });
            if let Err(error) = recorded {
                self.fail(error);
            }
        }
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

    /// The `/scene` and `/outcomes` messages of scene `index` of batch `range`.
    fn encode(
        &self,
        range: &Range<usize>,
        index: usize,
        scene: &Grid<D>,
        validity: &Validity,
    ) -> Result<[Encoded; 2], RecordError> {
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
        if scene.shape() != self.shape || validity.len() != self.entries {
            return Err(RecordError::Mismatch(format!(
                "scene {index} has shape {:?} and {} entries, the agent {:?} and {}",
                scene.shape(),
                validity.len(),
                self.shape,
                self.entries
            )));
        }
        let scene = schema::Scene {
            index: index as u32,
            environment: layout.environment as u32,
            placements: numbers(layout.placements.iter().flatten().copied()),
            paste_order: numbers(layout.paste_order.iter().copied()),
            values: scene.values().to_vec(),
        }
        .encode_to_vec();
        let outcomes = schema::Outcomes::of(index, validity).encode_to_vec();
        let channels = self.channels;
        Ok(pair(
            index,
            ((channels.scene, scene), (channels.outcomes, outcomes)),
        ))
    }

    /// Writes the final `/counts` and the caller's `/summary` (a JSON
    /// document), closes the log and reports what was written, or the first
    /// error met since [`Recorder::create`].
    ///
    /// `/counts` and `/summary` are logged at time `counts.scenes()`, after
    /// the last scene. `counts` must cover exactly the scenes recorded:
    /// otherwise the log is left without a summary and an error returned.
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
        match (sent, written) {
            (_, Err(error)) => Err(error),
            (Err(error), Ok(_)) => Err(error),
            (Ok(()), Ok(None)) => Err(RecordError::WriterStopped),
            (Ok(()), Ok(Some(written))) => Ok(RecordStats {
                path: self.path.clone(),
                bytes: written.bytes,
                messages: written.messages,
                chunks: written.chunks,
                scenes: counts.scenes() as usize,
                entries: self.entries,
            }),
        }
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
        let counts = schema::Counts {
            scenes: counts.scenes(),
            entries: self.entries as u32,
            valid: counts.valid().iter().copied().collect(),
        };
        let summary = schema::Summary {
            summary_json: summary_json.to_string(),
        };
        let (channels, time) = (self.channels, recorded);
        self.send(Command::Write(
            pair(
                time,
                (
                    (channels.counts, counts.encode_to_vec()),
                    (channels.summary, summary.encode_to_vec()),
                ),
            )
            .into(),
        ))?;
        self.send(Command::Finish)
    }
}

impl<const D: usize> Drop for Recorder<D> {
    /// Closes the log without a summary if [`Recorder::finish`] was not called.
    fn drop(&mut self) {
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
    use umwelt_world::{Filter, Rational, Saliency, Scale, WorldSpec};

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
