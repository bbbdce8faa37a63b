//! The run configuration: a TOML schema, the built-in presets, `--set` overrides
//! and validation into a typed [`WorldSpec`].
//!
//! ```
//! use umwelt::config::{Config, Source};
//! let mut table = Source::Preset("sim1".into()).load().unwrap();
//! umwelt::config::set(&mut table, "scenes.p_env=0.05").unwrap();
//! let config = Config::from_table(table).unwrap();
//! assert_eq!(config.scenes.p_env, 0.05);
//! assert_eq!(config.world.shape, vec![150]);
//! ```

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use serde::{Deserialize, Serialize};
use umwelt_explore::{MemoryMode, Tolerance};
pub use umwelt_world::ForDimension;
use umwelt_world::{
    Appearance, DIMENSIONS, Filter, Grid, Image, ImageChanges, ImageOf, NoiseKind, NoiseSpec,
    Rational, Saliency, Scale, Sensor, Shape, WorldError, WorldSpec, with_dimension,
};

/// The built-in presets: name and TOML text.
pub const PRESETS: &[(&str, &str)] = &[
    ("sim1", include_str!("../data/presets/sim1.toml")),
    (
        "sim1-changing",
        include_str!("../data/presets/sim1-changing.toml"),
    ),
    ("sim2", include_str!("../data/presets/sim2.toml")),
    (
        "sim2-continuous",
        include_str!("../data/presets/sim2-continuous.toml"),
    ),
    (
        "sim2-rotating",
        include_str!("../data/presets/sim2-rotating.toml"),
    ),
];

/// Most scene changes a run may ask for (`scenes.changes`): counts are 32-bit
/// and the scene plan is held in memory.
pub const MAX_CHANGES: usize = 10_000_000;
/// Most tries to place the objects (`objects.placement_tries`).
pub const MAX_PLACEMENT_TRIES: u32 = 1_000_000;
/// Most neighbours per entry of the kNN affinity (`cluster.neighbours`).
pub const MAX_NEIGHBOURS: usize = 10_000;
/// Most k-means restarts (`cluster.restarts`).
pub const MAX_RESTARTS: usize = 1_000;
/// Most entries a continuous memory may take in (`memory.max_entries`); the
/// memory budget refuses far fewer on most machines.
pub const MAX_ENTRIES: usize = 1_000_000;

/// A complete run configuration (see the README's config reference).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// One line saying what this configuration is.
    #[serde(default)]
    pub description: String,
    /// The seed of every random stream (overridden by `--seed`).
    #[serde(default)]
    pub seed: u64,
    /// The world grid.
    pub world: WorldConfig,
    /// The objects.
    pub objects: ObjectsConfig,
    /// The sensor.
    pub sensor: SensorConfig,
    /// The saliency test.
    pub saliency: SaliencyConfig,
    /// The scene-change process.
    pub scenes: ScenesConfig,
    /// The spectral clustering of C.
    #[serde(default)]
    pub cluster: ClusterConfig,
    /// The sensor's noise (left out of the resolved config while it is the
    /// default, so that a preset's outputs do not change).
    #[serde(default, skip_serializing_if = "NoiseConfig::is_default")]
    pub noise: NoiseConfig,
    /// How readings match memory states (left out of the resolved config
    /// while it is the default).
    #[serde(default, skip_serializing_if = "MatchingConfig::is_default")]
    pub matching: MatchingConfig,
    /// How the memory is acquired (left out of the resolved config while it
    /// is the default).
    #[serde(default, skip_serializing_if = "MemoryConfig::is_default")]
    pub memory: MemoryConfig,
    /// The `--record` log (left out of the resolved config while it is the
    /// default, so that a preset's outputs do not change; `/config` logs the
    /// scene period in its own field).
    #[serde(default, skip_serializing_if = "RecordConfig::is_default")]
    pub record: RecordConfig,
}

/// `[noise]`: each cell of each reading is corrupted with probability `p`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseConfig {
    /// Probability that a cell of a reading is corrupted, in `[0, 1]`.
    #[serde(default)]
    pub p: f64,
    /// What a corrupted cell reads: `uniform` (a value of `1..=V`) or
    /// `jitter` (±1, clamped).
    #[serde(default)]
    pub kind: NoiseKind,
}

