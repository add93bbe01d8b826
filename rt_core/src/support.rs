//! Model support: which parts of the scene the model P was built from, so that points of the
//! current cloud Q that P never saw are left out of the alignment.
//!
//! P is built once from one frame. Whatever was hidden then (by the robot's own arm at its home
//! pose, by the person's arm, outside the mask) is missing from P; when it comes into view, Q
//! holds points with no counterpart in P. Point-to-point ICP pulls the nearest P points toward
//! them (a systematic slide of T), and Eq. (2) counts them as failures. This is the Q-side half
//! of the visibility reasoning whose P-side half is [`crate::visibility`]: a q is kept only if,
//! mapped back into the model frame by the warm-start T⁻¹, it lands on a pixel that was inside
//! the model frame's extraction mask (grown by a margin, so the back's own edges stay) and,
//! where the model frame had a depth there, at about that depth: an object held in front of
//! the back inside the mask (a towel the segmenter takes for the back) is not the back either.
//!
//! The test also says *why* a q is dropped ([`Landing`], counted in [`SupportCounts`]): off the
//! model's mask is normal (the back's edge moving, an arm that hid part of it at model time);
//! on the mask but nearer to the camera than the model frame's depth by more than the depth
//! margin is something in front of the back. [`SupportCounts::front_share`] is the share of the
//! latter among the points that landed on the support; the interlock's `object_in_front` gate
//! reads it (a towel held up covers the back, its points are dropped here, and the rest of the
//! back keeps a good fit: no other gate sees it).
//!
//! Cost per frame: one transform and one projection per q (|Q| ≤ `max_points`). No allocation
//! after [`ModelSupport::from_frame`].

use crate::camera::{Intrinsics, ray_to_pixel};
use crate::cloud::PointCloud;
use crate::error::{Error, check_range};
use crate::extract::{DepthFrame, Extractor};
use crate::front_noise::FrontNoise;
use crate::{Point, Real};
use nalgebra::Isometry3;

/// Largest margin (pixels) the support mask may be grown by.
pub const MAX_MARGIN_PX: u32 = 30;

/// Fixed-point steps of the ray cast ([`ModelSupport::back_along_ray`]), a bound on its cost
/// (each reads one model pixel). The step is exact on a flat back under a rigid map; a ray
/// not converged within it is left off the mask (not counted: the side that cannot trip).
pub const CAST_ITERATIONS: usize = 8;

/// The depth step (m) the ray cast differences `to_model` over for dp.z/dz (exact for a
/// rigid map, whatever the step).
const CAST_STEP_M: Real = 0.1;

/// `[tracker] model_support*`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupportConfig {
    /// Drop Q points outside the model's support before ICP.
    pub enabled: bool,
    /// Growth of the model frame's mask (pixels): tolerance for the back's own edge moving.
    pub margin_px: u32,
    /// Largest difference (m) between q's depth in the model frame and the model frame's depth
    /// at that pixel: what the warm-start T leaves of the back's motion and bending.
    pub depth_margin_m: Real,
    /// The least margin (m) in front of the model frame's depth beyond which a point counts as
    /// covering the back in [`count_landings`] (the `object_in_front` share only; the points
    /// kept for ICP use `depth_margin_m`): the floor of the noise-scaled margin
    /// ([`crate::front_noise`]).
    pub front_margin_m: Real,
    /// That margin in σ of the measured depth-residual noise at the point's depth
    /// ([`crate::front_noise`]), at least `front_margin_m`.
    pub front_sigmas: Real,
    /// With the piecewise-rigid refinement on, map q into the model frame by the bands'
    /// carried transforms rather than the one rigid T: on a twisting back the rigid T is off at
    /// the ends, and a tight mask there drops the very points that would show the bands the turn.
    pub banded: bool,
}

impl Default for SupportConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            margin_px: 3,
            depth_margin_m: 0.05,
            front_margin_m: 0.02,
            front_sigmas: 4.0,
            banded: true,
        }
    }
}

impl SupportConfig {
    /// Checks every value, naming the key.
    pub fn validate(&self) -> Result<(), Error> {
        check_range(
            "tracker.model_support_margin_px",
            f64::from(self.margin_px),
            0.0,
            f64::from(MAX_MARGIN_PX),
            "0..=30 px",
        )?;
        check_range("tracker.model_support_depth_m", self.depth_margin_m, 0.005, 0.5, "0.005..=0.5 m")?;
        check_range(
            "tracker.model_support_front_m",
            self.front_margin_m,
            0.005,
            self.depth_margin_m,
            "0.005 m..=model_support_depth_m",
        )?;
        check_range("tracker.model_support_front_sigmas", self.front_sigmas, 2.0, 10.0, "2..=10")
    }
}

/// The model frame's mask, grown by the margin: true where the model saw the back.
#[derive(Debug, Clone)]
pub struct ModelSupport {
    intr: Intrinsics,
    mask: Vec<bool>,
    depth: Vec<f32>,
    depth_margin_m: f32,
    /// The ray cast's convergence tolerance (m): half the least front margin.
    cast_tol_m: f32,
    /// Mean depth (m) of the model frame's masked pixels: where a ray cast starts when the
    /// point itself lands off the mask ([`ModelSupport::back_along_ray`]).
    mean_depth_m: f32,
}

impl ModelSupport {
    /// The depth margin (m): how far from the back a point still is the back.
    pub fn depth_margin_m(&self) -> f32 {
        self.depth_margin_m
    }

    /// From the frame P was built from, masked by `extractor` (the same test that built P).
    pub fn from_frame(extractor: &Extractor, frame: &DepthFrame, cfg: &SupportConfig) -> Result<Self, Error> {
        cfg.validate()?;
        extractor.check_frame(frame)?;
        let intr = *extractor.intrinsics();
        let (w, h) = (intr.width as usize, intr.height as usize);
        let depth: Vec<f32> = (0..w * h)
            .map(|i| extractor.masked_depth(frame, (i % w) as u32, (i / w) as u32).unwrap_or(0.0))
            .collect();
        let seen: Vec<bool> = depth.iter().map(|&d| d > 0.0).collect();
        let n_seen = seen.iter().filter(|&&s| s).count();
        let mean_depth_m = depth.iter().sum::<f32>() / n_seen.max(1) as f32;
        let mask = grow(&seen, w, h, cfg.margin_px as usize);
        Ok(Self {
            intr,
            mask,
            depth,
            depth_margin_m: cfg.depth_margin_m as f32,
            cast_tol_m: 0.5 * cfg.front_margin_m as f32,
            mean_depth_m,
        })
    }

