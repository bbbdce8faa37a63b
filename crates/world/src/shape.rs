//! Object shapes and how a world looks: the mask each object pastes inside
//! its bounding box, its texture, and an image as the environment.
//!
//! Each object fills its bounding box (`WorldSpec::objects`); its [`Shape`]
//! says which cells of the box are the object. The built-in shapes are
//! defined on the box by a distance rule, so they exist in any dimension:
//! with `a_k = (2 c_k + 1 − e_k) / e_k ∈ (−1, 1)` the centre of cell `c` in a
//! box of extent `e`, scaled so the box is `[−1, 1]^D`,
//!
//! - `square`: every cell (the paper's objects);
//! - `disc`: `Σ a_k² ≤ 1`, the inscribed disc (ellipse, ball);
//! - `ring`: `1/4 < Σ a_k² ≤ 1`, the disc without the disc of half its radius;
//! - `cross`: `|a_k| ≤ 1/3` on all axes but at most one, bars a third of the box wide;
//! - `L`: every cell but those with `a_0 < 0` and `a_{D−1} > 0` (the box
//!   without its top-right quarter; in 3D an L extruded along the middle axis);
//! - `blob`: a random connected set of half the box's cells (rounded up),
//!   grown from the centre cell by adding a uniformly drawn cell of its
//!   frontier (neighbours along one axis) at a time, from the object's own
//!   stream ([`Purpose::Shape`](crate::Purpose::Shape));
//! - a mask ([`Shape::Mask`]): its non-zero cells, centred in the box.
//!
//! In 1D a connected shape that fills its box is the whole segment, so disc,
//! cross and L are the square there (a blob is half the segment; a ring, its
//! two outer quarters). The tests are exact integer inequalities.
//!
//! ```
//! use umwelt_world::{Grid, Shape};
//! let mut rng = umwelt_world::stream(1, 0, 0, umwelt_world::Purpose::Shape);
//! let disc = Shape::Disc.mask([5, 5], &mut rng).unwrap();
//! assert_eq!(disc.values().iter().filter(|&&c| c == 1).count(), 21);
//! assert_eq!(disc.get([0, 0]), 0);
//! let l = Shape::<2>::named("L").unwrap().mask([4, 4], &mut rng).unwrap();
//! assert_eq!(l.get([0, 3]), 0);
//! assert_eq!(l.get([3, 3]), 1);
//! ```

use rand::{Rng, RngExt};

use crate::grid::{strides, unravel, volume};
use crate::{Grid, WorldError};

/// Which cells of its bounding box an object covers.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum Shape<const D: usize> {
    /// The whole box.
    #[default]
    Square,
    /// The inscribed disc (ellipse, ball).
    Disc,
    /// The disc without the disc of half its radius.
    Ring,
    /// Bars a third of the box wide along every axis.
    Cross,
    /// The box without its quarter of low first and high last coordinate.
    L,
    /// A random connected set of half the box's cells.
    Blob,
    /// The non-zero cells of this grid, centred in the box (at most its extent).
    Mask(Grid<D>),
}

impl<const D: usize> Shape<D> {
    /// The names of the built-in shapes.
    pub const NAMES: [&'static str; 6] = ["square", "disc", "ring", "cross", "L", "blob"];

    /// The built-in shape called `name`.
    pub fn named(name: &str) -> Option<Self> {
        Some(match name {
            "square" => Self::Square,
            "disc" => Self::Disc,
            "ring" => Self::Ring,
            "cross" => Self::Cross,
            "L" => Self::L,
            "blob" => Self::Blob,
            _ => return None,
        })
    }

    /// Its name (`"mask"` for a given mask).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Square => "square",
            Self::Disc => "disc",
            Self::Ring => "ring",
            Self::Cross => "cross",
            Self::L => "L",
            Self::Blob => "blob",
            Self::Mask(_) => "mask",
        }
    }

    /// The mask of this shape in a box of `extent`: 1 on the object, 0 off it.
    /// A blob is drawn from `rng`; no other shape draws from it.
    pub fn mask(&self, extent: [usize; D], rng: &mut impl Rng) -> Result<Grid<D>, WorldError> {
        let cell = |index: usize| -> [i128; D] {
            let c = unravel(extent, index);
            std::array::from_fn(|k| 2 * c[k] as i128 + 1 - extent[k] as i128)
        };
        // Σ a_k² scaled by P = Π e_k², so that `Σ (a_k / e_k)² ≤ 1` is `radius(c) ≤ P`.
        let p: i128 = extent.iter().map(|&e| (e as i128).pow(2)).product();
        let radius = |a: [i128; D]| -> i128 {
            (0..D)
                .map(|k| a[k] * a[k] * (p / (extent[k] as i128).pow(2)))
                .sum()
        };
        let rule = |inside: &dyn Fn([i128; D]) -> bool| {
            Grid::from_values(
                extent,
                (0..volume(extent))
                    .map(|i| u8::from(inside(cell(i))))
                    .collect(),
            )
        };
        let mask = match self {
            Self::Square => Grid::filled(extent, 1),
            Self::Disc => rule(&|a| radius(a) <= p),
            Self::Ring => rule(&|a| radius(a) <= p && 4 * radius(a) > p),
            Self::Cross => rule(&|a| {
                (0..D)
                    .filter(|&k| 3 * a[k].abs() > extent[k] as i128)
                    .count()
                    <= 1
            }),
            Self::L => rule(&|a| D < 2 || !(a[0] < 0 && a[D - 1] > 0)),
            Self::Blob => blob(extent, rng),
            Self::Mask(given) => centred(given, extent)?,
        };
        if mask.values().iter().all(|&c| c == 0) {
            return Err(WorldError::EmptyShape {
                shape: self.name(),
                object: extent.to_vec(),
            });
        }
        Ok(mask)
    }
}