impl NoiseConfig {
    fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// The world crate's noise spec.
    pub fn spec(&self) -> NoiseSpec {
        NoiseSpec {
            p: self.p,
            kind: self.kind,
        }
    }
}

/// `[matching]`: a reading matches a memory state when at most `cells` of
/// its cells differ by more than `delta`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MatchingConfig {
    /// `h`: most cells that may differ (at most the sensor's cells).
    #[serde(default)]
    pub cells: usize,
    /// `d`: two cell values differing by at most this count as equal.
    #[serde(default)]
    pub delta: u8,
    /// Whether a transition also holds when its quarter-turned copy does
    /// (a sensor square in axes 0 and 1; 2D and 3D worlds).
    #[serde(default, skip_serializing_if = "is_default")]
    pub rotations: bool,
}

impl MatchingConfig {
    fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// The explorer's tolerance.
    pub fn tolerance(&self) -> Tolerance {
        Tolerance {
            cells: self.cells,
            delta: self.delta,
        }
    }
}

/// `[memory]`: the paper's first-scene memory, or one that keeps learning.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MemoryConfig {
    /// `first-scene` (the paper's) or `continuous`.
    #[serde(default)]
    pub mode: Learning,
    /// The most entries a `continuous` memory takes in, the first scene's
    /// included (unused by `first-scene`).
    #[serde(default = "default_max_entries")]
    pub max_entries: usize,
}

/// `memory.mode`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Learning {
    /// The salient positions of the first scene (the paper's).
    #[default]
    FirstScene,
    /// After each scene, its salient readings that match no state held before it.
    Continuous,
}

/// The default `memory.max_entries`.
pub const DEFAULT_MAX_ENTRIES: usize = 2000;

fn default_max_entries() -> usize {
    DEFAULT_MAX_ENTRIES
}

impl Default for MemoryConfig {
    fn default() -> Self {
        Self {
            mode: Learning::FirstScene,
            max_entries: DEFAULT_MAX_ENTRIES,
        }
    }
}

impl MemoryConfig {
    fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// The explorer's memory mode.
    pub fn mode(&self) -> MemoryMode {
        match self.mode {
            Learning::FirstScene => MemoryMode::FirstScene,
            Learning::Continuous => MemoryMode::Continuous {
                max_entries: self.max_entries,
            },
        }
    }
}

/// `[record]`
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordConfig {
    /// Seconds of log time between two scenes: scene `k` is logged at `k × scene_period`.
    #[serde(default = "default_scene_period")]
    pub scene_period: f64,
    /// How the log's chunks are compressed: `"lz4"` (the default), `"zstd"` or `"none"`.
    #[serde(default)]
    pub compression: umwelt_record::Compression,
    /// Whether each scene is also logged as `/scene/image` and `/scene/annotations`, for viewers.
    #[serde(default = "default_images")]
    pub images: bool,
}

impl Default for RecordConfig {
    fn default() -> Self {
        Self {
            scene_period: default_scene_period(),
            compression: umwelt_record::Compression::default(),
            images: default_images(),
        }
    }
}

fn default_scene_period() -> f64 {
    umwelt_record::DEFAULT_SCENE_PERIOD.as_secs_f64()
}

fn default_images() -> bool {
    umwelt_record::RecordOptions::default().images
}

impl RecordConfig {
    fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// The recorder's options: `scene_period` as a duration, the chunks'
    /// compression, and whether scenes are logged as images too.
    pub fn options(&self) -> Result<umwelt_record::RecordOptions> {
        let scene_period = std::time::Duration::try_from_secs_f64(self.scene_period)
            .map_err(|e| key_error("record.scene_period", e))?;
        Ok(umwelt_record::RecordOptions {
            scene_period,
            compression: self.compression,
            images: self.images,
            ..umwelt_record::RecordOptions::default()
        })
    }
}

/// `[world]`
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldConfig {
    /// Extent per axis; its length is the world's dimension.
    pub shape: Vec<usize>,
    /// Element values are `1..=values`.
    #[serde(default = "default_values")]
    pub values: u8,
    /// How values are seen as intensities: `minmax`, `div10` or `raw`.
    #[serde(default)]
    pub scale: Scale,
    /// A PNG of the world's shape as the first environment (2D worlds).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image: Option<PathBuf>,
    /// What a redraw of an image environment is: `random` values or the image `shift`ed.
    #[serde(default, skip_serializing_if = "is_default")]
    pub image_changes: ImageChanges,
}

