//! Where a run's time and memory go: seconds per stage, peak resident memory,
//! the `--profile` table and the `--trace` Chrome trace.
//!
//! The stages are those of the paper's pipeline: building the **world** (its
//! plan, the first scene's memory, and rendering every later scene), the
//! sensor's **scan** of each scene, the **match** that decides every
//! transition's validity, the **count** that adds it up, the **merge** of the
//! batches' counts into C, the spectral **cluster**ing, the MCAP **record**ing
//! and the **output** files.
//!
//! Exploration runs its per-scene stages interleaved on every thread. Their
//! thread times ([`umwelt_explore::Stages`]) share out the exploration's wall
//! time in proportion ([`Timing::add_exploration`]), so the stages of a run add
//! up to its wall time, and [`Timing::utilisation`] says how busy the threads
//! were meanwhile.
//!
//! ```
//! use std::time::Duration;
//! use umwelt::explore::Stages;
//! use umwelt::profile::{Stage, Timing};
//! let mut timing = Timing::default();
//! timing[Stage::World] = 0.5;
//! let stages = Stages {
//!     scan: Duration::from_millis(300),
//!     matching: Duration::from_millis(900),
//!     ..Stages::default()
//! };
//! // 1.2 thread-seconds within 1 s on 2 threads: 60 % busy.
//! timing.add_exploration(1.0, &stages, 2);
//! assert!((timing[Stage::Match] - 0.75).abs() < 1e-12);
//! assert!((timing.sum() - 1.5).abs() < 1e-12);
//! assert!((timing.utilisation.unwrap() - 0.6).abs() < 1e-12);
//! ```

use std::fmt::Write as _;
use std::fs::File;
use std::ops::{Index, IndexMut};
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use serde::Serialize;
use serde::ser::{SerializeMap, Serializer};
pub use tracing_chrome::FlushGuard;
use tracing_chrome::{ChromeLayerBuilder, TraceStyle};
use tracing_subscriber::prelude::*;
use umwelt_explore::Stages;

/// A stage of the pipeline.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// The world, its plan and memory; rendering each scene.
    World,
    /// Sensor responses and salient states of each scene.
    Scan,
    /// Validity of every transition in each scene.
    Match,
    /// Adding each scene's validity to the counts.
    Count,
    /// Adding the batches' counts into C and its snapshots.
    Merge,
    /// Spectral clustering of C, its reordering and the metrics.
    Cluster,
    /// Encoding and writing the MCAP log.
    Record,
    /// Writing the arrays, the figures and the summary.
    Output,
}

impl Stage {
    /// Every stage, in pipeline order.
    pub const ALL: [Stage; 8] = [
        Stage::World,
        Stage::Scan,
        Stage::Match,
        Stage::Count,
        Stage::Merge,
        Stage::Cluster,
        Stage::Record,
        Stage::Output,
    ];

    /// The stage's `tracing` span, named after it.
    pub fn span(self) -> tracing::Span {
        match self {
            Stage::World => tracing::info_span!("world"),
            Stage::Scan => tracing::info_span!("scan"),
            Stage::Match => tracing::info_span!("match"),
            Stage::Count => tracing::info_span!("count"),
            Stage::Merge => tracing::info_span!("merge"),
            Stage::Cluster => tracing::info_span!("cluster"),
            Stage::Record => tracing::info_span!("record"),
            Stage::Output => tracing::info_span!("output"),
        }
    }

    /// The stage's name, as in `summary.json` and the `*_seconds` columns.
    pub fn name(self) -> &'static str {
        match self {
            Stage::World => "world",
            Stage::Scan => "scan",
            Stage::Match => "match",
            Stage::Count => "count",
            Stage::Merge => "merge",
            Stage::Cluster => "cluster",
            Stage::Record => "record",
            Stage::Output => "output",
        }
    }
}

/// Wall seconds per stage; serialised as `{"world": s, …, "output": s,
/// "total": s, "utilisation": u}`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Timing {
    seconds: [f64; 8],
    /// The whole run's wall seconds, timed on its own clock: the stages should
    /// add up to it, less the few steps between them.
    pub total: f64,
    /// During exploration, the stages' thread time over (wall time × threads):
    /// 1 when every thread was busy throughout.
    pub utilisation: Option<f64>,
}

impl Index<Stage> for Timing {
    type Output = f64;
    fn index(&self, stage: Stage) -> &f64 {
        &self.seconds[stage as usize]
    }
}

impl IndexMut<Stage> for Timing {
    fn index_mut(&mut self, stage: Stage) -> &mut f64 {
        &mut self.seconds[stage as usize]
    }
}

impl Timing {
    /// The sum over stages.
    pub fn sum(&self) -> f64 {
        self.seconds.iter().sum()
    }

    /// Runs `work` as `stage`: inside the stage's span, adding its wall
    /// seconds to the stage.
    pub fn time<T>(&mut self, stage: Stage, work: impl FnOnce() -> T) -> T {
        let _span = stage.span().entered();
        let clock = Instant::now();
        let result = work();
        self[stage] += clock.elapsed().as_secs_f64();
        result
    }

    /// The exploration's seconds: stages `world`, `scan`, `match` and `count`.
    pub fn exploration(&self) -> f64 {
        [Stage::World, Stage::Scan, Stage::Match, Stage::Count]
            .iter()
            .map(|&stage| self[stage])
            .sum()
    }

