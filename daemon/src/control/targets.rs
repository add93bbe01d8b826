//! Where the ball should be: the Cartesian targets of the stroke's phases, built from the
//! tracked contact poses (world frame). Each is a ball centre and the palm's approach axis
//! (into the back), the two things whole-body IK solves for.

use rt_core::hand_pose::ContactPose;
use rt_core::{Point, Real, Vector};

/// A ball pose target: centre and approach axis (unit, pointing into the back).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BallTarget {
    /// Ball centre (m, `odom`).
    pub centre: Point,
    /// Approach axis (unit).
    pub axis: Vector,
}

/// The ball on the back: the contact pose itself (its rotation's third column is the approach).
pub fn on(pose: &ContactPose) -> BallTarget {
    BallTarget { centre: pose.centre, axis: pose.rotation.matrix().column(2).into_owned() }
}

/// The ball `offset_m` above the contact pose, backed off along the outward normal (−approach):
/// where it waits before touching and where it lifts off to.
pub fn above(pose: &ContactPose, offset_m: Real) -> BallTarget {
    let t = on(pose);
    BallTarget { centre: t.centre - t.axis * offset_m, ..t }
}

/// Straight-line blend from `a` to `b` at `sigma` ∈ [0, 1] (clamped): centre linearly, axis by
/// normalised linear interpolation (the axes of consecutive targets differ by a few degrees;
/// where they are opposite the start axis is kept rather than dividing by zero).
pub fn blend(a: &BallTarget, b: &BallTarget, sigma: Real) -> BallTarget {
    let s = sigma.clamp(0.0, 1.0);
    let axis = a.axis * (1.0 - s) + b.axis * s;
    let n = axis.norm();
    BallTarget {
        centre: a.centre + (b.centre - a.centre) * s,
        axis: if n > 1e-9 { axis / n } else { a.axis },
    }
}

/// Whether `p` is inside the box `(min, max)`.
pub fn in_box(p: &Point, (min, max): &([Real; 3], [Real; 3])) -> bool {
    (0..3).all(|i| p[i] >= min[i] && p[i] <= max[i])
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Rotation3};

    #[test]
    fn above_backs_off_along_the_normal_and_blend_interpolates() {
        let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
            Vector::y(),
            -Vector::z(),
            -Vector::x(),
        ]));
        let pose = ContactPose {
            centre: Point::new(1.0, 0.0, 0.5),
            rotation: rot,
            contact: Point::new(0.95, 0.0, 0.5),
            arc_length: 0.0,
        };
        let a = above(&pose, 0.1);
        assert!((a.centre - Point::new(1.1, 0.0, 0.5)).norm() < 1e-12, "backs off against the approach");
        let o = on(&pose);
        assert_eq!(o.axis, -Vector::x());
        let mid = blend(&a, &o, 0.5);
        assert!((mid.centre - Point::new(1.05, 0.0, 0.5)).norm() < 1e-12);
        assert_eq!(blend(&a, &o, 7.0).centre, o.centre);
        let flipped = BallTarget { axis: Vector::x(), ..o };
        assert_eq!(blend(&o, &flipped, 0.5).axis, o.axis);
        assert!(in_box(&o.centre, &([0.0; 3], [2.0; 3])) && !in_box(&o.centre, &([0.0; 3], [0.9; 3])));
    }
}