fn is_default<T: Default + PartialEq>(value: &T) -> bool {
    *value == T::default()
}

/// A list given as one item or as an array (`"disc"` or `["disc", "ring"]`).
fn one_or_many<'de, D: serde::Deserializer<'de>, T: Deserialize<'de>>(
    d: D,
) -> Result<Vec<T>, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged, expecting = "a string or a list of strings")]
    enum OneOrMany<T> {
        One(T),
        Many(Vec<T>),
    }
    Ok(match OneOrMany::deserialize(d)? {
        OneOrMany::One(item) => vec![item],
        OneOrMany::Many(items) => items,
    })
}

fn default_values() -> u8 {
    10
}

/// `[objects]`
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectsConfig {
    /// Number of objects.
    pub count: usize,
    /// Extent of every object.
    pub shape: Vec<usize>,
    /// Tries to place the objects without overlap in the first scene.
    #[serde(default = "default_tries")]
    pub placement_tries: u32,
    /// Each object's shape in its box, cycled: a built-in name or a PNG mask path.
    #[serde(
        default,
        deserialize_with = "one_or_many",
        skip_serializing_if = "Vec::is_empty"
    )]
    pub shapes: Vec<String>,
    /// Each object's texture, cycled: PNGs of `shape` (2D worlds).
    #[serde(
        default,
        deserialize_with = "one_or_many",
        skip_serializing_if = "Vec::is_empty"
    )]
    pub images: Vec<PathBuf>,
    /// The probability that an object turns by a uniform quarter turn at a
    /// scene change (2D and 3D worlds).
    #[serde(default, skip_serializing_if = "is_default")]
    pub p_rotate: f64,
}

fn default_tries() -> u32 {
    10_000
}

/// `[sensor]`
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// Extent of the sensor's box of cells.
    pub shape: Vec<usize>,
}

/// `[saliency]`
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SaliencyConfig {
    /// `paper1d`, `paper2d`, `center-surround`, or one coefficient per cell.
    pub filter: FilterConfig,
    /// A state is salient iff its filter response is greater than this.
    pub threshold: f64,
}

/// A filter by name or by its coefficients.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum FilterConfig {
    /// A named filter.
    Named(String),
    /// Coefficients, row-major; each a number or a fraction string such as `"-3/16"`.
    Coefficients(Vec<Coefficient>),
}

/// One filter coefficient.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Coefficient {
    /// A decimal number, read exactly.
    Number(f64),
    /// An exact fraction such as `"-1/16"`.
    Fraction(String),
}

/// `[scenes]`
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenesConfig {
    /// Number of scene changes after the first scene.
    pub changes: usize,
    /// Probability that the environment is redrawn at a change.
    #[serde(default)]
    pub p_env: f64,
}

/// `[cluster]`
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClusterConfig {
    /// Number of clusters, or `"auto"` for the largest eigengap.
    #[serde(default)]
    pub k: ClusterCount,
    /// k-means restarts; the one of least inertia is kept.
    #[serde(default = "default_restarts")]
    pub restarts: usize,
    /// The first ceiling of `"auto"`'s eigengap search, which grows by half
    /// while the search looks truncated (so `"auto"` may choose more).
    #[serde(default = "default_max_k")]
    pub max_k: usize,
    /// Which affinity is clustered: C itself (`"dense"`), C restricted to each
    /// entry's nearest neighbours (`"knn"`), or dense below
    /// [`LARGE`](crate::agent::LARGE) entries and kNN from there on (`"auto"`).
    #[serde(default)]
    pub affinity: Affinity,
    /// Neighbours per entry of the kNN affinity.
    #[serde(default = "default_neighbours")]
    pub neighbours: usize,
}

impl Default for ClusterConfig {
    fn default() -> Self {
        Self {
            k: ClusterCount::default(),
            restarts: default_restarts(),
            max_k: default_max_k(),
            affinity: Affinity::default(),
            neighbours: default_neighbours(),
        }
    }
}

/// The affinity that the clustering decomposes (`cluster.affinity`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Affinity {
    /// Dense below [`LARGE`](crate::agent::LARGE) entries, kNN from there on.
    #[default]
    Auto,
    /// C as a dense `n × n` matrix.
    Dense,
    /// The symmetric k-nearest-neighbour graph of C
    /// ([`umwelt_cluster::knn_similarity`]), sparse.
    Knn,
}

