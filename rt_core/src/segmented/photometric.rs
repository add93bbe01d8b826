//! The bands' photometric term: the colour image aligned to depth shows what depth barely does,
//! the skin sliding along itself under a twist (a torso is close to a cylinder about its own
//! twist axis, so the point-to-plane term is nearly flat along that slide).
//!
//! Direct alignment as in DVO (Kerl, Sturm & Cremers 2013) and colored ICP (Park, Zhou & Koltun
//! 2017), one residual per selected model point and band: r = I(π(T_b p)) − (g + c_b), with I the
//! current grey image (bilinear), π the camera's projection, g the point's brightness in the
//! frame P was built from and c_b the band's brightness offset (light, auto exposure; carried
//! over frames). Linearised, ∂r/∂y = ∇I · ∂π/∂y =: n (a 1×3 row), and with the motion
//! y ↦ y + ω × (y − c) + τ the Jacobian is [(y − c) × n ; n], the point-to-plane form
//! ([`PlaneSums::add_residual`]): the rows go into the same normal equations as the surface pairs.
//!
//! Only points whose pixel (and the ±2 px window the samples read) is on the masked back at the
//! depth the band puts the point count: the arm, the ball and the back's own silhouette are left
//! out. Worst case per pass: `photo_max_points` × 2 bands × (5 masked-depth tests + 5 bilinear
//! samples), no search; nothing is allocated after [`Photometric::new`].

use super::bands::MAX_SEGMENTS;
use super::layout::Layout;
use crate::camera::ray_to_pixel;
use crate::error::Error;
use crate::extract::{DepthFrame, Extractor};
use crate::icp::kernel::{Kernel, weight};
use crate::icp::plane::PlaneSums;
use crate::{Point, Real, Vector};
use nalgebra::Isometry3;

/// A pixel's depth must be within this of the band's depth of the point (m): else something
/// else (the arm, the ball) is in front, or the band is off.
const OCCLUSION_M: f32 = 0.03;
/// Huber threshold of the brightness residual (of full scale): a shadow or a highlight the
/// model frame did not have weighs less.
const KERNEL: Kernel = Kernel::Huber { k: 0.05 };
/// Largest brightness offset a band may take (of full scale).
const MAX_OFFSET: Real = 0.3;
/// Samples read up to this many pixels from the projection (the central differences).
const WINDOW_PX: f32 = 2.0;

/// One frame's colour image (RGB8, aligned to the depth image: the same pixels) with the depth
/// frame and the extractor whose mask says which pixels are the back.
#[derive(Clone, Copy)]
pub struct ColourInput<'a> {
    /// RGB8, 3 bytes a pixel, width × height of the extractor's intrinsics.
    pub rgb: &'a [u8],
    /// The depth frame the colour was aligned to.
    pub frame: &'a DepthFrame<'a>,
    /// Mask and intrinsics.
    pub extractor: &'a Extractor,
}

impl ColourInput<'_> {
    /// Errors when the image is not 3 × width × height bytes or the depth frame does not fit.
    pub fn check(&self) -> Result<(), Error> {
        self.extractor.check_frame(self.frame)?;
        let i = self.extractor.intrinsics();
        let expected = 3 * i.width as usize * i.height as usize;
        if self.rgb.len() != expected {
            return Err(Error::InputSize {
                what: "colour image (RGB8, aligned to depth)",
                got: self.rgb.len(),
                expected,
            });
        }
        Ok(())
    }

    /// Grey value (0..1) of pixel (x, y), in the image.
    #[inline]
    fn grey(&self, x: usize, y: usize) -> f32 {
        let i = 3 * (y * self.extractor.intrinsics().width as usize + x);
        let px = &self.rgb[i..i + 3];
        (px[0] as f32 + 2.0 * px[1] as f32 + px[2] as f32) * (1.0 / 1020.0)
    }

    /// Grey value and its gradient (per pixel, central differences over ±1 px) at (u, v), or
    /// None when the window leaves the image or any of its five pixels is not the back at `z`.
    fn sample(&self, u: f32, v: f32, z: f32) -> Option<(f32, [f32; 2])> {
        let i = self.extractor.intrinsics();
        let (w, h) = (i.width as f32, i.height as f32);
        if !(u >= WINDOW_PX && v >= WINDOW_PX && u < w - 1.0 - WINDOW_PX && v < h - 1.0 - WINDOW_PX) {
            return None;
        }
        let near = |x: f32, y: f32| {
            self.extractor
                .masked_depth(self.frame, x.round() as u32, y.round() as u32)
                .is_some_and(|d| (d - z).abs() < OCCLUSION_M)
        };
        let d = WINDOW_PX;
        if !(near(u, v) && near(u - d, v) && near(u + d, v) && near(u, v - d) && near(u, v + d)) {
            return None;
        }
        let patch = Patch::around(self, u, v);
        let c = patch.bilinear(u, v);
        let gx = 0.5 * (patch.bilinear(u + 1.0, v) - patch.bilinear(u - 1.0, v));
        let gy = 0.5 * (patch.bilinear(u, v + 1.0) - patch.bilinear(u, v - 1.0));
        Some((c, [gx, gy]))
    }

    /// The pixel of camera-frame point `y` (None behind the camera).
    #[inline]
    fn project(&self, y: &Point) -> Option<[f32; 2]> {
        (y.z > 1e-3)
            .then(|| ray_to_pixel(self.extractor.intrinsics(), [(y.x / y.z) as f32, (y.y / y.z) as f32]))
    }

    /// ∂r/∂y = ∇I · ∂π/∂y for the pinhole model at `y` (the depth stream is rectified).
    #[inline]
    fn image_jacobian(&self, y: &Point, g: [f32; 2]) -> Vector {
        let i = self.extractor.intrinsics();
        let (gx, gy) = (g[0] as Real * i.fx as Real, g[1] as Real * i.fy as Real);
        let iz = 1.0 / y.z;
        Vector::new(gx * iz, gy * iz, -(gx * y.x + gy * y.y) * iz * iz)
    }
}

