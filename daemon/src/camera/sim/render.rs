//! The simulated D435 image: depth (Z16, 1 mm) and BodyPix-style part labels of a scene made of
//! parametric patches (the body) and analytic primitives (arm links, the ball, the wall).
//!
//! Pipeline per frame: clear the z-buffer (casting the wall in the same pass); tessellate and
//! rasterise each patch; ray-cast each other primitive; apply the sensor model ([`super::noise`]) to depth and the segmenter model
//! ([`super::labels`]) to labels. Every buffer is allocated in [`DepthRenderer::new`];
//! [`DepthRenderer::render`] allocates nothing.

use super::body::ColumnTerms;
use super::gown::PrintCoord;
use super::labels::{self, LABEL_SLOTS, LabelNoiseConfig};
use super::noise::{self, NoiseConfig, NoiseRows};
use super::occluder::Primitive;
use super::raster::{Frame, Tessellator};
use super::rays::RayTable;
use rt_core::camera::{Distortion, Intrinsics};
use rt_core::{Point, Real};

/// A surface patch given parametrically: the renderer tessellates (u, v) and rasterises.
pub trait Patch {
    /// The parameter rectangle u0, u1, v0, v1 (metres along the surface, so the grid step is a length).
    fn domain(&self) -> [Real; 4];
    /// The surface point at (u, v), camera frame (x right, y down, z forward).
    fn point(&self, u: Real, v: Real) -> Point;
    /// BodyPix part id at (u, v) (13 torso_back for the back).
    fn label(&self, u: Real, v: Real) -> i8;
    /// Albedo (0..1) at (u, v): what the colour image shows of the surface before the light
    /// ([`super::shading`]). A plain mid grey unless the patch is printed.
    fn albedo(&self, u: Real, v: Real) -> f32 {
        let _ = (u, v);
        0.5
    }
    /// A row of cells' albedo, `out[i] = albedo(us[i], v)`, to the bit. `cols` persists across
    /// the rows of one tessellation (`first` on its first call) so a tabulated print can work
    /// out its per-column terms once; the default ignores it.
    fn albedo_row(&self, us: &[Real], v: Real, first: bool, cols: &mut [PrintCoord], out: &mut [f32]) {
        let _ = (first, cols);
        for (o, &u) in out.iter_mut().zip(us) {
            *o = self.albedo(u, v);
        }
    }
    /// One grid row, `out[i] = point(us[i], v)`. `cols` persists across the rows of one
    /// tessellation (`first` on its first row) so a separable surface can cache per-column
    /// work; the default ignores it.
    fn point_row(&self, us: &[Real], v: Real, first: bool, cols: &mut [ColumnTerms], out: &mut [Point]) {
        let _ = (first, cols);
        for (o, &u) in out.iter_mut().zip(us) {
            *o = self.point(u, v);
        }
    }
}

/// Camera, tessellation and imperfection settings of the simulated depth stream.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderConfig {
    /// Depth intrinsics (pinhole; the D435 depth stream is rectified, coefficients zero).
    pub intrinsics: Intrinsics,
    /// Patch grid step (m): 3 mm projects to ~1.3 px at 1 m with fx 425 (triangles of about a
    /// pixel; the chord error over a 0.3 m radius is under 4 µm).
    pub tess_step_m: Real,
    /// Most grid vertices per patch row; wider patches get a coarser step instead of an allocation.
    pub max_grid_cols: usize,
    /// Depth sensor model.
    pub noise: NoiseConfig,
    /// Segmenter model.
    pub labels: LabelNoiseConfig,
}

impl RenderConfig {
    /// 848x480, the D435's recommended depth mode (intrinsics as the bench generator's).
    pub fn d435_848x480() -> Self {
        Self::with_intrinsics(intrinsics(848, 480, 425.0, 423.5, 239.5))
    }

    /// 640x480 with the intrinsics of the real unit in librealsense's test recording.
    pub fn d435_640x480() -> Self {
        Self::with_intrinsics(intrinsics(640, 480, 390.43, 331.39, 242.19))
    }

    /// 424x240, the D435's low-resolution depth mode (848x480's intrinsics halved): a quarter
    /// of the pixels to render and extract, for the fault campaign's many strokes.
    pub fn d435_424x240() -> Self {
        Self::with_intrinsics(intrinsics(424, 240, 212.5, 211.75, 119.75))
    }

    /// Default tessellation and imperfections for the given camera.
    pub fn with_intrinsics(intrinsics: Intrinsics) -> Self {
        let (noise, labels) = (NoiseConfig::default(), LabelNoiseConfig::default());
        Self { intrinsics, tess_step_m: 0.003, max_grid_cols: 2048, noise, labels }
    }
}

impl Default for RenderConfig {
    fn default() -> Self {
        Self::d435_848x480()
    }
}

fn intrinsics(width: u32, height: u32, f: f32, ppx: f32, ppy: f32) -> Intrinsics {
    Intrinsics { width, height, ppx, ppy, fx: f, fy: f, model: Distortion::BrownConrady, coeffs: [0.0; 5] }
}

/// What one frame contained: where depth went missing and how much of each part is visible.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RenderReport {
    /// Pixels with a depth value.
    pub valid_pixels: u32,
    /// Pixels whose ray hit nothing.
    pub no_surface: u32,
    /// Random (i.i.d.) dropouts.
    pub dropped_iid: u32,
    /// Dropouts at grazing incidence.
    pub dropped_grazing: u32,
    /// Dropouts at depth edges.
    pub dropped_edge: u32,
    /// Measured depth nearer than Min-Z.
    pub too_close: u32,
    /// Measured depth beyond the max range.
    pub too_far: u32,
    /// Patch triangles that covered at least one pixel centre's bounding box.
    pub triangles: u32,
    /// Final label image counts, index id + 1 (index 0 = background −1, 14 = torso_back).
    pub label_pixels_per_part: [u32; LABEL_SLOTS],
}