fn default_neighbours() -> usize {
    umwelt_cluster::DEFAULT_NEIGHBOURS
}

fn default_restarts() -> usize {
    10
}

fn default_max_k() -> usize {
    10
}

/// A number of clusters, or automatic: `4` or `"auto"` in TOML.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ClusterCount {
    /// Exactly this many clusters.
    Fixed(usize),
    /// The largest eigengap (`"auto"`).
    #[default]
    Auto,
}

impl Serialize for ClusterCount {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            ClusterCount::Fixed(k) => s.serialize_u64(*k as u64),
            ClusterCount::Auto => s.serialize_str("auto"),
        }
    }
}

impl<'de> Deserialize<'de> for ClusterCount {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = ClusterCount;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number of clusters or \"auto\"")
            }
            fn visit_i64<E: serde::de::Error>(self, k: i64) -> Result<ClusterCount, E> {
                usize::try_from(k).map(ClusterCount::Fixed).map_err(|_| {
                    E::custom(format!(
                        "expected a number of clusters or \"auto\", got {k}"
                    ))
                })
            }
            fn visit_u64<E: serde::de::Error>(self, k: u64) -> Result<ClusterCount, E> {
                self.visit_i64(i64::try_from(k).unwrap_or(-1))
            }
            fn visit_str<E: serde::de::Error>(self, text: &str) -> Result<ClusterCount, E> {
                match text {
                    "auto" => Ok(ClusterCount::Auto),
                    other => Err(E::custom(format!(
                        "expected a number of clusters or \"auto\", got \"{other}\""
                    ))),
                }
            }
        }
        d.deserialize_any(Visitor)
    }
}

/// Where a configuration comes from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Source {
    /// A built-in preset by name.
    Preset(String),
    /// A TOML file.
    File(PathBuf),
}

impl Source {
    /// A file if `arg` names an existing file or ends in `.toml`, a preset otherwise.
    pub fn parse(arg: &str) -> Self {
        let path = Path::new(arg);
        if path.extension().is_some_and(|e| e == "toml") || path.is_file() {
            Source::File(path.to_path_buf())
        } else {
            Source::Preset(arg.to_string())
        }
    }

    /// A short name: the preset's, or the file's stem.
    pub fn name(&self) -> String {
        match self {
            Source::Preset(name) => name.clone(),
            Source::File(path) => path
                .file_stem()
                .map_or_else(|| "run".into(), |s| s.to_string_lossy().into_owned()),
        }
    }

    /// The TOML table of this source.
    pub fn load(&self) -> Result<toml::Table> {
        let (text, origin) = match self {
            Source::Preset(name) => {
                let text = PRESETS
                    .iter()
                    .find(|(n, _)| n == name)
                    .map(|(_, text)| text.to_string())
                    .ok_or_else(|| {
                        let names: Vec<_> = PRESETS.iter().map(|(n, _)| *n).collect();
                        anyhow!(
                            "unknown preset `{name}` (presets: {}; or give a FILE.toml)",
                            names.join(", ")
                        )
                    })?;
                (text, format!("preset {name}"))
            }
            Source::File(path) => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("cannot read {}", path.display()))?;
                (text, path.display().to_string())
            }
        };
        text.parse::<toml::Table>().map_err(|e| {
            let line = e.span().map(|s| text[..s.start].lines().count().max(1));
            let at = line.map(|l| format!(" at line {l}")).unwrap_or_default();
            anyhow!("{origin}{at}: {}", e.message().trim().replace('\n', " "))
        })
    }
}

/// Applies one `--set KEY=VALUE` override; `VALUE` is TOML (`0.1`, `[5]`, `"x"`),
/// or a bare string when it does not parse as TOML.
pub fn set(table: &mut toml::Table, assignment: &str) -> Result<()> {
    let (key, value) = assignment.split_once('=').ok_or_else(|| {
        anyhow!("--set `{assignment}`: expected KEY=VALUE, e.g. scenes.p_env=0.1")
    })?;
    let key = key.trim();
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        bail!("--set `{assignment}`: `{key}` is not a dotted key such as scenes.p_env");
    }
    let value = value.trim();
    let value = format!("v = {value}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value.to_string()));
    let (last, path) = parts.split_last().expect("split yields at least one part");
    let mut node = table;
    for (depth, part) in path.iter().enumerate() {
        node = node
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| {
                anyhow!(
                    "--set `{assignment}`: `{}` is not a table",
                    parts[..=depth].join(".")
                )
            })?;
    }
    node.insert(last.to_string(), value);
    Ok(())
}