/// `given`'s non-zero cells as a 0/1 mask of `extent`, centred (rounding towards the origin).
fn centred<const D: usize>(given: &Grid<D>, extent: [usize; D]) -> Result<Grid<D>, WorldError> {
    let shape = given.shape();
    if (0..D).any(|k| shape[k] > extent[k]) {
        return Err(WorldError::MaskTooLarge {
            mask: shape.to_vec(),
            object: extent.to_vec(),
        });
    }
    let mut mask = Grid::filled(extent, 0);
    let ones = Grid::from_values(
        shape,
        given.values().iter().map(|&v| u8::from(v != 0)).collect(),
    );
    mask.paste(&ones, std::array::from_fn(|k| (extent[k] - shape[k]) / 2));
    Ok(mask)
}

/// Eden growth from the centre cell to half the box's cells (rounded up).
fn blob<const D: usize>(extent: [usize; D], rng: &mut impl Rng) -> Grid<D> {
    const OUT: u8 = 0;
    const IN: u8 = 1;
    const FRONTIER: u8 = 2;
    let cells = volume(extent);
    let stride = strides(extent);
    let mut state = vec![OUT; cells];
    let centre: [usize; D] = std::array::from_fn(|k| extent[k] / 2);
    let mut frontier = vec![(0..D).map(|k| centre[k] * stride[k]).sum::<usize>()];
    state[frontier[0]] = FRONTIER;
    for _ in 0..cells.div_ceil(2) {
        let index = frontier.swap_remove(rng.random_range(0..frontier.len()));
        state[index] = IN;
        let at = unravel(extent, index);
        for k in 0..D {
            let below = (at[k] > 0).then(|| index - stride[k]);
            let above = (at[k] + 1 < extent[k]).then(|| index + stride[k]);
            for next in [below, above].into_iter().flatten() {
                if state[next] == OUT {
                    state[next] = FRONTIER;
                    frontier.push(next);
                }
            }
        }
    }
    Grid::from_values(
        extent,
        state.into_iter().map(|s| u8::from(s == IN)).collect(),
    )
}

/// How a world looks beyond the paper's random values and square objects.
/// The default is the paper's world.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Appearance<const D: usize> {
    /// Object shapes, cycled over the objects; empty: every object is a square.
    pub shapes: Vec<Shape<D>>,
    /// Object textures (values `1..=V`, each of its object's extent), cycled
    /// over the objects; empty: values drawn uniformly, as in the paper.
    pub textures: Vec<Grid<D>>,
    /// The first environment (values `1..=V`, of the world's extent); `None`:
    /// drawn uniformly, as in the paper.
    pub environment: Option<Grid<D>>,
    /// What a redraw of the environment (`p_env`) draws when `environment` is given.
    pub image_changes: ImageChanges,
    /// The probability that an object turns at a scene change (by a
    /// uniformly drawn quarter turn in the plane of axes 0 and 1, see
    /// [`Turn`](crate::Turn)); 0, the paper's objects, never turn.
    pub p_rotate: f64,
}

/// What a redrawn environment is when the first one is a given image.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ImageChanges {
    /// Uniform random values, as without an image.
    #[default]
    Random,
    /// The image shifted cyclically by a uniform offset along every axis
    /// (same texture, elsewhere), from the redraw's environment stream.
    Shift,
}

impl<const D: usize> Appearance<D> {
    /// The shape of object `k` (shapes cycled).
    pub fn shape(&self, k: usize) -> Shape<D> {
        match self.shapes.len() {
            0 => Shape::Square,
            n => self.shapes[k % n].clone(),
        }
    }

    /// The texture of object `k`, if any (textures cycled).
    pub fn texture(&self, k: usize) -> Option<&Grid<D>> {
        (!self.textures.is_empty()).then(|| &self.textures[k % self.textures.len()])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Purpose, stream};

    fn mask<const D: usize>(shape: Shape<D>, extent: [usize; D]) -> Grid<D> {
        shape
            .mask(extent, &mut stream(3, 1, 0, Purpose::Shape))
            .unwrap()
    }

    fn area<const D: usize>(mask: &Grid<D>) -> usize {
        mask.values().iter().filter(|&&c| c == 1).count()
    }