    /// The pixel index a model-frame point projects to: None for a non-finite point, one at or
    /// behind the camera, off the image or off the grown mask.
    #[inline]
    fn pixel_on_mask(&self, p: &Point) -> Option<usize> {
        if !p.coords.iter().all(|v| v.is_finite()) || p.z <= 1e-3 {
            return None;
        }
        let [u, v] = ray_to_pixel(&self.intr, [(p.x / p.z) as f32, (p.y / p.z) as f32]);
        let (u, v) = (u.round(), v.round());
        if !(u >= 0.0 && v >= 0.0 && u < self.intr.width as f32 && v < self.intr.height as f32) {
            return None;
        }
        let i = v as usize * self.intr.width as usize + u as usize;
        self.mask[i].then_some(i)
    }

    /// The model frame's depth (m) at the pixel a model-frame point projects to: None off the
    /// image, off the grown mask, or where the model frame had no depth.
    #[inline]
    fn depth_under(&self, p: &Point) -> Option<f32> {
        self.pixel_on_mask(p).map(|i| self.depth[i]).filter(|&d| d > 0.0)
    }

    /// The depth (m, current camera frame) at which the camera ray through `q` meets the back
    /// the model frame saw, or None when it does not (within [`CAST_ITERATIONS`]).
    ///
    /// Why: a point far in front of the back (an object near the camera) is not near the back
    /// in 3-D, so `to_model(q)` carries the camera's motion since the model frame as parallax
    /// (f·t/z: 424 px · 0.1 m / 0.3 m = 140 px for a 10 cm move at 30 cm) and lands off the
    /// mask, though the object hides the back along its own ray. The back the camera would
    /// see there is on that ray: z_b with f(z_b) = p(z_b).z − D(π(p(z_b))) = 0, p(z) =
    /// `to_model`(z·q/q.z), D the model frame's depth, π its projection. Solved by the
    /// fixed-point (Newton) step z_b ← z_b − f/g, g = dp.z/dz (constant for a rigid map), from
    /// q's own depth, or from the model frame's mean depth when q lands off the mask; a step
    /// off the mask ends it (no back there); converged when |f| ≤ half the depth margin.
    pub fn back_along_ray(&self, q: &Point, to_model: &impl Fn(&Point) -> Point) -> Option<Real> {
        if !q.coords.iter().all(|v| v.is_finite()) || q.z <= 1e-3 {
            return None;
        }
        let ray = q.coords / q.z;
        let at = |z: Real| to_model(&Point::from(ray * z));
        let g = (at(q.z + CAST_STEP_M).z - at(q.z).z) / CAST_STEP_M;
        if g.is_nan() || g < 0.1 {
            return None;
        }
        let mut z = q.z;
        if self.depth_under(&at(z)).is_none() {
            z += (Real::from(self.mean_depth_m) - at(z).z) / g;
        }
        let tol = Real::from(self.cast_tol_m);
        for _ in 0..CAST_ITERATIONS {
            if z.is_nan() || z <= 1e-3 {
                return None;
            }
            let p = at(z);
            let f = p.z - Real::from(self.depth_under(&p)?);
            if f.abs() <= tol {
                return Some(z);
            }
            z -= f / g;
        }
        None
    }

    /// Where a camera-frame point `q` lands ([`ModelSupport::classify_model_point`] of
    /// `to_model(q)`), a point landing off the mask judged again along its camera ray
    /// ([`ModelSupport::back_along_ray`]): in front when the back lies farther along the ray
    /// than q by more than the depth margin, on the back when within it. Only the points that
    /// land off the mask are cast, so what the test said of the others is unchanged.
    /// The margin at each point is `noise`'s at its depth ([`FrontNoise::margin_at`]); with it
    /// comes the probability that noise alone put a healthy point in front there (0 for a
    /// point with no model depth to compare with, which cannot be in front).
    pub fn classify_along_ray(
        &self,
        q: &Point,
        to_model: &impl Fn(&Point) -> Point,
        noise: &FrontNoise,
    ) -> (Landing, f32) {
        let p = to_model(q);
        match self.residual(&p) {
            Some(None) => (Landing::OnBack, 0.0),
            Some(Some(dz)) => {
                let (m, tail) = noise.margin_and_tail(p.z as f32);
                (landing_of(dz, m), tail)
            }
            None => match self.back_along_ray(q, to_model) {
                Some(zb) => {
                    let (m, tail) = noise.margin_and_tail(zb as f32);
                    let m = Real::from(m);
                    if zb - q.z > m {
                        (Landing::InFront, tail)
                    } else if (zb - q.z).abs() <= m {
                        (Landing::OnBack, tail)
                    } else {
                        (Landing::Outside, 0.0)
                    }
                }
                None => (Landing::Outside, 0.0),
            },
        }
    }

    /// A model-frame point's depth residual: None off the image or the grown mask, Some(None)
    /// where the model frame had no depth, else Some(z − D) (m; negative = nearer the camera).
    #[inline]
    pub fn residual(&self, p: &Point) -> Option<Option<f32>> {
        let d = self.depth[self.pixel_on_mask(p)?];
        Some((d > 0.0).then(|| p.z as f32 - d))
    }

    /// Pixels in the (grown) support.
    pub fn pixels(&self) -> usize {
        self.mask.iter().filter(|&&m| m).count()
    }

    /// Whether `q` (current camera frame), taken into the model frame by `model_from_cam`, lands
    /// on a pixel the model saw, and near the depth it saw there (pixels of the grown margin
    /// and holes of the model frame have no depth to compare with: the pixel test alone).
    #[inline]
    pub fn contains(&self, model_from_cam: &Isometry3<Real>, q: &Point) -> bool {
        self.contains_model_point(&(model_from_cam * q))
    }

    /// [`ModelSupport::contains`] for a point already in the model frame (the piecewise-rigid
    /// map of [`crate::segmented::band_map`] puts it there).
    #[inline]
    pub fn contains_model_point(&self, p: &Point) -> bool {
        self.classify_model_point(p) == Landing::OnBack
    }

    /// Where a point already in the model frame lands: off the grown mask, or on it and then
    /// at the model frame's depth there (within the margin), in front of it or behind it.
    /// Pixels of the grown margin and holes of the model frame have no depth: on the back.
    #[inline]
    pub fn classify_model_point(&self, p: &Point) -> Landing {
        self.classify_within(p, self.depth_margin_m)
    }