/// An error about configuration key `key`.
pub fn key_error(key: &str, message: impl std::fmt::Display) -> anyhow::Error {
    anyhow!("{key}: {message}")
}

/// An error of the world crate, named by the config key that sets what it is
/// about.
pub fn world_error(error: WorldError) -> anyhow::Error {
    let key = match &error {
        WorldError::EmptyWorld(_) | WorldError::TooManyPositions(_) => "world.shape",
        WorldError::TooFewValues(_) => "world.values",
        WorldError::SensorTooLarge { .. } | WorldError::StateTooLarge { .. } => "sensor.shape",
        WorldError::ObjectTooLarge { .. } => "objects.shape",
        WorldError::Placement { .. } => "objects.placement_tries",
        WorldError::FilterShape { .. } => "saliency.filter",
        WorldError::InexactSaliency => "saliency",
        WorldError::NoSalientState { .. } => "saliency.threshold",
        WorldError::Probability(_) => "scenes.p_env",
        WorldError::EmptyShape { .. } | WorldError::MaskTooLarge { .. } => "objects.shapes",
        WorldError::ImageShape { of, .. } | WorldError::ImageValues { of, .. } => match of {
            ImageOf::Environment => "world.image",
            ImageOf::Texture(_) => "objects.images",
        },
        WorldError::NoiseProbability(_) => "noise.p",
        WorldError::RotateProbability(_) | WorldError::TurnIn1d => "objects.p_rotate",
    };
    key_error(key, error)
}

/// The PNG at `path` (set by `key`), for a world of `D` axes: images are 2D.
fn image<const D: usize>(key: &str, path: &Path) -> Result<Image> {
    if D != 2 {
        bail!(
            "{key}: {} is an image, which needs a 2D world; this world is {D}D",
            path.display()
        );
    }
    Image::read(path).map_err(|e| key_error(key, e))
}

/// A 2D grid as the grid of a world of `D = 2` axes.
fn planar<const D: usize>(grid: Grid<2>) -> Grid<D> {
    let shape = <[usize; D]>::try_from(&grid.shape()[..]).expect("images are read in 2D only");
    Grid::from_values(shape, grid.values().to_vec())
}

/// Whether a shape names a PNG mask rather than a built-in shape.
fn is_png(name: &str) -> bool {
    Path::new(name)
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"))
}

/// `value` as the exact fraction it was written as.
fn exact(key: &str, value: f64) -> Result<Rational> {
    Rational::from_f64(value).ok_or_else(|| {
        if value.is_finite() {
            key_error(
                key,
                format!(
                    "{value:e} cannot be held exactly as a fraction of 64-bit integers (at most 18 significant digits, 10^-18 to 10^18)"
                ),
            )
        } else {
            key_error(key, format!("{value} is not a finite number"))
        }
    })
}

/// Refuses `value` above `max`, naming `key`.
fn at_most<T: PartialOrd + std::fmt::Display>(key: &str, value: T, max: T) -> Result<()> {
    if value > max {
        bail!("{key} = {value} is above its maximum {max}");
    }
    Ok(())
}

impl Config {
    /// A built-in preset with `KEY=VALUE` overrides applied in order (the
    /// fixture of benchmarks and tests).
    pub fn preset(name: &str, sets: &[&str]) -> Result<Self> {
        let mut table = Source::Preset(name.into()).load()?;
        for assignment in sets {
            set(&mut table, assignment)?;
        }
        Self::from_table(table)
    }

