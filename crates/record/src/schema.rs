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
//! let scene = Scene { index: 3, environment: 1, placements: vec![4, 7], paste_order: vec![0], turns: vec![] };
//! let decoded = Scene::decode(scene.encode_to_vec().as_slice()).unwrap();
//! assert_eq!(decoded, scene);
//! assert_eq!(schema::message("Scene").unwrap().topic, "/scene");
//! ```

use std::ops::Range;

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
    /// `fixed64` (always eight bytes).
    Fixed64,
    /// `int32`.
    Int32,
    /// `sint32` (zigzag: small negative numbers stay short).
    Sint32,
    /// `sint64`.
    Sint64,
    /// `double` (IEEE 754 binary64, exact).
    Double,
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
            Kind::Fixed64 => "fixed64",
            Kind::Int32 => "int32",
            Kind::Sint32 => "sint32",
            Kind::Sint64 => "sint64",
            Kind::Double => "double",
            Kind::String => "string",
            Kind::Bytes => "bytes",
        }
    }

    fn descriptor_type(self) -> Type {
        match self {
            Kind::Uint32 => Type::Uint32,
            Kind::Uint64 => Type::Uint64,
            Kind::Fixed32 => Type::Fixed32,
            Kind::Fixed64 => Type::Fixed64,
            Kind::Int32 => Type::Int32,
            Kind::Sint32 => Type::Sint32,
            Kind::Sint64 => Type::Sint64,
            Kind::Double => Type::Double,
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
    (fixed64) => { u64 };
    (int32) => { i32 };
    (sint32) => { i32 };
    (sint64) => { i64 };
    (double) => { f64 };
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
    (fixed64) => {
        Kind::Fixed64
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
    (double) => {
        Kind::Double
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
        /// Log time between two scenes, in nanoseconds: scene k is logged at k × scene_period_ns.
        scene_period_ns: single uint64 = 4,
    }

    /// What replay needs to re-run the explorer: the world's geometry, values and saliency test,
    /// and how the agent senses it (sensor noise, tolerant matching).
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
        /// Object bounding boxes (objects x D numbers).
        object_shapes: repeated uint32 = 8,
        /// Every object's fixed values over its box, row-major, object after object;
        /// 0 off the object's shape (left out when it is pasted).
        object_values: single bytes = 9,
        /// Scenes planned: the first one and one per change.
        scenes: single uint32 = 10,
        /// Sensor noise (noise.p): each cell of each reading is corrupted with this probability;
        /// 0 (and in logs written before noise was recorded): the sensor reads the scene as it is.
        noise_p: single double = 11,
        /// What a corrupted cell reads (noise.kind): "uniform" (a value drawn from 1..=values)
        /// or "jitter" (its value +-1, clamped to 1..=values); empty without noise.
        noise_kind: single string = 12,
        /// The agent whose noise streams, keyed (Config.seed, agent, scene, position), every
        /// reading goes through; 0 without noise. Logged scene values are the world's, before noise.
        noise_agent: single uint64 = 13,
        /// Tolerant matching (matching.cells): a reading matches a memory state when at most this
        /// many of its cells differ; 0: exact matching.
        matching_cells: single uint32 = 14,
        /// Tolerant matching (matching.delta): two cell values count as equal when they differ
        /// by at most this.
        matching_delta: single uint32 = 15,
        /// Rotation-aware matching (matching.rotations): 1 if a transition also holds when its
        /// quarter-turned copy does, 0 (and in older logs) if not.
        matching_rotations: single uint32 = 16,
    }

    /// The memory: one entry (m_i, s_i) per salient position of the first scene, and for a memory
    /// that keeps learning, those it acquired after.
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
        /// The scene in which each entry was acquired (n numbers, in order); empty (and in logs
        /// written before memories could learn): every entry comes from scene 0.
        acquired: repeated uint32 = 6,
        /// The most entries a memory that keeps learning takes in (memory.max_entries); 0: the
        /// memory of the first scene only.
        max_entries: single uint32 = 7,
    }

    /// One environment: the element values of a scene before its objects are pasted, logged once,
    /// by the batch that explores the scene at which it was drawn.
    Environment on "/environment" {
        /// Environment id: the index of the scene at which it was drawn, and logged.
        id: single uint32 = 1,
        /// Every element's value, row-major over the world shape.
        values: single bytes = 2,
    }

    /// One scene's layout: its values are its environment's with the objects pasted over them at
    /// their placements, in paste order.
    Scene on "/scene" {
        /// Scene index.
        index: single uint32 = 1,
        /// Environment id: the index of the scene at which the environment was drawn.
        environment: single uint32 = 2,
        /// Object origins (objects x D numbers).
        placements: repeated uint32 = 3,
        /// Object indices in paste order (later ones cover earlier ones).
        paste_order: repeated uint32 = 4,
        /// Each object's quarter turns (0 to 3, in the plane of axes 0 and 1; objects.p_rotate),
        /// one number per object; empty (and in older logs): no object is turned.
        turns: repeated uint32 = 5,
    }

    /// One scene's counts, for plotting.
    SceneStats on "/scene/stats" {
        /// Scene index.
        index: single uint32 = 1,
        /// Valid triplets (i, j) of the whole n x n matrix.
        valid_triplets: single uint32 = 2,
        /// Sensor positions whose reading is salient.
        salient_readings: single uint32 = 3,
        /// Objects placed elsewhere than in the scene before (0 in scene 0).
        objects_moved: single uint32 = 4,
    }

    /// Every triplet's outcome in one scene, in either of two forms (or both): the upper triangle
    /// (j >= i) of the symmetric validity bit matrix as its non-zero 64-bit words, and the
    /// scene's offset cliques, sets of entries sensed at a common offset p - m_i, where (i, j) is
    /// valid for every i and j of a clique. Every triplet set by neither is invalid.
    Outcomes on "/outcomes" {
        /// Scene index.
        index: single uint32 = 1,
        /// Number of memory entries n.
        entries: single uint32 = 2,
        /// Number of valid triplets (i, j) of the whole n x n matrix.
        valid_count: single uint32 = 3,
        /// Where each word lies, ascending: word i*W + k holds columns 64k..64k+63 of row i,
        /// W = ceil(n/64) words per row.
        word_index: repeated uint32 = 4,
        /// The words: bit b (LSB first) of word i*W + k is (i, 64k + b), set only for
        /// i <= 64k + b < n; (j, i) is (i, j).
        words: repeated fixed64 = 5,
        /// The number of entries of each offset clique.
        clique_sizes: repeated uint32 = 6,
        /// The cliques' entries, clique after clique: each entry minus the one before it in its
        /// clique (the first one as it is).
        clique_steps: repeated sint32 = 7,
    }

    /// The run's final counts: in how many scenes each triplet was valid. Logged as blocks of
    /// whole rows, one message each, so that no message of a large memory is larger than a block
    /// (at most 16 MiB of counts); the blocks together hold every row once.
    Counts on "/counts" {
        /// Number of scenes counted.
        scenes: single uint32 = 1,
        /// Number of memory entries n.
        entries: single uint32 = 2,
        /// The block's rows of the n x n counts, row-major, from row first_row on (fixed
        /// 32-bit: cheaper to write than varints).
        valid: repeated fixed32 = 3,
        /// The first row the block holds (0 in a log of one block).
        first_row: single uint32 = 4,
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

/// Most bytes of counts one `/counts` message holds (whole rows; a row longer
/// than this is a block of its own).
pub const COUNTS_BLOCK_BYTES: usize = 16 << 20;

impl Counts {
    /// The row blocks `/counts` logs a memory of `n` entries in: consecutive
    /// ranges of rows covering `0..n`, each of at most [`COUNTS_BLOCK_BYTES`]
    /// of counts (at least one row); one empty block for `n = 0`.
    ///
    /// ```
    /// use umwelt_record::schema::Counts;
    /// assert_eq!(Counts::blocks(327), vec![0..327]);
    /// let blocks = Counts::blocks(12_857); // a 300² world's memory: 661 MB of counts
    /// assert_eq!((blocks.len(), blocks[0].clone()), (40, 0..326));
    /// assert_eq!(blocks.last().unwrap().end, 12_857);
    /// ```
    pub fn blocks(n: usize) -> Vec<Range<usize>> {
        let rows = (COUNTS_BLOCK_BYTES / (4 * n.max(1))).max(1);
        let mut blocks: Vec<Range<usize>> = (0..n)
            .step_by(rows)
            .map(|first| first..(first + rows).min(n))
            .collect();
        if blocks.is_empty() {
            blocks.push(0..0);
        }
        blocks
    }

    /// Appends to `out` the encoded `/counts` message of the rows `rows` of
    /// `counts` (`valid` those rows' counts as `u32`, row-major, from
    /// `first_row = rows.start`), writing each count once, straight from its
    /// matrix: a large memory's counts are neither widened into a matrix nor
    /// collected into a list on the way.
    ///
    /// ```
    /// use prost::Message;
    /// use umwelt_record::schema::Counts;
    /// let counts = umwelt_explore::Counts::from_parts(2, ndarray::array![[0, 2], [1, 0]]);
    /// let mut out = Vec::new();
    /// Counts::encode_rows(&counts, 1..2, &mut out);
    /// let decoded = Counts::decode(out.as_slice()).unwrap();
    /// assert_eq!((decoded.scenes, decoded.entries, decoded.first_row), (2, 2, 1));
    /// assert_eq!(decoded.valid, [1, 0]);
    /// ```
    ///
    /// # Panics
    /// If `rows` is not within `0..n`.
    pub fn encode_rows(counts: &umwelt_explore::Counts, rows: Range<usize>, out: &mut Vec<u8>) {
        use prost::encoding::{WireType, encode_key, encode_varint, uint32};
        use umwelt_explore::CountMatrix;
        let n = counts.len();
        assert!(rows.end <= n, "rows {rows:?} of a {n}-entry memory");
        for (tag, value) in [(1, counts.scenes()), (2, n as u32)] {
            if value != 0 {
                uint32::encode(tag, &value, out);
            }
        }
        let values = rows.len() * n;
        if values > 0 {
            encode_key(3, WireType::LengthDelimited, out);
            encode_varint(4 * values as u64, out);
            let start = out.len();
            out.resize(start + 4 * values, 0);
            let bytes = out[start..].chunks_exact_mut(4);
            let block = ndarray::s![rows.clone(), ..];
            match counts.valid() {
                CountMatrix::U8(a) => fixed32(bytes, a.slice(block).iter().map(|&c| c.into())),
                CountMatrix::U16(a) => fixed32(bytes, a.slice(block).iter().map(|&c| c.into())),
                CountMatrix::U32(a) => fixed32(bytes, a.slice(block).iter().copied()),
            }
        }
        if rows.start != 0 {
            uint32::encode(4, &(rows.start as u32), out);
        }
    }
}

/// Writes `values` as little-endian `u32`s into `bytes`, four bytes each.
fn fixed32<'b>(bytes: impl Iterator<Item = &'b mut [u8]>, values: impl Iterator<Item = u32>) {
    for (b, v) in bytes.zip(values) {
        b.copy_from_slice(&v.to_le_bytes());
    }
}

impl Outcomes {
    /// The `/outcomes` message of scene `index` with validity matrix `validity`.
    ///
    /// Validity is symmetric: `(i, j)` holds iff some position shows `s_i` and
    /// the position `Δm_ij` away shows `s_j`, and then the move `Δm_ji = −Δm_ij`
    /// from there leads back to `s_i`. So the entries `j ≥ i` hold the whole
    /// matrix; the diagonal `(i, i)` is kept (it holds iff `s_i` is seen
    /// anywhere in the scene). Of that upper triangle, laid out as the
    /// validity's own rows of `W = ⌈n/64⌉` words, only the non-zero words are
    /// logged, with their flat index `i·W + k`: a sim2 scene has about 160 of
    /// 327 × 6, read straight from the validity's non-empty rows.
    ///
    /// ```
    /// use umwelt_explore::Validity;
    /// use umwelt_record::schema::Outcomes;
    /// let mut v = Validity::new(70);
    /// for (i, j) in [(0, 0), (0, 66), (66, 0)] {
    ///     v.set(i, j);
    /// }
    /// let outcomes = Outcomes::of(4, &v);
    /// // Row 0 has two words; (66, 0) lies below the diagonal.
    /// assert_eq!(outcomes.word_index, [0, 1]);
    /// assert_eq!(outcomes.words, [1, 1 << 2]);
    /// assert_eq!(outcomes.valid_count, 3);
    /// assert_eq!(outcomes.validity(), Some(v));
    /// ```
    pub fn of(index: usize, validity: &umwelt_explore::Validity) -> Self {
        let mut words = Vec::new();
        let valid_count = upper_words(validity, &mut words);
        Self {
            index: index as u32,
            entries: validity.len() as u32,
            valid_count,
            word_index: words.iter().map(|&(at, _)| at).collect(),
            words: words.iter().map(|&(_, word)| word).collect(),
            clique_sizes: Vec::new(),
            clique_steps: Vec::new(),
        }
    }

    /// The `/outcomes` message of scene `index` whose validity matrix of
    /// `entries` entries, with `valid_count` valid triplets, is the union of
    /// the squares of `cliques` (each a set of entries sensed at one offset:
    /// [`TurnMatcher::cliques`](umwelt_explore::TurnMatcher::cliques)).
    ///
    /// A scene's transitions hold exactly within its offset cliques, so
    /// these are the whole outcome, in one or two bytes per member: a sim2
    /// scene's 300 or so members against its 160 non-zero words of the
    /// upper triangle (ten bytes each).
    ///
    /// ```
    /// use umwelt_explore::Validity;
    /// use umwelt_record::schema::Outcomes;
    /// let mut v = Validity::new(70);
    /// for (i, j) in [(3, 3), (3, 66), (66, 3), (66, 66), (5, 5)] {
    ///     v.set(i, j);
    /// }
    /// let cliques: [&[u32]; 2] = [&[3, 66], &[5]];
    /// let outcomes = Outcomes::of_cliques(4, 70, v.count() as u32, cliques);
    /// assert_eq!(outcomes.clique_sizes, [2, 1]);
    /// assert_eq!(outcomes.clique_steps, [3, 63, 5]);
    /// assert_eq!(outcomes.validity(), Some(v));
    /// ```
    pub fn of_cliques<'c>(
        index: usize,
        entries: usize,
        valid_count: u32,
        cliques: impl IntoIterator<Item = &'c [u32]>,
    ) -> Self {
        let (mut clique_sizes, mut clique_steps) = (Vec::new(), Vec::new());
        for clique in cliques {
            clique_sizes.push(clique.len() as u32);
            clique_steps.extend(steps(clique));
        }
        Self {
            index: index as u32,
            entries: entries as u32,
            valid_count,
            word_index: Vec::new(),
            words: Vec::new(),
            clique_sizes,
            clique_steps,
        }
    }

    /// Appends to `out` the encoded [`Outcomes::of`] (the same bytes) and
    /// returns its `valid_count`, with no message built: the words are
    /// gathered in `scratch` (reused from scene to scene) and written as prost
    /// writes them, in tag order.
    pub fn encode_of(
        index: usize,
        validity: &umwelt_explore::Validity,
        scratch: &mut Vec<(u32, u64)>,
        out: &mut Vec<u8>,
    ) -> u32 {
        use prost::encoding::{WireType, encode_key, encode_varint, encoded_len_varint, uint32};
        let valid_count = upper_words(validity, scratch);
        let places: usize = scratch
            .iter()
            .map(|&(at, _)| encoded_len_varint(u64::from(at)))
            .sum();
        // Room for the whole message at once: three keys and numbers, two
        // keys and lengths, and the packed fields (one allocation, no copy).
        out.reserve(3 * 6 + 2 * 11 + places + 8 * scratch.len());
        for (tag, value) in [
            (1, index as u32),
            (2, validity.len() as u32),
            (3, valid_count),
        ] {
            if value != 0 {
                uint32::encode(tag, &value, out);
            }
        }
        if scratch.is_empty() {
            return valid_count;
        }
        // The packed fields, each written into bytes sized for it at once.
        let (bytes, mut k) = (packed(4, places, out), 0);
        for &(at, _) in scratch.iter() {
            k = put_varint(bytes, k, u64::from(at));
        }
        encode_key(5, WireType::LengthDelimited, out);
        encode_varint(8 * scratch.len() as u64, out);
        let start = out.len();
        out.resize(start + 8 * scratch.len(), 0);
        for (bytes, &(_, word)) in out[start..].chunks_exact_mut(8).zip(scratch.iter()) {
            bytes.copy_from_slice(&word.to_le_bytes());
        }
        valid_count
    }

    /// Appends to `out` the encoded [`Outcomes::of_cliques`] (the same
    /// bytes) of scene `index`, whose validity `validity` is the union of
    /// the squares of `cliques`, and returns its `valid_count`, with no
    /// message built: the packed fields are measured, then written in place.
    /// When no entry lies in two cliques (nor twice in one), the valid count
    /// is the sum of the cliques' squared sizes, and the matrix is not read
    /// (`seen`, reused from scene to scene, holds one bit per entry on the way).
    pub fn encode_cliques<'c, C>(
        index: usize,
        validity: &umwelt_explore::Validity,
        cliques: C,
        seen: &mut Vec<u64>,
        out: &mut Vec<u8>,
    ) -> u32
    where
        C: Iterator<Item = &'c [u32]> + Clone,
    {
        use prost::encoding::{WireType, encode_key, encode_varint, encoded_len_varint, uint32};
        let n = validity.len();
        // One bit per entry: whether some clique holds it yet.
        seen.clear();
        seen.resize(n.div_ceil(64), 0);
        let (mut sizes, mut members, mut squares, mut disjoint) = (0, 0, 0u64, true);
        for clique in cliques.clone() {
            sizes += encoded_len_varint(clique.len() as u64);
            members += steps(clique)
                .map(|d| encoded_len_varint(zigzag(d)))
                .sum::<usize>();
            squares += (clique.len() as u64).pow(2);
            for &i in clique {
                let (word, bit) = (&mut seen[i as usize / 64], 1 << (i % 64));
                disjoint &= *word & bit == 0;
                *word |= bit;
            }
        }
        let valid_count = match disjoint {
            true => squares as u32,
            false => validity.count() as u32,
        };
        for (tag, value) in [(1, index as u32), (2, n as u32), (3, valid_count)] {
            if value != 0 {
                uint32::encode(tag, &value, out);
            }
        }
        if sizes == 0 {
            return valid_count;
        }
        out.reserve(2 * 11 + sizes + members);
        encode_key(6, WireType::LengthDelimited, out);
        encode_varint(sizes as u64, out);
        for clique in cliques.clone() {
            encode_varint(clique.len() as u64, out);
        }
        let (bytes, mut k) = (packed(7, members, out), 0);
        for clique in cliques {
            for step in steps(clique) {
                k = put_varint(bytes, k, zigzag(step));
            }
        }
        valid_count
    }

    /// The validity matrix these outcomes log, or `None` unless the words are
    /// non-zero, in ascending place, inside the upper triangle of an
    /// `entries × entries` matrix, the cliques' sizes add up to their steps,
    /// none is empty and their entries lie below `entries`, and words and
    /// cliques set `valid_count` triplets in all.
    pub fn validity(&self) -> Option<umwelt_explore::Validity> {
        let n = self.entries as usize;
        // Words per row (at least one, so that an empty matrix refuses every word).
        let w = n.div_ceil(64).max(1);
        let ascending = self.word_index.windows(2).all(|p| p[0] < p[1]);
        if self.word_index.len() != self.words.len() || !ascending {
            return None;
        }
        // The bits below `bits` of a word.
        let low = |bits: usize| if bits >= 64 { !0 } else { (1u64 << bits) - 1 };
        let mut validity = umwelt_explore::Validity::new(n);
        for (&at, &word) in self.word_index.iter().zip(&self.words) {
            let (i, k) = (at as usize / w, at as usize % w);
            let start = 64 * k;
            // Columns i..n of this word's 64.
            let inside = low(n.saturating_sub(start)) & !low(i.saturating_sub(start));
            if i >= n || word == 0 || word & !inside != 0 {
                return None;
            }
            for j in umwelt_explore::ones(word).map(|b| start + b) {
                validity.set(i, j);
                validity.set(j, i);
            }
        }
        let total: u64 = self.clique_sizes.iter().map(|&s| u64::from(s)).sum();
        if total != self.clique_steps.len() as u64 {
            return None;
        }
        let (mut steps, mut row) = (self.clique_steps.iter(), vec![0; w]);
        let mut clique = Vec::new();
        for &size in &self.clique_sizes {
            clique.clear();
            let mut entry = 0i64;
            for &step in steps.by_ref().take(size as usize) {
                entry += i64::from(step);
                if !(0..n as i64).contains(&entry) {
                    return None;
                }
                clique.push(entry as u32);
            }
            if clique.is_empty() {
                return None;
            }
            validity.add_square(&clique, &mut row);
        }
        (validity.count() == self.valid_count as usize).then_some(validity)
    }
}