    /// [`ModelSupport::classify_model_point`] with the depth margin `margin` (m).
    #[inline]
    fn classify_within(&self, p: &Point, margin: f32) -> Landing {
        match self.residual(p) {
            None => Landing::Outside,
            Some(None) => Landing::OnBack,
            Some(Some(dz)) => landing_of(dz, margin),
        }
    }
}

/// Where a point with depth residual `dz` (m, z − D) lands on the mask, with margin `margin`:
/// z is the depth along the model frame's optical axis, so negative is nearer the camera.
#[inline]
fn landing_of(dz: f32, margin: f32) -> Landing {
    if dz.abs() <= margin {
        Landing::OnBack
    } else if dz < 0.0 {
        Landing::InFront
    } else {
        Landing::Behind
    }
}

/// Where one q lands in the model frame ([`ModelSupport::classify_model_point`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Landing {
    /// Off the model frame's grown mask (or not a usable point): the model never saw there.
    Outside,
    /// On the mask and, where the model frame had a depth, within the depth margin of it: kept.
    OnBack,
    /// On the mask, nearer to the camera than the model frame's depth by more than the margin:
    /// an object between the camera and the back.
    InFront,
    /// On the mask, farther than the model frame's depth by more than the margin.
    Behind,
}

/// What the support test made of one cloud Q, point by point.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SupportCounts {
    /// Kept ([`Landing::OnBack`]).
    pub kept: usize,
    /// Dropped as off the model's mask ([`Landing::Outside`]): normal at the back's edges.
    pub outside: usize,
    /// Dropped as in front of the model's back ([`Landing::InFront`]).
    pub in_front: usize,
    /// Dropped as behind the model's back ([`Landing::Behind`]).
    pub behind: usize,
    /// How many of `in_front` the depth noise alone is expected to put there (the sum of each
    /// counted point's [`FrontNoise::tail_at`]; 0 before calibration and in the drop test).
    pub expected_in_front: f32,
}

impl SupportCounts {
    /// Points dropped for any reason.
    pub fn dropped(&self) -> usize {
        self.outside + self.in_front + self.behind
    }

    /// Points that landed on the model's (grown) mask: kept, in front or behind.
    pub fn on_support(&self) -> usize {
        self.kept + self.in_front + self.behind
    }

    /// (in_front − what the noise explains) / on_support, at least 0 (0 when nothing landed on
    /// the support, or the test did not run): the share of the masked points the model saw
    /// that something covers. Off-mask points are in neither count, so an arm uncovering an
    /// unseen part of the back does not dilute it.
    pub fn front_share(&self) -> Real {
        match self.on_support() {
            0 => 0.0,
            n => (self.in_front as Real - Real::from(self.expected_in_front)).max(0.0) / n as Real,
        }
    }
}

/// Square growth of a binary mask by `r` pixels (a separable max filter: rows, then columns).
fn grow(mask: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    if r == 0 {
        return mask.to_vec();
    }
    let mut rows = vec![false; w * h];
    for y in 0..h {
        let row = &mask[y * w..(y + 1) * w];
        for x in 0..w {
            rows[y * w + x] = row[x.saturating_sub(r)..(x + r + 1).min(w)].iter().any(|&m| m);
        }
    }
    let mut out = vec![false; w * h];
    for x in 0..w {
        for y in 0..h {
            out[y * w + x] = (y.saturating_sub(r)..(y + r + 1).min(h)).any(|k| rows[k * w + x]);
        }
    }
    out
}

/// Keeps, in place and in order, the points of `cloud` the support contains under
/// `cam_from_model` (the warm-start T, P → Q); returns what it kept and why it dropped the rest.
pub fn keep_supported(
    cloud: &mut PointCloud,
    support: &ModelSupport,
    cam_from_model: &Isometry3<Real>,
) -> SupportCounts {
    let inv = cam_from_model.inverse();
    keep_supported_mapped(cloud, support, |q| inv * q)
}

/// [`keep_supported`] with each q taken into the model frame by `to_model` (the bands' blended
/// inverse on a bending back, [`crate::segmented::band_map::BandMap`]).
pub fn keep_supported_mapped(
    cloud: &mut PointCloud,
    support: &ModelSupport,
    to_model: impl Fn(&Point) -> Point,
) -> SupportCounts {
    let n = cloud.len();
    let pts = cloud.points_mut();
    let mut c = SupportCounts::default();
    for i in 0..n {
        match support.classify_model_point(&to_model(&pts[i])) {
            Landing::OnBack => {
                pts[c.kept] = pts[i];
                c.kept += 1;
            }
            Landing::Outside => c.outside += 1,
            Landing::InFront => c.in_front += 1,
            Landing::Behind => c.behind += 1,
        }
    }
    cloud.truncate(c.kept);
    c
}

/// Where the points of `points` land, each taken into the model frame by `to_model`, without
/// changing them: every k-th point, k = ⌈|points| / max⌉, so at most `max` are tested (the
/// cost of the support test itself). Run on the frame's masked points before the voxel grid,
/// it measures image area: a voxel grid counts a flat object facing the camera, nearer than an
/// oblique back, with fewer points per pixel than the back it hides (measured: an arm band over
/// 41 % of the back's height read 0.14 of Q), and so under-weights what covers the back.
/// A point landing off the mask is judged again along its camera ray
/// ([`ModelSupport::classify_along_ray`]): an object near the camera lands off the mask by
/// parallax though it hides the back. One still off the mask is in front when `across(q)`
/// finds the back behind it in the frame itself ([`crate::occluder::across_the_back`]: where
/// the model frame saw no back, it has no depth to compare with). In front means beyond
/// `noise`'s margin at the point's depth, and the count carries what the noise alone explains
/// of it ([`crate::front_noise`]); while `noise` is calibrating, the residuals feed it, and the
/// frame is ended on it.
pub fn count_landings(
    points: &[Point],
    support: &ModelSupport,
    to_model: impl Fn(&Point) -> Point,
    across: impl Fn(&Point) -> bool,
    max: usize,
    noise: &mut FrontNoise,
) -> SupportCounts {
    let stride = points.len().div_ceil(max.max(1)).max(1);
    let mut c = SupportCounts::default();
    if noise.calibrating() {
        for q in points.iter().step_by(stride) {
            let p = to_model(q);
            if let Some(Some(dz)) = support.residual(&p) {
                noise.observe(dz, p.z as f32);
            }
        }
        noise.update_running();
    }
    for q in points.iter().step_by(stride) {
        let (landing, tail) = support.classify_along_ray(q, &to_model, noise);
        c.expected_in_front += tail;
        match landing {
            Landing::OnBack => c.kept += 1,
            Landing::Outside if across(q) => c.in_front += 1,
            Landing::Outside => c.outside += 1,
            Landing::InFront => c.in_front += 1,
            Landing::Behind => c.behind += 1,
        }
    }
    noise.end_frame();
    c
}

