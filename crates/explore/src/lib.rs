//! # umwelt-explore
//!
//! The agent of Laflaquière & Hemion (ICDL 2015) at work: it memorises the
//! salient sensorimotor experiences of its first scene ([`Memory`]), checks
//! every transition `(s_i, Δm_ij, s_j)` in each later scene ([`literal`], the
//! paper's active checking, and [`Matcher`], the fast offset-clique form), and
//! counts in how many scenes each one held ([`Counts`], [`Tally`]). The
//! [`Explorer`] runs batches of scenes across threads and merges their counts
//! exactly.
//!
//! ```
//! use umwelt_explore::{Agent, Algorithm};
//! use umwelt_world::{Appearance, Filter, Rational, Saliency, Scale, WorldSpec};
//! let filter = Filter::Paper2d.coefficients([3, 3]).unwrap();
//! let spec = WorldSpec {
//!     shape: [50, 50],
//!     values: 10,
//!     objects: vec![[20, 20]; 3],
//!     sensor: [3, 3],
//!     saliency: Saliency::new(&filter, Rational::new(2, 5), Scale::MinMax, 10).unwrap(),
//!     changes: 20,
//!     p_env: 0.05,
//!     placement_tries: 10_000,
//!     appearance: Appearance::default(),
//! };
//! let agent = Agent::new(spec, 1, 0).unwrap();
//! let counts = agent.explorer(Algorithm::Fast).batch(0..21, |_| {});
//! let c = counts.probability();
//! // An entry's transition to itself holds wherever its state is seen.
//! assert!(c.diag().iter().all(|&p| p > 0.0));
//! ```

mod counts;
mod explorer;
mod memory;
mod rotation;
mod stages;
mod tolerance;
mod validity;

pub use counts::{CountMatrix, Counts, Tally};
pub use explorer::{Agent, Algorithm, Explored, Explorer, Observation, split};
pub use memory::{Entry, Memory, MemoryMode};
pub use rotation::{TurnMatcher, literal_rotating, turned_cells, turned_memory, turns};
pub use stages::Stages;
pub use tolerance::{Neighbours, Tolerance};
pub use validity::{Matcher, Validity, literal, ones};

use thiserror::Error;
use umwelt_world::WorldError;

/// Why an agent cannot explore.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum ExploreError {
    /// The world is not valid.
    #[error(transparent)]
    World(#[from] WorldError),
    /// The tolerance allows more differing cells than the sensor has.
    #[error("a reading may differ in {cells} cells, but the sensor has {sensor}")]
    Tolerance {
        /// `h`, the cells that may differ.
        cells: usize,
        /// The sensor's cells.
        sensor: usize,
    },
    /// The first scene has no salient position.
    #[error("the first scene has no salient position: lower the threshold or change the filter")]
    EmptyMemory,
}
