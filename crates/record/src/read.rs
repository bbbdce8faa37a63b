//! Reading a log record by record, in file order, stopping at the damage.
//!
//! The walk frames top-level MCAP records itself (an opcode and a length) so
//! that it knows the byte offset of every record and can tell a cut file (a
//! record that runs past the end, no footer) from a corrupt one (a chunk whose
//! CRC or compression fails, a data or summary section whose CRC does not
//! match). Records are parsed by the `mcap` crate; a chunk's messages are kept
//! only once the whole chunk has decompressed and passed its CRC. A corrupt
//! chunk whose framing is intact is skipped and the walk goes on, so the scenes
//! of later chunks are still counted as recoverable.

use std::collections::{BTreeMap, HashMap};
use std::fmt;

use mcap::records::{MessageHeader, Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::{MAGIC, parse_record};

use crate::schema::{self, MESSAGE_ENCODING, SCHEMA_ENCODING};

/// A chunk claiming more than this uncompressed is taken as corrupt, not read:
/// a damaged chunk header must not make replay allocate gigabytes. (The
/// recorder's chunks are 1 MiB, or one message when a message is larger: a
/// block of `/counts` holds at most 16 MiB of counts.)
const MAX_CHUNK: u64 = 1 << 28;

/// What is wrong with a log.
///
/// Replay frames the log's top-level records itself (an opcode and a length),
/// so it knows the byte offset of every record and tells a cut file (a record
/// that runs past the end, no footer) from a corrupt one (a chunk whose CRC or
/// compression fails, a data or summary section whose CRC does not match).
/// Records are parsed by the `mcap` crate; a chunk's messages are kept only
/// once the whole chunk has decompressed and passed its CRC. A corrupt chunk
/// whose framing is intact is skipped and the walk goes on, so the scenes of
/// later chunks still count as recoverable; the first damage is reported.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Damage {
    /// The file does not start with the MCAP magic.
    NotMcap,
    /// The file ends before its footer.
    Cut {
        /// The file's length: where it was cut.
        at: u64,
        /// What the cut fell inside, if anything (e.g. "chunk record"), and where it starts.
        inside: Option<(&'static str, u64)>,
        /// What the log lacks (e.g. "no summary or footer").
        lacks: &'static str,
    },
    /// Bytes that do not check out.
    Corrupt {
        /// Where the damaged record starts.
        at: u64,
        /// What is wrong.
        what: String,
    },
    /// A complete log lacks a message replay needs.
    Missing(&'static str),
    /// A valid MCAP file that has none of an umwelt log's channels.
    Foreign {
        /// The topics it has, in file order.
        topics: Vec<String>,
    },
    /// The messages contradict each other.
    Invalid(String),
}

impl fmt::Display for Damage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Damage::NotMcap => write!(
                f,
                "not an MCAP log: the file does not start with the MCAP magic"
            ),
            Damage::Cut {
                at,
                inside: Some((kind, start)),
                lacks,
            } => write!(
                f,
                "log cut at byte {at}, inside the {kind} that starts at byte {start}: {lacks} \
                 (a killed run or a truncated file)"
            ),
            Damage::Cut {
                at,
                inside: None,
                lacks,
            } => write!(
                f,
                "log cut at byte {at}, after a complete record: {lacks} (a killed run, a \
                 truncated file, or a recording never finished)"
            ),
            Damage::Corrupt { at, what } => write!(f, "log corrupt at byte {at}: {what}"),
            Damage::Missing(topic) => write!(
                f,
                "log has no {topic} message: the recording was not finished"
            ),
            Damage::Foreign { topics } if topics.is_empty() => {
                write!(f, "not an umwelt log: a valid MCAP file with no channels")
            }
            Damage::Foreign { topics } => write!(
                f,
                "not an umwelt log: a valid MCAP file whose topics ({}) are none of an umwelt log's",
                topics.join(", ")
            ),
            Damage::Invalid(what) => write!(f, "log inconsistent: {what}"),
        }
    }
}

