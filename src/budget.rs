//! What a run or a study will hold in memory, estimated before it allocates,
//! against the memory it may use: `--max-memory`, or else what the system
//! reports available (`MemAvailable` in `/proc/meminfo`).
//!
//! Two checks, each before the allocations it covers: [`world_bytes`] from the
//! configuration alone (grids, scene plan and matcher tables of every thread),
//! before the world is built; [`memory_bytes`] once the first scene has fixed
//! the memory's `n` entries (the `n × n` matrices of counting, merging,
//! clustering and outputs), before the exploration. A run over budget is
//! refused with one line that names the estimate, the limit and the keys that
//! set the size.
//!
//! ```
//! use umwelt::budget::{Budget, parse_size};
//! assert_eq!(parse_size("1.5G").unwrap(), 1_610_612_736);
//! let budget = Budget::new(Some(parse_size("1M").unwrap()));
//! assert!(budget.check(1_000, || "tiny".into()).is_ok());
//! let refused = budget.check(2 << 20, || "the memory's 512 entries".into()).unwrap_err();
//! assert!(refused.to_string().contains("2.0 MiB"));
//! ```

use anyhow::{Result, anyhow, bail};

use crate::config::Config;

/// The memory a run may use, and where that limit comes from.
#[derive(Clone, Copy, Debug)]
pub struct Budget {
    /// Bytes.
    pub limit: u64,
    /// `--max-memory` given (true) or the system's available memory (false).
    pub explicit: bool,
}

impl Budget {
    /// `--max-memory` if given, else the memory available now (unlimited
    /// where the system does not say).
    pub fn new(max_memory: Option<u64>) -> Self {
        match max_memory {
            Some(limit) => Self {
                limit,
                explicit: true,
            },
            None => Self {
                limit: available_bytes().unwrap_or(u64::MAX),
                explicit: false,
            },
        }
    }

    /// Refuses `bytes` (saturated estimates included) above the limit; `what`
    /// says what needs them.
    pub fn check(&self, bytes: u64, what: impl FnOnce() -> String) -> Result<()> {
        if bytes > self.limit {
            let limit = if self.explicit {
                format!("--max-memory is {}", human(self.limit))
            } else {
                format!(
                    "{} is available (raise it with --max-memory)",
                    human(self.limit)
                )
            };
            bail!("{} needs about {}, but {limit}", what(), human(bytes));
        }
        Ok(())
    }
}

impl Budget {
    /// Checks [`world_bytes`] of `config` with the current worker threads.
    pub fn check_world(&self, config: &Config) -> Result<()> {
        let threads = rayon::current_num_threads();
        let scenes = config.scenes.changes as u64 + 1;
        let (shape, sensor) = (&config.world.shape, &config.sensor.shape);
        self.check(
            world_bytes(shape, sensor, config.objects.count, scenes, threads),
            || {
                format!(
                    "world.shape {shape:?} with sensor.shape {sensor:?} over {scenes} scenes on {threads} threads"
                )
            },
        )
    }
}

/// `MemAvailable` from `/proc/meminfo`, in bytes.
fn available_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// Bytes as `12.3 GiB`.
pub fn human(bytes: u64) -> String {
    let units = ["bytes", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut value = bytes as f64;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < units.len() {
        value /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{bytes} bytes")
    } else {
        format!("{value:.1} {}", units[unit])
    }
}

/// Parses a size: bytes, or a number with `K`, `M`, `G` or `T` (powers of 1024;
/// `KiB`, `MB`, … are read the same).
pub fn parse_size(text: &str) -> Result<u64> {
    let t = text.trim();
    let split = t.find(|c: char| c.is_ascii_alphabetic()).unwrap_or(t.len());
    let (number, unit) = t.split_at(split);
    let scale: u64 = match unit
        .trim()
        .to_ascii_uppercase()
        .trim_end_matches(['B', 'I'])
    {
        "" => 1,
        "K" => 1 << 10,
        "M" => 1 << 20,
        "G" => 1 << 30,
        "T" => 1 << 40,
        _ => bail!("--max-memory `{text}`: expected bytes or a size such as 512M or 4G"),
    };
    let number: f64 = number
        .trim()
        .parse()
        .map_err(|_| anyhow!("--max-memory `{text}`: expected a size such as 512M or 4G"))?;
    let bytes = number * scale as f64;
    if !(bytes.is_finite() && bytes >= 1.0 && bytes < u64::MAX as f64) {
        bail!("--max-memory `{text}`: expected a size of at least one byte");
    }
    Ok(bytes as u64)
}

/// The product of `values`, saturating at `u64::MAX`.
fn product(values: impl IntoIterator<Item = usize>) -> u64 {
    values
        .into_iter()
        .fold(1u64, |p, v| p.saturating_mul(v as u64))
}

/// What the world of one agent holds, before its memory is known: per thread
/// (`threads` explore at once) a scene and its environment, the filter
/// responses and the matcher's offset table (`Π (2 P_k − 1)` slots of 8 bytes,
/// `P_k` sensor positions per axis); once, the scene plan.
pub fn world_bytes(
    shape: &[usize],
    sensor: &[usize],
    objects: usize,
    scenes: u64,
    threads: usize,
) -> u64 {
    let cells = product(shape.iter().copied());
    let positions: Vec<usize> = shape
        .iter()
        .zip(sensor)
        .map(|(&s, &c)| s.saturating_sub(c) + 1)
        .collect();
    let offsets = product(positions.iter().map(|&p| 2 * p - 1));
    let per_thread = cells
        .saturating_mul(2)
        .saturating_add(product(positions.iter().copied()).saturating_mul(8))
        .saturating_add(offsets.saturating_mul(8));
    let plan = scenes.saturating_mul(64 + 16 * objects as u64 * shape.len() as u64);
    per_thread
        .saturating_mul(threads as u64)
        .saturating_add(plan)
}

/// Bytes per memory pair that a run holds at its peak, for `batches` count
/// matrices (`u32`, one per batch until they are merged), `snapshots` merged
/// ones, C and the clustering's dense affinity (`f64` each), the motor
/// transitions `T` (`i32` per axis) and a copy for the figures.
pub fn run_pair_bytes(batches: usize, snapshots: usize, dimension: usize) -> u64 {
    4 * (batches + snapshots) as u64 + 8 + 8 + 4 * dimension as u64 + 8
}

/// Bytes per memory pair of one study agent: its counts, C and the affinity.
pub const STUDY_PAIR_BYTES: u64 = 4 + 8 + 8;

/// What `n` memory entries cost at `pair_bytes` per pair, with `copies` agents
/// at once.
pub fn memory_bytes(n: usize, pair_bytes: u64, copies: usize) -> u64 {
    (n as u64)
        .saturating_mul(n as u64)
        .saturating_mul(pair_bytes)
        .saturating_mul(copies as u64)
}
