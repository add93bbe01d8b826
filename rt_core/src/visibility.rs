//! Visibility-aware fitness: the share of the model P that *should be visible in this frame*
//! and is seen where the transform T puts it.
//!
//! The paper's Eq. (2) fitness N_K / N_Q counts correspondences over the current cloud Q. It
//! falls although tracking is right when parts of the back were hidden while P was built (Q then
//! holds points P lacks), and the robot's own arm changes what Q holds. This score instead asks,
//! for each model point p, whether the camera should see it now and whether it does:
//!
//! - x = T·p (T: this frame's ICP transform, P → Q, in the current camera frame);
//! - p is *expected visible* iff x.z > 0, x projects (the depth intrinsics, inverse of the
//!   extractor's deprojection including distortion: [`crate::camera::ray_to_pixel`]) onto a pixel
//!   inside the image, and that pixel is inside this frame's extraction mask
//!   ([`Extractor::masked_depth`]: the very test that puts pixels into Q — label in the set when
//!   the frame has labels, depth valid and in range, inside the ROI). Pixels the robot
//!   self-filter cleared have depth 0, so the arm's silhouette is excluded automatically;
//! - an expected-visible p is *matched* iff a masked pixel in the (2w+1)² window around its
//!   pixel deprojects to a point within τ of x (projective association: no search structure);
//! - fitness = matched / max(visible, ⌈min_visible_share · |P|⌉): when almost nothing of P is
//!   expected visible (the person left, T points at nothing) the score falls to 0 instead of
//!   becoming 0/0 or 1.
//!
//! A wrong T (x off the surface by more than τ), the person gone (nothing in the mask where P
//! projects) or a foreign object in front of the back *inside the mask* (its depth is not where
//! x is) all score low; only what the mask itself excludes is forgiven.
//!
//! Worst case per frame: |P| projections plus |P|·(2w+1)² pixel tests (mask test, one ray-table
//! read, one distance), with w = `window_px` (default 1: 9 per point). No allocation.

use crate::camera::{Intrinsics, ray_to_pixel};
use crate::error::{Error, check_range};
use crate::extract::{DepthFrame, Extractor};
use crate::{Point, Real};
use nalgebra::Isometry3;

/// Largest `window_px`: an 11 × 11 window, 121 pixel tests per model point.
pub const MAX_WINDOW_PX: u32 = 5;

/// Parameters of the visibility-aware fitness; keys are `tracker.visibility_*`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VisibilityConfig {
    /// Match distance τ (m). Default 0.025: the ICP correspondence threshold (the daemon sets it
    /// from `tracker.max_correspondence_m`).
    pub threshold_m: Real,
    /// Half-width w of the (2w+1)² pixel window searched around a model point's projection.
    /// Default 1 (3 × 3): at 1 m a D435 pixel is 2.4 mm, so the window covers the voxel the
    /// model point stands for and a pixel of projection rounding.
    pub window_px: u32,
    /// Floor of the denominator as a share of |P|. Default 0.25: a frame in which less than a
    /// quarter of P is expected visible cannot score above visible / (|P| / 4).
    pub min_visible_share: Real,
    /// Compute it in the tracker (the report is None when off).
    pub enabled: bool,
}

impl Default for VisibilityConfig {
    fn default() -> Self {
        Self { threshold_m: 0.025, window_px: 1, min_visible_share: 0.25, enabled: true }
    }
}

impl VisibilityConfig {
    /// Checks every value, naming the key.
    pub fn validate(&self) -> Result<(), Error> {
        check_range("tracker.visibility_threshold_m", self.threshold_m, 1e-3, 0.2, "1e-3..=0.2 m")?;
        check_range(
            "tracker.visibility_window_px",
            f64::from(self.window_px),
            0.0,
            f64::from(MAX_WINDOW_PX),
            "0..=5 pixels",
        )?;
        check_range("tracker.visibility_min_share", self.min_visible_share, 0.0, 1.0, "0..=1")
    }
}

