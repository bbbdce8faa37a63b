//! What a run or a study will hold in memory, estimated before it allocates,
//! against the memory it may use: `--max-memory`, or else what the system
//! reports available (`MemAvailable` in `/proc/meminfo`).
//!
//! Two checks, each before the allocations it covers: [`world_bytes`] from the
//! configuration alone (grids, scene plan and matcher tables of every thread),
//! before the world is built; [`peak_bytes`] once the first scene has fixed
//! the memory's `n` entries (the `n × n` matrices of
//! counting, merging, clustering and outputs), before the exploration. A run over budget is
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

use umwelt_explore::{CountMatrix, Tally};
use umwelt_figures::MAX_BLOCKS;

use crate::agent::LARGE;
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
            world_bytes(
                shape,
                sensor,
                config.objects.count,
                scenes,
                (threads, config.matching.rotations),
            ),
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
/// `P_k` sensor positions per axis), and with rotation-aware matching
/// (`rotations`) three more, one per turned memory (spanning, at most, the
/// larger of `P_0` and `P_1` on both axes 0 and 1); once, the scene plan.
pub fn world_bytes(
    shape: &[usize],
    sensor: &[usize],
    objects: usize,
    scenes: u64,
    (threads, rotations): (usize, bool),
) -> u64 {
    let cells = product(shape.iter().copied());
    let positions: Vec<usize> = shape
        .iter()
        .zip(sensor)
        .map(|(&s, &c)| s.saturating_sub(c) + 1)
        .collect();
    let offsets = product(positions.iter().map(|&p| 2 * p - 1));
    let turned = match rotations {
        false => 0,
        true => {
            let widest = positions.iter().take(2).copied().max().unwrap_or(1);
            let span = |(k, &p): (usize, &usize)| 2 * if k < 2 { widest } else { p } - 1;
            product(positions.iter().enumerate().map(span)).saturating_mul(3)
        }
    };
    let per_thread = cells
        .saturating_mul(2)
        .saturating_add(product(positions.iter().copied()).saturating_mul(8))
        .saturating_add(offsets.saturating_add(turned).saturating_mul(8));
    let plan = scenes.saturating_mul(64 + 16 * objects as u64 * shape.len() as u64);
    per_thread
        .saturating_mul(threads as u64)
        .saturating_add(plan)
}

/// What one agent holds at its peak for an `n`-entry memory over `scenes`
/// scenes, with `snapshots` snapshots of the counts kept along the way,
/// `threads` exploring threads, C clustered as a dense matrix or not
/// ([`crate::agent::dense`]), and the outputs of a run in `dimension` axes
/// (`None` for a study agent, which writes none).
///
/// Per memory pair: the total counts, in the type that holds the scenes (1,
/// 2 or 4 bytes), and the largest of what the stages add in turn: the
/// exploration one bit-sliced tally per thread ([`Tally::bits_per_pair`]:
/// `⌈log₂(s+1)⌉ + 3` bits per pair for `s` scenes) and its scene's validity
/// (1 bit per pair), the dense clustering C and its affinity (`f64` each), the
/// outputs below [`LARGE`] entries C (`f64`) then T (`i32` per axis). Per
/// snapshot, its block sums ([`crate::panels::Snapshot`]: an `i64` per block,
/// at most [`MAX_BLOCKS`]² blocks). The kNN affinity and the downsampled
/// figures are `O(n)` and `O(pixels)`, left out.
pub fn peak_bytes(
    n: usize,
    scenes: usize,
    snapshots: usize,
    threads: usize,
    dense: bool,
    dimension: Option<usize>,
) -> u64 {
    let kept = CountMatrix::element_bytes_for(saturate(scenes)) as u64 * 8;
    let exploring = threads as u64 * (u64::from(Tally::bits_per_pair(saturate(scenes))) + 1);
    let clustering = if dense { 16 * 8 } else { 0 };
    let output = match dimension {
        Some(d) if n < LARGE => 8u64.max(4 * d as u64) * 8,
        _ => 0,
    };
    let blocks = n.min(MAX_BLOCKS) as u64;
    let snapshots = (snapshots as u64).saturating_mul(blocks * blocks * 8);
    eighths(n, kept + exploring.max(clustering).max(output)).saturating_add(snapshots)
}

/// What an MPI run's rank 0 holds beside [`peak_bytes`] for an `n`-entry
/// memory over `scenes` scenes: at one snapshot end at a time, its counts in
/// the type that holds every rank's scenes and their sum over the ranks.
pub fn mpi_reduction_bytes(n: usize, scenes: usize) -> u64 {
    let kept = CountMatrix::element_bytes_for(saturate(scenes)) as u64 * 8;
    eighths(n, kept).saturating_mul(2)
}

/// `scenes` as `u32`, saturating.
fn saturate(scenes: usize) -> u32 {
    u32::try_from(scenes).unwrap_or(u32::MAX)
}

/// `n²` pairs at `per_pair` eighths of a byte each, saturating.
fn eighths(n: usize, per_pair: u64) -> u64 {
    (n as u64).saturating_mul(n as u64).saturating_mul(per_pair) / 8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_large_run_holds_under_twelve_bytes_per_pair_and_a_small_one_pays_for_dense_c() {
        // Snapshots after scenes 1, 5 and 50.
        let snapshots = 3;
        // sim2: u16 counts, then C and its affinity; three snapshots of an
        // i64 per entry.
        let small = peak_bytes(327, 351, snapshots, 2, true, Some(2));
        assert_eq!(small, 327 * 327 * (2 + 16) + 3 * 327 * 327 * 8);
        // 300²: no dense matrix; two threads' tallies (9 high and 3 low bit
        // planes) and validity bits while exploring; snapshots of 640² blocks.
        let n = 12_857u64;
        let large = peak_bytes(n as usize, 351, snapshots, 2, false, Some(2));
        assert_eq!(large, n * n * (16 + 2 * (12 + 1)) / 8 + 3 * 640 * 640 * 8);
        // Over MPI, rank 0 also holds u16 counts twice while it reduces.
        assert_eq!(mpi_reduction_bytes(n as usize, 351), n * n * 2 * 2);
        assert!(large <= 6 * n * n);
        // A study agent keeps no snapshot and writes nothing.
        assert_eq!(peak_bytes(327, 351, 0, 1, true, None), 327 * 327 * 18);
    }

    #[test]
    fn rotation_aware_matching_adds_three_turned_offset_tables_per_thread() {
        // sim2: 48 × 48 positions, offsets 95 × 95; a 40 × 30 world turns into 40 × 40 spans.
        let plain = world_bytes(&[50, 50], &[3, 3], 3, 351, (2, false));
        let turning = world_bytes(&[50, 50], &[3, 3], 3, 351, (2, true));
        assert_eq!(turning - plain, 2 * 3 * 95 * 95 * 8);
        let plain = world_bytes(&[42, 32], &[3, 3], 3, 351, (1, false));
        let turning = world_bytes(&[42, 32], &[3, 3], 3, 351, (1, true));
        assert_eq!(turning - plain, 3 * 79 * 79 * 8);
    }
}