/// Appends the key and length of packed field `tag` of `len` bytes, and
/// `len` bytes to write it into (as prost writes it, sized at once).
fn packed(tag: u32, len: usize, out: &mut Vec<u8>) -> &mut [u8] {
    use prost::encoding::{WireType, encode_key, encode_varint};
    encode_key(tag, WireType::LengthDelimited, out);
    encode_varint(len as u64, out);
    let start = out.len();
    out.resize(start + len, 0);
    &mut out[start..]
}

/// Writes `v` as a varint into `bytes` at `k`; returns where the next one goes.
#[inline]
fn put_varint(bytes: &mut [u8], mut k: usize, mut v: u64) -> usize {
    while v >= 0x80 {
        (bytes[k], v, k) = (v as u8 | 0x80, v >> 7, k + 1);
    }
    bytes[k] = v as u8;
    k + 1
}

/// A `sint32` as protobuf writes it: small magnitudes, of either sign, short.
fn zigzag(step: i32) -> u64 {
    u64::from((step << 1 ^ step >> 31) as u32)
}

/// Each entry of `clique` minus the one before it (the first as it is).
fn steps(clique: &[u32]) -> impl Iterator<Item = i32> + '_ {
    let before = std::iter::once(0).chain(clique.iter().copied());
    clique.iter().zip(before).map(|(&i, b)| i as i32 - b as i32)
}