#[cfg(test)]
mod tests {
    use crate::front_noise::FrontNoise;

    /// The front count's noise before calibration: the support's own 5 cm margin.
    fn uncalibrated() -> FrontNoise {
        let c = SupportConfig::default();
        FrontNoise::new(c.front_sigmas, c.front_margin_m, c.depth_margin_m)
    }

    use super::*;
    use crate::camera::Distortion;
    use crate::extract::ExtractConfig;

    fn intr() -> Intrinsics {
        Intrinsics {
            width: 64,
            height: 48,
            ppx: 32.0,
            ppy: 24.0,
            fx: 60.0,
            fy: 60.0,
            model: Distortion::None,
            coeffs: [0.0; 5],
        }
    }

    fn frame_with(hole: impl Fn(usize, usize) -> bool) -> (Vec<u16>, Vec<i8>) {
        let (w, h) = (64, 48);
        let mut depth = vec![1000u16; w * h];
        let labels = vec![13i8; w * h];
        for y in 0..h {
            for x in 0..w {
                if hole(x, y) {
                    depth[y * w + x] = 0;
                }
            }
        }
        (depth, labels)
    }

    fn margin(margin_px: u32) -> SupportConfig {
        SupportConfig { enabled: true, margin_px, ..SupportConfig::default() }
    }

    fn extractor() -> Extractor {
        let cfg = ExtractConfig { depth_scale: 0.001, ..ExtractConfig::default() };
        Extractor::new(&intr(), &cfg).expect("extractor")
    }

    #[test]
    fn points_the_model_never_saw_are_dropped_and_the_rest_kept_in_order() {
        // The model frame had a hole (an arm) over columns 40..: the plane behind it is unseen.
        let (depth, labels) = frame_with(|x, _| x >= 40);
        let ex = extractor();
        let s =
            ModelSupport::from_frame(&ex, &DepthFrame { depth: &depth, labels: Some(&labels) }, &margin(0))
                .expect("support");
        assert_eq!(s.pixels(), 40 * 48);
        // Points on the plane z = 1 at columns 10, 30 (seen) and 50 (unseen).
        let at = |u: f64| Point::new((u - 32.0) / 60.0, 0.0, 1.0);
        let mut c = PointCloud::with_capacity(8);
        for u in [10.0, 50.0, 30.0] {
            c.push(at(u)).expect("room");
        }
        // And one in front of the seen back at column 20 (a towel held up, 25 cm nearer).
        let towel = Point::new((20.0 - 32.0) / 60.0 * 0.75, 0.0, 0.75);
        c.push(towel).expect("room");
        let counts = keep_supported(&mut c, &s, &Isometry3::identity());
        assert_eq!(counts.dropped(), 2, "the unseen point and the one in front of the back");
        let want = SupportCounts { kept: 2, outside: 1, in_front: 1, behind: 0, expected_in_front: 0.0 };
        assert_eq!(counts, want, "each dropped for its reason");
        assert_eq!((counts.on_support(), counts.front_share()), (3, 1.0 / 3.0));
        assert_eq!(c.points(), &[at(10.0), at(30.0)]);
        // The same point moved by T is judged where T⁻¹ takes it: shifted 20 px right, the
        // point seen at column 50 maps back to column 30, inside the support.
        let t = Isometry3::translation(20.0 / 60.0, 0.0, 0.0);
        let mut c = PointCloud::with_capacity(2);
        c.push(at(50.0)).expect("room");
        assert_eq!(keep_supported(&mut c, &s, &t).dropped(), 0);
    }

    /// The front count judged against the measured noise (`crate::front_noise`): a flat back at
    /// 1 m, the model frame exact, each frame's depths with Gaussian noise σ. A towel 3 cm in
    /// front over 40 % of the back (σ 5.4 mm: Intel's floor on two frames) is inside the
    /// support's 5 cm margin, so the old fixed-margin count saw none of it; after the 15
    /// calibration frames it is counted beyond 4σ = 2.16 cm. A healthy back 5.5× noisier (σ 3 cm)
    /// put 5 % in front of the fixed 5 cm margin; beyond 4σ, less the expected tail, ~0.
    #[test]
    fn a_towel_inside_the_margin_counts_once_the_noise_is_measured_and_noise_alone_does_not() {
        let (depth, labels) = frame_with(|_, _| false);
        let s = ModelSupport::from_frame(
            &extractor(),
            &DepthFrame { depth: &depth, labels: Some(&labels) },
            &margin(0),
        )
        .expect("support");
        let mut seed = 99u64;
        let mut normal = move || {
            let mut u = || {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                ((seed >> 40) as f64 + 0.5) / (1u64 << 24) as f64
            };
            (-2.0 * u().ln()).sqrt() * (std::f64::consts::TAU * u()).cos()
        };
        // One frame: every pixel's ray at 1 m + noise, the towel's pixels (x < 26: 40 %) at
        // `towel` m in front.
        let mut frame = |sigma: f64, towel: Option<f64>| -> Vec<Point> {
            (0..64 * 48)
                .map(|i| {
                    let (u, v) = ((i % 64) as f64, (i / 64) as f64);
                    let z = match towel {
                        Some(d) if u < 26.0 => 1.0 - d,
                        _ => 1.0 + sigma * normal(),
                    };
                    Point::new((u - 32.0) / 60.0 * z, (v - 24.0) / 60.0 * z, z)
                })
                .collect()
        };
        for (sigma, towel, fixed_range, measured_range) in
            [(0.0054, Some(0.03), (0.0, 0.0), (0.39, 0.41)), (0.03, None, (0.04, 0.06), (0.0, 0.005))]
        {
            let mut noise = uncalibrated();
            for k in 0..crate::front_noise::CALIBRATION_FRAMES {
                let c = count_landings(&frame(sigma, None), &s, |q| *q, |_| false, usize::MAX, &mut noise);
                assert!(c.front_share() < 0.005, "calibration frame {k}, σ {sigma}: {}", c.front_share());
            }
            let e = noise.coeff().expect("calibrated");
            // Residuals beyond the support's 5 cm are left out of the calibration: at σ 3 cm
            // that cut reads ε̂ ~12 % low.
            let e = Real::from(e);
            assert!(e > 0.85 * sigma && e < 1.05 * sigma, "ε̂ {e} for σ {sigma}");
            let q = frame(sigma, towel);
            // The old count: in front of the support's own 5 cm margin.
            let fixed = q.iter().filter(|p| s.classify_model_point(p) == Landing::InFront).count();
            let measured = count_landings(&q, &s, |q| *q, |_| false, usize::MAX, &mut noise);
            let (f, m) = (fixed as Real / q.len() as Real, measured.front_share());
            assert!(f >= fixed_range.0 && f <= fixed_range.1, "σ {sigma}: fixed 5 cm margin {f}");
            assert!(m >= measured_range.0 && m <= measured_range.1, "σ {sigma}: measured {m}");
        }
    }