    fn picture(mask: &Grid<2>) -> Vec<String> {
        let [_, w] = mask.shape();
        mask.values()
            .chunks(w)
            .map(|row| {
                row.iter()
                    .map(|&c| if c == 1 { '#' } else { '.' })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn built_in_shapes_in_2d() {
        assert_eq!(
            picture(&mask(Shape::Disc, [6, 6])),
            [".####.", "######", "######", "######", "######", ".####."]
        );
        assert_eq!(
            picture(&mask(Shape::Ring, [6, 6])),
            [".####.", "######", "##..##", "##..##", "######", ".####."]
        );
        assert_eq!(
            picture(&mask(Shape::Cross, [6, 6])),
            ["..##..", "..##..", "######", "######", "..##..", "..##.."]
        );
        assert_eq!(
            picture(&mask(Shape::L, [4, 4])),
            ["##..", "##..", "####", "####"]
        );
        assert_eq!(area(&mask(Shape::Square, [3, 5])), 15);
    }

    #[test]
    fn shapes_in_1d_and_3d() {
        for shape in [Shape::Square, Shape::Disc, Shape::Cross, Shape::L] {
            assert_eq!(area(&mask(shape, [8])), 8);
        }
        assert_eq!(mask(Shape::Ring, [8]).values(), [1, 1, 0, 0, 0, 0, 1, 1]);
        let ball = mask(Shape::Disc, [5, 5, 5]);
        assert_eq!(ball.get([2, 2, 2]), 1);
        assert_eq!(ball.get([0, 0, 0]), 0);
        // The 3D L: the box without the quarter of low first and high last coordinate.
        let l = mask(Shape::L, [4, 4, 4]);
        assert_eq!(area(&l), 48);
        assert_eq!(
            (l.get([0, 2, 3]), l.get([3, 2, 3]), l.get([0, 2, 0])),
            (0, 1, 1)
        );
        // The 3D cross: three orthogonal bars.
        let cross = mask(Shape::Cross, [6, 6, 6]);
        assert_eq!((cross.get([0, 2, 3]), cross.get([0, 0, 3])), (1, 0));
    }

    #[test]
    fn blobs_are_connected_with_half_the_cells_and_differ_by_stream() {
        for (extent, seed) in [([20, 20], 1), ([7, 9], 2), ([3, 1], 3)] {
            let blob = Shape::Blob
                .mask(extent, &mut stream(seed, 0, 0, Purpose::Shape))
                .unwrap();
            let cells = area(&blob);
            assert_eq!(cells, volume(extent).div_ceil(2));
            // Flood fill from one cell reaches every cell of the blob.
            let start = blob.values().iter().position(|&c| c == 1).unwrap();
            let (mut seen, mut todo) = (vec![start], vec![start]);
            while let Some(i) = todo.pop() {
                let at = unravel(extent, i);
                for (k, delta) in [(0, -1), (0, 1), (1, -1), (1, 1)] {
                    let mut next = at;
                    let Some(c) = at[k].checked_add_signed(delta).filter(|&c| c < extent[k]) else {
                        continue;
                    };
                    next[k] = c;
                    let j = blob.index(next);
                    if blob.values()[j] == 1 && !seen.contains(&j) {
                        seen.push(j);
                        todo.push(j);
                    }
                }
            }
            assert_eq!(seen.len(), cells);
        }
        let a = Shape::Blob.mask([20, 20], &mut stream(1, 0, 0, Purpose::Shape));
        let b = Shape::Blob.mask([20, 20], &mut stream(1, 1, 0, Purpose::Shape));
        assert_ne!(a, b);
    }

    #[test]
    fn masks_are_centred_and_checked() {
        let given = Grid::from_values([2, 2], vec![0, 9, 9, 9]);
        let placed = mask(Shape::Mask(given.clone()), [4, 5]);
        assert_eq!(picture(&placed), [".....", "..#..", ".##..", "....."]);
        let mut rng = stream(0, 0, 0, Purpose::Shape);
        assert_eq!(
            Shape::Mask(given).mask([1, 5], &mut rng),
            Err(WorldError::MaskTooLarge {
                mask: vec![2, 2],
                object: vec![1, 5]
            })
        );
        assert_eq!(
            Shape::Mask(Grid::filled([2, 2], 0)).mask([4, 4], &mut rng),
            Err(WorldError::EmptyShape {
                shape: "mask",
                object: vec![4, 4]
            })
        );
        // A ring of one cell is its hole.
        assert!(matches!(
            Shape::<2>::Ring.mask([1, 1], &mut rng),
            Err(WorldError::EmptyShape { shape: "ring", .. })
        ));
    }

    #[test]
    fn shapes_cycle_over_objects() {
        let look = Appearance::<2> {
            shapes: vec![Shape::Disc, Shape::Ring],
            ..Appearance::default()
        };
        assert_eq!(look.shape(2), Shape::Disc);
        assert_eq!(look.shape(3), Shape::Ring);
        assert_eq!(Appearance::<2>::default().shape(5), Shape::Square);
        assert_eq!(Appearance::<2>::default().texture(0), None);
    }
}