/// What a walk decoded, whatever damage stopped it.
#[derive(Debug, Default)]
pub(crate) struct Contents {
    pub config: Option<schema::Config>,
    pub world: Option<schema::World>,
    pub memory: Option<schema::Memory>,
    pub environments: BTreeMap<u32, schema::Environment>,
    pub scenes: BTreeMap<u32, schema::Scene>,
    pub stats: BTreeMap<u32, schema::SceneStats>,
    pub outcomes: BTreeMap<u32, schema::Outcomes>,
    /// Every per-scene message's topic, scene index and log time, checked
    /// against the scene period of `/config` once the walk is done.
    pub times: Vec<(&'static str, u32, u64)>,
    /// The blocks of rows of `/counts`, in file order.
    pub counts: Vec<schema::Counts>,
    pub summary: Option<schema::Summary>,
}

impl Contents {
    /// Scenes whose `/scene` and `/outcomes` were both read.
    pub fn complete_scenes(&self) -> usize {
        self.scenes
            .keys()
            .filter(|k| self.outcomes.contains_key(k))
            .count()
    }
}

/// The name of a record kind, for messages.
fn kind(opcode: u8) -> &'static str {
    match opcode {
        op::HEADER => "header record",
        op::FOOTER => "footer record",
        op::SCHEMA => "schema record",
        op::CHANNEL => "channel record",
        op::MESSAGE => "message record",
        op::CHUNK => "chunk record",
        op::MESSAGE_INDEX => "message index record",
        op::CHUNK_INDEX => "chunk index record",
        op::ATTACHMENT => "attachment record",
        op::ATTACHMENT_INDEX => "attachment index record",
        op::STATISTICS => "statistics record",
        op::METADATA => "metadata record",
        op::METADATA_INDEX => "metadata index record",
        op::SUMMARY_OFFSET => "summary offset record",
        op::DATA_END => "data end record",
        _ => "unknown record",
    }
}

/// A walk under way: what it decoded, the schemas and channels it met, and
/// the first damage.
#[derive(Default)]
struct Walk {
    contents: Contents,
    schemas: HashMap<u16, (String, String)>,
    channels: HashMap<u16, &'static schema::MessageSchema>,
    /// The topics of the channels that are not umwelt's, in file order.
    foreign: Vec<String>,
    /// The first damage met; the walk may go on past a corrupt chunk.
    damage: Option<Damage>,
}

impl Walk {
    fn note(&mut self, damage: Damage) {
        self.damage.get_or_insert(damage);
    }

    /// Takes one parsed schema, channel or message record of the data section.
    fn take(&mut self, record: Record<'_>) -> Result<(), String> {
        match record {
            Record::Schema { header, .. } => {
                self.schemas
                    .insert(header.id, (header.name, header.encoding));
            }
            Record::Channel(channel) => {
                let Some(message) = schema::MESSAGES.iter().find(|m| m.topic == channel.topic)
                else {
                    self.foreign.push(channel.topic);
                    return Ok(());
                };
                let found = self.schemas.get(&channel.schema_id);
                if found != Some(&(message.full_name(), SCHEMA_ENCODING.to_string()))
                    || channel.message_encoding != MESSAGE_ENCODING
                {
                    return Err(format!(
                        "channel {} has schema {found:?} and encoding {:?}, expected {} in {}",
                        channel.topic,
                        channel.message_encoding,
                        message.full_name(),
                        MESSAGE_ENCODING
                    ));
                }
                self.channels.insert(channel.id, message);
            }
            Record::Message { header, data } => self.message(&header, &data)?,
            _ => {}
        }
        Ok(())
    }