    /// The reason a q is dropped: the model frame's depth at its pixel (1 m) within the 5 cm
    /// margin keeps it, nearer by more is in front, farther by more is behind, off the mask is
    /// outside; the margin ring and the holes of the model frame have no depth to compare with.
    #[test]
    fn each_point_is_classified_by_where_it_lands_and_at_what_depth() {
        let (depth, labels) = frame_with(|x, y| x >= 40 || (x == 5 && y == 24));
        let s = ModelSupport::from_frame(
            &extractor(),
            &DepthFrame { depth: &depth, labels: Some(&labels) },
            &margin(2),
        )
        .expect("support");
        // A point on the ray through column u at depth z (row 24).
        let at = |u: f64, z: f64| Point::new((u - 32.0) / 60.0 * z, 0.0, z);
        for (u, z, want) in [
            (20.0, 1.0, Landing::OnBack),
            (20.0, 0.951, Landing::OnBack),
            (20.0, 1.049, Landing::OnBack),
            (20.0, 0.94, Landing::InFront),
            (20.0, 0.5, Landing::InFront),
            (20.0, 1.06, Landing::Behind),
            // The grown margin (columns 40, 41) and a hole of the model frame: no depth there.
            (41.0, 0.5, Landing::OnBack),
            (5.0, 0.5, Landing::OnBack),
            (50.0, 1.0, Landing::Outside),
            (f64::NAN, 1.0, Landing::Outside),
        ] {
            assert_eq!(s.classify_model_point(&at(u, z)), want, "column {u}, depth {z}");
            assert_eq!(s.contains_model_point(&at(u, z)), want == Landing::OnBack);
        }
        // Counted without being moved, every k-th point when there are more than `max`.
        let pts: Vec<Point> = (0..10).map(|k| at(20.0, if k < 4 { 0.5 } else { 1.0 })).collect();
        let all = count_landings(&pts, &s, |q| *q, |_| false, 100, &mut uncalibrated());
        assert_eq!((all.in_front, all.kept, all.front_share()), (4, 6, 0.4));
        let half = count_landings(&pts, &s, |q| *q, |_| false, 5, &mut uncalibrated());
        assert_eq!((half.in_front, half.kept), (2, 3), "points 0, 2, 4, 6, 8");
        assert_eq!(
            count_landings(&pts, &s, |q| *q, |_| false, 0, &mut uncalibrated()).on_support(),
            1,
            "max 0 tests one point"
        );
        assert_eq!(
            count_landings(&[], &s, |q| *q, |_| false, 5, &mut uncalibrated()),
            SupportCounts::default()
        );
        // Nothing on the support: the share is 0, not NaN.
        let none = SupportCounts { outside: 7, ..SupportCounts::default() };
        assert_eq!((none.on_support(), none.front_share()), (0, 0.0));
        assert_eq!(SupportCounts::default().front_share(), 0.0);
    }

    /// On a bending back the bands' carried transforms, not the one rigid T, say where q was
    /// in the model frame: a lower band moved 20 px right keeps its points, which the rigid
    /// test at T drops as never seen; the upper band, not moved, is judged as before.
    #[test]
    fn the_banded_map_keeps_the_points_of_a_band_that_moved() {
        use crate::Vector;
        use crate::nn_index::IndexConfig;
        use crate::segmented::{MAX_SEGMENTS, SegmentedConfig, SegmentedTracker};
        let (depth, labels) = frame_with(|x, _| x >= 40);
        let ex = extractor();
        let f = DepthFrame { depth: &depth, labels: Some(&labels) };
        let s = ModelSupport::from_frame(&ex, &f, &margin(0)).expect("support");
        // P: the seen part of the plane z = 1, spine axis along +y (image rows), two bands.
        let px = |u: f64, v: f64| Point::new((u - 32.0) / 60.0, (v - 24.0) / 60.0, 1.0);
        let p: Vec<Point> = (0..40 * 48).map(|i| px((i % 40) as f64, (i / 40) as f64)).collect();
        let cfg = SegmentedConfig { segments: 2, ..SegmentedConfig::default() };
        let o = px(20.0, 0.0);
        let mut seg =
            SegmentedTracker::new(&cfg, &p, &[], o, Vector::y(), &IndexConfig::default()).expect("bands");
        let mut d = [Isometry3::identity(); MAX_SEGMENTS];
        d[1] = Isometry3::translation(20.0 / 60.0, 0.0, 0.0);
        seg.set_deformation(&d);
        let map = seg.start_map(&Isometry3::identity());
        // The last row lies past the lower band's centre (all its weight on band 1): a point seen
        // at column 50 there came from column 30. The first row is all band 0's.
        let lower = px(50.0, 47.0);
        let upper = px(50.0, 0.0);
        for (q, banded, rigid) in [(lower, true, false), (upper, false, false), (px(30.0, 0.0), true, true)] {
            assert_eq!(s.contains_model_point(&map.to_model(&q)), banded, "{q:?} banded");
            assert_eq!(s.contains(&Isometry3::identity(), &q), rigid, "{q:?} rigid");
        }
        let mut c = PointCloud::with_capacity(2);
        c.push(lower).expect("room");
        c.push(upper).expect("room");
        assert_eq!(keep_supported_mapped(&mut c, &s, |q| map.to_model(q)).dropped(), 1);
        assert_eq!(c.points(), &[lower]);
    }

