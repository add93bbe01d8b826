//! Model support: which parts of the scene the model P was built from, so that points of the
//! current cloud Q that P never saw are left out of the alignment.
//!
//! P is built once from one frame. Whatever was hidden then (by the robot's own arm at its home
//! pose, by the person's arm, outside the mask) is missing from P; when it comes into view, Q
//! holds points with no counterpart in P. Point-to-point ICP pulls the nearest P points toward
//! them (a systematic slide of T), and Eq. (2) counts them as failures. This is the Q-side half
//! of the visibility reasoning whose P-side half is [`crate::visibility`]: a q is kept only if,
//! mapped back into the model frame by the warm-start T⁻¹, it lands on a pixel that was inside
//! the model frame's extraction mask (grown by a margin, so the back's own edges stay).
//!
//! Cost per frame: one transform and one projection per q (|Q| ≤ `max_points`). No allocation
//! after [`ModelSupport::from_frame`].

use crate::camera::{Intrinsics, ray_to_pixel};
use crate::cloud::PointCloud;
use crate::error::{Error, check_range};
use crate::extract::{DepthFrame, Extractor};
use crate::{Point, Real};
use nalgebra::Isometry3;

/// Largest margin (pixels) the support mask may be grown by.
pub const MAX_MARGIN_PX: u32 = 30;

/// `[tracker] model_support*`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupportConfig {
    /// Drop Q points outside the model's support before ICP.
    pub enabled: bool,
    /// Growth of the model frame's mask (pixels): tolerance for the back's own edge moving.
    pub margin_px: u32,
}

impl Default for SupportConfig {
    fn default() -> Self {
        Self { enabled: false, margin_px: 3 }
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
        )
    }
}

/// The model frame's mask, grown by the margin: true where the model saw the back.
#[derive(Debug, Clone)]
pub struct ModelSupport {
    intr: Intrinsics,
    mask: Vec<bool>,
}

impl ModelSupport {
    /// From the frame P was built from, masked by `extractor` (the same test that built P).
    pub fn from_frame(extractor: &Extractor, frame: &DepthFrame, margin_px: u32) -> Result<Self, Error> {
        extractor.check_frame(frame)?;
        let intr = *extractor.intrinsics();
        let (w, h) = (intr.width as usize, intr.height as usize);
        let seen: Vec<bool> = (0..w * h)
            .map(|i| extractor.masked_depth(frame, (i % w) as u32, (i / w) as u32).is_some())
            .collect();
        Ok(Self { intr, mask: grow(&seen, w, h, margin_px as usize) })
    }

    /// Pixels in the (grown) support.
    pub fn pixels(&self) -> usize {
        self.mask.iter().filter(|&&m| m).count()
    }

    /// Whether `q` (current camera frame), taken into the model frame by `model_from_cam`, lands
    /// on a pixel the model saw.
    #[inline]
    pub fn contains(&self, model_from_cam: &Isometry3<Real>, q: &Point) -> bool {
        let p = model_from_cam * q;
        if !p.coords.iter().all(|v| v.is_finite()) || p.z <= 1e-3 {
            return false;
        }
        let [u, v] = ray_to_pixel(&self.intr, [(p.x / p.z) as f32, (p.y / p.z) as f32]);
        let (u, v) = (u.round(), v.round());
        if !(u >= 0.0 && v >= 0.0 && u < self.intr.width as f32 && v < self.intr.height as f32) {
            return false;
        }
        self.mask[v as usize * self.intr.width as usize + u as usize]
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
/// `cam_from_model` (the warm-start T, P → Q); returns how many were dropped.
pub fn keep_supported(
    cloud: &mut PointCloud,
    support: &ModelSupport,
    cam_from_model: &Isometry3<Real>,
) -> usize {
    let inv = cam_from_model.inverse();
    let n = cloud.len();
    let pts = cloud.points_mut();
    let mut kept = 0;
    for i in 0..n {
        if support.contains(&inv, &pts[i]) {
            pts[kept] = pts[i];
            kept += 1;
        }
    }
    cloud.truncate(kept);
    n - kept
}

#[cfg(test)]
mod tests {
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

    fn extractor() -> Extractor {
        let cfg = ExtractConfig { depth_scale: 0.001, ..ExtractConfig::default() };
        Extractor::new(&intr(), &cfg).expect("extractor")
    }

    #[test]
    fn points_the_model_never_saw_are_dropped_and_the_rest_kept_in_order() {
        // The model frame had a hole (an arm) over columns 40..: the plane behind it is unseen.
        let (depth, labels) = frame_with(|x, _| x >= 40);
        let ex = extractor();
        let s = ModelSupport::from_frame(&ex, &DepthFrame { depth: &depth, labels: Some(&labels) }, 0)
            .expect("support");
        assert_eq!(s.pixels(), 40 * 48);
        // Points on the plane z = 1 at columns 10, 30 (seen) and 50 (unseen).
        let at = |u: f64| Point::new((u - 32.0) / 60.0, 0.0, 1.0);
        let mut c = PointCloud::with_capacity(8);
        for u in [10.0, 50.0, 30.0] {
            c.push(at(u)).expect("room");
        }
        let dropped = keep_supported(&mut c, &s, &Isometry3::identity());
        assert_eq!(dropped, 1);
        assert_eq!(c.points(), &[at(10.0), at(30.0)]);
        // The same point moved by T is judged where T⁻¹ takes it: shifted 20 px right, the
        // point seen at column 50 maps back to column 30, inside the support.
        let t = Isometry3::translation(20.0 / 60.0, 0.0, 0.0);
        let mut c = PointCloud::with_capacity(2);
        c.push(at(50.0)).expect("room");
        assert_eq!(keep_supported(&mut c, &s, &t), 0);
    }

    #[test]
    fn the_margin_grows_the_mask_and_bad_points_are_outside() {
        let (depth, labels) = frame_with(|x, _| x >= 40);
        let ex = extractor();
        let f = DepthFrame { depth: &depth, labels: Some(&labels) };
        let s = ModelSupport::from_frame(&ex, &f, 3).expect("support");
        assert_eq!(s.pixels(), 43 * 48);
        let id = Isometry3::identity();
        assert!(s.contains(&id, &Point::new((42.0 - 32.0) / 60.0, 0.0, 1.0)));
        assert!(!s.contains(&id, &Point::new((44.0 - 32.0) / 60.0, 0.0, 1.0)));
        assert!(!s.contains(&id, &Point::new(f64::NAN, 0.0, 1.0)));
        assert!(!s.contains(&id, &Point::new(0.0, 0.0, -1.0)));
        assert!(!s.contains(&id, &Point::new(5.0, 0.0, 1.0)));
        // A frame of the wrong size is an error, not a panic.
        let short = vec![0u16; 10];
        assert!(ModelSupport::from_frame(&ex, &DepthFrame { depth: &short, labels: None }, 0).is_err());
        let bad = SupportConfig { margin_px: 31, ..SupportConfig::default() };
        assert!(matches!(
            bad.validate(),
            Err(Error::InvalidConfig { key: "tracker.model_support_margin_px", .. })
        ));
    }
}