    fn message(&mut self, header: &MessageHeader, data: &[u8]) -> Result<(), String> {
        let Some(message) = self.channels.get(&header.channel_id) else {
            return Ok(());
        };
        let (topic, c) = (message.topic, &mut self.contents);
        let at = (topic, header.log_time, &mut c.times);
        match message.name {
            "Config" => once(&mut c.config, data, topic),
            "World" => once(&mut c.world, data, topic),
            "Memory" => once(&mut c.memory, data, topic),
            "Counts" => {
                c.counts.push(decode(data, topic)?);
                Ok(())
            }
            "Summary" => once(&mut c.summary, data, topic),
            "Environment" => per_scene(&mut c.environments, data, at, |e| e.id),
            "Scene" => per_scene(&mut c.scenes, data, at, |s| s.index),
            "SceneStats" => per_scene(&mut c.stats, data, at, |s| s.index),
            "Outcomes" => per_scene(&mut c.outcomes, data, at, |o| o.index),
            _ => Ok(()),
        }
    }

    /// Reads the chunk record `record` (opcode, length and body) whole: its
    /// records count only once all of it has decompressed and passed its CRC.
    fn chunk(&mut self, record: &[u8]) -> Result<(), String> {
        let header = match parse_record(op::CHUNK, &record[9..]) {
            Ok(Record::Chunk { header, .. }) => header,
            Ok(_) => return Err("bad chunk record".into()),
            Err(e) => return Err(format!("bad chunk record: {e}")),
        };
        if header.uncompressed_size > MAX_CHUNK {
            return Err(format!(
                "chunk claims {} bytes uncompressed",
                header.uncompressed_size
            ));
        }
        // No record inside can be longer than the chunk's uncompressed data.
        let limit = (header.uncompressed_size as usize).max(record.len());
        let records = chunk_records(record, limit).map_err(|e| format!("bad chunk: {e}"))?;
        records.into_iter().try_for_each(|r| self.take(r))
    }
}

fn decode<T: prost::Message + Default>(data: &[u8], topic: &str) -> Result<T, String> {
    T::decode(data).map_err(|e| format!("a {topic} message does not decode: {e}"))
}

/// Decodes the one message of `topic` into `slot`.
fn once<T: prost::Message + Default>(
    slot: &mut Option<T>,
    data: &[u8],
    topic: &str,
) -> Result<(), String> {
    match slot.replace(decode(data, topic)?) {
        Some(_) => Err(format!("{topic} is logged twice")),
        None => Ok(()),
    }
}

/// Decodes a message of `topic`, logged once per scene, and notes its log time.
fn per_scene<T: prost::Message + Default>(
    scenes: &mut BTreeMap<u32, T>,
    data: &[u8],
    (topic, time, times): (&'static str, u64, &mut Vec<(&'static str, u32, u64)>),
    index: impl Fn(&T) -> u32,
) -> Result<(), String> {
    let message: T = decode(data, topic)?;
    let index = index(&message);
    times.push((topic, index, time));
    match scenes.insert(index, message) {
        Some(_) => Err(format!("{topic} of scene {index} is logged twice")),
        None => Ok(()),
    }
}

/// The records of one chunk record, decompressed and CRC-checked before any is
/// parsed, with every length bounded by `limit`.
fn chunk_records(mut record: &[u8], limit: usize) -> mcap::McapResult<Vec<Record<'static>>> {
    let options = LinearReaderOptions::default()
        .with_skip_start_magic(true)
        .with_skip_end_magic(true)
        .with_prevalidate_chunk_crcs(true)
        .with_record_length_limit(limit);
    let mut reader = LinearReader::new_with_options(options);
    let mut records = Vec::new();
    while let Some(event) = reader.next_event() {
        match event? {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(record.len());
                reader.insert(n).copy_from_slice(&record[..n]);
                reader.notify_read(n);
                record = &record[n..];
            }
            LinearReadEvent::Record { data, opcode } => {
                records.push(parse_record(opcode, data)?.into_owned());
            }
        }
    }
    Ok(records)
}

/// Walks `bytes` (a whole log) and returns what it decoded and the first damage.
pub(crate) fn walk(bytes: &[u8]) -> (Contents, Option<Damage>) {
    let mut walk = Walk::default();
    walk_records(bytes, &mut walk);
    if walk.damage.is_none() && walk.channels.is_empty() {
        walk.damage = Some(Damage::Foreign {
            topics: walk.foreign,
        });
    }
    (walk.contents, walk.damage)
}