/// Renders frames of one camera mode into caller-provided images, allocation-free.
#[derive(Debug, Clone)]
pub struct DepthRenderer {
    cfg: RenderConfig,
    frame: Frame,
    rays: RayTable,
    tess: Tessellator,
    scratch: Vec<u8>,
    counts: Vec<u32>,
    noise_rows: NoiseRows,
}

impl DepthRenderer {
    /// Allocates the z-buffer, label, incidence and scratch images, the per-pixel ray table and
    /// the tessellation rows once.
    pub fn new(cfg: &RenderConfig) -> Self {
        let intr = &cfg.intrinsics;
        let (w, h) = (intr.width as usize, intr.height as usize);
        let rays = RayTable::new(intr);
        let (scratch, counts) = (vec![0; w * h + w], vec![0; w]);
        let tess = Tessellator::new(cfg.max_grid_cols);
        let noise_rows = NoiseRows::new(w);
        Self { cfg: *cfg, frame: Frame::new(w, h), rays, tess, scratch, counts, noise_rows }
    }

    /// The colour image (RGB8, aligned to depth: the same pixels) of the last frame rendered,
    /// with the colour sensor's noise drawn from `seed` ([`super::shading::expose`]).
    ///
    /// # Panics
    /// If `out` is not 3 × width × height long.
    pub fn colour(&self, seed: u64, out: &mut [u8]) {
        assert!(out.len() == 3 * self.frame.grey.len(), "colour image must be 3 × width × height");
        super::shading::expose(&self.frame.grey, self.frame.width, seed ^ 0x3C6E_F372_FE94_F82B, out);
    }

    /// Whether the clean frame's brightness is rendered for [`DepthRenderer::colour`] (on by
    /// default; depth and labels are the same either way).
    pub fn set_colour(&mut self, on: bool) {
        self.frame.lit = on;
    }

    /// The configuration the renderer was built with.
    pub fn config(&self) -> &RenderConfig {
        &self.cfg
    }

    /// The noise-free image of the last frame (z in metres, labels before label noise).
    pub fn clean(&self) -> &Frame {
        &self.frame
    }

    /// Renders one frame: `out_depth` (Z16, 1 mm, 0 = none) and `out_labels` (−1 = background),
    /// both width × height row-major. The same `seed` and scene give bit-identical images.
    ///
    /// # Panics
    /// If an output slice is not width × height long.
    pub fn render(
        &mut self,
        patches: &[&dyn Patch],
        prims: &[Primitive],
        seed: u64,
        out_depth: &mut [u16],
        out_labels: &mut [i8],
    ) -> RenderReport {
        let mut report = RenderReport::default();
        self.draw(patches, prims, seed, out_depth, out_labels, Some(&mut report));
        labels::count(out_labels, &mut report.label_pixels_per_part);
        report
    }

    /// [`DepthRenderer::render`] without the report (whose counts are passes over the image a
    /// camera backend has no use for): the same images.
    ///
    /// # Panics
    /// If an output slice is not width × height long.
    pub fn render_images(
        &mut self,
        patches: &[&dyn Patch],
        prims: &[Primitive],
        seed: u64,
        out_depth: &mut [u16],
        out_labels: &mut [i8],
    ) {
        self.draw(patches, prims, seed, out_depth, out_labels, None);
    }

    /// The images of one frame, and the report's counts but the per-part ones if asked for.
    fn draw(
        &mut self,
        patches: &[&dyn Patch],
        prims: &[Primitive],
        seed: u64,
        out_depth: &mut [u16],
        out_labels: &mut [i8],
        mut report: Option<&mut RenderReport>,
    ) {
        let (w, n) = (self.frame.width, self.frame.z.len());
        assert!(out_depth.len() == n && out_labels.len() == n, "output images must be {w} × height");
        let intr = self.cfg.intrinsics;
        // A wall labelled like the background is drawn first, fused with the clear: nearest wins
        // whatever the order (only an exact tie in depth with the wall would differ), and an
        // inheriting primitive drawn before it in `prims` sees the same label −1 either way.
        let wall = prims.iter().enumerate().find_map(|(k, p)| match *p {
            Primitive::Plane { point, normal, label: -1 } => Some((k, point, normal)),
            _ => None,
        });
        match wall {
            Some((_, point, normal)) => {
                super::plane::clear_with_plane(&mut self.frame, &self.rays, &point, &normal)
            }
            None => self.frame.clear(),
        }
        let hoisted = wall.map(|(k, ..)| k);
        for p in patches {
            let triangles = self.tess.draw(&mut self.frame, &intr, *p, self.cfg.tess_step_m);
            if let Some(r) = report.as_deref_mut() {
                r.triangles += triangles;
            }
        }
        let (fx, fy, pp) = (intr.fx as Real, intr.fy as Real, [intr.ppx as Real, intr.ppy as Real]);
        for (k, prim) in prims.iter().enumerate() {
            if Some(k) != hoisted {
                prim.draw(&mut self.frame, &self.rays, fx, fy, pp);
            }
        }
        let rows = &mut self.noise_rows;
        noise::apply(&self.cfg.noise, intr.fx, &self.frame, seed, out_depth, report, rows);
        out_labels.copy_from_slice(&self.frame.label);
        labels::apply(&self.cfg.labels, w, seed, out_labels, &mut self.scratch, &mut self.counts);
    }
}

#[cfg(test)]
#[path = "render_tests.rs"]
mod tests;

#[cfg(test)]
#[path = "occluder_tests.rs"]
mod occluder_tests;