/// Bilinear interpolation at (u, v) (pixel centres at integers; the caller keeps (u, v) at
/// least [`WINDOW_PX`] inside the image) of the grey values `grey` gives for pixel (x, y).
#[inline(always)]
fn bilinear_of(u: f32, v: f32, grey: impl Fn(usize, usize) -> f32) -> f32 {
    let (x, y) = (u.floor(), v.floor());
    let (fx, fy) = (u - x, v - y);
    let (x, y) = (x as usize, y as usize);
    let (g00, g10) = (grey(x, y), grey(x + 1, y));
    let (g01, g11) = (grey(x, y + 1), grey(x + 1, y + 1));
    let top = g00 + fx * (g10 - g00);
    let bottom = g01 + fx * (g11 - g01);
    top + fy * (bottom - top)
}

/// The grey values a sample's five bilinear reads share: the 4×4 pixels around
/// (⌊u⌋, ⌊v⌋) but the corners, each computed once (the five reads need 20). A read whose pixel
/// is outside (u ± 1 rounded across a pixel) computes its own: the same value either way.
struct Patch<'a, 'b> {
    img: &'a ColourInput<'b>,
    x0: usize,
    y0: usize,
    /// Row-major from (x0, y0); the corners NaN (not computed).
    grey: [f32; 16],
}

impl<'a, 'b> Patch<'a, 'b> {
    /// The patch of (u, v), at least [`WINDOW_PX`] inside the image (its pixels are).
    #[inline]
    fn around(img: &'a ColourInput<'b>, u: f32, v: f32) -> Self {
        let (x0, y0) = (u.floor() as usize - 1, v.floor() as usize - 1);
        let mut grey = [f32::NAN; 16];
        for (dy, row) in grey.chunks_exact_mut(4).enumerate() {
            let corner_row = dy == 0 || dy == 3;
            for (dx, g) in row.iter_mut().enumerate() {
                if !(corner_row && (dx == 0 || dx == 3)) {
                    *g = img.grey(x0 + dx, y0 + dy);
                }
            }
        }
        Self { img, x0, y0, grey }
    }

    /// The bilinear grey value at (u, v) ([`bilinear_of`]) from the patch.
    #[inline]
    fn bilinear(&self, u: f32, v: f32) -> f32 {
        bilinear_of(u, v, |x, y| {
            let (dx, dy) = (x.wrapping_sub(self.x0), y.wrapping_sub(self.y0));
            match self.grey.get(dy.wrapping_mul(4).wrapping_add(dx)) {
                Some(&g) if dx < 4 && dy < 4 && !g.is_nan() => g,
                _ => self.img.grey(x, y),
            }
        })
    }
}

/// What one frame's photometric rows amounted to.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PhotoReport {
    /// Residuals used at the last pass (a point counts once per band it weighs in).
    pub residuals: usize,
    /// RMS brightness residual of those (of full scale; 0 without any).
    pub rmse: Real,
}

