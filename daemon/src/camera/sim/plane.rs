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

/// Clears `frame` and casts the plane into it in the same pass, as [`Frame::clear`] followed by
/// [`plane`] would leave it: every pixel is written once and nothing is read back (the clear and
/// the wall were the renderer's two widest memory passes). `label` must be −1, the cleared
/// label, so the label plane is a fill. Never inlined: inlined into the renderer's draw, its
/// row loop once came out scalar (a change elsewhere in the crate moved the inlining; the
/// clear then took a fifth of a frame's render, measured).
#[inline(never)]
pub fn clear_with_plane(frame: &mut Frame, rays: &RayTable, point: &Point, normal: &Vector) {
    let (w, h) = (rays.width.min(frame.width), rays.height().min(frame.height));
    if w != frame.width || h != frame.height {
        // A table smaller than the frame: the general path (never the case in the simulator).
        frame.clear();
        return plane(frame, rays, point, normal, -1);
    }
    let nn = normal.normalize();
    let p =
        Plane { num: nn.dot(&point.coords) as f32, n: [nn.x as f32, nn.y as f32, nn.z as f32], label: None };
    frame.label.fill(-1);
    for y in 0..h {
        let span = y * w..(y + 1) * w;
        let (z, cos, grey) =
            (&mut frame.z[span.clone()], &mut frame.cos[span.clone()], &mut frame.grey[span]);
        match &rays.grid {
            Some((cols, rows)) => p.fresh_row(z, cos, grey, cols[..w].iter().map(|&x| [x, rows[y]])),
            None => p.fresh_row(z, cos, grey, rays.xy[y * w..(y + 1) * w].iter().copied()),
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
    /// The hit of the ray (x/z, y/z, 1): its depth (the hit parameter along the unnormalised
    /// ray is z itself; not finite or not positive where the ray misses) and the incidence
    /// |cos|. Branch-free, so the row loops vectorise.
    #[inline(always)]
    fn cast(&self, r: [f32; 2]) -> (f32, f32) {
        let den = self.n[0] * r[0] + self.n[1] * r[1] + self.n[2];
        (self.num / den, den.abs() / (r[0] * r[0] + r[1] * r[1] + 1.0).sqrt())
    }

    /// One row of a cleared frame with the plane cast into it: the values [`Plane::row`] keeps
    /// over a cleared pixel (depth ∞, incidence 1, brightness 0), written without reading.
    #[inline(always)]
    fn fresh_row(
        &self,
        z: &mut [f32],
        cos: &mut [f32],
        grey: &mut [f32],
        rays: impl Iterator<Item = [f32; 2]>,
    ) {
        for (((zo, co), go), r) in z.iter_mut().zip(cos.iter_mut()).zip(grey.iter_mut()).zip(rays) {
            let (zp, c) = self.cast(r);
            let win = (zp > 0.0) & (zp < f32::INFINITY);
            *zo = if win { zp } else { f32::INFINITY };
            *co = if win { c } else { 1.0 };
            *go = if win { WALL_GREY } else { 0.0 };
        }
    }

    /// Casts the pixels of one row, whose rays are `rays`.
    #[inline(always)]
    fn row(&self, out: Pixels, mut rays: impl Iterator<Item = [f32; 2]>) {
        let blocks = out.z.chunks_mut(BLOCK).zip(out.cos.chunks_mut(BLOCK)).zip(out.label.chunks_mut(BLOCK));
        for (((zs, cs), ls), gs) in blocks.zip(out.grey.chunks_mut(BLOCK)) {
            let mut nearer = [0u32; BLOCK];
            for (((zo, co), m), r) in zs.iter_mut().zip(cs.iter_mut()).zip(&mut nearer).zip(&mut rays) {
                let (z, cos) = self.cast(r);
                // z.is_finite() as a comparison, which vectorises.
                let win = (z > 0.0) & (z.abs() < f32::INFINITY) & (z < *zo);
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The fused pass leaves every buffer as the clear followed by the plane did, bit for bit,
    /// for planes in front, tilted, edge-on to some rays and behind the camera.
    #[test]
    fn clear_with_plane_matches_clear_then_plane() {
        let cfg = crate::camera::sim::RenderConfig::d435_848x480();
        let rays = RayTable::new(&cfg.intrinsics);
        let (w, h) = (cfg.intrinsics.width as usize, cfg.intrinsics.height as usize);
        let planes = [
            (Point::new(0.0, 0.0, 2.5), Vector::new(0.01, 0.02, 1.0)),
            (Point::new(0.3, -0.2, 1.2), Vector::new(0.5, -0.3, 0.8)),
            (Point::new(0.0, 0.0, 1.0), Vector::new(1.0, 0.0, 0.0)),
            (Point::new(0.0, 0.0, -1.0), Vector::new(0.0, 0.0, 1.0)),
        ];
        let (mut fused, mut twice) = (Frame::new(w, h), Frame::new(w, h));
        for (point, normal) in planes {
            // Leftovers of a previous frame, which both must overwrite.
            for f in [&mut fused, &mut twice] {
                f.z.fill(0.7);
                f.cos.fill(0.3);
                f.grey.fill(0.9);
                f.label.fill(12);
            }
            clear_with_plane(&mut fused, &rays, &point, &normal);
            twice.clear();
            plane(&mut twice, &rays, &point, &normal, -1);
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&fused.z), bits(&twice.z), "z, plane {point:?} {normal:?}");
            assert_eq!(bits(&fused.cos), bits(&twice.cos), "cos");
            assert_eq!(bits(&fused.grey), bits(&twice.grey), "grey");
            assert_eq!(fused.label, twice.label);
        }
        assert!(twice.z.iter().all(|z| z.is_infinite()), "the plane behind the camera hides nothing");
    }
}
