//! Each pixel's undistorted view ray, computed once per camera: the table the primitives are
//! ray-cast with.

use rt_core::camera::{Intrinsics, pixel_to_ray};

/// (x/z, y/z) of every pixel's ray, row-major, and the same as one x per column and one y per
/// row when every ray is exactly (column's x, row's y) and x increases along a row, as for a
/// pinhole without distortion: a whole-image cast then reads two short rows instead of the
/// table, and each row's rays lie on a line in order.
#[derive(Debug, Clone)]
pub struct RayTable {
    /// Per pixel, row-major; empty when `grid` holds them.
    pub xy: Vec<[f32; 2]>,
    /// Image width (pixels).
    pub width: usize,
    /// x/z per column (increasing) and y/z per row, if the table is separable.
    pub grid: Option<(Vec<f32>, Vec<f32>)>,
}

impl RayTable {
    /// Computes the table (allocates; once per renderer).
    pub fn new(intr: &Intrinsics) -> Self {
        let (w, h) = (intr.width as usize, intr.height as usize);
        let xy: Vec<[f32; 2]> =
            (0..w * h).map(|i| pixel_to_ray(intr, [(i % w) as f32, (i / w) as f32])).collect();
        let cols: Vec<f32> = xy.iter().take(w).map(|r| r[0]).collect();
        let rows: Vec<f32> = xy.iter().step_by(w.max(1)).map(|r| r[1]).collect();
        // Bitwise: the grid must give the very values of the table.
        let same = |a: f32, b: f32| a.to_bits() == b.to_bits();
        let separable = cols.windows(2).all(|c| c[0] < c[1])
            && xy.iter().enumerate().all(|(i, r)| same(r[0], cols[i % w]) && same(r[1], rows[i / w]));
        match separable {
            true => Self { xy: Vec::new(), width: w, grid: Some((cols, rows)) },
            false => Self { xy, width: w, grid: None },
        }
    }

    /// Image height (pixels).
    pub fn height(&self) -> usize {
        match &self.grid {
            Some((_, rows)) => rows.len(),
            None => self.xy.len() / self.width.max(1),
        }
    }
}