    /// An object near the camera, after the camera moved since the model frame, lands off the
    /// model's mask by parallax (the point test alone: outside, not counted), yet its camera
    /// ray meets the back the model saw: cast along the ray it is in front. A point on the
    /// back the model never saw stays outside; one on the seen back is kept either way.
    #[test]
    fn a_near_object_off_the_mask_by_parallax_is_found_in_front_along_its_ray() {
        let (depth, labels) = frame_with(|x, _| x >= 40);
        let s = ModelSupport::from_frame(
            &extractor(),
            &DepthFrame { depth: &depth, labels: Some(&labels) },
            &margin(0),
        )
        .expect("support");
        // The camera moved 10 cm along −x since the model frame: q (current) = p (model) − t.
        let to_model = |q: &Point| q + crate::Vector::new(0.1, 0.0, 0.0);
        // On the ray through column 20 (current), 0.3 m from the camera: in the model frame it
        // projects to column 32 + 60·(−0.06 + 0.1)/0.3 = 40, off the mask (0..40).
        let at = |u: f64, z: f64| Point::new((u - 32.0) / 60.0 * z, 0.0, z);
        let near = at(20.0, 0.3);
        assert_eq!(s.classify_model_point(&to_model(&near)), Landing::Outside);
        // Its ray meets the plane z = 1 of the model frame at column 32 + 60·(−0.2 + 0.1) = 26.
        let zb = s.back_along_ray(&near, &to_model).expect("the ray meets the back");
        assert!((zb - 1.0).abs() < 0.025, "{zb}");
        assert_eq!(s.classify_along_ray(&near, &to_model, &uncalibrated()).0, Landing::InFront);
        // On the back (column 20, 1 m): on the mask, kept, no cast.
        assert_eq!(s.classify_along_ray(&at(20.0, 1.0), &to_model, &uncalibrated()).0, Landing::OnBack);
        // Column 50 at 1 m maps to column 56 and its ray stays on columns ≥ 50: never seen.
        assert_eq!(s.classify_along_ray(&at(50.0, 1.0), &to_model, &uncalibrated()).0, Landing::Outside);
        assert_eq!(s.back_along_ray(&at(50.0, 1.0), &to_model), None);
        // A bad point is no point.
        assert_eq!(
            s.classify_along_ray(&Point::new(f64::NAN, 0.0, 1.0), &to_model, &uncalibrated()).0,
            Landing::Outside
        );
        // count_landings casts: 3 near points, 7 on the back: a share of 0.3 (0 by the point test).
        let pts: Vec<Point> = (0..10).map(|k| at(20.0, if k < 3 { 0.3 } else { 1.0 })).collect();
        let c = count_landings(&pts, &s, to_model, |_| false, 100, &mut uncalibrated());
        assert_eq!((c.in_front, c.kept, c.outside), (3, 7, 0), "{c:?}");
    }

    #[test]
    fn the_margin_grows_the_mask_and_bad_points_are_outside() {
        let (depth, labels) = frame_with(|x, _| x >= 40);
        let ex = extractor();
        let f = DepthFrame { depth: &depth, labels: Some(&labels) };
        let s = ModelSupport::from_frame(&ex, &f, &margin(3)).expect("support");
        assert_eq!(s.pixels(), 43 * 48);
        let id = Isometry3::identity();
        assert!(s.contains(&id, &Point::new((42.0 - 32.0) / 60.0, 0.0, 1.0)));
        assert!(!s.contains(&id, &Point::new((44.0 - 32.0) / 60.0, 0.0, 1.0)));
        assert!(!s.contains(&id, &Point::new(f64::NAN, 0.0, 1.0)));
        assert!(!s.contains(&id, &Point::new(0.0, 0.0, -1.0)));
        assert!(!s.contains(&id, &Point::new(5.0, 0.0, 1.0)));
        // A frame of the wrong size is an error, not a panic.
        let short = vec![0u16; 10];
        assert!(
            ModelSupport::from_frame(&ex, &DepthFrame { depth: &short, labels: None }, &margin(0)).is_err()
        );
        let bad = SupportConfig { margin_px: 31, ..SupportConfig::default() };
        assert!(matches!(
            bad.validate(),
            Err(Error::InvalidConfig { key: "tracker.model_support_margin_px", .. })
        ));
    }
}

/// The model-support filter through the `Tracker`: P built from a frame in which the robot's
/// arm hid a band across the back; the current frame sees the whole back. With support on, the
/// Q points in the band P never saw are left out of ICP (counted in `unsupported`), the rest are
/// kept, Eq. (2) fitness no longer counts the band against the fit; with it off (or no support
/// frame given) every point of Q is used, as in the paper.
#[cfg(test)]
mod through_the_tracker {
    use crate::camera::{Distortion, Intrinsics};
    use crate::clock::NoClock;
    use crate::extract::{DepthFrame, TORSO_BACK};
    use crate::support::SupportConfig;
    use crate::synthetic_depth::raycast;
    use crate::tracker::{Tracker, TrackerConfig};
    use crate::{Point, Real, Vector};
    use nalgebra::Isometry3;

    /// The columns the arm hid in the model frame (the back spans about 84..128).
    const HOLE: std::ops::Range<u32> = 96..112;

    fn intr() -> Intrinsics {
        Intrinsics {
            width: 212,
            height: 120,
            ppx: 105.5,
            ppy: 59.5,
            fx: 106.25,
            fy: 106.25,
            model: Distortion::None,
            coeffs: [0.0; 5],
        }
    }

    /// A back-like surface about 1 m in front of the camera, its centre moved `dx` sideways.
    fn surface(x: Real, y: Real, dx: Real) -> Real {
        1.0 + 0.8 * (x - dx) * (x - dx) - 0.15 * y
    }

    /// Depth (mm) and labels of the back moved by `dx`, with the columns `hole` cleared.
    fn render(dx: Real, hole: Option<std::ops::Range<u32>>) -> (Vec<u16>, Vec<i8>) {
        let i = intr();
        let n = (i.width * i.height) as usize;
        let (mut depth, mut labels) = (vec![0u16; n], vec![-1i8; n]);
        let inside = |x: Real, y: Real| (x - dx).abs() <= 0.2 && y.abs() <= 0.25;
        raycast(&i, |x, y| surface(x, y, dx), inside, TORSO_BACK, &mut depth, &mut labels);
        for (k, d) in depth.iter_mut().enumerate() {
            if hole.as_ref().is_some_and(|h| h.contains(&((k as u32) % i.width))) {
                *d = 0;
            }
        }
        (depth, labels)
    }

    fn column(p: &Point) -> Real {
        106.25 * p.x / p.z + 105.5
    }

    /// P: a 1 cm grid on the back at dx = 0, without the band the model frame did not see.
    fn model() -> (Vec<Point>, Vec<Vector>) {
        model_without(HOLE)
    }

