//! The log's messages: protobuf (proto3) types, their topics, and the
//! `FileDescriptorSet` that makes each MCAP schema self-describing.
//!
//! Every message type is declared once, in the `messages!` table below, which
//! expands to the Rust struct (a `prost::Message`), its entry in [`MESSAGES`]
//! (topic, fields, numbers, types) and hence the descriptor and the `.proto`
//! text of [`proto_source`]: the structs and the descriptor that standard
//! readers decode them with cannot drift apart.
//!
//! Multi-dimensional data is flattened row-major: a list of `k` points in `D`
//! dimensions is `k × D` numbers, point `i` at `[i·D, (i+1)·D)`.
//!
//! ```
//! use prost::Message;
//! use umwelt_record::schema::{self, Scene};
//! let scene = Scene { index: 3, environment: 1, placements: vec![4, 7], paste_order: vec![0],
//!     values: vec![1, 2, 3] };
//! let decoded = Scene::decode(scene.encode_to_vec().as_slice()).unwrap();
//! assert_eq!(decoded, scene);
//! assert_eq!(schema::message("Scene").unwrap().topic, "/scene");
//! ```

use prost::Message as _;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet};

/// The protobuf package of every message.
pub const PACKAGE: &str = "umwelt.record";
/// The `.proto` file name inside the descriptor set.
pub const FILE: &str = "umwelt/record.proto";
/// The MCAP schema encoding of every schema.
pub const SCHEMA_ENCODING: &str = "protobuf";
/// The MCAP message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "protobuf";

/// The wire type of a field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `uint32`.
    Uint32,
    /// `uint64`.
    Uint64,
    /// `fixed32` (always four bytes).
    Fixed32,
    /// `int32`.
    Int32,
    /// `sint32` (zigzag: small negative numbers stay short).
    Sint32,
    /// `sint64`.
    Sint64,
    /// `string` (UTF-8).
    String,
    /// `bytes`.
    Bytes,
}

impl Kind {
    /// The name of the type in a `.proto` file.
    pub fn proto_name(self) -> &'static str {
        match self {
            Kind::Uint32 => "uint32",
            Kind::Uint64 => "uint64",
            Kind::Fixed32 => "fixed32",
            Kind::Int32 => "int32",
            Kind::Sint32 => "sint32",
            Kind::Sint64 => "sint64",
            Kind::String => "string",
            Kind::Bytes => "bytes",
        }
    }

    fn descriptor_type(self) -> Type {
        match self {
            Kind::Uint32 => Type::Uint32,
            Kind::Uint64 => Type::Uint64,
            Kind::Fixed32 => Type::Fixed32,
            Kind::Int32 => Type::Int32,
            Kind::Sint32 => Type::Sint32,
            Kind::Sint64 => Type::Sint64,
            Kind::String => Type::String,
            Kind::Bytes => Type::Bytes,
        }
    }
}

/// One field of a message.
#[derive(Clone, Copy, Debug)]
pub struct FieldSchema {
    /// Field name.
    pub name: &'static str,
    /// Field number.
    pub number: i32,
    /// Wire type.
    pub kind: Kind,
    /// Whether the field is `repeated` (packed, as proto3 packs scalars).
    pub repeated: bool,
    /// What the field holds.
    pub doc: &'static str,
}

/// One message type and the topic it is logged on.
#[derive(Clone, Copy, Debug)]
pub struct MessageSchema {
    /// Message name (the MCAP schema name is `umwelt.record.<name>`).
    pub name: &'static str,
    /// The MCAP topic.
    pub topic: &'static str,
    /// What a message holds.
    pub doc: &'static str,
    /// Its fields, in number order.
    pub fields: &'static [FieldSchema],
}

impl MessageSchema {
    /// The fully qualified name: the MCAP schema name.
    pub fn full_name(&self) -> String {
        format!("{PACKAGE}.{}", self.name)
    }
}

macro_rules! rust_type {
    (uint32) => { u32 };
    (uint64) => { u64 };
    (fixed32) => { u32 };
    (int32) => { i32 };
    (sint32) => { i32 };
    (sint64) => { i64 };
    (string) => { String };
    (bytes) => { Vec<u8> };
}

