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

    /// Every triplet's outcome in one scene: the validity bit matrix, which is symmetric.
    Outcomes on "/outcomes" {
        /// Scene index (also the log time).
        index: single uint32 = 1,
        /// Number of memory entries n.
        entries: single uint32 = 2,
        /// Number of valid triplets (i, j) of the whole n x n matrix.
        valid_count: single uint32 = 3,
        /// The upper triangle, row by row: (i, j) for j >= i is bit t = i*n - i*(i-1)/2 + (j - i),
        /// bit t%8 (LSB first) of byte t/8, ceil(n*(n+1)/16) bytes; (j, i) is (i, j).
        upper: single bytes = 4,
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

/// Bytes of [`Outcomes::upper`] for `n` entries: `n(n+1)/2` bits.
pub fn upper_len(n: usize) -> usize {
    (n * (n + 1) / 2).div_ceil(8)
}

/// Appends the upper triangle of a validity matrix to `out` as
/// [`Outcomes::upper`] packs it, and returns the number of valid transitions
/// of the whole matrix.
///
/// Validity is symmetric: `(i, j)` holds iff some position shows `s_i` and the
/// position `Δm_ij` away shows `s_j`, and then the move `Δm_ji = −Δm_ij` from
/// there leads back to `s_i`. So the entries `j ≥ i` of row `i`, row after row,
/// hold the whole matrix in half the bits; the diagonal `(i, i)` is kept (it
/// holds iff `s_i` is seen anywhere in the scene). Bit `t` of the stream is bit
/// `t % 8` (least significant first) of byte `t / 8`; row `i` starts at bit
/// `i·n − i(i−1)/2`. Each non-empty row (a sim2 scene has about 90 of 327) is
/// copied a word at a time, shifted into place.
///
/// ```
/// use umwelt_explore::Validity;
/// use umwelt_record::schema::{pack_outcomes, unpack_outcomes, upper_len};
/// let mut v = Validity::new(3);
/// for (i, j) in [(0, 0), (0, 2), (2, 0)] {
///     v.set(i, j);
/// }
/// let mut upper = Vec::new();
/// assert_eq!(pack_outcomes(&v, &mut upper), 3);
/// // (0,0) (0,1) (0,2) (1,1) (1,2) (2,2): bits 0 and 2.
/// assert_eq!(upper, [0b101]);
/// assert_eq!(upper.len(), upper_len(3));
/// assert_eq!(unpack_outcomes(3, &upper), Some(v));
/// ```
pub fn pack_outcomes(validity: &umwelt_explore::Validity, out: &mut Vec<u8>) -> usize {
    let n = validity.len();
    let len = upper_len(n);
    // The stream as words, one spare for the high half of a shifted last word.
    let mut stream = vec![0u64; len.div_ceil(8) + 1];
    let (mut upper, mut diagonal) = (0, 0);
    for &i in validity.nonempty_rows() {
        let i = i as usize;
        let first = i / 64;
        // Column j of row i is stream bit `i·n − i(i−1)/2 + (j − i)`: the row's
        // words from `first` on all move by one shift.
        let to = i * n - i * i.saturating_sub(1) / 2 - i + first * 64;
        let (word_at, shift) = (to / 64, to % 64);
        let row = &validity.row(i)[first..];
        for (k, &word) in row.iter().enumerate() {
            // Columns below i belong to the lower triangle, bits from n on to no column.
            let mut word = if k == 0 { word & !0 << (i % 64) } else { word };
            if k + 1 == row.len() && !n.is_multiple_of(64) {
                word &= (1 << (n % 64)) - 1;
            }
            upper += word.count_ones() as usize;
            let wide = u128::from(word) << shift;
            stream[word_at + k] |= wide as u64;
            stream[word_at + k + 1] |= (wide >> 64) as u64;
        }
        diagonal += (row[0] >> (i % 64) & 1) as usize;
    }
    let start = out.len();
    out.resize(start + len, 0);
    let (whole, part) = out[start..].split_at_mut(len / 8 * 8);
    for (bytes, word) in whole.chunks_exact_mut(8).zip(&stream) {
        bytes.copy_from_slice(&word.to_le_bytes());
    }
    part.copy_from_slice(&stream[len / 8].to_le_bytes()[..part.len()]);
    2 * upper - diagonal
}

/// The validity matrix of `n` entries packed by [`pack_outcomes`], or `None`
/// if `upper` has the wrong length or sets a padding bit.
pub fn unpack_outcomes(n: usize, upper: &[u8]) -> Option<umwelt_explore::Validity> {
    let total = n * (n + 1) / 2;
    if upper.len() != upper_len(n) || (total..upper.len() * 8).any(|t| bit(upper, t)) {
        return None;
    }
    let mut validity = umwelt_explore::Validity::new(n);
    let mut t = 0;
    for i in 0..n {
        for j in i..n {
            if bit(upper, t) {
                validity.set(i, j);
                validity.set(j, i);
            }
            t += 1;
        }
    }
    Some(validity)
}

fn bit(bytes: &[u8], t: usize) -> bool {
    bytes[t / 8] >> (t % 8) & 1 == 1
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
    fn outcomes_pack_the_upper_triangle_and_unpack_exactly() {
        for n in [1, 7, 8, 9, 63, 64, 65, 130, 200] {
            let mut v = Validity::new(n);
            for i in 0..n {
                for j in 0..n {
                    if ((i + j) * 7 + i * j) % 5 == 0 {
                        v.set(i, j);
                    }
                }
            }
            let mut upper = vec![7];
            assert_eq!(pack_outcomes(&v, &mut upper), v.count());
            let upper = upper.split_off(1);
            assert_eq!(upper.len(), (n * (n + 1) / 2).div_ceil(8));
            for (i, j) in [(0, 0), (0, n - 1), (n / 2, n - 1), (n - 1, n - 1)] {
                let t = i * n - i * i.saturating_sub(1) / 2 + (j - i);
                assert_eq!(bit(&upper, t), v.get(i, j), "n {n}, ({i}, {j})");
            }
            assert_eq!(unpack_outcomes(n, &upper), Some(v));
        }
        // Three entries: six bits in one byte, the top two are padding.
        assert_eq!(unpack_outcomes(3, &[0, 0]), None);
        assert_eq!(unpack_outcomes(3, &[0b0100_0000]), None);
        assert_eq!(
            unpack_outcomes(3, &[0b0010_0000]).map(|v| v.get(2, 2)),
            Some(true)
        );
    }

    #[test]
    fn proto_source_lists_every_field() {
        let text = proto_source();
        assert!(text.contains("message Outcomes {\n"));
        assert!(text.contains("  repeated sint32 weights = 6;\n"));
        assert!(text.contains("  bytes upper = 4;\n"));
    }
}
