//! # umwelt-world
//!
//! The simulated worlds of Laflaquière & Hemion (ICDL 2015), in any dimension
//! through one generic code path (`const D: usize`): grids of element values
//! `1..=V`, environments drawn uniformly, objects as boxes of fixed random
//! values pasted over them, the scene-change process, the box-shaped sensor
//! and its motor positions, and the exact saliency test. Every random draw
//! comes from a stream keyed by `(seed, agent, scene, purpose)`.
//!
//! ```
//! use umwelt_world::{Appearance, Filter, Rational, Saliency, Scale, SceneBuffer, World, WorldSpec};
//! // Simulation 2 of the paper: a 50×50 world with three 20×20 objects.
//! let filter = Filter::Paper2d.coefficients([3, 3]).unwrap();
//! let spec = WorldSpec {
//!     shape: [50, 50],
//!     values: 10,
//!     objects: vec![[20, 20]; 3],
//!     sensor: [3, 3],
//!     saliency: Saliency::new(&filter, Rational::new(2, 5), Scale::MinMax, 10).unwrap(),
//!     changes: 350,
//!     p_env: 0.05,
//!     placement_tries: 10_000,
//!     appearance: Appearance::default(),
//! };
//! let world = World::new(spec, 1, 0).unwrap();
//! let plan = world.plan().unwrap();
//! let mut scenes = SceneBuffer::new(&world);
//! let scene = scenes.render(&plan[0]);
//! let salient = world.sensor().salient_map(scene, world.saliency());
//! assert_eq!(salient.len(), 48 * 48);
//! assert!(salient.iter().any(|&s| s));
//! ```

mod dimension;
mod error;
mod grid;
mod image;
mod noise;
mod saliency;
mod scene;
mod sensor;
mod shape;
mod stream;
mod turn;

pub use dimension::{DIMENSIONS, ForDimension, with_dimension};
pub use error::{ImageOf, WorldError};
pub use grid::{Grid, boxes_overlap, strides, unravel, volume};
pub use image::{Image, ImageError};
pub use noise::{Noise, NoiseKind, NoiseSpec, SceneNoise};
pub use saliency::{Filter, Rational, Saliency, Scale};
pub use scene::{Layout, SceneBuffer, Truth, World, WorldSpec};
pub use sensor::{Motor, ScanBuffer, Sensor, State};
pub use shape::{Appearance, ImageChanges, Shape};
pub use stream::{Purpose, key, mix, stream};
pub use turn::Turn;