/// What a log cut before its footer lacks, by whether its data end was read.
fn lacks(summary_start: Option<usize>) -> &'static str {
    match summary_start {
        None => "no summary or footer",
        Some(_) => "an incomplete summary and no footer",
    }
}

fn walk_records(bytes: &[u8], walk: &mut Walk) {
    let len = bytes.len() as u64;
    if !bytes.starts_with(MAGIC) {
        walk.note(if MAGIC.starts_with(bytes) {
            Damage::Cut {
                at: len,
                inside: Some(("opening magic", 0)),
                lacks: "no MCAP header",
            }
        } else {
            Damage::NotMcap
        });
        return;
    }
    let mut at = MAGIC.len();
    // Start of the summary section, once the data end record has been read.
    let mut summary_start = None;
    loop {
        let start = at as u64;
        let Some(head) = bytes.get(at..at + 9) else {
            let inside = (at < bytes.len()).then(|| (kind(bytes[at]), start));
            return walk.note(Damage::Cut {
                at: len,
                inside,
                lacks: lacks(summary_start),
            });
        };
        let opcode = head[0];
        let body_len = u64::from_le_bytes(head[1..].try_into().expect("8 bytes"));
        let end = (at as u64 + 9).checked_add(body_len).filter(|&e| e <= len);
        let Some(end) = end.map(|e| e as usize) else {
            return walk.note(Damage::Cut {
                at: len,
                inside: Some((kind(opcode), start)),
                lacks: lacks(summary_start),
            });
        };
        let body = &bytes[at + 9..end];
        let corrupt = |what: String| Damage::Corrupt { at: start, what };
        match (opcode, summary_start) {
            (op::CHUNK, None) => {
                if let Err(what) = walk.chunk(&bytes[at..end]) {
                    walk.note(corrupt(what));
                }
            }
            (op::SCHEMA | op::CHANNEL | op::MESSAGE, None) => {
                let taken = parse_record(opcode, body)
                    .map_err(|e| format!("bad {}: {e}", kind(opcode)))
                    .and_then(|record| walk.take(record));
                if let Err(what) = taken {
                    walk.note(corrupt(what));
                }
            }
            (op::DATA_END, None) => {
                let Ok(Record::DataEnd(data_end)) = parse_record(opcode, body) else {
                    return walk.note(corrupt("bad data end record".into()));
                };
                let calculated = crc32fast::hash(&bytes[..at]);
                if data_end.data_section_crc != 0 && data_end.data_section_crc != calculated {
                    walk.note(corrupt(format!(
                        "data section CRC {calculated:08x} does not match the logged {:08x}",
                        data_end.data_section_crc
                    )));
                }
                summary_start = Some(end);
            }
            (op::FOOTER, Some(summary)) => {
                let Ok(Record::Footer(footer)) = parse_record(opcode, body) else {
                    return walk.note(corrupt("bad footer record".into()));
                };
                let calculated = crc32fast::hash(&bytes[summary..(at + 9 + 16).min(end)]);
                if footer.summary_crc != 0 && footer.summary_crc != calculated {
                    walk.note(corrupt(format!(
                        "summary section CRC {calculated:08x} does not match the logged {:08x}",
                        footer.summary_crc
                    )));
                }
                let tail = &bytes[end..];
                if tail.len() < MAGIC.len() && MAGIC.starts_with(tail) {
                    walk.note(Damage::Cut {
                        at: len,
                        inside: Some(("closing magic", end as u64)),
                        lacks: "no closing magic",
                    });
                } else if tail != MAGIC {
                    walk.note(Damage::Corrupt {
                        at: end as u64,
                        what: "the footer is not followed by the closing MCAP magic alone".into(),
                    });
                }
                return;
            }
            (op::FOOTER, None) | (op::DATA_END, Some(_)) => {
                return walk.note(corrupt(format!("misplaced {}", kind(opcode))));
            }
            // Indexes, statistics, attachments, metadata, unknown records, and the
            // summary's copies of schemas and channels: not needed for replay.
            _ => {}
        }
        at = end;
    }
}