macro_rules! kind {
    (uint32) => {
        Kind::Uint32
    };
    (uint64) => {
        Kind::Uint64
    };
    (fixed32) => {
        Kind::Fixed32
    };
    (int32) => {
        Kind::Int32
    };
    (sint32) => {
        Kind::Sint32
    };
    (sint64) => {
        Kind::Sint64
    };
    (string) => {
        Kind::String
    };
    (bytes) => {
        Kind::Bytes
    };
}

macro_rules! repeated {
    (single) => {
        false
    };
    (repeated) => {
        true
    };
}

macro_rules! messages {
    // Accumulates the struct's fields one at a time (attributes cannot come from macros).
    (@struct [$(#[$meta:meta])*] $name:ident [$($done:tt)*]) => {
        $(#[$meta])*
        #[derive(Clone, PartialEq, prost::Message)]
        pub struct $name { $($done)* }
    };
    (@struct $metas:tt $name:ident [$($done:tt)*]
        [$(#[doc = $doc:literal])*] $field:ident single $kind:ident $tag:literal $($rest:tt)*) => {
        messages!(@struct $metas $name [$($done)*
            $(#[doc = $doc])* #[prost($kind, tag = $tag)] pub $field: rust_type!($kind),] $($rest)*);
    };
    (@struct $metas:tt $name:ident [$($done:tt)*]
        [$(#[doc = $doc:literal])*] $field:ident repeated $kind:ident $tag:literal $($rest:tt)*) => {
        messages!(@struct $metas $name [$($done)*
            $(#[doc = $doc])* #[prost($kind, repeated, tag = $tag)] pub $field: Vec<rust_type!($kind)>,]
            $($rest)*);
    };
    ($(
        $(#[doc = $mdoc:literal])*
        $name:ident on $topic:literal {
            $( $(#[doc = $fdoc:literal])* $field:ident: $label:ident $kind:ident = $tag:literal, )*
        }
    )*) => {
        $(
            messages!(@struct [$(#[doc = $mdoc])* #[doc = ""] #[doc = concat!("Logged on `", $topic, "`.")]]
                $name [] $( [$(#[doc = $fdoc])*] $field $label $kind $tag )*);
        )*

        /// Every message type of the log, in the order of the `.proto` file.
        pub const MESSAGES: &[MessageSchema] = &[$(
            MessageSchema {
                name: stringify!($name),
                topic: $topic,
                doc: concat!($($mdoc, "\n"),*),
                fields: &[$(FieldSchema {
                    name: stringify!($field),
                    number: $tag,
                    kind: kind!($kind),
                    repeated: repeated!($label),
                    doc: concat!($($fdoc, "\n"),*),
                }),*],
            }
        ),*];
    };
}

messages! {
    /// The run's configuration, as the caller gave it, and its seed.
    Config on "/config" {
        /// The configuration as a JSON document.
        config_json: single string = 1,
        /// The seed of every random stream.
        seed: single uint64 = 2,
        /// The version of umwelt-record that wrote the log.
        version: single string = 3,
    }

    /// What replay needs to re-run the explorer: the world's geometry, values and saliency test.
    World on "/world" {
        /// Number of axes D (1, 2 or 3).
        dimension: single uint32 = 1,
        /// World extent per axis (D numbers).
        shape: repeated uint32 = 2,
        /// Sensor extent per axis (D numbers).
        sensor: repeated uint32 = 3,
        /// Sensor positions per axis (D numbers): `shape - sensor + 1`.
        motor_shape: repeated uint32 = 4,
        /// Element values are 1..=values.
        values: single uint32 = 5,
        /// Saliency weights w_k, one per sensor cell, row-major.
        weights: repeated sint32 = 6,
        /// A state x is salient iff sum_k w_k x_k > bound.
        bound: single sint64 = 7,
        /// Object shapes (objects x D numbers).
        object_shapes: repeated uint32 = 8,
        /// Every object's fixed values, row-major, object after object.
        object_values: single bytes = 9,
        /// Scenes planned: the first one and one per change.
        scenes: single uint32 = 10,
    }

    /// The memory of the first scene: one entry (m_i, s_i) per salient position.
    Memory on "/memory" {
        /// Number of entries n.
        entries: single uint32 = 1,
        /// Sensor cells per state.
        cells: single uint32 = 2,
        /// Motor configurations m_i (n x D numbers); the transition i -> j is m_j - m_i.
        motors: repeated int32 = 3,
        /// The sensor position index of each m_i (row-major over motor_shape).
        positions: repeated uint32 = 4,
        /// Sensory states s_i: n x cells element values, row-major.
        states: single bytes = 5,
    }

    /// One scene: its layout and the value of every element.
    Scene on "/scene" {
        /// Scene index (also the log time).
        index: single uint32 = 1,
        /// Environment id: the index of the scene at which the environment was drawn.
        environment: single uint32 = 2,
        /// Object origins (objects x D numbers).
        placements: repeated uint32 = 3,
        /// Object indices in paste order (later ones cover earlier ones).
        paste_order: repeated uint32 = 4,
        /// Every element's value, row-major over the world shape.
        values: single bytes = 5,
    }

    /// Every triplet's outcome in one scene: the validity bit matrix.
    Outcomes on "/outcomes" {
        /// Scene index (also the log time).
        index: single uint32 = 1,
        /// Number of memory entries n.
        entries: single uint32 = 2,
        /// Number of valid triplets (set bits).
        valid_count: single uint32 = 3,
        /// n rows of ceil(n/8) bytes; (i, j) is valid iff bit j%8 (LSB first) of byte j/8 of row i is set.
        bits: single bytes = 4,
    }

    /// The run's final counts: in how many scenes each triplet was valid.
    Counts on "/counts" {
        /// Number of scenes counted.
        scenes: single uint32 = 1,
        /// Number of memory entries n.
        entries: single uint32 = 2,
        /// n x n counts, row-major (fixed 32-bit: cheaper to write than varints).
        valid: repeated fixed32 = 3,
    }

    /// The run's summary, as the caller gave it.
    Summary on "/summary" {
        /// The summary as a JSON document.
        summary_json: single string = 1,
    }
}

/// The schema of message `name` (e.g. `"Scene"`).
pub fn message(name: &str) -> Option<&'static MessageSchema> {
    MESSAGES.iter().find(|m| m.name == name)
}

/// The descriptor of the log's `.proto` file.
pub fn file_descriptor() -> FileDescriptorProto {
    let field = |f: &FieldSchema| FieldDescriptorProto {
        name: Some(f.name.into()),
        number: Some(f.number),
        label: Some(if f.repeated {
            Label::Repeated
        } else {
            Label::Optional
        } as i32),
        r#type: Some(f.kind.descriptor_type() as i32),
        ..FieldDescriptorProto::default()
    };
    FileDescriptorProto {
        name: Some(FILE.into()),
        package: Some(PACKAGE.into()),
        syntax: Some("proto3".into()),
        message_type: MESSAGES
            .iter()
            .map(|m| DescriptorProto {
                name: Some(m.name.into()),
                field: m.fields.iter().map(field).collect(),
                ..DescriptorProto::default()
            })
            .collect(),
        ..FileDescriptorProto::default()
    }
}

/// The serialised `FileDescriptorSet`: the data of every MCAP schema of the log.
pub fn descriptor_set() -> Vec<u8> {
    FileDescriptorSet {
        file: vec![file_descriptor()],
    }
    .encode_to_vec()
}

/// The log's `.proto` file, rendered from [`MESSAGES`].
pub fn proto_source() -> String {
    let comment = |text: &str, indent: &str| -> String {
        text.lines()
            .map(|l| format!("{indent}// {}\n", l.trim()))
            .collect()
    };
    let mut out = format!("syntax = \"proto3\";\n\npackage {PACKAGE};\n");
    for m in MESSAGES {
        out += "\n";
        out += &comment(m.doc, "");
        out += &format!("// Topic: {}\n", m.topic);
        out += &format!("message {} {{\n", m.name);
        for f in m.fields {
            out += &comment(f.doc, "  ");
            let label = if f.repeated { "repeated " } else { "" };
            out += &format!(
                "  {label}{} {} = {};\n",
                f.kind.proto_name(),
                f.name,
                f.number
            );
        }
        out += "}\n";
    }
    out
}

/// Appends a validity bit matrix to `out` as [`Outcomes::bits`] are packed:
/// row `i` of `n` entries takes `ceil(n/8)` bytes, entry `j` at bit `j % 8` of
/// byte `j / 8`. Returns the number of valid transitions.
pub fn pack_outcomes(validity: &umwelt_explore::Validity, out: &mut Vec<u8>) -> usize {
    let n = validity.len();
    let row_bytes = n.div_ceil(8);
    let start = out.len();
    out.resize(start + n * row_bytes, 0);
    let mut count = 0;
    for (i, bytes) in out[start..].chunks_exact_mut(row_bytes.max(1)).enumerate() {
        // Little-endian words are LSB-first bytes: whole words, then the part
        // of the last one that lies in the row.
        let row = validity.row(i);
        let (whole, part) = bytes.split_at_mut(row_bytes / 8 * 8);
        for (bytes, word) in whole.chunks_exact_mut(8).zip(row) {
            bytes.copy_from_slice(&word.to_le_bytes());
        }
        if let Some(last) = row.get(row_bytes / 8) {
            part.copy_from_slice(&last.to_le_bytes()[..part.len()]);
        }
        count += row.iter().map(|w| w.count_ones() as usize).sum::<usize>();
    }
    count
}

/// The validity matrix of `n` entries packed by [`pack_outcomes`], or `None`
/// if `bits` has the wrong length or sets a padding bit.
pub fn unpack_outcomes(n: usize, bits: &[u8]) -> Option<umwelt_explore::Validity> {
    let row_bytes = n.div_ceil(8);
    if bits.len() != n * row_bytes {
        return None;
    }
    let mut validity = umwelt_explore::Validity::new(n);
    for (i, row) in bits.chunks_exact(row_bytes.max(1)).take(n).enumerate() {
        for (b, &byte) in row.iter().enumerate() {
            let mut byte = byte;
            while byte != 0 {
                let j = b * 8 + byte.trailing_zeros() as usize;
                if j >= n {
                    return None;
                }
                validity.set(i, j);
                byte &= byte - 1;
            }
        }
    }
    Some(validity)
}

#[cfg(test)]
mod tests {
    use super::*;
    use umwelt_explore::Validity;

    #[test]
    fn every_message_has_a_topic_and_distinct_field_numbers() {
        let mut topics: Vec<_> = MESSAGES.iter().map(|m| m.topic).collect();
        topics.sort_unstable();
        topics.dedup();
        assert_eq!(topics.len(), MESSAGES.len());
        for m in MESSAGES {
            let numbers: Vec<i32> = m.fields.iter().map(|f| f.number).collect();
            assert!(numbers.windows(2).all(|w| w[0] < w[1]), "{}", m.name);
            assert!(m.fields.iter().all(|f| !f.doc.is_empty()), "{}", m.name);
        }
        assert!(message("World").unwrap().fields[1].repeated);
        assert!(!message("World").unwrap().fields[0].repeated);
    }

    #[test]
    fn outcomes_pack_row_by_row_and_unpack_exactly() {
        for n in [1, 7, 8, 9, 64, 65, 130] {
            let mut v = Validity::new(n);
            for i in 0..n {
                for j in 0..n {
                    if (i * 31 + j * 17) % 5 == 0 {
                        v.set(i, j);
                    }
                }
            }
            let mut bits = vec![7];
            assert_eq!(pack_outcomes(&v, &mut bits), v.count());
            let bits = bits.split_off(1);
            assert_eq!(bits.len(), n * n.div_ceil(8));
            let (i, j) = (n - 1, n / 2);
            assert_eq!(
                bits[i * n.div_ceil(8) + j / 8] >> (j % 8) & 1 == 1,
                v.get(i, j)
            );
            assert_eq!(unpack_outcomes(n, &bits), Some(v));
        }
        assert_eq!(unpack_outcomes(3, &[0, 0]), None);
        assert_eq!(unpack_outcomes(3, &[0b1000, 0, 0]), None);
    }

    #[test]
    fn proto_source_lists_every_field() {
        let text = proto_source();
        assert!(text.contains("message Outcomes {\n"));
        assert!(text.contains("  repeated sint32 weights = 6;\n"));
        assert!(text.contains("  bytes bits = 4;\n"));
    }
}