/// The visibility-aware fitness of one frame and its counts.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct VisibilityReport {
    /// matched / max(visible, ⌈min_visible_share · model_points⌉); 0 when that is 0.
    pub fitness: Real,
    /// Model points expected visible (in front of the camera, inside the image and the mask).
    pub visible: usize,
    /// Expected-visible model points with a masked depth pixel within τ in their window.
    pub matched: usize,
    /// |P|.
    pub model_points: usize,
}

/// Computes the visibility-aware fitness of `model` (P, model camera frame) moved by `t` (P → Q)
/// against `frame`, with `extractor`'s intrinsics and mask (see the module doc for the
/// definition). Does not read `cfg.enabled` (the tracker does). Never allocates; bounded by
/// |P|·(2w+1)² pixel tests.
///
/// Errors: a frame whose depth or label image has the wrong size ([`Error::InputSize`]), a
/// non-finite T ([`Error::NonFinite`]), an invalid `cfg`. A non-finite model point is simply
/// not expected visible.
pub fn visibility_fitness(
    cfg: &VisibilityConfig,
    extractor: &Extractor,
    frame: &DepthFrame,
    model: &[Point],
    t: &Isometry3<Real>,
) -> Result<VisibilityReport, Error> {
    cfg.validate()?;
    extractor.check_frame(frame)?;
    if !t.translation.vector.iter().chain(t.rotation.coords.iter()).all(|x| x.is_finite()) {
        return Err(Error::NonFinite { what: "visibility transform T" });
    }
    let intr = extractor.intrinsics();
    let (width, height) = (intr.width as i64, intr.height as i64);
    let (rot, tr) = (t.rotation.to_rotation_matrix().into_inner(), t.translation.vector);
    let tau2 = cfg.threshold_m * cfg.threshold_m;
    let w = i64::from(cfg.window_px);
    let (mut visible, mut matched) = (0usize, 0usize);
    for p in model {
        let x = rot * p.coords + tr;
        if !(x.z > 0.0 && x.iter().all(|c| c.is_finite())) {
            continue;
        }
        let ray = [(x.x / x.z) as f32, (x.y / x.z) as f32];
        let [pu, pv] = ray_to_pixel(intr, ray);
        // Integer pixel coordinates are pixel centres (librealsense's convention).
        let (cu, cv) = (pu.round(), pv.round());
        if !(cu >= 0.0 && cu < intr.width as f32 && cv >= 0.0 && cv < intr.height as f32) {
            continue;
        }
        let (cu, cv) = (cu as u32, cv as u32);
        // Far outside the field of view a distortion polynomial can fold a ray back into the
        // image: the pixel counts only if its own ray is within 2 pixels of x's.
        let Some(own) = extractor.ray(cu, cv) else { continue };
        if !((own[0] - ray[0]).abs() * intr.fx <= 2.0 && (own[1] - ray[1]).abs() * intr.fy <= 2.0) {
            continue;
        }
        if extractor.masked_depth(frame, cu, cv).is_none() {
            continue;
        }
        visible += 1;
        if window_matches(extractor, frame, (i64::from(cu), i64::from(cv)), (width, height), w, &x, tau2) {
            matched += 1;
        }
    }
    let floor = (cfg.min_visible_share * model.len() as Real).ceil() as usize;
    let denominator = visible.max(floor);
    let fitness = if denominator == 0 { 0.0 } else { matched as Real / denominator as Real };
    Ok(VisibilityReport { fitness, visible, matched, model_points: model.len() })
}