    /// P: the 1 cm grid on the back at dx = 0 but for the columns `hole`.
    fn model_without(hole: std::ops::Range<u32>) -> (Vec<Point>, Vec<Vector>) {
        let mut p = Vec::new();
        for j in 0..51 {
            for i in 0..41 {
                let (x, y) = (-0.2 + 0.01 * i as Real, -0.25 + 0.01 * j as Real);
                let q = Point::new(x, y, surface(x, y, 0.0));
                if !hole.contains(&(column(&q).round() as u32)) {
                    p.push(q);
                }
            }
        }
        let normals = vec![Vector::new(0.0, 0.0, -1.0); p.len()];
        (p, normals)
    }

    /// `depth` with a flat patch over the pixels `cols` × `rows` of the back, `ahead_mm` nearer
    /// to the camera than the back's nearest point there (labels untouched: the segmenter takes
    /// it for the back, as it takes a towel); returns the back's pixels and the patch's.
    fn patch(
        depth: &mut [u16],
        cols: std::ops::Range<usize>,
        rows: std::ops::Range<usize>,
        ahead_mm: u16,
    ) -> (usize, usize) {
        let w = intr().width as usize;
        let inside = |k: usize| cols.contains(&(k % w)) && rows.contains(&(k / w)) && depth[k] > 0;
        let near = (0..depth.len()).filter(|&k| inside(k)).map(|k| depth[k]).min().expect("on the back");
        let covered: Vec<usize> = (0..depth.len()).filter(|&k| inside(k)).collect();
        for &k in &covered {
            depth[k] = near - ahead_mm;
        }
        (depth.iter().filter(|&&d| d > 0).count(), covered.len())
    }

    /// A towel held up 8 cm in front of the back, over about half of it, inside the mask: the
    /// support drops its points as in front (not as unseen), the rest of the back keeps the fit
    /// (no fitness or RMSE gate would see it), and the share of in-front points among those on
    /// the model's support is about the towel's share of the back. The clean back has none.
    #[test]
    fn a_patch_in_front_of_the_back_is_counted_as_in_front_and_the_clean_back_has_none() {
        let (p, n) = model_without(0..0);
        let (model_depth, labels) = render(0.0, None);
        let model_frame = DepthFrame { depth: &model_depth, labels: Some(&labels) };
        let mut t = Tracker::new(&with_support(true), Some(&intr()), &p, &n).unwrap();
        t.set_support(&model_frame).unwrap();

        let clean = t.step(&model_frame, &NoClock).unwrap();
        println!("clean: {:?}, share {}", clean.support, clean.support.front_share());
        assert_eq!((clean.support.in_front, clean.support.front_share()), (0, 0.0), "{:?}", clean.support);
        assert!(clean.support.kept > 1000 && clean.icp.fitness > 0.95, "{:?}", clean.support);

        let (mut depth, labels) = render(0.0, None);
        let (back_px, towel_px) = patch(&mut depth, 92..120, 38..80, 80);
        let frame = DepthFrame { depth: &depth, labels: Some(&labels) };
        t.reset(Isometry3::identity());
        let r = t.step(&frame, &NoClock).unwrap();
        let (c, share) = (r.support, r.support.front_share());
        let towel = towel_px as Real / back_px as Real;
        println!(
            "towel over {towel:.3} of the back's pixels: {c:?}, share {share:.3}, fitness {:.3}",
            r.icp.fitness
        );
        assert_eq!(c.kept, r.icp.q_points, "what is kept is what ICP aligns");
        assert!(c.behind == 0 && c.in_front > 300, "{c:?}");
        assert!((share - towel).abs() < 0.1 && share > 0.35, "share {share} vs the towel's {towel}");
        assert_eq!(share, c.in_front as Real / c.on_support() as Real);
        // Counted on the frame's masked pixels (what goes to the interlock): the towel's share
        // of the back's pixels, to the pixel, as every pixel of the back is on the support.
        let cover = r.coverage;
        println!("on the masked pixels: {cover:?}, share {:.3}", cover.front_share());
        assert_eq!((cover.in_front, cover.on_support()), (towel_px, back_px), "{cover:?}");
        assert_eq!(clean.coverage.in_front, 0, "{:?}", clean.coverage);
        assert_eq!(r.unsupported, c.dropped());
        // The rest of the back keeps the fit, well inside the fitness and RMSE gates (0.4,
        // 12 mm): nothing but the share tells.
        assert!(r.icp.fitness > 0.95 && r.icp.inlier_rmse < 0.006, "{:?}", r.icp);
        assert!(r.icp.transform.translation.vector.norm() < 0.005, "{:?}", r.icp.transform);
    }

    /// The campaign's missed towels (docs/fault_campaign.md, "Open gaps" 1): the robot's arm
    /// over the back (its silhouette cleared by the self-filter: depth 0) and a small towel
    /// held near the camera, 30 cm from it, after the back moved 15 cm sideways since the model
    /// frame. Mapped into the model frame by T⁻¹ the towel's points carry the move as parallax
    /// (106 px · 0.15 m / 0.3 m = 53 px, against 16 px for the back) and land off the model's
    /// mask: the point test alone counts none of them (share 0). Cast along their camera rays
    /// they meet the back: the share is the towel's share of the visible back, above the
    /// interlock's limit. The same frame with the arm alone has none in front.
    #[test]
    fn a_near_towel_beside_the_arm_is_in_front_and_the_arm_alone_is_not() {
        use crate::interlock::InterlockConfig;
        use crate::support::{Landing, count_landings};
        let (p, n) = model_without(0..0);
        let (model_depth, model_labels) = render(0.0, None);
        let model_frame = DepthFrame { depth: &model_depth, labels: Some(&model_labels) };
        let mut t = Tracker::new(&with_support(true), Some(&intr()), &p, &n).unwrap();
        t.set_support(&model_frame).unwrap();
        let dx = 0.15;
        let moved = Isometry3::translation(dx, 0.0, 0.0);
        // The arm's silhouette: columns 124..136 (the back spans about 100..142 now) cleared.
        let (arm_only, labels) = render(dx, Some(124..136));
        let (mut towel, _) = render(dx, Some(124..136));
        let w = intr().width as usize;
        let mut towel_px = 0;
        for (k, d) in towel.iter_mut().enumerate() {
            let (u, v) = (k % w, k / w);
            if (104..116).contains(&u) && (40..80).contains(&v) && *d > 0 {
                *d = 300;
                towel_px += 1;
            }
        }
        let limit = InterlockConfig::default().front_share_max;
        let mut share = |depth: &[u16]| {
            t.reset(moved);
            t.step(&DepthFrame { depth, labels: Some(&labels) }, &NoClock).unwrap().coverage
        };
        let clean = share(&arm_only);
        let c = share(&towel);
        println!("arm alone {clean:?}; arm + towel ({towel_px} px) {c:?}, share {:.3}", c.front_share());
        assert_eq!(clean.in_front, 0, "{clean:?}");
        assert!(c.front_share() > limit, "share {:.3} ≤ {limit}: {c:?}", c.front_share());
        assert!(c.in_front >= towel_px * 9 / 10, "{c:?}");
        // The point test alone (no cast): the towel's points land off the mask.
        let mut ex = crate::extract::Extractor::new(&intr(), &with_support(true).extract).unwrap();
        let mut raw = crate::cloud::PointCloud::with_capacity(towel.len());
        ex.step(&DepthFrame { depth: &towel, labels: Some(&labels) }, &mut raw).unwrap();
        let s =
            crate::support::ModelSupport::from_frame(&ex, &model_frame, &with_support(true).support).unwrap();
        let inv = moved.inverse();
        let near: Vec<Point> = raw.points().iter().copied().filter(|q| q.z < 0.35).collect();
        let old = near.iter().filter(|q| s.classify_model_point(&(inv * *q)) == Landing::InFront).count();
        println!("towel points {}: {old} in front by the point test alone", near.len());
        assert!(old * 10 < near.len(), "{old} of {}", near.len());
        assert_eq!(
            count_landings(
                &near,
                &s,
                |q| inv * q,
                |_| false,
                usize::MAX,
                &mut crate::front_noise::FrontNoise::new(4.0, 0.02, 0.05)
            )
            .in_front,
            near.len()
        );
    }