    /// Shares an exploration's `wall` seconds out among its stages in
    /// proportion to their thread time (rendering goes to the world, the
    /// observer to the recording), and notes the threads' utilisation.
    pub fn add_exploration(&mut self, wall: f64, stages: &Stages, threads: usize) {
        let busy = stages.total().as_secs_f64();
        if busy <= 0.0 {
            self[Stage::Match] += wall;
            return;
        }
        for (stage, time) in [
            (Stage::World, stages.world),
            (Stage::Scan, stages.scan),
            (Stage::Match, stages.matching),
            (Stage::Count, stages.count),
            (Stage::Record, stages.record),
        ] {
            self[stage] += wall * time.as_secs_f64() / busy;
        }
        self.utilisation = Some(busy / (wall * threads as f64)).filter(|u| u.is_finite());
    }

    /// The `--profile` table: stage, seconds, share of the total and
    /// throughput (the total's share is how much of it the stages cover), for `scenes` scenes of `transitions` transitions each.
    pub fn table(&self, scenes: usize, transitions: usize) -> String {
        let total = self.total;
        let checked = (scenes * transitions) as f64;
        let rate = |count: f64, seconds: f64| {
            if seconds > 0.0 {
                format!("{}/s", si(count / seconds))
            } else {
                "-".into()
            }
        };
        let mut text = format!(
            "{:<8} {:>10} {:>7}  throughput\n",
            "stage", "seconds", "share"
        );
        for stage in Stage::ALL {
            let seconds = self[stage];
            let throughput = match stage {
                Stage::World | Stage::Scan | Stage::Record => {
                    format!("{} scenes", rate(scenes as f64, seconds))
                }
                Stage::Match | Stage::Count => {
                    format!("{} transitions", rate(checked, seconds))
                }
                Stage::Merge | Stage::Cluster | Stage::Output => String::new(),
            };
            let share = if total > 0.0 { seconds / total } else { 0.0 };
            let _ = writeln!(
                text,
                "{:<8} {seconds:>10.6} {:>6.1}%  {throughput}",
                stage.name(),
                100.0 * share
            );
        }
        let covered = if total > 0.0 { self.sum() / total } else { 0.0 };
        let _ = write!(
            text,
            "{:<8} {total:>10.6} {:>6.1}%  {} scenes, {} transitions checked",
            "total",
            100.0 * covered,
            rate(scenes as f64, total),
            rate(checked, total)
        );
        if let Some(u) = self.utilisation {
            let _ = write!(
                text,
                "\nexploration kept the threads {:.0}% busy",
                100.0 * u
            );
        }
        text
    }
}

impl Serialize for Timing {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(Stage::ALL.len() + 2))?;
        for stage in Stage::ALL {
            map.serialize_entry(stage.name(), &self[stage])?;
        }
        map.serialize_entry("total", &self.total)?;
        map.serialize_entry("utilisation", &self.utilisation)?;
        map.end()
    }
}

/// A number with an SI prefix, e.g. `48.3 k`, `1.20 G`.
fn si(x: f64) -> String {
    let (value, prefix) = [(1e9, "G"), (1e6, "M"), (1e3, "k")]
        .into_iter()
        .find(|&(scale, _)| x >= scale)
        .map_or((x, ""), |(scale, prefix)| (x / scale, prefix));
    format!("{value:.3} {prefix}")
}

/// The process's peak resident memory in bytes (`VmHWM` of
/// `/proc/self/status`), where the system reports it.
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Writes every span of the process to `path` in the Chrome trace-event format
/// (Perfetto, chrome://tracing), one track per thread, until the guard drops.
/// Without it, spans cost one relaxed atomic load each.
pub fn trace(path: &Path) -> Result<FlushGuard> {
    let file =
        File::create(path).with_context(|| format!("--trace: cannot create {}", path.display()))?;
    let (layer, guard) = ChromeLayerBuilder::new()
        .writer(file)
        .trace_style(TraceStyle::Threaded)
        .include_args(true)
        .build();
    tracing_subscriber::registry()
        .with(layer)
        .try_init()
        .context("--trace: a tracing subscriber is already installed")?;
    Ok(guard)
}

/// A progress bar over `len` items named `unit` (hidden unless `enabled`;
/// indicatif draws on stderr only when it is a terminal).
pub fn progress_bar(len: u64, unit: &str, enabled: bool) -> indicatif::ProgressBar {
    if !enabled {
        return indicatif::ProgressBar::hidden();
    }
    indicatif::ProgressBar::new(len).with_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{bar:40}} {{pos}}/{{len}} {unit}  {{per_sec}}  eta {{eta}}"
        ))
        .expect("valid template"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_take_the_largest_prefix_below_them() {
        assert_eq!(si(950.0), "950.000 ");
        assert_eq!(si(48_300.0), "48.300 k");
        assert_eq!(si(1.2e9), "1.200 G");
    }

    #[test]
    fn an_idle_exploration_goes_to_matching_and_the_table_has_no_rate_for_zero_time() {
        let mut timing = Timing::default();
        timing.add_exploration(0.25, &Stages::default(), 2);
        assert_eq!(timing[Stage::Match], 0.25);
        assert_eq!(timing.utilisation, None);
        timing.total = 0.5;
        let table = timing.table(10, 100);
        let row = |name: &str| {
            table
                .lines()
                .find(|l| l.starts_with(name))
                .unwrap()
                .to_string()
        };
        assert!(row("match").contains("4.000 k/s transitions"), "{table}");
        assert!(row("scan").contains("- scenes"), "{table}");
        assert!(row("total").contains("50.0%"), "{table}");
    }
}
