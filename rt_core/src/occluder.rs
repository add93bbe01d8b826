//! Something across the back, seen in the current frame alone: a masked pixel nearer than the
//! back both above and below it along its image column.
//!
//! The model support ([`crate::support`]) finds an object in front of the back by comparing
//! with the depth the model frame saw there. Where the model frame saw nothing (the robot's own
//! arm hid that part of the back at its home pose) it has nothing to compare with, and an arm
//! laid across that part of the back landed off the model's mask: no front share (the fault
//! campaign's arm_across seeds 253409 and 419708, 41 % of the arm's pixels). An occluder has an
//! occlusion edge of its own, though: walking along the image column from one of its pixels,
//! the depth stays continuous (its own surface) until it jumps *deeper* to a surface that goes
//! on (the back behind it), on both sides. The back itself never does that: along a column it
//! is continuous up to where the mask ends (its edge, the robot's arm cut out by the
//! self-filter), and a pitched or curved back is nearer on one side and farther on the other.
//!
//! Rule, per side (up, then down), in steps of [`STEP_PX`] up to [`MAX_WALK_PX`]: a step whose
//! depth differs from the last by at most the margin continues the surface; a step deeper by
//! more than the margin is an edge, which counts only if the deeper surface continues for
//! [`BEHIND_RUN`] steps (the segmenter's boundary noise is ≤ 4 px of background wide, one
//! step; noise alone does not make a continuous deeper run); a step nearer by more than the
//! margin, a pixel off the mask or the walk's end is no edge. The margin is the support's
//! depth margin (5 cm: 9σ of the difference of two D435 depths at 1 m).
//!
//! Cost: at most 2·(MAX_WALK_PX / STEP_PX + BEHIND_RUN) = 128 pixel reads per point, and only
//! for the points the support test left off the mask.

use crate::Point;
use crate::camera::{Intrinsics, ray_to_pixel};

/// Distance between two depth reads along the column (pixels).
pub const STEP_PX: u32 = 4;

/// Longest walk per side (pixels): an arm 0.35 m wide (70 % of a 0.5 m back's height, the
/// campaign's widest) seen from 0.6 m is 0.35 · 421 / 0.6 ≈ 245 px at 848x480.
pub const MAX_WALK_PX: u32 = 248;

/// Steps the deeper surface must go on for after an edge.
pub const BEHIND_RUN: u32 = 3;

/// Whether the camera-frame point `q` (a masked pixel's deprojection) lies on something nearer
/// than the back both above and below it. `depth_at(u, v)` is the frame's masked depth (m,
/// None off the mask), `margin_m` the support's depth margin.
pub fn across_the_back(
    intr: &Intrinsics,
    depth_at: &impl Fn(u32, u32) -> Option<f32>,
    q: &Point,
    margin_m: f32,
) -> bool {
    if !q.coords.iter().all(|c| c.is_finite()) || q.z <= 1e-3 {
        return false;
    }
    let [u, v] = ray_to_pixel(intr, [(q.x / q.z) as f32, (q.y / q.z) as f32]);
    let (u, v) = (u.round(), v.round());
    if !(u >= 0.0 && v >= 0.0 && u < intr.width as f32 && v < intr.height as f32) {
        return false;
    }
    let (u, v, z) = (u as u32, v as u32, q.z as f32);
    let column = |dir: i64| {
        move |k: u32| {
            let row = i64::from(v) + dir * i64::from(k * STEP_PX);
            u32::try_from(row).ok().and_then(|row| depth_at(u, row))
        }
    };
    edge_behind(column(-1), z, margin_m) && edge_behind(column(1), z, margin_m)
}

/// One side of [`across_the_back`]: `at(k)` is the depth k steps away (None off the mask).
fn edge_behind(at: impl Fn(u32) -> Option<f32>, start_m: f32, margin_m: f32) -> bool {
    let mut last = start_m;
    for k in 1..=MAX_WALK_PX / STEP_PX {
        let Some(d) = at(k) else { return false };
        if d - last > margin_m {
            return deeper_surface_goes_on(&at, k, margin_m);
        }
        if last - d > margin_m {
            return false;
        }
        last = d;
    }
    false
}

