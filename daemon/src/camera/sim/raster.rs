//! The z-buffer and the patch tessellator: parametric surfaces become ~1-pixel triangles that are
//! rasterised with perspective-correct depth (1/z interpolated in screen space), nearest wins.
//!
//! Pixel centres sit at integer coordinates, as librealsense counts them, so a rendered depth
//! deprojected with `rt_core::camera::deproject_pixel_to_point` lands on the surface.

use super::body::ColumnTerms;
use super::gown::PrintCoord;
use super::render::Patch;
use rt_core::camera::Intrinsics;
use rt_core::{Point, Real};

/// Vertices closer than this (m) are behind the image plane for our purposes; their triangles
/// are skipped (the sensor's Min-Z removes anything that near anyway).
const NEAR_M: Real = 0.01;

/// The clean (noise-free) image of the scene: depth, surface label and incidence per pixel.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Image width (pixels).
    pub width: usize,
    /// Image height (pixels).
    pub height: usize,
    /// z of the nearest surface (m); `f32::INFINITY` where nothing was hit.
    pub z: Vec<f32>,
    /// BodyPix part id of that surface; −1 where nothing (or a non-person) was hit.
    pub label: Vec<i8>,
    /// |cos| of the angle between the view ray and the surface normal (1 = facing the camera).
    pub cos: Vec<f32>,
    /// Brightness the colour camera sees (0..1): albedo × shading ([`super::shading`]).
    pub grey: Vec<f32>,
    /// Whether patches' albedo is looked up for `grey` (off when nobody reads the colour).
    pub lit: bool,
}

impl Frame {
    /// A cleared frame; the only allocation of the renderer's image buffers.
    pub fn new(width: usize, height: usize) -> Self {
        let n = width * height;
        let (z, label, cos, grey) = (vec![f32::INFINITY; n], vec![-1; n], vec![1.0; n], vec![0.0; n]);
        Self { width, height, z, label, cos, grey, lit: true }
    }

    /// Resets every pixel to "nothing hit" without reallocating.
    pub fn clear(&mut self) {
        self.z.fill(f32::INFINITY);
        self.label.fill(-1);
        self.cos.fill(1.0);
        self.grey.fill(0.0);
    }

    /// Depth test and write: keeps the sample only if it is nearer than what the pixel holds.
    /// A sample labelled [`INHERIT_LABEL`] keeps the label of what it covers.
    #[inline]
    pub fn write(&mut self, i: usize, z: f32, label: i8, cos: f32, grey: f32) {
        if z < self.z[i] {
            self.z[i] = z;
            if label != INHERIT_LABEL {
                self.label[i] = label;
            }
            self.cos[i] = cos;
            self.grey[i] = grey;
        }
    }
}

/// Label of an object the segmenter cannot tell from what is behind it: its pixels take the
/// label of the surface they cover (background where they cover nothing labelled).
pub const INHERIT_LABEL: i8 = -2;

/// One tessellated vertex: camera-frame point, its projection (column, row, 1/z) and the
/// [`pixel_bounds`] of the column and the row.
#[derive(Debug, Clone, Copy, Default)]
struct Vertex {
    p: [Real; 3],
    s: [Real; 3],
    bx: [i32; 2],
    by: [i32; 2],
}

/// Streams a patch's (u, v) grid two rows at a time, so its buffers are fixed-size.
#[derive(Debug, Clone)]
pub struct Tessellator {
    prev: Vec<Vertex>,
    cur: Vec<Vertex>,
    us: Vec<Real>,
    pts: Vec<Point>,
    cols: Vec<ColumnTerms>,
    /// The cells' centres along u, their print terms and one row's albedo.
    centres: Vec<Real>,
    print: Vec<PrintCoord>,
    albedo: Vec<f32>,
}

impl Tessellator {
    /// Room for `max_cols` vertices per grid row; wider patches are tessellated more coarsely.
    pub fn new(max_cols: usize) -> Self {
        let max_cols = max_cols.max(2);
        Self {
            prev: vec![Vertex::default(); max_cols],
            cur: vec![Vertex::default(); max_cols],
            us: vec![0.0; max_cols],
            pts: vec![Point::origin(); max_cols],
            cols: vec![ColumnTerms::default(); max_cols],
            centres: vec![0.0; max_cols],
            print: vec![PrintCoord::default(); max_cols],
            albedo: vec![0.0; max_cols],
        }
    }

