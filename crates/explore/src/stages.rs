//! Where an exploration's time goes: thread time per stage of the scene loop.
//!
//! [`Explorer::batch_timed`](crate::Explorer::batch_timed) times each stage of
//! every scene with one clock read per stage boundary (a few tens of
//! nanoseconds, against ~20 µs per simulation-2 scene), and batches add up
//! their [`Stages`], so the totals are thread time summed over threads.
//!
//! ```
//! use std::time::Duration;
//! use umwelt_explore::Stages;
//! let a = Stages { scan: Duration::from_millis(3), ..Stages::default() };
//! let b = Stages { scan: Duration::from_millis(1), count: Duration::from_millis(2), ..a };
//! let total = a + b;
//! assert_eq!(total.scan, Duration::from_millis(4));
//! assert_eq!(total.total(), Duration::from_millis(6));
//! ```

use std::ops::{Add, AddAssign};
use std::time::{Duration, Instant};

/// Thread time spent in each stage of the scene loop.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stages {
    /// Rendering each scene from its layout: the scene loop's part of stage
    /// `world`.
    pub world: Duration,
    /// Reading the sensor: filter responses everywhere and the states of the
    /// salient positions (fast path only; the literal check reads as it goes).
    pub scan: Duration,
    /// Deciding every transition's validity from what was sensed: stage
    /// `match`.
    pub matching: Duration,
    /// Adding the scene's validity to the counts.
    pub count: Duration,
    /// The batch's observer (e.g. a recorder encoding the scene's messages):
    /// stage `record`.
    pub record: Duration,
}

impl Stages {
    /// The sum over stages.
    pub fn total(&self) -> Duration {
        self.world + self.scan + self.matching + self.count + self.record
    }
}

impl Stages {
    /// These stages with the observer's time counted as counting: without a
    /// real observer, its slot is only the scene loop's bookkeeping.
    pub fn without_observer(self) -> Self {
        Self {
            count: self.count + self.record,
            record: Duration::ZERO,
            ..self
        }
    }
}

impl AddAssign for Stages {
    fn add_assign(&mut self, other: Self) {
        self.world += other.world;
        self.scan += other.scan;
        self.matching += other.matching;
        self.count += other.count;
        self.record += other.record;
    }
}

impl Add for Stages {
    type Output = Self;
    fn add(mut self, other: Self) -> Self {
        self += other;
        self
    }
}

/// A stopwatch read once per stage boundary.
pub(crate) struct Lap(Instant);

impl Lap {
    pub(crate) fn start() -> Self {
        Self(Instant::now())
    }

    /// The time since the previous lap (or the start).
    pub(crate) fn next(&mut self) -> Duration {
        let now = Instant::now();
        let elapsed = now - self.0;
        self.0 = now;
        elapsed
    }
}
