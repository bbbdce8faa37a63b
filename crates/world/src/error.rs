//! Errors of world construction, each naming the configuration key at fault.

use thiserror::Error;

/// Why a world cannot be built as specified.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum WorldError {
    /// An axis of the world has no element.
    #[error("world.shape {0:?} has an empty axis")]
    EmptyWorld(Vec<usize>),
    /// Fewer than two element values.
    #[error("world.values = {0}: at least 2 values are needed")]
    TooFewValues(u8),
    /// The sensor does not fit in the world.
    #[error("sensor.shape {sensor:?} does not fit in world.shape {world:?}")]
    SensorTooLarge {
        /// Sensor extent.
        sensor: Vec<usize>,
        /// World extent.
        world: Vec<usize>,
    },
    /// More sensor positions than scans can index.
    #[error("world.shape {0:?} has more than 2^31 sensor positions")]
    TooManyPositions(Vec<usize>),
    /// The packed state key would need more than 128 bits.
    #[error(
        "sensor.shape: {cells} cells with values 1..={values} exceed the 128-bit sensory state key"
    )]
    StateTooLarge {
        /// Number of sensor cells.
        cells: usize,
        /// Largest element value.
        values: u8,
    },
    /// An object does not fit in the world.
    #[error("objects.shape {object:?} does not fit in world.shape {world:?}")]
    ObjectTooLarge {
        /// Object extent.
        object: Vec<usize>,
        /// World extent.
        world: Vec<usize>,
    },
    /// The objects could not be placed without overlap in the first scene.
    #[error(
        "objects: {count} objects of shape {shape:?} could not be placed without overlap in \
         world.shape {world:?} within {tries} tries (objects.placement_tries)"
    )]
    Placement {
        /// Number of objects.
        count: usize,
        /// Shape of the first object.
        shape: Vec<usize>,
        /// World extent.
        world: Vec<usize>,
        /// Tries made.
        tries: u32,
    },
    /// The filter does not match the sensor.
    #[error("saliency.filter {filter} needs a sensor of {needs}, but sensor.shape is {sensor:?}")]
    FilterShape {
        /// The filter given.
        filter: String,
        /// What it needs.
        needs: String,
        /// The sensor's shape.
        sensor: Vec<usize>,
    },
    /// The filter or threshold cannot be evaluated exactly in 64-bit integers.
    #[error(
        "saliency: filter and threshold are too fine to be evaluated exactly in 32-bit integers"
    )]
    InexactSaliency,
    /// No state can exceed the threshold.
    #[error(
        "saliency.threshold = {threshold} leaves no salient state: the filter's largest response is {max}"
    )]
    NoSalientState {
        /// The threshold.
        threshold: f64,
        /// The largest response, in intensity units.
        max: f64,
    },
    /// A probability outside `[0, 1]`.
    #[error("{key} = {value} is not a probability in [0, 1]")]
    Probability {
        /// The key.
        key: &'static str,
        /// The value given.
        value: f64,
    },
}