/// Whether the surface starting at step `k` continues for [`BEHIND_RUN`] steps.
fn deeper_surface_goes_on(at: &impl Fn(u32) -> Option<f32>, k: u32, margin_m: f32) -> bool {
    let Some(mut last) = at(k) else { return false };
    for j in k + 1..k + BEHIND_RUN {
        match at(j) {
            Some(d) if (d - last).abs() <= margin_m => last = d,
            _ => return false,
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Distortion;

    fn intr() -> Intrinsics {
        Intrinsics {
            width: 200,
            height: 200,
            fx: 200.0,
            fy: 200.0,
            ppx: 100.0,
            ppy: 100.0,
            model: Distortion::None,
            coeffs: [0.0; 5],
        }
    }

    /// The point on pixel (u, v) at depth z.
    fn at(u: u32, v: u32, z: f32) -> Point {
        let i = intr();
        Point::new(((u as f32 - i.ppx) / i.fx * z) as f64, ((v as f32 - i.ppy) / i.fy * z) as f64, z as f64)
    }

    /// A back at 1 m on rows 20..180 (pitched: `slope` m per row), an arm `arm_m` nearer on
    /// rows 80..120, the robot's cut-out on columns 0..10.
    fn scene(slope: f32, arm_m: f32) -> impl Fn(u32, u32) -> Option<f32> {
        move |u, v| {
            let back = 1.0 + slope * (v as f32 - 100.0);
            match (u, v) {
                (0..10, _) => None,
                (_, 80..120) => Some(back - arm_m),
                (_, 20..180) => Some(back),
                _ => None,
            }
        }
    }

    #[test]
    fn an_arm_across_the_back_is_found_and_the_back_is_not() {
        let s = scene(0.0, 0.1);
        assert!(across_the_back(&intr(), &s, &at(50, 100, 0.9), 0.05));
        assert!(across_the_back(&intr(), &s, &at(50, 81, 0.9), 0.05));
        for v in [22, 60, 79, 120, 150, 178] {
            assert!(!across_the_back(&intr(), &s, &at(50, v, 1.0), 0.05), "row {v}");
        }
        // Within the margin of the back it is the back; where the robot was cut out, unknown.
        assert!(!across_the_back(&intr(), &scene(0.0, 0.04), &at(50, 100, 0.96), 0.05));
        assert!(!across_the_back(&intr(), &s, &at(5, 100, 0.9), 0.05));
    }

    #[test]
    fn a_pitched_or_noisy_back_has_no_edge_on_both_sides() {
        // Pitched 2 mm a row: 0.32 m nearer at the top than at the bottom, continuous.
        let pitched = scene(0.002, 0.0);
        for v in (20..180).step_by(7) {
            let z = 1.0 + 0.002 * (v as f32 - 100.0);
            assert!(!across_the_back(&intr(), &pitched, &at(60, v, z), 0.05), "row {v}");
        }
        // A jump of background (one step wide, the segmenter's boundary) at both ends of a back.
        let fringe = |u: u32, v: u32| match v {
            18..22 | 178..182 if u > 10 => Some(2.5),
            22..178 if u > 10 => Some(1.0),
            _ => None,
        };
        for v in [30, 100, 170] {
            assert!(!across_the_back(&intr(), &fringe, &at(60, v, 1.0), 0.05), "row {v}");
        }
        // Alternate-pixel noise of ±2 cm: steps of 4 cm, continuous at a 5 cm margin.
        let noisy =
            |u: u32, v: u32| (20..180).contains(&v).then(|| 1.0 + if (u + v) % 8 < 4 { 0.02 } else { -0.02 });
        assert!(!across_the_back(&intr(), &noisy, &at(60, 100, 1.0), 0.05));
    }

    #[test]
    fn non_finite_or_off_image_points_are_not_across() {
        let s = scene(0.0, 0.1);
        assert!(!across_the_back(&intr(), &s, &Point::new(f64::NAN, 0.0, 1.0), 0.05));
        assert!(!across_the_back(&intr(), &s, &Point::new(0.0, 0.0, -1.0), 0.05));
        assert!(!across_the_back(&intr(), &s, &Point::new(10.0, 0.0, 1.0), 0.05));
    }
}
