//! Row-major grids of element values in any dimension.
//!
//! A [`Grid<D>`] stores one `u8` per element, the last axis contiguous. Boxes
//! (objects, the sensor) are described by an origin and a shape, both `[usize; D]`.
//!
//! ```
//! use umwelt_world::Grid;
//! let mut world = Grid::filled([4, 5], 1);
//! let object = Grid::filled([2, 2], 7);
//! world.paste(&object, [1, 3]);
//! assert_eq!(world.get([2, 4]), 7);
//! assert_eq!(world.get([0, 0]), 1);
//! ```

/// A box-shaped array of element values, row-major (the last axis is contiguous).
/// Two grids are equal when their shapes and values are.
#[derive(Clone, Debug)]
pub struct Grid<const D: usize> {
    shape: [usize; D],
    strides: [usize; D],
    values: Vec<u8>,
    /// Whether some element may be 0, so that [`Grid::paste`] must skip
    /// elements of this grid rather than copy its rows whole.
    holes: bool,
}

impl<const D: usize> PartialEq for Grid<D> {
    fn eq(&self, other: &Self) -> bool {
        self.shape == other.shape && self.values == other.values
    }
}

impl<const D: usize> Eq for Grid<D> {}

/// Row-major strides of `shape`.
pub fn strides<const D: usize>(shape: [usize; D]) -> [usize; D] {
    let mut strides = [1; D];
    for axis in (0..D.saturating_sub(1)).rev() {
        strides[axis] = strides[axis + 1] * shape[axis + 1];
    }
    strides
}

/// Number of elements in a box of `shape`.
pub fn volume<const D: usize>(shape: [usize; D]) -> usize {
    shape.iter().product()
}

/// The coordinates of flat index `index` in a row-major box of `shape`.
pub fn unravel<const D: usize>(shape: [usize; D], mut index: usize) -> [usize; D] {
    let mut coords = [0; D];
    for axis in (0..D).rev() {
        coords[axis] = index % shape[axis];
        index /= shape[axis];
    }
    coords
}

/// Whether two boxes, given by origin and shape, share at least one element.
pub fn boxes_overlap<const D: usize>(
    (a, a_shape): ([usize; D], [usize; D]),
    (b, b_shape): ([usize; D], [usize; D]),
) -> bool {
    (0..D).all(|k| a[k] < b[k] + b_shape[k] && b[k] < a[k] + a_shape[k])
}

impl<const D: usize> Grid<D> {
    /// A grid of `shape` with every element equal to `value`.
    pub fn filled(shape: [usize; D], value: u8) -> Self {
        Self::from_values(shape, vec![value; volume(shape)])
    }

    /// A grid of `shape` holding `values` in row-major order.
    ///
    /// # Panics
    /// If `values.len()` is not the volume of `shape` (a programming error).
    pub fn from_values(shape: [usize; D], values: Vec<u8>) -> Self {
        assert_eq!(
            values.len(),
            volume(shape),
            "grid values do not match its shape"
        );
        Self {
            shape,
            strides: strides(shape),
            holes: values.contains(&0),
            values,
        }
    }

    /// The extent along each axis.
    pub fn shape(&self) -> [usize; D] {
        self.shape
    }

    /// Row-major strides.
    pub fn strides(&self) -> [usize; D] {
        self.strides
    }

    /// All element values, row-major.
    pub fn values(&self) -> &[u8] {
        &self.values
    }

    /// Flat index of `coords`.
    pub fn index(&self, coords: [usize; D]) -> usize {
        (0..D).map(|k| coords[k] * self.strides[k]).sum()
    }

    /// The value at `coords`.
    pub fn get(&self, coords: [usize; D]) -> u8 {
        self.values[self.index(coords)]
    }

    /// Overwrites this grid with the values of `other` (same shape), keeping the allocation.
    pub fn copy_from(&mut self, other: &Grid<D>) {
        debug_assert_eq!(self.shape, other.shape);
        self.values.copy_from_slice(&other.values);
        self.holes = other.holes;
    }

    /// Copies `patch` over this grid with its origin at `origin`; the patch must fit.
    /// A patch element of value 0 is transparent (outside the patch's mask:
    /// element values are `1..=V`, never 0) and leaves this grid's element as it was.
    pub fn paste(&mut self, patch: &Grid<D>, origin: [usize; D]) {
        debug_assert!((0..D).all(|k| origin[k] + patch.shape[k] <= self.shape[k]));
        let Some(&row_len) = patch.shape.last() else {
            overlay(&mut self.values[..1], &patch.values);
            return;
        };
        if row_len == 0 {
            return;
        }
        // The first element of each patch row, counted like an odometer over
        // the axes before the last (no division per row).
        let mut at = origin;
        for from in patch.values.chunks_exact(row_len) {
            let start = self.index(at);
            let to = &mut self.values[start..start + row_len];
            if patch.holes {
                overlay(to, from);
            } else {
                to.copy_from_slice(from);
            }
            for k in (0..D - 1).rev() {
                at[k] += 1;
                if at[k] < origin[k] + patch.shape[k] {
                    break;
                }
                at[k] = origin[k];
            }
        }
    }
}

/// `to[i] = from[i]` where `from[i]` is not 0 (a select the compiler vectorises).
fn overlay(to: &mut [u8], from: &[u8]) {
    for (t, &f) in to.iter_mut().zip(from) {
        *t = if f == 0 { *t } else { f };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strides_and_unravel_are_row_major() {
        assert_eq!(strides([4, 5, 6]), [30, 6, 1]);
        assert_eq!(unravel([4, 5, 6], 30 + 12 + 5), [1, 2, 5]);
        let grid = Grid::filled([4, 5, 6], 0);
        assert_eq!(grid.index([1, 2, 5]), 47);
    }

    #[test]
    fn paste_copies_a_3d_box() {
        let mut world = Grid::filled([4, 4, 4], 1);
        let patch = Grid::from_values([2, 1, 2], vec![2, 3, 4, 5]);
        world.paste(&patch, [1, 3, 2]);
        assert_eq!(world.get([1, 3, 2]), 2);
        assert_eq!(world.get([1, 3, 3]), 3);
        assert_eq!(world.get([2, 3, 2]), 4);
        assert_eq!(world.get([2, 3, 3]), 5);
        assert_eq!(world.values().iter().filter(|&&v| v != 1).count(), 4);
    }

    #[test]
    fn paste_leaves_zero_cells_of_the_patch_transparent() {
        let mut world = Grid::from_values([2, 3], vec![1, 2, 3, 4, 5, 6]);
        world.paste(&Grid::from_values([2, 2], vec![0, 9, 8, 0]), [0, 1]);
        assert_eq!(world.values(), [1, 2, 9, 4, 8, 6]);
    }

    #[test]
    fn overlap_of_boxes() {
        assert!(boxes_overlap(([0], [40]), ([39], [40])));
        assert!(!boxes_overlap(([0], [40]), ([40], [40])));
        assert!(!boxes_overlap(([0, 0], [20, 20]), ([5, 20], [20, 20])));
        assert!(boxes_overlap(([0, 0], [20, 20]), ([19, 19], [20, 20])));
    }
}
