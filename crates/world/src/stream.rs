//! Seeded random streams, one per `(seed, agent, scene, purpose)`.
//!
//! No generator is ever shared: every draw of a run comes from a stream that
//! is a pure function of the run's seed, the agent, the scene and what the draw
//! is for. Scenes can therefore be generated in any order, on any thread.
//!
//! ```
//! use rand::RngExt;
//! use umwelt_world::{stream, Purpose};
//! let a: u64 = stream(7, 0, 3, Purpose::Environment).random();
//! let b: u64 = stream(7, 0, 3, Purpose::Environment).random();
//! let c: u64 = stream(7, 0, 3, Purpose::Placement).random();
//! assert_eq!(a, b);
//! assert_ne!(a, c);
//! ```

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// What a random stream is used for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Purpose {
    /// The element values of an environment (keyed by its environment id).
    Environment = 1,
    /// The fixed values of the objects (scene 0 only).
    ObjectValues = 2,
    /// Where the objects lie in a scene.
    Placement = 3,
    /// The order in which objects are pasted in a scene.
    PasteOrder = 4,
    /// Whether the environment is redrawn at a scene change.
    EnvironmentChange = 5,
    /// The cells of an object's random shape (keyed by the object's index as the scene).
    Shape = 6,
    /// The sensor's noise (each position's stream is keyed further by the position).
    Noise = 7,
    /// Whether and how far each object turns at a scene change.
    Turn = 8,
}

/// SplitMix64's finaliser: a bijection of `u64` with good avalanche.
pub fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The key of `(seed, agent, scene, purpose)`: the four chained through
/// [`mix`] (each step a bijection, so two keys that differ in their last
/// component never collide).
pub fn key(seed: u64, agent: u64, scene: u64, purpose: Purpose) -> u64 {
    [agent, scene, purpose as u64]
        .into_iter()
        .fold(mix(seed), |state, part| mix(state ^ part))
}

/// The stream for `(seed, agent, scene, purpose)`: its [`key`] seeds a
/// xoshiro256++ generator through SplitMix64.
pub fn stream(seed: u64, agent: u64, scene: u64, purpose: Purpose) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(key(seed, agent, scene, purpose))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn streams_differ_in_every_key() {
        let base: u64 = stream(1, 2, 3, Purpose::Placement).random();
        assert_ne!(base, stream(0, 2, 3, Purpose::Placement).random::<u64>());
        assert_ne!(base, stream(1, 0, 3, Purpose::Placement).random::<u64>());
        assert_ne!(base, stream(1, 2, 0, Purpose::Placement).random::<u64>());
        assert_ne!(base, stream(1, 2, 3, Purpose::PasteOrder).random::<u64>());
        assert_eq!(base, stream(1, 2, 3, Purpose::Placement).random::<u64>());
    }
}