/// P in the order of the pixels its points project to in the model frame (row by row, then
/// column; points behind the camera last), for [`visibility_fitness`].
///
/// Why: the fitness only counts points, so their order does not change it, and P as built
/// (voxel order, x-major) projects column-wise: each point reads the ray table, the depth and
/// the labels a whole image row from the last one, a cache miss each. The current frame's T is
/// close to the model frame's, so in this order consecutive points read neighbouring pixels.
pub fn in_pixel_order(intr: &Intrinsics, model: &[Point]) -> Vec<Point> {
    let pixel = |p: &Point| -> (u32, u32) {
        if !(p.z > 0.0 && crate::cloud::is_finite(p)) {
            return (u32::MAX, u32::MAX);
        }
        let [u, v] = ray_to_pixel(intr, [(p.x / p.z) as f32, (p.y / p.z) as f32]);
        // Saturating casts: off-image points sort to the edges, NaN to 0.
        (v.round().max(0.0) as u32, u.round().max(0.0) as u32)
    };
    let mut keyed: Vec<((u32, u32), Point)> = model.iter().map(|p| (pixel(p), *p)).collect();
    keyed.sort_by_key(|k| k.0);
    keyed.into_iter().map(|k| k.1).collect()
}

/// Projective association of one model point: true when some masked pixel of the (2w+1)²
/// window around `centre` deprojects (as the extractor does, single precision) to within
/// √`tau2` of `x`. Stops at the first such pixel, the centre tested first (the likeliest, and
/// the answer does not depend on the order); at most (2w+1)² pixel tests.
#[inline]
fn window_matches(
    extractor: &Extractor,
    frame: &DepthFrame,
    centre: (i64, i64),
    size: (i64, i64),
    w: i64,
    x: &nalgebra::Vector3<Real>,
    tau2: Real,
) -> bool {
    let near = |u: i64, v: i64| {
        let (u, v) = (u as u32, v as u32);
        let (Some(z), Some(r)) = (extractor.masked_depth(frame, u, v), extractor.ray(u, v)) else {
            return false;
        };
        let q = [z * r[0], z * r[1], z];
        let d2 = (q[0] as Real - x.x).powi(2) + (q[1] as Real - x.y).powi(2) + (q[2] as Real - x.z).powi(2);
        d2 <= tau2
    };
    if near(centre.0, centre.1) {
        return true;
    }
    let (v0, v1) = ((centre.1 - w).max(0), (centre.1 + w).min(size.1 - 1));
    let (u0, u1) = ((centre.0 - w).max(0), (centre.0 + w).min(size.0 - 1));
    (v0..=v1).any(|v| (u0..=u1).any(|u| (u, v) != centre && near(u, v)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Vector;
    use crate::camera::{Distortion, Intrinsics};
    use crate::clock::NoClock;
    use crate::extract::{ExtractConfig, TORSO_BACK};
    use crate::synthetic_depth::raycast;
    use crate::tracker::{Tracker, TrackerConfig};
    use nalgebra::{Translation3, UnitQuaternion};

    /// Half extents of the back patch (m), as the bench back's 0.40 × 0.50 m.
    const HALF_W: Real = 0.20;
    const HALF_H: Real = 0.25;

    /// A back-like surface 1 m in front of the camera: curved across, leaning back.
    fn surface(x: Real, y: Real) -> Real {
        1.0 + 0.8 * x * x - 0.15 * y
    }

    fn intrinsics(width: u32, height: u32, f: f32, model: Distortion, coeffs: [f32; 5]) -> Intrinsics {
        let (ppx, ppy) = ((width as f32 - 1.0) / 2.0, (height as f32 - 1.0) / 2.0);
        Intrinsics { width, height, ppx, ppy, fx: f, fy: f, model, coeffs }
    }

    /// A quarter-resolution D435 (212 × 120, 9.4 mm per pixel at 1 m).
    fn small() -> Intrinsics {
        intrinsics(212, 120, 106.25, Distortion::None, [0.0; 5])
    }

    /// Depth (mm) and labels of the back in front of a wall at 1.8 m (background label −1),
    /// ray-cast through every pixel's own undistorted ray.
    struct Scene {
        intr: Intrinsics,
        depth: Vec<u16>,
        labels: Vec<i8>,
    }

    impl Scene {
        fn render(intr: Intrinsics) -> Self {
            let n = (intr.width * intr.height) as usize;
            let (mut depth, mut labels) = (vec![1800u16; n], vec![-1i8; n]);
            let inside = |x: Real, y: Real| x.abs() <= HALF_W && y.abs() <= HALF_H;
            raycast(&intr, surface, inside, TORSO_BACK, &mut depth, &mut labels);
            Self { intr, depth, labels }
        }

        fn frame(&self) -> DepthFrame<'_> {
            DepthFrame { depth: &self.depth, labels: Some(&self.labels) }
        }

        fn extractor(&self) -> Extractor {
            Extractor::new(&self.intr, &ExtractConfig::default()).unwrap()
        }

        /// Zeroes the depth of a pixel rectangle (as the self-filter clears the arm).
        fn clear(&mut self, u: std::ops::Range<u32>, v: std::ops::Range<u32>) {
            for y in v {
                for x in u.clone() {
                    self.depth[(y * self.intr.width + x) as usize] = 0;
                }
            }
        }

        fn back_pixels(&self) -> usize {
            self.depth.iter().zip(&self.labels).filter(|(d, l)| **d > 0 && **l == TORSO_BACK).count()
        }
    }

    /// P: an nx × ny grid on the back patch.
    fn model(nx: usize, ny: usize) -> Vec<Point> {
        let mut p = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                let x = -HALF_W + 2.0 * HALF_W * i as Real / (nx - 1) as Real;
                let y = -HALF_H + 2.0 * HALF_H * j as Real / (ny - 1) as Real;
                p.push(Point::new(x, y, surface(x, y)));
            }
        }
        p
    }

    fn score(s: &Scene, p: &[Point], t: &Isometry3<Real>) -> VisibilityReport {
        visibility_fitness(&VisibilityConfig::default(), &s.extractor(), &s.frame(), p, t).unwrap()
    }

    fn shift(x: Real, y: Real, z: Real) -> Isometry3<Real> {
        Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::identity())
    }

    #[test]
    fn a_tracked_back_scores_one() {
        let s = Scene::render(small());
        let p = model(41, 51);
        let r = score(&s, &p, &Isometry3::identity());
        assert_eq!(r.model_points, p.len());
        assert!(r.visible as f64 > 0.95 * p.len() as f64, "{r:?}");
        assert!(r.fitness > 0.99, "{r:?}");
        // The same with lens distortion: the projection inverts the extractor's deprojection.
        let bc = intrinsics(212, 120, 106.25, Distortion::BrownConrady, [0.1, -0.2, 0.001, -0.002, 0.05]);
        let r = score(&Scene::render(bc), &p, &Isometry3::identity());
        assert!(r.fitness > 0.99 && r.visible as f64 > 0.95 * p.len() as f64, "{r:?}");
        // Without part labels the mask is range and ROI alone (the wall is then in it too).
        let ex = s.extractor();
        let no_labels = DepthFrame { depth: &s.depth, labels: None };
        let r = visibility_fitness(&VisibilityConfig::default(), &ex, &no_labels, &p, &Isometry3::identity());
        assert!(r.unwrap().fitness > 0.99);
    }

    #[test]
    fn an_occluded_but_tracked_back_still_scores_one() {
        let mut s = Scene::render(small());
        let p = model(41, 51);
        let full = score(&s, &p, &Isometry3::identity());
        let pixels = s.back_pixels();
        // An arm across the middle of the back, cleared by the self-filter.
        s.clear(96..112, 20..100);
        let cleared = 1.0 - s.back_pixels() as f64 / pixels as f64;
        let r = score(&s, &p, &Isometry3::identity());
        assert!(cleared > 0.3, "the arm hides {cleared:.2} of the back");
        assert!((r.visible as f64) < 0.8 * full.visible as f64, "visible drops: {r:?} vs {full:?}");
        assert!(r.fitness > 0.99, "{r:?}");
        // A foreign object in front of the back *inside the mask* (depth 0.8 m, labelled as back)
        // is not forgiven: P is expected there and not seen.
        for y in 20..100 {
            for x in 96..112 {
                s.depth[(y * s.intr.width + x) as usize] = 800;
            }
        }
        let r = score(&s, &p, &Isometry3::identity());
        assert!(r.fitness < 0.75, "{r:?}");
    }

    #[test]
    fn a_model_with_holes_scores_one_where_eq2_does_not() {
        // P built while a band across the back was hidden; the frame sees the whole back. Q then
        // holds points P lacks: Eq. (2) falls, the visibility score does not.
        let s = Scene::render(small());
        let p: Vec<Point> = model(41, 51).into_iter().filter(|p| p.y.abs() > 0.1).collect();
        let normals = vec![Vector::new(0.0, 0.0, -1.0); p.len()];
        let mut tr = Tracker::new(&TrackerConfig::default(), Some(&s.intr), &p, &normals).unwrap();
        let rep = tr.step(&s.frame(), &NoClock).unwrap();
        let vis = rep.visibility.expect("the tracker has intrinsics");
        println!(
            "hole in P: Eq. (2) fitness {:.3}, visibility fitness {:.3} ({vis:?})",
            rep.icp.fitness, vis.fitness
        );
        assert!(rep.icp.fitness < 0.8, "Eq. (2) sees the hole: {}", rep.icp.fitness);
        assert!(vis.fitness > 0.97, "{vis:?}");
        assert!(rep.time_visibility_ns == 0, "NoClock");
        let q = tr.current_cloud().to_vec();
        assert!(tr.step_cloud(&q, &NoClock).unwrap().visibility.is_none(), "no frame, no score");
    }

    #[test]
    fn a_wrong_transform_scores_near_zero() {
        let s = Scene::render(small());
        let p = model(41, 51);
        let r = score(&s, &p, &shift(0.0, 0.0, 0.05));
        assert!(r.visible as f64 > 0.8 * p.len() as f64, "P still projects onto the back: {r:?}");
        assert!(r.fitness < 0.02, "{r:?}");
        // 5 cm towards the camera: in front of the surface, as far from it.
        let r = score(&s, &p, &shift(0.0, 0.0, -0.05));
        assert!(r.visible as f64 > 0.8 * p.len() as f64 && r.fitness < 0.02, "{r:?}");
    }

    #[test]
    fn a_model_outside_the_mask_scores_small() {
        let s = Scene::render(small());
        let p = model(41, 51);
        // On the wall (label −1), behind the camera, beside the image: nothing expected visible.
        for t in [shift(1.0, 0.0, 0.0), shift(0.0, 0.0, -2.0), shift(5.0, 0.0, 0.0)] {
            let r = score(&s, &p, &t);
            assert_eq!((r.visible, r.matched, r.fitness), (0, 0, 0.0), "{t:?}");
        }
        // The person (almost) gone: only a small patch of the back is left in the mask. What is
        // left matches, but it is scored against a quarter of P, not against itself.
        let mut gone = Scene::render(small());
        gone.clear(0..212, 0..55);
        gone.clear(0..212, 60..120);
        gone.clear(0..100, 55..60);
        let r = score(&gone, &p, &Isometry3::identity());
        assert!(r.visible > 0 && (r.visible as f64) < 0.1 * p.len() as f64, "{r:?}");
        assert!(r.matched == r.visible, "{r:?}");
        let floor = (0.25 * p.len() as Real).ceil();
        assert!((r.fitness - r.matched as Real / floor).abs() < 1e-12 && r.fitness < 0.4, "{r:?}");
        // With no floor the same frame would score 1.
        let cfg = VisibilityConfig { min_visible_share: 0.0, ..Default::default() };
        let r0 = visibility_fitness(&cfg, &gone.extractor(), &gone.frame(), &p, &Isometry3::identity());
        assert_eq!(r0.unwrap().fitness, 1.0);
        // An empty model: 0, not 0/0.
        assert_eq!(score(&s, &[], &Isometry3::identity()).fitness, 0.0);
    }

    #[test]
    fn bad_input_is_an_error_or_a_zero_never_a_panic() {
        let s = Scene::render(small());
        let (ex, cfg) = (s.extractor(), VisibilityConfig::default());
        let p = model(11, 11);
        let nan = shift(Real::NAN, 0.0, 0.0);
        assert!(matches!(
            visibility_fitness(&cfg, &ex, &s.frame(), &p, &nan),
            Err(Error::NonFinite { what: "visibility transform T" })
        ));
        let mut bad_rot = Isometry3::identity();
        bad_rot.rotation = UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(Real::NAN, 0.0, 0.0, 0.0));
        assert!(matches!(
            visibility_fitness(&cfg, &ex, &s.frame(), &p, &bad_rot),
            Err(Error::NonFinite { .. })
        ));
        let short = DepthFrame { depth: &s.depth[1..], labels: None };
        assert!(matches!(
            visibility_fitness(&cfg, &ex, &short, &p, &Isometry3::identity()),
            Err(Error::InputSize { what: "depth image", .. })
        ));
        let labels = DepthFrame { depth: &s.depth, labels: Some(&s.labels[..10]) };
        assert!(matches!(
            visibility_fitness(&cfg, &ex, &labels, &p, &Isometry3::identity()),
            Err(Error::InputSize { what: "label image", .. })
        ));
        // Non-finite and absurd model points are not visible; huge transforms project nowhere.
        let odd = [
            Point::new(Real::NAN, 0.0, 1.0),
            Point::new(0.0, 0.0, Real::INFINITY),
            Point::new(1e300, -1e300, 1e-300),
            Point::new(0.0, 0.0, 0.0),
        ];
        let r = visibility_fitness(&cfg, &ex, &s.frame(), &odd, &Isometry3::identity()).unwrap();
        assert_eq!((r.visible, r.fitness), (0, 0.0));
        let r = visibility_fitness(&cfg, &ex, &s.frame(), &p, &shift(1e300, 1e300, 1e300)).unwrap();
        assert_eq!((r.visible, r.fitness), (0, 0.0));
    }

    #[test]
    fn config_errors_name_the_key() {
        let d = VisibilityConfig::default();
        let key = |c: VisibilityConfig| match c.validate() {
            Err(Error::InvalidConfig { key, .. }) => key,
            other => panic!("{other:?}"),
        };
        assert_eq!(key(VisibilityConfig { window_px: 6, ..d }), "tracker.visibility_window_px");
        assert_eq!(key(VisibilityConfig { min_visible_share: 1.5, ..d }), "tracker.visibility_min_share");
        assert_eq!(
            key(VisibilityConfig { min_visible_share: Real::NAN, ..d }),
            "tracker.visibility_min_share"
        );
        assert_eq!(key(VisibilityConfig { threshold_m: 0.0, ..d }), "tracker.visibility_threshold_m");
        assert!(d.validate().is_ok());
        let s = Scene::render(small());
        let bad = VisibilityConfig { window_px: 100, ..d };
        assert!(visibility_fitness(&bad, &s.extractor(), &s.frame(), &[], &Isometry3::identity()).is_err());
    }

    /// A figure, not an assertion: the time of one call on a 6 003-point P at 848 × 480, on
    /// track (most points stop at the first window pixel) and 5 cm off (every point tests its
    /// whole window: the worst case). `cargo test -p rt_core --release visibility_time -- --nocapture`.
    #[test]
    fn visibility_time_on_6000_points() {
        let s = Scene::render(intrinsics(848, 480, 425.0, Distortion::BrownConrady, [0.0; 5]));
        let (ex, cfg) = (s.extractor(), VisibilityConfig::default());
        let p = model(69, 87);
        for (name, t) in [("on track", Isometry3::identity()), ("5 cm off (worst)", shift(0.0, 0.0, 0.05))] {
            let mut times = Vec::new();
            let mut r = VisibilityReport::default();
            for _ in 0..30 {
                let c = std::time::Instant::now();
                r = visibility_fitness(&cfg, &ex, &s.frame(), &p, &t).unwrap();
                times.push(c.elapsed().as_secs_f64() * 1e3);
            }
            times.sort_by(f64::total_cmp);
            println!(
                "visibility fitness, |P| = {}, w = {}, {name}: median {:.3} ms, worst {:.3} ms ({r:?})",
                p.len(),
                cfg.window_px,
                times[times.len() / 2],
                times[times.len() - 1]
            );
        }
    }
}
