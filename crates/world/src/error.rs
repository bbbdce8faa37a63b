//! Errors of world construction. They name the world's parts (the sensor, the
//! objects, the filter), not how a caller configures them: the command line
//! maps each to its configuration key.

use thiserror::Error;

/// Why a world cannot be built as specified.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum WorldError {
    /// An axis of the world has no element.
    #[error("the world's shape {0:?} has an empty axis")]
    EmptyWorld(Vec<usize>),
    /// Fewer than two element values.
    #[error("{0} element values: at least 2 are needed")]
    TooFewValues(u8),
    /// The sensor does not fit in the world.
    #[error("the sensor {sensor:?} does not fit in the world {world:?}")]
    SensorTooLarge {
        /// Sensor extent.
        sensor: Vec<usize>,
        /// World extent.
        world: Vec<usize>,
    },
    /// More sensor positions, or world elements, than scans can index.
    #[error("the world {0:?} has more than 2^31 sensor positions or 2^32 elements")]
    TooManyPositions(Vec<usize>),
    /// The packed state key would need more than 128 bits.
    #[error("{cells} sensor cells with values 1..={values} exceed the 128-bit sensory state key")]
    StateTooLarge {
        /// Number of sensor cells.
        cells: usize,
        /// Largest element value.
        values: u8,
    },
    /// An object does not fit in the world.
    #[error("an object of shape {object:?} does not fit in the world {world:?}")]
    ObjectTooLarge {
        /// Object extent.
        object: Vec<usize>,
        /// World extent.
        world: Vec<usize>,
    },
    /// The objects could not be placed without overlap in the first scene.
    #[error(
        "{count} objects of shape {shape:?} could not be placed without overlap in the world \
         {world:?} within {tries} tries"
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
    #[error("the filter {filter} needs a sensor of {needs}, but the sensor is {sensor:?}")]
    FilterShape {
        /// The filter given.
        filter: String,
        /// What it needs.
        needs: String,
        /// The sensor's shape.
        sensor: Vec<usize>,
    },
    /// The filter or threshold cannot be evaluated exactly in 64-bit integers.
    #[error("the filter and threshold are too fine to be evaluated exactly in 32-bit integers")]
    InexactSaliency,
    /// No state can exceed the threshold.
    #[error(
        "the threshold {threshold} leaves no salient state: the filter's largest response is {max}"
    )]
    NoSalientState {
        /// The threshold.
        threshold: f64,
        /// The largest response, in intensity units.
        max: f64,
    },
    /// The probability that the environment changes is outside `[0, 1]`.
    #[error("the probability that the environment changes, {0}, is not in [0, 1]")]
    Probability(f64),
    /// An object's shape covers no cell of its box.
    #[error("the shape {shape} covers no cell of an object of shape {object:?}")]
    EmptyShape {
        /// The shape's name (`mask` for a given mask).
        shape: &'static str,
        /// The object's extent.
        object: Vec<usize>,
    },
    /// A mask is larger than its object's box.
    #[error("a mask of shape {mask:?} is larger than its object's shape {object:?}")]
    MaskTooLarge {
        /// The mask's extent.
        mask: Vec<usize>,
        /// The object's extent.
        object: Vec<usize>,
    },
    /// An image does not have the extent of what it shows.
    #[error("{of} has the shape {image:?}, but must be {expected:?}")]
    ImageShape {
        /// What the image is.
        of: ImageOf,
        /// Its extent.
        image: Vec<usize>,
        /// The extent it must have.
        expected: Vec<usize>,
    },
    /// An image has values outside `1..=V`.
    #[error("{of} has values outside 1..={values}")]
    ImageValues {
        /// What the image is.
        of: ImageOf,
        /// The largest element value.
        values: u8,
    },
    /// The probability that a sensor cell is corrupted is outside `[0, 1]`.
    #[error("the probability that a sensor cell is corrupted, {0}, is not in [0, 1]")]
    NoiseProbability(f64),
    /// The probability that an object turns is outside `[0, 1]`.
    #[error("the probability that an object turns at a scene change, {0}, is not in [0, 1]")]
    RotateProbability(f64),
    /// Objects are to turn in a 1D world, which has no plane to turn in.
    #[error("objects turn in the plane of axes 0 and 1, which a 1D world does not have")]
    TurnIn1d,
}

/// What an image of the world shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageOf {
    /// The first environment.
    Environment,
    /// The texture of this object.
    Texture(usize),
}

impl std::fmt::Display for ImageOf {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self {
            ImageOf::Environment => f.write_str("the environment image"),
            ImageOf::Texture(k) => write!(f, "the texture of object {k}"),
        }
    }
}
