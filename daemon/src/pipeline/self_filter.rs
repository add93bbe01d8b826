//! Robot self-filtering: the robot's own arm and ball are where the kinematics say they are, so
//! their pixels — grown by a margin of a few pixels — are removed from the depth image before extraction.
//!
//! The segmenter already labels the arm as "not a person", but the pixels around its silhouette
//! are not clean: stereo depth bleeds the near arm onto the back behind it (flying pixels that
//! keep the back's label), and they pull point-to-point ICP off the back. Stamping the projected
//! shapes plus a margin clears them. Pinhole projection (distortion is within the margin).
//!
//! Only what can be the arm is cleared: a pixel nearer to the camera than the arm's near
//! surface (by more than [`ARM_DEPTH_TOL_M`]) is something between the camera and the arm (a
//! towel held up, a hand), not the arm nor its bleeding (which lies between the arm's depth and
//! the back's), and is left for the tracker to see: cleared, an object over the arm's
//! silhouette vanished from the frame and its share in front of the back with it (measured on
//! the fault campaign's missed towels and bands: 46–90 % of their pixels were cleared).

use crate::robot::{ARM_RADII_M, arm_in_camera};
use nalgebra::Isometry3;
use rt_core::camera::Intrinsics;
use rt_core::extract::SELF_FILTERED;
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
    /// Metres per depth unit of the frames it filters (the D435's 0.001).
    pub depth_scale: Real,
}

/// How much nearer to the camera than a link's near surface (m) a pixel may read and still be
/// taken for the link: the head camera's extrinsic calibration (~1 cm in depth), the arm's
/// kinematics (encoders: < 1 mm at the arm's reach) and the D435's noise at the arm's
/// 0.3–0.6 m (0.3–1.4 mm RMS, z²·0.08/(424·0.05); 5σ ≤ 7 mm) add to under 2 cm; the near
/// surface is bounded by the stamped sphere's nearest point, centre depth − radius, nearer
/// than the surface anywhere else in its disc. Assumed: the capsules enclose every part of the
/// arm the camera sees (a part sticking out nearer than them would be left, and read as an
/// object in front of the back).
pub const ARM_DEPTH_TOL_M: Real = 0.02;

/// Clears (depth 0) every pixel of `depth` covered by the arm links and the ball of joints `j`
/// seen from `world_from_cam`; returns the number of pixels cleared. O(pixels covered).
pub fn clear_robot(
    depth: &mut [u16],
    intr: &Intrinsics,
    j: &HsrJoints,
    world_from_cam: &Isometry3<Real>,
    cfg: &SelfFilterConfig,
) -> usize {
    clear_robot_marked(depth, None, intr, j, world_from_cam, cfg)
}

/// [`clear_robot`], also marking every covered pixel of `labels` (when given)
/// [`SELF_FILTERED`]: the tracker's outline must know where the arm was taken out (the segmenter
/// labels the arm as the back behind it, and the fringe the margin leaves is in the mask).
pub fn clear_robot_marked(
    depth: &mut [u16],
    mut labels: Option<&mut [i8]>,
    intr: &Intrinsics,
    j: &HsrJoints,
    world_from_cam: &Isometry3<Real>,
    cfg: &SelfFilterConfig,
) -> usize {
    let arm = arm_in_camera(j, world_from_cam, &cfg.ball_in_hand);
    let (s, w, p, ball) = (arm.shoulder, arm.wrist, arm.palm, arm.ball);
    let m = cfg.margin_px;
    let mut cleared = 0;
    let scale = cfg.depth_scale;
    let mut clear = |i: usize, near_m: Real| {
        let Some(px) = depth.get_mut(i) else { return };
        if in_front_of_arm(*px, scale, near_m) {
            return;
        }
        cleared += usize::from(*px != 0);
        *px = 0;
        if let Some(l) = labels.as_deref_mut().and_then(|l| l.get_mut(i)) {
            *l = SELF_FILTERED;
        }
    };
    stamp_sphere(&mut clear, intr, &ball, cfg.ball_radius_m, m);
    for (a, b, r) in [(s, w, ARM_RADII_M[0]), (w, p, ARM_RADII_M[1]), (p, ball, ARM_RADII_M[1])] {
        stamp_capsule(&mut clear, intr, &a, &b, r, m);
    }
    cleared
}