    /// Rasterises `patch` into `frame` with grid step about `step` (m); returns the triangle count.
    pub fn draw(&mut self, frame: &mut Frame, intr: &Intrinsics, patch: &dyn Patch, step: Real) -> u32 {
        let [u0, u1, v0, v1] = patch.domain();
        if !(u1 > u0 && v1 > v0 && step > 0.0) {
            return 0;
        }
        let cap = self.prev.len() - 1;
        let nu = (((u1 - u0) / step).ceil() as usize).clamp(1, cap);
        let nv = (((v1 - v0) / step).ceil() as usize).max(1);
        let (du, dv) = ((u1 - u0) / nu as Real, (v1 - v0) / nv as Real);
        let max = [frame.width as i32 - 1, frame.height as i32 - 1];
        let mut tris = 0;
        for (i, u) in self.us[..=nu].iter_mut().enumerate() {
            *u = u0 + du * i as Real;
        }
        for (i, u) in self.centres[..nu].iter_mut().enumerate() {
            *u = u0 + du * (i as Real + 0.5);
        }
        for j in 0..=nv {
            let v = v0 + dv * j as Real;
            patch.point_row(&self.us[..=nu], v, j == 0, &mut self.cols[..=nu], &mut self.pts[..=nu]);
            for (c, p) in self.cur[..=nu].iter_mut().zip(&self.pts[..=nu]) {
                *c = vertex(intr, *p, max);
            }
            if j > 0 {
                let vc = v - 0.5 * dv;
                // The row's albedo at once (a print's per-column terms are the same every row).
                if frame.lit {
                    let (us, print) = (&self.centres[..nu], &mut self.print[..nu]);
                    patch.albedo_row(us, vc, j == 1, print, &mut self.albedo[..nu]);
                }
                for i in 0..nu {
                    let (a, b, c, d) = (&self.prev[i], &self.prev[i + 1], &self.cur[i], &self.cur[i + 1]);
                    // Most cells are smaller than a pixel: reject the ones whose bounding box holds
                    // no pixel centre before any per-triangle setup (both triangles would draw nothing).
                    if !cell_may_cover(a, b, c, d, max) {
                        continue;
                    }
                    let albedo = if frame.lit { self.albedo[i] } else { 0.0 };
                    let label = patch.label(self.centres[i], vc);
                    tris += triangle(frame, [a, b, d], label, albedo, max)
                        + triangle(frame, [a, d, c], label, albedo, max);
                }
            }
            std::mem::swap(&mut self.prev, &mut self.cur);
        }
        tris
    }
}

/// Projects a camera-frame point with the pinhole model (the D435 depth stream is rectified);
/// `max` is the last column and row.
fn vertex(intr: &Intrinsics, p: Point, max: [i32; 2]) -> Vertex {
    let iz = 1.0 / p.z;
    let s =
        [intr.fx as Real * p.x * iz + intr.ppx as Real, intr.fy as Real * p.y * iz + intr.ppy as Real, iz];
    Vertex { p: [p.x, p.y, p.z], s, bx: pixel_bounds(s[0], max[0]), by: pixel_bounds(s[1], max[1]) }
}

/// [ceil(x), floor(x)] of x clamped to [−1, max + 1], or [i32::MAX, i32::MIN] for NaN, once per
/// vertex: ceil and clamp commute with min (floor with max), so the smallest ceiling and the
/// largest floor over a cell's or a triangle's vertices, clipped to 0..=max, are the pixel
/// centres of its bounding box clipped to the image — integer min/max instead of float ones
/// per triangle (and a NaN vertex is ignored, as `f64::min` ignores it).
fn pixel_bounds(x: Real, max: i32) -> [i32; 2] {
    if x.is_nan() {
        return [i32::MAX, i32::MIN];
    }
    let c = x.clamp(-1.0, max as Real + 1.0);
    // c + 1.5·2^52 lies where the float spacing is 1: the sum rounds c to an integer k (ties to
    // even), held in the low mantissa bits as 2^51 + k, and the subtraction is exact; a
    // comparison with c makes k the ceiling or the floor.
    const ROUND: Real = 6_755_399_441_055_744.0;
    let sum = c + ROUND;
    let (r, k) = (sum - ROUND, sum.to_bits() as u32 as i32);
    [k + (r < c) as i32, k - (r > c) as i32]
}

