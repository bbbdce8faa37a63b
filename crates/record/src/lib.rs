//! # umwelt-record
//!
//! MCAP logs of every sensorimotor triplet `(s_i, Δm_ij, s_j)` an umwelt agent
//! checks, and their replay. A log holds the run's configuration and seed, the
//! world (geometry, values, the exact saliency test, the objects, and how the
//! agent senses it: its sensor noise and matching tolerance), the memory of
//! the first scene (what the sensor read there), every environment once,
//! every scene (object placements, paste order, environment id: its element
//! values are its environment's with the objects pasted) with every
//! triplet's outcome in it and its counts, and
//! the final counts: enough to rebuild `C` without the configuration or the
//! code that drew the scenes. Scenes are logged as the world is, before
//! noise: replay reads them through the noise rebuilt from its spec, the
//! logged agent and the seed. For viewers, each scene is also a Foxglove
//! image with its salient positions and object boxes drawn over it
//! ([`foxglove`]), scene `k` at log time `k ×` [`RecordOptions::scene_period`].
//!
//! - [`Recorder`] writes a log while the explorer runs: each batch's observer
//!   encodes its scenes on the batch's thread, one writer thread compresses
//!   ([`Compression`]: LZ4 by default) and writes, to a temporary name renamed to the log's path when
//!   the recording is finished. Recording changes no result. A scene's
//!   outcomes are stored as its offset cliques (the entries sensed at a common
//!   offset: a transition holds iff its two entries share one), or, from the
//!   literal algorithm, as the non-zero 64-bit words of the upper triangle of
//!   its symmetric bit matrix, diagonal included.
//! - [`replay`] reads a log and rebuilds the counts three ways (from the logged
//!   outcomes, by re-checking the logged scenes, and as logged); a cut,
//!   corrupt, inconsistent or foreign log is an error naming the damage and
//!   the scenes recoverable ([`ReplayError::is_bad_input`] tells it from a
//!   file that cannot be read).
//! - [`schema`] declares umwelt's messages: protobuf, each MCAP schema carrying its
//!   `FileDescriptorSet`, so standard MCAP readers (Foxglove, the `mcap` Python
//!   package) decode every message; [`foxglove`] holds the published Foxglove
//!   schemas of the image topics. The workspace README ("Replayable MCAP logs") describes the layout.
//!
//! ```
//! use umwelt_explore::{Agent, Algorithm, Counts, split};
//! use umwelt_record::{Recorder, replay};
//! use umwelt_world::{Appearance, Filter, Rational, Saliency, Scale, WorldSpec};
//! let filter = Filter::Paper1d.coefficients([3]).unwrap();
//! let spec = WorldSpec {
//!     shape: [60],
//!     values: 10,
//!     objects: vec![[15]],
//!     sensor: [3],
//!     saliency: Saliency::new(&filter, Rational::new(2, 5), Scale::MinMax, 10).unwrap(),
//!     changes: 30,
//!     p_env: 0.0,
//!     placement_tries: 100,
//!     appearance: Appearance::default(),
//! };
//! let agent = Agent::new(spec, 1, 0).unwrap();
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("run.mcap");
//!
//! let recorder = Recorder::create(&path, r#"{"world": "tiny"}"#, 1, &agent).unwrap();
//! let scenes = agent.plan.len();
//! let batches = split(scenes, &[], 8);
//! let explorer = agent.explorer(Algorithm::Fast);
//! let explored = explorer.explore_with(&batches, &[scenes], &|_| {}, |range| recorder.observer(range));
//! let counts = &explored.counts[0];
//! let stats = recorder.finish(counts, r#"{"note": "done"}"#).unwrap();
//! assert_eq!(stats.scenes, 31);
//!
//! let replayed = replay(&path).unwrap();
//! assert!(replayed.agrees());
//! assert_eq!(&replayed.logged, counts);
//! assert_eq!((replayed.dimension, replayed.scenes), (1, 31));
//! ```

pub mod foxglove;
mod read;
mod recorder;
mod replay;
pub mod schema;

pub use read::Damage;
pub use recorder::{
    BYTES_PER_SEND, Compression, DEFAULT_SCENE_PERIOD, RecordError, RecordOptions, RecordStats,
    Recorder, partial_path,
};
pub use replay::{Replay, ReplayError, replay};