/// A pixel reading `px` (depth units of `scale` m; 0 = no data) is nearer to the camera than
/// a link whose near surface is at `near_m` by more than [`ARM_DEPTH_TOL_M`]: not the link.
#[inline]
fn in_front_of_arm(px: u16, scale: Real, near_m: Real) -> bool {
    px != 0 && Real::from(px) * scale < near_m - ARM_DEPTH_TOL_M
}

/// A capsule as spheres every half radius along its axis (their union covers it).
fn stamp_capsule(
    clear: &mut dyn FnMut(usize, Real),
    intr: &Intrinsics,
    a: &Point,
    b: &Point,
    r: Real,
    margin_px: Real,
) {
    let n = (((b - a).norm() / (0.5 * r)).ceil() as usize).clamp(1, 256);
    for k in 0..=n {
        stamp_sphere(clear, intr, &(a + (b - a) * (k as Real / n as Real)), r, margin_px);
    }
}

/// Nearest depth a shape is stamped at (m): the D435 measures nothing closer than ~0.28 m, so a
/// link nearer than this (the upper arm below the head) has no depth pixels to remove, and the
/// disc approximation of a sphere's silhouette would grow without bound as it nears the camera.
pub const MIN_STAMP_DEPTH_M: Real = 0.2;

/// Clears the disc a sphere (centre `c`, radius `r`, camera frame) projects onto, grown by
/// `margin_px` (`clear` is given each pixel and the sphere's nearest depth, c.z − r); nothing
/// for a sphere reaching nearer than [`MIN_STAMP_DEPTH_M`].
fn stamp_sphere(clear: &mut dyn FnMut(usize, Real), intr: &Intrinsics, c: &Point, r: Real, margin_px: Real) {
    if c.z - r < MIN_STAMP_DEPTH_M {
        return;
    }
    let (fx, fy) = (Real::from(intr.fx), Real::from(intr.fy));
    let (u, v) = (fx * c.x / c.z + Real::from(intr.ppx), fy * c.y / c.z + Real::from(intr.ppy));
    // The silhouette's radius (exact for a sphere on the optical axis: f·r/√(z² − r²)).
    let rp = fx.max(fy) * r / (c.z * c.z - r * r).sqrt() + margin_px;
    let (w, h) = (intr.width as i64, intr.height as i64);
    let (x0, x1) = (((u - rp).floor() as i64).max(0), ((u + rp).ceil() as i64).min(w - 1));
    let (y0, y1) = (((v - rp).floor() as i64).max(0), ((v + rp).ceil() as i64).min(h - 1));
    for y in y0..=y1 {
        for x in x0..=x1 {
            let (dx, dy) = (x as Real - u, y as Real - v);
            if dx * dx + dy * dy <= rp * rp {
                clear((y * w + x) as usize, c.z - r);
            }
        }
    }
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

    /// Clears what `stamp` covers in `d`; the pixels it newly cleared.
    fn on_depth(d: &mut [u16], stamp: impl FnOnce(&mut dyn FnMut(usize, Real))) -> usize {
        let mut n = 0;
        stamp(&mut |i: usize, _| {
            n += usize::from(d[i] != 0);
            d[i] = 0;
        });
        n
    }

    fn sphere(d: &mut [u16], c: Point, r: Real, m: Real) -> usize {
        on_depth(d, |f| stamp_sphere(f, &intr(), &c, r, m))
    }

    #[test]
    fn a_sphere_ahead_clears_its_disc_and_nothing_else() {
        let mut d = vec![1000u16; 64 * 48];
        let n = sphere(&mut d, Point::new(0.0, 0.0, 1.0), 0.1, 0.0);
        // Silhouette radius 50·0.1/√(1 − 0.01) = 5.03 px: about π·5.03² ≈ 79 pixels.
        assert!((65..=95).contains(&n), "{n}");
        assert_eq!(d[24 * 64 + 32], 0);
        assert_eq!(d[0], 1000);
        assert_eq!(sphere(&mut d, Point::new(0.0, 0.0, 1.0), 0.1, 0.0), 0, "already cleared");
        assert_eq!(sphere(&mut d, Point::new(0.0, 0.0, -1.0), 0.1, 0.0), 0, "behind the camera");
        assert_eq!(sphere(&mut d, Point::new(0.0, 0.3, 0.25), 0.1, 0.0), 0, "nearer than the D435 sees");
        // Far off the image: clamped, no panic.
        assert_eq!(sphere(&mut d, Point::new(50.0, 0.0, 1.0), 0.1, 0.0), 0);
    }

    /// Only what can be the arm is cleared: seen with the ball 0.7 m ahead, a pixel of its disc
    /// showing the back behind it (1 m) and one at the ball's own near surface are cleared and
    /// marked; one 5 cm nearer than the ball's nearest point (a towel over the hand) is left,
    /// label and depth; one within the 2 cm tolerance is still taken for the ball.
    #[test]
    fn a_pixel_nearer_than_the_arm_is_not_the_arm_and_is_left() {
        let j = HsrJoints::default();
        let cfg = SelfFilterConfig {
            margin_px: 2.0,
            ball_in_hand: [0.0, 0.0, 0.1],
            ball_radius_m: 0.05,
            depth_scale: 0.001,
        };
        let ball = rt_core::whole_body_ik::ball_pose(&j, &cfg.ball_in_hand).0;
        let palm = arm_in_camera(&j, &Isometry3::identity(), &cfg.ball_in_hand).palm;
        // The camera 0.7 m beyond the ball along palm → ball, looking back at it: the hand and
        // the links lie behind the ball.
        let out = (ball - palm).normalize();
        // (Half a turn about x when −out is −z, where rotation_between has no unique answer.)
        let half_turn =
            || nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::x_axis(), std::f64::consts::PI);
        let look = nalgebra::UnitQuaternion::rotation_between(&nalgebra::Vector3::z(), &-out)
            .unwrap_or_else(half_turn);
        let world_from_cam = Isometry3::from_parts((ball + out * 0.7).into(), look);
        let arm = arm_in_camera(&j, &world_from_cam, &cfg.ball_in_hand);
        assert!((arm.ball - Point::new(0.0, 0.0, 0.7)).norm() < 1e-9, "{:?}", arm.ball);
        let i = intr();
        let centre = 24 * 64 + 32;
        let near_mm = 650; // the ball's nearest point: 0.7 − 0.05 m
        let cases = [
            (centre, 600u16, false),
            (centre + 1, 1000, true),
            (centre - 1, near_mm, true),
            (centre + 64, near_mm - 15, true),
        ];
        let mut d = vec![1000u16; 64 * 48];
        let mut l = vec![13i8; 64 * 48];
        for &(k, mm, _) in &cases {
            d[k] = mm;
        }
        clear_robot_marked(&mut d, Some(&mut l), &i, &j, &world_from_cam, &cfg);
        for (k, mm, cleared) in cases {
            let want = if cleared { (0, SELF_FILTERED) } else { (mm, 13) };
            assert_eq!((d[k], l[k]), want, "pixel {k} reading {mm} mm");
        }
        // Without the towel the whole disc goes.
        let mut d = vec![1000u16; 64 * 48];
        assert!(clear_robot(&mut d, &i, &j, &world_from_cam, &cfg) > 0);
        assert_eq!(d[centre], 0);
    }

    #[test]
    fn a_capsule_clears_a_band() {
        let mut d = vec![1000u16; 64 * 48];
        let (a, b) = (Point::new(-0.3, 0.0, 1.0), Point::new(0.3, 0.0, 1.0));
        let n = on_depth(&mut d, |f| stamp_capsule(f, &intr(), &a, &b, 0.05, 2.0));
        assert!(n > 30 * 5, "{n}");
        assert!((18..46).all(|x| d[24 * 64 + x] == 0));
        assert_eq!(d[5 * 64 + 32], 1000);
    }
}