/// The selected model points with their brightness and band weights, and each band's offset.
#[derive(Debug, Clone)]
pub struct Photometric {
    points: Vec<Point>,
    grey: Vec<f32>,
    /// Hat weights (k, f) of each point's axis coordinate: weight 1 − f on band k, f on k + 1.
    hat: Vec<(usize, Real)>,
    offset: [Real; MAX_SEGMENTS],
    weight: Real,
}

impl Photometric {
    /// Samples the model frame's colour (`model`: the frame P was built from, so P's frame is
    /// its camera frame) at every point of P and keeps those that see the back there with a
    /// brightness gradient of at least `min_gradient` per pixel (flat patches say nothing),
    /// thinned evenly to `max_points`. `weight` is one residual's weight relative to one surface
    /// pair (brightness in full scale against metres). Allocates: this is the construction
    /// phase. Errors when no point qualifies.
    pub fn new(
        model: &ColourInput,
        p: &[Point],
        layout: &Layout,
        weight: Real,
        min_gradient: Real,
        max_points: usize,
    ) -> Result<Self, Error> {
        model.check()?;
        let keep: Vec<(Point, f32)> = p
            .iter()
            .filter_map(|x| {
                let [u, v] = model.project(x)?;
                let (c, g) = model.sample(u, v, x.z as f32)?;
                ((g[0] * g[0] + g[1] * g[1]).sqrt() as Real >= min_gradient).then_some((*x, c))
            })
            .collect();
        if keep.is_empty() {
            return Err(Error::Empty { what: "textured model points for the photometric term" });
        }
        let stride = keep.len().div_ceil(max_points.max(1));
        let chosen: Vec<_> = keep.iter().step_by(stride).collect();
        let hat = chosen.iter().map(|(x, _)| layout.bands.hat(layout.axis.coordinate(x))).collect();
        Ok(Self {
            points: chosen.iter().map(|(x, _)| *x).collect(),
            grey: chosen.iter().map(|(_, c)| *c).collect(),
            hat,
            offset: [0.0; MAX_SEGMENTS],
            weight,
        })
    }

    /// Model points in use.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether no model point is in use (never after a successful [`Photometric::new`]).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The bands' brightness offsets, carried into the next frame.
    pub fn offsets(&self) -> [Real; MAX_SEGMENTS] {
        self.offset
    }

    /// Puts back offsets saved with [`Photometric::offsets`].
    pub fn set_offsets(&mut self, offsets: &[Real; MAX_SEGMENTS]) {
        self.offset = *offsets;
    }

    /// Forgets the bands' brightness offsets (after a lost track).
    pub fn reset(&mut self) {
        self.offset = [0.0; MAX_SEGMENTS];
    }

    /// Adds every usable residual of the selected points under the band transforms `t` to the
    /// bands' normal equations `sums` (linearised about `centres`, the bands' moved centroids),
    /// then refits each band's brightness offset from this pass's residuals.
    pub fn add_rows(
        &mut self,
        img: &ColourInput,
        t: &[Isometry3<Real>; MAX_SEGMENTS],
        centres: &[Point; MAX_SEGMENTS],
        sums: &mut [PlaneSums; MAX_SEGMENTS],
    ) -> PhotoReport {
        let mut off_sum = [(0.0, 0.0); MAX_SEGMENTS];
        let (mut n, mut sse) = (0usize, 0.0);
        for ((p, &g), &(k, f)) in self.points.iter().zip(&self.grey).zip(&self.hat) {
            for (b, wb) in [(k, 1.0 - f), (k + 1, f)] {
                if wb <= 0.0 {
                    continue;
                }
                let y = t[b] * p;
                let Some([u, v]) = img.project(&y) else { continue };
                let Some((c, grad)) = img.sample(u, v, y.z as f32) else { continue };
                let r = (c - g) as Real - self.offset[b];
                let j = img.image_jacobian(&y, grad);
                let w = self.weight * wb * weight(&KERNEL, r);
                sums[b].add_residual(&y, &j, r, &centres[b], w);
                off_sum[b].0 += wb * (c - g) as Real;
                off_sum[b].1 += wb;
                n += 1;
                sse += r * r;
            }
        }
        for (o, (s, w)) in self.offset.iter_mut().zip(off_sum) {
            if w > 10.0 {
                *o = (s / w).clamp(-MAX_OFFSET, MAX_OFFSET);
            }
        }
        PhotoReport { residuals: n, rmse: if n == 0 { 0.0 } else { (sse / n as Real).sqrt() } }
    }
}
