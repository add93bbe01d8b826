//! Which cells of a uniform grid lie within a few cells of any point: the cheap pre-test that
//! lets [`crate::nn_index::ModelIndex::build`] skip the kd-tree query of every cell that is
//! certainly empty (most of the grid's box around a curved back is air).
//!
//! The points are binned into their cells, then the occupancy is dilated by `reach` cells along
//! each axis in turn (a Chebyshev ball, separable): three passes of running counts over the
//! grid, O(cells) each, whatever `reach` is. Written here because no crate does a 3-D binary
//! dilation on a plain grid without pulling in an image-processing stack; it runs once, at
//! model time.

use crate::{Point, Real};

/// Flags, in x-major order (`(ix · dims[1] + iy) · dims[2] + iz`), of the cells within `reach`
/// cells (per axis) of a cell holding one of `points`. Cells of edge `h` start at `origin`;
/// points outside the grid are ignored.
pub fn cells_within_reach(
    points: &[Point],
    origin: &Point,
    h: Real,
    dims: [usize; 3],
    reach: usize,
) -> Vec<bool> {
    let n = dims[0] * dims[1] * dims[2];
    let mut occupied = vec![false; n];
    for p in points {
        let idx = [0, 1, 2].map(|k| ((p[k] - origin[k]) / h).floor());
        if idx.iter().zip(&dims).all(|(&i, &d)| i >= 0.0 && (i as usize) < d) {
            let [ix, iy, iz] = idx.map(|i| i as usize);
            occupied[(ix * dims[1] + iy) * dims[2] + iz] = true;
        }
    }
    let strides = [dims[1] * dims[2], dims[2], 1];
    let mut line = Vec::new();
    for axis in 0..3 {
        let (len, stride) = (dims[axis], strides[axis]);
        // Every line along `axis`: its first cell ranges over the other two axes.
        for start in (0..n).filter(|&i| (i / stride) % len == 0) {
            line.clear();
            line.extend((0..len).map(|j| occupied[start + j * stride]));
            // A window count of the occupied cells in [j − reach, j + reach].
            let mut count = line[..reach.min(len)].iter().filter(|&&o| o).count();
            for j in 0..len {
                if j + reach < len && line[j + reach] {
                    count += 1;
                }
                occupied[start + j * stride] = count > 0;
                if j >= reach && line[j - reach] {
                    count -= 1;
                }
            }
        }
    }
    occupied
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The dilation equals the brute-force test: some point's cell within `reach` per axis.
    #[test]
    fn the_dilation_is_the_chebyshev_ball_of_the_occupied_cells() {
        let origin = Point::new(-0.1, 0.2, 0.9);
        let (h, dims) = (0.01, [9, 7, 11]);
        let points = [
            Point::new(-0.095, 0.205, 0.905),
            Point::new(-0.041, 0.253, 0.987),
            Point::new(-0.017, 0.262, 0.999),
            Point::new(5.0, 5.0, 5.0), // outside the grid: ignored
        ];
        for reach in [0, 1, 2, 4, 20] {
            let got = cells_within_reach(&points, &origin, h, dims, reach);
            for ix in 0..dims[0] {
                for iy in 0..dims[1] {
                    for iz in 0..dims[2] {
                        let want = points.iter().any(|p| {
                            let c = [0, 1, 2].map(|k| ((p[k] - origin[k]) / h).floor() as i64);
                            let cell = [ix as i64, iy as i64, iz as i64];
                            c.iter().zip(&dims).all(|(&i, &d)| i >= 0 && i < d as i64)
                                && c.iter().zip(&cell).all(|(a, b)| (a - b).unsigned_abs() as usize <= reach)
                        });
                        let i = (ix * dims[1] + iy) * dims[2] + iz;
                        assert_eq!(got[i], want, "reach {reach} cell {ix},{iy},{iz}");
                    }
                }
            }
        }
    }
}