/// Gathers into `words` (cleared first) the non-zero words of `validity`'s
/// upper triangle, diagonal included, as `(place, word)` in ascending place
/// (`place = i × words per row + k` for word `k` of row `i`), and returns the
/// matrix's valid count: twice the upper triangle's bits less the diagonal's.
fn upper_words(validity: &umwelt_explore::Validity, words: &mut Vec<(u32, u64)>) -> u32 {
    let w = validity.words();
    words.clear();
    let (mut upper, mut diagonal) = (0, 0);
    for (i, row) in validity.nonempty_rows_ascending() {
        let (first, shift) = (i / 64, i % 64);
        let (row, at) = (&row[first..], (i * w + first) as u32);
        diagonal += (row[0] >> shift & 1) as u32;
        for (k, &word) in (0..).zip(row) {
            // Columns below i belong to the lower triangle.
            let word = if k == 0 { word & !0 << shift } else { word };
            if word != 0 {
                words.push((at + k, word));
                upper += word.count_ones();
            }
        }
    }
    2 * upper - diagonal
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

    proptest::proptest! {
        #[test]
        fn the_direct_outcomes_encoding_is_the_messages_encoding(
            n in 0usize..200,
            pairs in proptest::collection::vec((0usize..200, 0usize..200), 0..400),
            index in proptest::prop_oneof![proptest::strategy::Just(0usize), 0usize..1 << 20],
        ) {
            let mut v = Validity::new(n);
            for &(i, j) in pairs.iter().filter(|&&(i, j)| i < n && j < n) {
                v.set(i, j);
                v.set(j, i);
            }
            let (mut scratch, mut out) = (vec![(7, 7)], vec![7]);
            let valid = Outcomes::encode_of(index, &v, &mut scratch, &mut out);
            let expected = Outcomes::of(index, &v);
            proptest::prop_assert_eq!(valid, expected.valid_count);
            proptest::prop_assert_eq!(&out[1..], &expected.encode_to_vec()[..]);
        }
    }

    #[test]
    fn outcomes_hold_the_upper_triangle_and_give_back_the_validity() {
        for n in [1, 7, 63, 64, 65, 130, 200] {
            let mut v = Validity::new(n);
            for i in 0..n {
                for j in 0..n {
                    if ((i + j) * 7 + i * j) % 5 == 0 {
                        v.set(i, j);
                    }
                }
            }
            let outcomes = Outcomes::of(9, &v);
            assert_eq!((outcomes.index, outcomes.entries), (9, n as u32));
            assert_eq!(outcomes.valid_count as usize, v.count());
            let w = n.div_ceil(64);
            let mut logged = 0;
            for (i, j) in (0..n).flat_map(|i| (0..n).map(move |j| (i, j))) {
                let at = outcomes
                    .word_index
                    .iter()
                    .position(|&a| a as usize == i * w + j / 64);
                let bit = at.is_some_and(|m| outcomes.words[m] >> (j % 64) & 1 == 1);
                assert_eq!(bit, j >= i && v.get(i, j), "n {n}, ({i}, {j})");
                logged += usize::from(bit);
            }
            assert_eq!(
                logged,
                (v.count() + (0..n).filter(|&i| v.get(i, i)).count()) / 2
            );
            assert_eq!(outcomes.validity(), Some(v));
        }
        assert_eq!(
            Outcomes::of(0, &Validity::new(5)).validity(),
            Some(Validity::new(5))
        );
    }

    #[test]
    fn outcomes_outside_the_upper_triangle_are_refused() {
        let outcomes = |word_index: Vec<u32>, words: Vec<u64>, valid_count| Outcomes {
            index: 0,
            entries: 70,
            valid_count,
            word_index,
            words,
            clique_sizes: Vec::new(),
            clique_steps: Vec::new(),
        };
        // (1, 1) and (1, 65): two valid triplets and their mirror.
        assert!(
            outcomes(vec![2, 3], vec![0b10, 0b10], 3)
                .validity()
                .is_some()
        );
        for bad in [
            outcomes(vec![2, 3], vec![0b10, 0b10], 4), // wrong count
            outcomes(vec![3, 2], vec![0b10, 0b10], 3), // not ascending
            outcomes(vec![2], vec![0b10, 0b10], 3),    // lengths differ
            outcomes(vec![2], vec![0b01], 1),          // (1, 0) is below the diagonal
            outcomes(vec![3], vec![1 << 6], 2),        // column 70 is past n
            outcomes(vec![2], vec![0], 0),             // a zero word
            outcomes(vec![140], vec![1], 1),           // row 70 is past n
        ] {
            assert_eq!(bad.validity(), None, "{bad:?}");
        }
    }

    #[test]
    fn count_blocks_cover_every_row_once_within_the_budget() {
        assert_eq!(Counts::blocks(0), vec![0..0]);
        for n in [1, 2, 327, 2_048, 2_049, 5_613, 12_857, 36_222, 5_000_000] {
            let blocks = Counts::blocks(n);
            assert_eq!(blocks[0].start, 0);
            assert_eq!(blocks.last().unwrap().end, n);
            assert!(blocks.windows(2).all(|w| w[0].end == w[1].start), "{n}");
            // Whole rows within the budget, or one row longer than it.
            assert!(
                blocks
                    .iter()
                    .all(|b| !b.is_empty()
                        && (4 * b.len() * n <= COUNTS_BLOCK_BYTES || b.len() == 1))
            );
            assert_eq!(blocks.len() == 1, 4 * n * n <= COUNTS_BLOCK_BYTES, "{n}");
        }
    }

    #[test]
    fn the_direct_counts_encoding_is_the_messages_encoding() {
        use umwelt_explore::CountMatrix;
        for (n, scenes) in [(0, 0), (1, 3), (5, 200), (17, 300), (9, 70_000)] {
            let valid = ndarray::Array2::from_shape_fn((n, n), |(i, j)| {
                (((i * 31 + j * 7) as u32).wrapping_mul(2_654_435_761) >> 7) % (scenes + 1)
            });
            let exact = umwelt_explore::Counts::from_parts(scenes, valid.clone());
            let expected = |rows: Range<usize>| {
                Counts {
                    scenes,
                    entries: n as u32,
                    valid: valid
                        .slice(ndarray::s![rows.clone(), ..])
                        .iter()
                        .copied()
                        .collect(),
                    first_row: rows.start as u32,
                }
                .encode_to_vec()
            };
            let compact = exact.compact();
            let types = match compact.valid() {
                CountMatrix::U8(_) => "u8",
                CountMatrix::U16(_) => "u16",
                CountMatrix::U32(_) => "u32",
            };
            let halves = [0..n, 0..n / 2, n / 2..n, n.saturating_sub(1)..n];
            for (counts, rows) in [&exact, &compact]
                .into_iter()
                .flat_map(|c| halves.clone().map(|r| (c, r)))
            {
                let mut out = vec![7];
                Counts::encode_rows(counts, rows.clone(), &mut out);
                assert_eq!(
                    &out[1..],
                    &expected(rows.clone())[..],
                    "n {n}, rows {rows:?}, {scenes} scenes, {types}"
                );
            }
        }
    }

    #[test]
    fn cliques_that_do_not_fit_the_matrix_are_refused() {
        let outcomes = |clique_sizes: Vec<u32>, clique_steps: Vec<i32>, valid_count| Outcomes {
            index: 0,
            entries: 70,
            valid_count,
            word_index: Vec::new(),
            words: Vec::new(),
            clique_sizes,
            clique_steps,
        };
        // Entries 3 and 66, entry 69: five valid triplets.
        let good = outcomes(vec![2, 1], vec![3, 63, 69], 5);
        assert_eq!(good.validity().map(|v| v.count()), Some(5));
        for bad in [
            outcomes(vec![2, 1], vec![3, 63, 69], 4),    // wrong count
            outcomes(vec![2, 1], vec![3, 63], 5),        // sizes past the steps
            outcomes(vec![2], vec![3, 63, 69], 5),       // steps past the sizes
            outcomes(vec![2, 1], vec![3, 67, 69], 5),    // entry 70 is past n
            outcomes(vec![2, 1], vec![3, -4, 69], 5),    // entry -1
            outcomes(vec![2, 0, 1], vec![3, 63, 69], 5), // an empty clique
        ] {
            assert_eq!(bad.validity(), None, "{bad:?}");
        }
    }

    proptest::proptest! {
        /// Any cliques (entries repeated, in any order, overlapping): the
        /// direct encoding is the message's, and the message gives back the
        /// union of their squares, with and without words beside them.
        #[test]
        fn cliques_encode_as_their_message_and_give_back_their_squares(
            n in 1usize..200,
            cliques in proptest::collection::vec(
                proptest::collection::vec(0u32..200, 1..40), 0..12,
            ),
            index in 0usize..1 << 20,
        ) {
            let cliques: Vec<Vec<u32>> = cliques
                .into_iter()
                .map(|c| c.into_iter().map(|i| i % n as u32).collect())
                .collect();
            let mut v = Validity::new(n);
            for clique in &cliques {
                for &i in clique {
                    for &j in clique {
                        v.set(i as usize, j as usize);
                    }
                }
            }
            let mut out = vec![7];
            let slices = cliques.iter().map(Vec::as_slice);
            let mut seen = vec![7];
            let valid = Outcomes::encode_cliques(index, &v, slices.clone(), &mut seen, &mut out);
            let expected = Outcomes::of_cliques(index, n, v.count() as u32, slices);
            proptest::prop_assert_eq!(valid as usize, v.count());
            proptest::prop_assert_eq!(&out[1..], &expected.encode_to_vec()[..]);
            let decoded = Outcomes::decode(&out[1..]).unwrap();
            proptest::prop_assert_eq!(decoded.validity(), Some(v.clone()));
            // Half the cliques as words, half as cliques: the same matrix.
            let (words, rest) = cliques.split_at(cliques.len() / 2);
            let mut w = Validity::new(n);
            for clique in words {
                for &i in clique {
                    for &j in clique {
                        w.set(i as usize, j as usize);
                    }
                }
            }
            let both = Outcomes {
                valid_count: v.count() as u32,
                ..Outcomes::of(index, &w)
            };
            let rest = Outcomes::of_cliques(index, n, 0, rest.iter().map(Vec::as_slice));
            let both = Outcomes { clique_sizes: rest.clique_sizes, clique_steps: rest.clique_steps, ..both };
            proptest::prop_assert_eq!(both.validity(), Some(v));
        }
    }

    #[test]
    fn proto_source_lists_every_field() {
        let text = proto_source();
        assert!(text.contains("message Outcomes {\n"));
        assert!(text.contains("  repeated sint32 weights = 6;\n"));
        assert!(text.contains("  repeated fixed64 words = 5;\n"));
    }
}
