//! Robot self-filtering: the robot's own arm and ball are where the kinematics say they are, so
//! their pixels — grown by a margin of a few pixels — are removed from the depth image before extraction.
//!
//! The segmenter already labels the arm as "not a person", but the pixels around its silhouette
//! are not clean: stereo depth bleeds the near arm onto the back behind it (flying pixels that
//! keep the back's label), and they pull point-to-point ICP off the back. Stamping the projected
//! shapes plus a margin clears them. Pinhole projection (distortion is within the margin).

use crate::robot::{ARM_RADII_M, arm_in_camera};
use nalgebra::Isometry3;
use rt_core::camera::Intrinsics;
use rt_core::hsr_kinematics::HsrJoints;
use rt_core::{Point, Real};

/// What to remove and how generously.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelfFilterConfig {
    /// Grow every silhouette by this many pixels (stereo bleeding is a few pixels wide whatever
    /// the depth, so the margin is in the image, not in metres).
    pub margin_px: Real,
    /// Ball centre in `hand_palm_link` (m) and ball radius (m).
    pub ball_in_hand: [Real; 3],
    /// See `ball_in_hand`.
    pub ball_radius_m: Real,
}

/// Clears (depth 0) every pixel of `depth` covered by the arm links and the ball of joints `j`
/// seen from `world_from_cam`; returns the number of pixels cleared. O(pixels covered).
pub fn clear_robot(
    depth: &mut [u16],
    intr: &Intrinsics,
    j: &HsrJoints,
    world_from_cam: &Isometry3<Real>,
    cfg: &SelfFilterConfig,
) -> usize {
    let arm = arm_in_camera(j, world_from_cam, &cfg.ball_in_hand);
    let (s, w, p, ball) = (arm.shoulder, arm.wrist, arm.palm, arm.ball);
    let m = cfg.margin_px;
    let mut cleared = stamp_sphere(depth, intr, &ball, cfg.ball_radius_m, m);
    for (a, b, r) in [(s, w, ARM_RADII_M[0]), (w, p, ARM_RADII_M[1]), (p, ball, ARM_RADII_M[1])] {
        cleared += stamp_capsule(depth, intr, &a, &b, r, m);
    }
    cleared
}

/// A capsule as spheres every half radius along its axis (their union covers it).
fn stamp_capsule(
    depth: &mut [u16],
    intr: &Intrinsics,
    a: &Point,
    b: &Point,
    r: Real,
    margin_px: Real,
) -> usize {
    let n = (((b - a).norm() / (0.5 * r)).ceil() as usize).clamp(1, 256);
    (0..=n).map(|k| stamp_sphere(depth, intr, &(a + (b - a) * (k as Real / n as Real)), r, margin_px)).sum()
}

/// Nearest depth a shape is stamped at (m): the D435 measures nothing closer than ~0.28 m, so a
/// link nearer than this (the upper arm below the head) has no depth pixels to remove, and the
/// disc approximation of a sphere's silhouette would grow without bound as it nears the camera.
pub const MIN_STAMP_DEPTH_M: Real = 0.2;

/// Clears the disc a sphere (centre `c`, radius `r`, camera frame) projects onto, grown by
/// `margin_px`; nothing for a sphere reaching nearer than [`MIN_STAMP_DEPTH_M`].
fn stamp_sphere(depth: &mut [u16], intr: &Intrinsics, c: &Point, r: Real, margin_px: Real) -> usize {
    if c.z - r < MIN_STAMP_DEPTH_M {
        return 0;
    }
    let (fx, fy) = (Real::from(intr.fx), Real::from(intr.fy));
    let (u, v) = (fx * c.x / c.z + Real::from(intr.ppx), fy * c.y / c.z + Real::from(intr.ppy));
    // The silhouette's radius (exact for a sphere on the optical axis: f·r/√(z² − r²)).
    let rp = fx.max(fy) * r / (c.z * c.z - r * r).sqrt() + margin_px;
    let (w, h) = (intr.width as i64, intr.height as i64);
    let (x0, x1) = (((u - rp).floor() as i64).max(0), ((u + rp).ceil() as i64).min(w - 1));
    let (y0, y1) = (((v - rp).floor() as i64).max(0), ((v + rp).ceil() as i64).min(h - 1));
    let mut n = 0;
    for y in y0..=y1 {
        for x in x0..=x1 {
            let (dx, dy) = (x as Real - u, y as Real - v);
            if dx * dx + dy * dy <= rp * rp {
                let px = &mut depth[(y * w + x) as usize];
                n += usize::from(*px != 0);
                *px = 0;
            }
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;
    use rt_core::camera::Distortion;

    fn intr() -> Intrinsics {
        Intrinsics {
            width: 64,
            height: 48,
            ppx: 32.0,
            ppy: 24.0,
            fx: 50.0,
            fy: 50.0,
            model: Distortion::None,
            coeffs: [0.0; 5],
        }
    }

    #[test]
    fn a_sphere_ahead_clears_its_disc_and_nothing_else() {
        let mut d = vec![1000u16; 64 * 48];
        let n = stamp_sphere(&mut d, &intr(), &Point::new(0.0, 0.0, 1.0), 0.1, 0.0);
        // Silhouette radius 50·0.1/√(1 − 0.01) = 5.03 px: about π·5.03² ≈ 79 pixels.
        assert!((65..=95).contains(&n), "{n}");
        assert_eq!(d[24 * 64 + 32], 0);
        assert_eq!(d[0], 1000);
        assert_eq!(stamp_sphere(&mut d, &intr(), &Point::new(0.0, 0.0, 1.0), 0.1, 0.0), 0, "already cleared");
        assert_eq!(
            stamp_sphere(&mut d, &intr(), &Point::new(0.0, 0.0, -1.0), 0.1, 0.0),
            0,
            "behind the camera"
        );
        assert_eq!(
            stamp_sphere(&mut d, &intr(), &Point::new(0.0, 0.3, 0.25), 0.1, 0.0),
            0,
            "nearer than the D435 sees"
        );
        // Far off the image: clamped, no panic.
        assert_eq!(stamp_sphere(&mut d, &intr(), &Point::new(50.0, 0.0, 1.0), 0.1, 0.0), 0);
    }

    #[test]
    fn a_capsule_clears_a_band() {
        let mut d = vec![1000u16; 64 * 48];
        let n = stamp_capsule(
            &mut d,
            &intr(),
            &Point::new(-0.3, 0.0, 1.0),
            &Point::new(0.3, 0.0, 1.0),
            0.05,
            2.0,
        );
        assert!(n > 30 * 5, "{n}");
        assert!((18..46).all(|x| d[24 * 64 + x] == 0));
        assert_eq!(d[5 * 64 + 32], 1000);
    }
}
