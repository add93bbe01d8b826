//! The plane primitive (the wall) ray-cast over the whole image: the renderer's widest loop,
//! written so that it vectorises.

use super::raster::{Frame, INHERIT_LABEL};
use super::rays::RayTable;
use rt_core::{Point, Vector};

/// Pixels per block of [`plane`]: the depth/incidence loop of a block vectorises (f32 only),
/// then its labels are set from the block's mask.
const BLOCK: usize = 64;

/// Ray-casts the plane through `point` with normal `normal` (camera frame) into `frame`. Along
/// the unnormalised ray (x/z, y/z, 1) the hit parameter is z itself. Single precision (2.4e-7 m
/// at 2.5 m, far below the 1 mm depth unit). Branch-free: every pixel's depth and incidence are
/// computed, then kept where the plane is nearer (what [`Frame::write`] keeps).
pub fn plane(frame: &mut Frame, rays: &RayTable, point: &Point, normal: &Vector, label: i8) {
    let nn = normal.normalize();
    let p = Plane {
        num: nn.dot(&point.coords) as f32,
        n: [nn.x as f32, nn.y as f32, nn.z as f32],
        label: (label != INHERIT_LABEL).then_some(label),
    };
    let (w, h) = (rays.width.min(frame.width), rays.height().min(frame.height));
    for y in 0..h {
        let span = y * frame.width..y * frame.width + w;
        let out = Pixels {
            z: &mut frame.z[span.clone()],
            cos: &mut frame.cos[span.clone()],
            label: &mut frame.label[span.clone()],
            grey: &mut frame.grey[span.clone()],
        };
        match &rays.grid {
            Some((cols, rows)) => p.row(out, cols[..w].iter().map(|&x| [x, rows[y]])),
            None => p.row(out, rays.xy[y * rays.width..y * rays.width + w].iter().copied()),
        }
    }
}

/// Brightness of the wall (and of any plane primitive) in the colour image.
const WALL_GREY: f32 = 0.7;

/// The plane's per-frame constants (single precision).
struct Plane {
    num: f32,
    n: [f32; 3],
    /// None: the label is inherited.
    label: Option<i8>,
}

/// One image row of the clean frame.
struct Pixels<'a> {
    z: &'a mut [f32],
    cos: &'a mut [f32],
    label: &'a mut [i8],
    grey: &'a mut [f32],
}

impl Plane {
    /// Casts the pixels of one row, whose rays are `rays`.
    #[inline(always)]
    fn row(&self, out: Pixels, mut rays: impl Iterator<Item = [f32; 2]>) {
        let (n, num) = (self.n, self.num);
        let blocks = out.z.chunks_mut(BLOCK).zip(out.cos.chunks_mut(BLOCK)).zip(out.label.chunks_mut(BLOCK));
        for (((zs, cs), ls), gs) in blocks.zip(out.grey.chunks_mut(BLOCK)) {
            let mut nearer = [0u32; BLOCK];
            for (((zo, co), m), r) in zs.iter_mut().zip(cs.iter_mut()).zip(&mut nearer).zip(&mut rays) {
                let den = n[0] * r[0] + n[1] * r[1] + n[2];
                let z = num / den;
                // z.is_finite() as a comparison, which vectorises.
                let win = (z > 0.0) & (z.abs() < f32::INFINITY) & (z < *zo);
                let cos = den.abs() / (r[0] * r[0] + r[1] * r[1] + 1.0).sqrt();
                *zo = if win { z } else { *zo };
                *co = if win { cos } else { *co };
                *m = win as u32;
            }
            // A plain painted surface, evenly lit: one brightness.
            for (g, &m) in gs.iter_mut().zip(&nearer) {
                *g = if m != 0 { WALL_GREY } else { *g };
            }
            if let Some(label) = self.label {
                for (l, &m) in ls.iter_mut().zip(&nearer) {
                    *l = if m != 0 { label } else { *l };
                }
            }
        }
    }
}