/// The pixel centres `lo..=hi` of bounds from [`pixel_bounds`], clipped to `0..=max`.
#[inline]
fn span<const N: usize>(b: [[i32; 2]; N], max: i32) -> Option<(usize, usize)> {
    let lo = b.iter().map(|b| b[0]).fold(i32::MAX, i32::min).max(0);
    let hi = b.iter().map(|b| b[1]).fold(i32::MIN, i32::max).min(max);
    (lo <= hi).then_some((lo as usize, hi as usize))
}

/// Whether the screen-space bounding box of a cell (clipped to the image) holds a pixel centre.
#[inline]
fn cell_may_cover(a: &Vertex, b: &Vertex, c: &Vertex, d: &Vertex, max: [i32; 2]) -> bool {
    span([a.bx, b.bx, c.bx, d.bx], max[0]).is_some() && span([a.by, b.by, c.by, d.by], max[1]).is_some()
}

/// Fills the pixel centres inside one triangle (edges inclusive, so shared edges leave no gaps).
#[inline]
fn triangle(frame: &mut Frame, [a, b, c]: [&Vertex; 3], label: i8, albedo: f32, max: [i32; 2]) -> u32 {
    if a.p[2] < NEAR_M || b.p[2] < NEAR_M || c.p[2] < NEAR_M {
        return 0;
    }
    let (sa, sb, sc) = (a.s, b.s, c.s);
    let Some((x0, x1)) = span([a.bx, b.bx, c.bx], max[0]) else {
        return 0;
    };
    let Some((y0, y1)) = span([a.by, b.by, c.by], max[1]) else {
        return 0;
    };
    let area = edge(sa, sb, sc);
    if area.abs() < 1e-12 || !area.is_finite() {
        return 0;
    }
    let inv = 1.0 / area;
    let mut lit = None;
    for y in y0..=y1 {
        for x in x0..=x1 {
            // (x, y ≤ max < 2^31: through i32, a single conversion instruction.)
            let p = [x as i32 as Real, y as i32 as Real, 0.0];
            let (w0, w1, w2) = (edge(sb, sc, p) * inv, edge(sc, sa, p) * inv, edge(sa, sb, p) * inv);
            if w0 >= 0.0 && w1 >= 0.0 && w2 >= 0.0 {
                let iz = w0 * sa[2] + w1 * sb[2] + w2 * sc[2];
                let (cos, shade) = *lit.get_or_insert_with(|| incidence(a.p, b.p, c.p));
                frame.write(y * frame.width + x, (1.0 / iz) as f32, label, cos, albedo * shade);
            }
        }
    }
    1
}

/// Twice the signed area of (a, b, p) in screen space.
#[inline]
fn edge(a: [Real; 3], b: [Real; 3], p: [Real; 3]) -> Real {
    (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
}

/// |cos| between the triangle's normal and the ray to its centroid, and the room light's
/// shading of the side facing the camera ([`super::shading::shade`]).
fn incidence(a: [Real; 3], b: [Real; 3], c: [Real; 3]) -> (f32, f32) {
    let (e1, e2) = ([b[0] - a[0], b[1] - a[1], b[2] - a[2]], [c[0] - a[0], c[1] - a[1], c[2] - a[2]]);
    let n = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]];
    let r = [a[0] + b[0] + c[0], a[1] + b[1] + c[1], a[2] + b[2] + c[2]];
    let dot = n[0] * r[0] + n[1] * r[1] + n[2] * r[2];
    let nn = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    let norm = nn * (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
    if norm > 0.0 {
        // The normal of the side the camera sees points against the ray.
        let s = -dot.signum() / nn;
        ((dot.abs() / norm) as f32, super::shading::shade([s * n[0], s * n[1], s * n[2]]))
    } else {
        (0.0, super::shading::shade([0.0, 0.0, -1.0]))
    }
}

#[cfg(test)]
#[path = "raster_tests.rs"]
mod tests;
