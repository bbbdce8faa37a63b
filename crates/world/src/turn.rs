//! Quarter turns in the plane of axes 0 and 1, in any dimension `D ≥ 2`.
//!
//! A [`Turn`] of `r` quarter turns maps a vector `v` to `R^r v`, where
//! `R (v_0, v_1, v_2, …) = (−v_1, v_0, v_2, …)` (axes from 2 on are left as
//! they are). A box of extent `e` turns into a box of extent `e` with axes 0
//! and 1 swapped when `r` is odd; a cell `c` of the box goes to the cell
//! `R^r c`, translated so that the turned box starts at the origin
//! ([`Turn::cell`]). Grids (objects, masks, sensory states read as sensor
//! grids) turn cell by cell ([`Turn::grid`]). In 1D there is no plane to turn
//! in, and every turn is the identity.
//!
//! ```
//! use umwelt_world::{Grid, Turn};
//! let grid = Grid::from_values([2, 3], vec![1, 2, 3, 4, 5, 6]);
//! // A quarter turn: the last column becomes the first row.
//! let turned = Turn::new(1).grid(&grid);
//! assert_eq!(turned.shape(), [3, 2]);
//! assert_eq!(turned.values(), [3, 6, 2, 5, 1, 4]);
//! assert_eq!(Turn::new(1).vector([1, 0]), [0, 1]);
//! assert_eq!(Turn::new(2).grid(&Turn::new(2).grid(&grid)), grid);
//! ```

use crate::Grid;
use crate::grid::{strides, unravel, volume};

/// `r` quarter turns (`r` in `0..4`) in the plane of axes 0 and 1.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Turn(u8);

impl Turn {
    /// No turn.
    pub const NONE: Turn = Turn(0);
    /// The four quarter turns, from none to three.
    pub const ALL: [Turn; 4] = [Turn(0), Turn(1), Turn(2), Turn(3)];

    /// `quarters` quarter turns (taken modulo 4).
    pub fn new(quarters: u8) -> Self {
        Self(quarters % 4)
    }

    /// Its number of quarter turns, in `0..4`.
    pub fn quarters(self) -> u8 {
        self.0
    }

    /// Whether it is no turn.
    pub fn is_none(self) -> bool {
        self.0 == 0
    }

    /// This turn followed by `other`.
    pub fn then(self, other: Turn) -> Turn {
        Turn::new(self.0 + other.0)
    }

    /// `R^r v`.
    pub fn vector<const D: usize>(self, v: [i32; D]) -> [i32; D] {
        let mut v = v;
        if D >= 2 {
            for _ in 0..self.0 {
                (v[0], v[1]) = (-v[1], v[0]);
            }
        }
        v
    }

    /// The extent of a box of `extent` turned: axes 0 and 1 swapped when the turn is odd.
    pub fn extent<const D: usize>(self, extent: [usize; D]) -> [usize; D] {
        let mut e = extent;
        if D >= 2 && self.0 % 2 == 1 {
            e.swap(0, 1);
        }
        e
    }

    /// Where cell `c` of a box of `extent` lies in the turned box (of
    /// [`Turn::extent`]): `R^r c`, translated into the turned box.
    pub fn cell<const D: usize>(self, c: [i32; D], extent: [usize; D]) -> [i32; D] {
        let mut c = c;
        let mut e = extent.map(|x| x as i32);
        if D >= 2 {
            for _ in 0..self.0 {
                // R c + (e_1 − 1, 0): the box [0, e_0) × [0, e_1) turns into [0, e_1) × [0, e_0).
                (c[0], c[1]) = (e[1] - 1 - c[1], c[0]);
                e.swap(0, 1);
            }
        }
        c
    }

    /// `grid` turned: the value of cell `c` moves to [`Turn::cell`]`(c)`.
    pub fn grid<const D: usize>(self, grid: &Grid<D>) -> Grid<D> {
        let (shape, turned) = (grid.shape(), self.extent(grid.shape()));
        let at = strides(turned);
        let mut values = vec![0; volume(shape)];
        for (index, &v) in grid.values().iter().enumerate() {
            let c = self.cell(unravel(shape, index).map(|x| x as i32), shape);
            values[(0..D).map(|k| c[k] as usize * at[k]).sum::<usize>()] = v;
        }
        Grid::from_values(turned, values)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn four_turns_are_none_and_turns_compose() {
        let grid = Grid::from_values([2, 3, 2], (1..=12).collect());
        for a in Turn::ALL {
            for b in Turn::ALL {
                assert_eq!(b.grid(&a.grid(&grid)), a.then(b).grid(&grid));
                assert_eq!(b.vector(a.vector([3, -5, 7])), a.then(b).vector([3, -5, 7]));
            }
        }
        assert_eq!(Turn::new(4), Turn::NONE);
        assert_eq!(Turn::new(3).extent([2, 3, 4]), [3, 2, 4]);
    }

    #[test]
    fn a_turn_moves_differences_of_cells_as_vectors() {
        // Two cells a, b of a box: cell(b) − cell(a) = R (b − a).
        let extent = [4, 7];
        for t in Turn::ALL {
            for a in [[0, 0], [3, 6], [1, 2]] {
                for b in [[2, 5], [0, 6], [3, 0]] {
                    let (ta, tb) = (t.cell(a, extent), t.cell(b, extent));
                    assert_eq!(
                        [tb[0] - ta[0], tb[1] - ta[1]],
                        t.vector([b[0] - a[0], b[1] - a[1]])
                    );
                    let turned = t.extent(extent);
                    assert!((0..2).all(|k| (0..turned[k] as i32).contains(&ta[k])));
                }
            }
        }
    }

    #[test]
    fn one_dimension_has_no_turn() {
        let grid = Grid::from_values([3], vec![1, 2, 3]);
        assert_eq!(Turn::new(1).grid(&grid), grid);
        assert_eq!(Turn::new(3).vector([5]), [5]);
    }
}