    /// Deserialises a table, naming the key at fault on error.
    pub fn from_table(table: toml::Table) -> Result<Self> {
        serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
            let path = e.path().to_string();
            let message = e.inner().to_string().replace('\n', " ").trim().to_string();
            if path == "." {
                anyhow!("config: {message}")
            } else {
                key_error(&path, message)
            }
        })
    }

    /// Checks the dimension ([`Config::dimension`], returned) and the documented
    /// maxima of scenes, placement tries and restarts, that no more shapes or
    /// textures are given than objects, and that the objects can fit in the
    /// world without overlap at all.
    pub fn validate(&self) -> Result<usize> {
        let d = self.dimension()?;
        at_most("scenes.changes", self.scenes.changes, MAX_CHANGES)?;
        at_most(
            "objects.placement_tries",
            self.objects.placement_tries,
            MAX_PLACEMENT_TRIES,
        )?;
        at_most("cluster.restarts", self.cluster.restarts, MAX_RESTARTS)?;
        at_most(
            "cluster.neighbours",
            self.cluster.neighbours,
            MAX_NEIGHBOURS,
        )?;
        if self.cluster.neighbours == 0 {
            bail!("cluster.neighbours: expected at least 1 neighbour per entry");
        }
        for (key, given) in [
            ("objects.shapes", self.objects.shapes.len()),
            ("objects.images", self.objects.images.len()),
        ] {
            if given > self.objects.count {
                bail!(
                    "{key}: {given} entries for objects.count = {} objects (they are cycled when fewer, never dropped)",
                    self.objects.count
                );
            }
        }
        at_most("memory.max_entries", self.memory.max_entries, MAX_ENTRIES)?;
        if self.memory.max_entries == 0 {
            bail!("memory.max_entries: expected at least 1 entry");
        }
        if !(0.0..=1.0).contains(&self.noise.p) {
            bail!("noise.p = {} is not a probability in [0, 1]", self.noise.p);
        }
        self.validate_rotations(d)?;
        let cells: usize = self.sensor.shape.iter().product();
        if self.matching.cells > cells {
            bail!(
                "matching.cells = {} is above the {cells} cells of sensor.shape {:?}",
                self.matching.cells,
                self.sensor.shape
            );
        }
        let volume = |shape: &[usize]| shape.iter().try_fold(1usize, |v, &s| v.checked_mul(s));
        let objects = volume(&self.objects.shape).and_then(|v| v.checked_mul(self.objects.count));
        let world = volume(&self.world.shape).unwrap_or(usize::MAX);
        if objects.is_none_or(|cells| cells > world) {
            bail!(
                "objects.count = {}: {} objects of shape {:?} cover more than the {world} cells of world.shape {:?}, so they cannot be placed without overlap",
                self.objects.count,
                self.objects.count,
                self.objects.shape,
                self.world.shape
            );
        }
        Ok(d)
    }

    /// Checks `objects.p_rotate` (a probability, 0 in 1D) and
    /// `matching.rotations` (not in 1D, a sensor square in axes 0 and 1).
    fn validate_rotations(&self, d: usize) -> Result<()> {
        let p_rotate = self.objects.p_rotate;
        if !(0.0..=1.0).contains(&p_rotate) {
            bail!("objects.p_rotate = {p_rotate} is not a probability in [0, 1]");
        }
        if d == 1 && p_rotate > 0.0 {
            bail!(
                "objects.p_rotate: objects turn in the plane of axes 0 and 1, which a 1D world does not have"
            );
        }
        if self.matching.rotations {
            if d == 1 {
                bail!(
                    "matching.rotations: states turn in the plane of axes 0 and 1, which a 1D world does not have"
                );
            }
            let shape = &self.sensor.shape;
            if shape[0] != shape[1] {
                bail!(
                    "matching.rotations: a turned state fits the sensor only if it is square in axes 0 and 1, but sensor.shape is {shape:?}"
                );
            }
        }
        Ok(())
    }

    /// Validates ([`Config::validate`]) and calls `f` with the world's
    /// dimension `D` ([`with_dimension`]).
    pub fn dispatch<F: ForDimension<Output = Result<T>>, T>(&self, f: F) -> Result<T> {
        with_dimension(self.validate()?, f).expect("Config::dimension admits 1, 2 or 3 axes")
    }

    /// The world's dimension (1, 2 or 3), checked to agree across world, objects and sensor.
    pub fn dimension(&self) -> Result<usize> {
        let d = self.world.shape.len();
        if !DIMENSIONS.contains(&d) {
            bail!("world.shape: a world has 1, 2 or 3 axes, not {d}");
        }
        for (key, shape) in [
            ("objects.shape", &self.objects.shape),
            ("sensor.shape", &self.sensor.shape),
        ] {
            if shape.len() != d {
                bail!(
                    "{key} {shape:?} has {} axes but world.shape {:?} has {d}",
                    shape.len(),
                    self.world.shape
                );
            }
        }
        Ok(d)
    }

    fn filter(&self) -> Result<Filter> {
        Ok(match &self.saliency.filter {
            FilterConfig::Named(name) => match name.as_str() {
                "paper1d" => Filter::Paper1d,
                "paper2d" => Filter::Paper2d,
                "center-surround" => Filter::CenterSurround,
                other => bail!(
                    "saliency.filter: unknown filter `{other}` (paper1d, paper2d, center-surround, or a list of coefficients)"
                ),
            },
            FilterConfig::Coefficients(coefficients) => Filter::Explicit(
                coefficients
                    .iter()
                    .enumerate()
                    .map(|(k, c)| {
                        let key = format!("saliency.filter[{k}]");
                        match c {
                            Coefficient::Number(x) => exact(&key, *x),
                            Coefficient::Fraction(s) => Rational::parse(s).ok_or_else(|| {
                                key_error(&key, format!("`{s}` is not a number or fraction such as \"-3/16\" that 64-bit integers hold exactly"))
                            }),
                        }
                    })
                    .collect::<Result<_>>()?,
            ),
        })
    }

    /// The typed world spec of dimension `D` (call after [`Config::dimension`]).
    /// The world's own invariants (the sensor fits, probabilities, values) are
    /// checked by the world crate when the world is built; [`world_error`]
    /// names their keys.
    pub fn world_spec<const D: usize>(&self) -> Result<WorldSpec<D>> {
        let array = |key: &str, v: &[usize]| -> Result<[usize; D]> {
            <[usize; D]>::try_from(v).map_err(|_| key_error(key, format!("expected {D} axes")))
        };
        let shape = array("world.shape", &self.world.shape)?;
        let sensor = array("sensor.shape", &self.sensor.shape)?;
        let threshold = exact("saliency.threshold", self.saliency.threshold)?;
        let (scale, values) = (self.world.scale, self.world.values);
        // The sensor must fit before its filter can be read for its shape.
        Sensor::new(shape, sensor, values).map_err(world_error)?;
        let coefficients = self.filter()?.coefficients(sensor).map_err(world_error)?;
        let saliency =
            Saliency::new(&coefficients, threshold, scale, values).map_err(world_error)?;
        Ok(WorldSpec {
            shape,
            values,
            objects: vec![array("objects.shape", &self.objects.shape)?; self.objects.count],
            sensor,
            saliency,
            changes: self.scenes.changes,
            p_env: self.scenes.p_env,
            placement_tries: self.objects.placement_tries,
            appearance: self.appearance()?,
        })
    }

    /// The objects' shapes and textures and the environment image, read from
    /// their PNGs (paths relative to the working directory).
    fn appearance<const D: usize>(&self) -> Result<Appearance<D>> {
        let values = self.world.values;
        let shapes = self
            .objects
            .shapes
            .iter()
            .enumerate()
            .map(|(k, name)| {
                let key = format!("objects.shapes[{k}]");
                if is_png(name) {
                    let mask = image::<D>(&key, Path::new(name))?.mask();
                    return Ok(Shape::Mask(planar(mask)));
                }
                Shape::named(name).ok_or_else(|| {
                    key_error(
                        &key,
                        format!(
                            "unknown shape `{name}` ({}, or the path of a PNG mask)",
                            Shape::<D>::NAMES.join(", ")
                        ),
                    )
                })
            })
            .collect::<Result<_>>()?;
        let textures = self
            .objects
            .images
            .iter()
            .enumerate()
            .map(|(k, path)| {
                let texture = image::<D>(&format!("objects.images[{k}]"), path)?;
                Ok(planar(texture.values(values)))
            })
            .collect::<Result<_>>()?;
        let environment = match &self.world.image {
            Some(path) => Some(planar(image::<D>("world.image", path)?.values(values))),
            None if self.world.image_changes != ImageChanges::default() => {
                bail!("world.image_changes: there is no world.image to change")
            }
            None => None,
        };
        Ok(Appearance {
            shapes,
            textures,
            environment,
            image_changes: self.world.image_changes,
            p_rotate: self.objects.p_rotate,
        })
    }
}