    fn with_support(enabled: bool) -> TrackerConfig {
        TrackerConfig {
            support: SupportConfig { enabled, margin_px: 3, ..SupportConfig::default() },
            ..TrackerConfig::default()
        }
    }

    #[test]
    fn q_points_the_model_never_saw_are_left_out_of_icp() {
        let (p, n) = model();
        let (model_depth, labels) = render(0.0, Some(HOLE));
        let model_frame = DepthFrame { depth: &model_depth, labels: Some(&labels) };
        let (depth, labels) = render(0.0, None);
        let frame = DepthFrame { depth: &depth, labels: Some(&labels) };

        // Off (the paper's method): all of Q goes to ICP, and the band P lacks lowers Eq. (2).
        let mut off = Tracker::new(&with_support(false), Some(&intr()), &p, &n).unwrap();
        off.set_support(&model_frame).unwrap();
        let all = off.step(&frame, &NoClock).unwrap();
        assert_eq!(all.unsupported, 0);
        let q_all = all.icp.q_points;
        let in_band =
            off.current_cloud().iter().filter(|q| HOLE.contains(&(column(q).round() as u32))).count();
        println!("support off: |Q| {q_all}, {in_band} in the band, Eq. (2) fitness {:.3}", all.icp.fitness);
        assert!(in_band as f64 > 0.25 * q_all as f64, "the band is a real share of Q: {in_band}/{q_all}");
        assert!(all.icp.fitness < 0.9, "the unseen band counts against Eq. (2): {}", all.icp.fitness);

        // On, but no support frame given yet: nothing is dropped.
        let mut unset = Tracker::new(&with_support(true), Some(&intr()), &p, &n).unwrap();
        let r = unset.step(&frame, &NoClock).unwrap();
        assert_eq!((r.unsupported, r.icp.q_points), (0, q_all));

        // On: the band (less the 3 px margin on each side) is dropped, every other point is kept.
        let mut on = Tracker::new(&with_support(true), Some(&intr()), &p, &n).unwrap();
        on.set_support(&model_frame).unwrap();
        let r = on.step(&frame, &NoClock).unwrap();
        println!(
            "support on: {} of {q_all} dropped, Eq. (2) fitness {:.3}, |t| {:.4} m",
            r.unsupported,
            r.icp.fitness,
            r.icp.transform.translation.vector.norm()
        );
        assert_eq!(r.unsupported + r.icp.q_points, q_all, "dropped + kept = the whole of Q");
        let inner = (HOLE.start + 3)..(HOLE.end - 3);
        let kept = on.current_cloud();
        assert!(
            kept.iter().all(|q| !inner.contains(&(column(q).round() as u32))),
            "nothing of the band kept"
        );
        assert!(
            r.unsupported as f64 >= 0.5 * in_band as f64 && r.unsupported <= in_band,
            "{}",
            r.unsupported
        );
        // What is left matches P, but for the margin's strip (up to 3 px = 2.8 cm into the band).
        assert!(
            r.icp.fitness > 0.9 && r.icp.fitness > all.icp.fitness + 0.15,
            "{} vs {}",
            r.icp.fitness,
            all.icp.fitness
        );
        assert!(r.icp.transform.translation.vector.norm() < 0.005, "{:?}", r.icp.transform);

        // The support is judged in the model frame through the warm start: the back moved 3 cm
        // sideways, tracked from the true T, loses the same band, not the one now in its place.
        let (moved, labels) = render(0.03, None);
        let frame = DepthFrame { depth: &moved, labels: Some(&labels) };
        let t = Isometry3::translation(0.03, 0.0, 0.0);
        on.reset(t);
        let r = on.step(&frame, &NoClock).unwrap();
        let moved_inner = |q: &Point| inner.contains(&(column(&(t.inverse() * q)).round() as u32));
        assert!(on.current_cloud().iter().all(|q| !moved_inner(q)), "the band, moved with the back, is out");
        assert!(
            r.unsupported > 0 && r.icp.fitness > 0.9,
            "{} dropped, fitness {}",
            r.unsupported,
            r.icp.fitness
        );
        assert!(
            (r.icp.transform.translation.vector - t.translation.vector).norm() < 0.005,
            "{:?}",
            r.icp.transform
        );
    }

    #[test]
    fn a_support_frame_needs_intrinsics_and_the_right_size() {
        let (p, n) = model();
        let mut clouds_only = Tracker::new(&with_support(true), None, &p, &n).unwrap();
        let (depth, labels) = render(0.0, None);
        assert!(clouds_only.set_support(&DepthFrame { depth: &depth, labels: Some(&labels) }).is_err());
        let mut t = Tracker::new(&with_support(true), Some(&intr()), &p, &n).unwrap();
        assert!(t.set_support(&DepthFrame { depth: &depth[1..], labels: None }).is_err());
        let bad = TrackerConfig {
            support: SupportConfig { enabled: true, margin_px: 31, ..SupportConfig::default() },
            ..TrackerConfig::default()
        };
        assert!(Tracker::new(&bad, Some(&intr()), &p, &n).is_err());
    }
}
