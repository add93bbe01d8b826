//! The evaluation's measures: orientation error against the simulated AR marker (the paper's
//! Table IV) and the summary statistics of a series.

use nalgebra::Isometry3;
use rt_core::segmented::SegmentedPose;
use rt_core::{Point, Real};

use crate::camera::sim::plate_motion;

/// |Orientation error| (deg) about the true marker's X, Y and Z axes: the marker moved by the
/// tracker's T (P's frame → the current camera frame) against where the simulator put it.
/// The error rotation R_true⁻¹ · R_est is taken as a rotation vector in the true marker's axes,
/// the way Table IV scores the alignment against the AR marker per axis.
pub fn orientation_error_deg(
    t_est: &Isometry3<Real>,
    marker_at_model: &Isometry3<Real>,
    marker_now: &Isometry3<Real>,
) -> [Real; 3] {
    let est = t_est.rotation * marker_at_model.rotation;
    let v = (marker_now.rotation.inverse() * est).scaled_axis();
    [v.x.to_degrees().abs(), v.y.to_degrees().abs(), v.z.to_degrees().abs()]
}

/// The tracker's estimate of how the marker plate moved, from P's frame: the rigid fit of its
/// local transforms applied to the skin under the plate (`plate0`, P's frame). A twist's
/// gradient along the spine shears that skin, and the plate turns with the shear's rotation
/// part, which the blended transform at the plate's centre alone leaves out; the truth
/// ([`crate::camera::sim::Body::marker_plate_pose`]) is fitted over the same points. The blended
/// transform at the centre stands in if the points ever do not determine a fit.
pub fn estimated_plate_motion<const N: usize>(local: &SegmentedPose, plate0: &[Point; N]) -> Isometry3<Real> {
    let moved = plate0.map(|p| local.transform_point(&p));
    plate_motion(plate0, &moved).unwrap_or_else(|| local.transform_at(local.axis_coordinate(&plate0[0])))
}

/// Mean, standard deviation (population), minimum and maximum of a series, NaN when empty.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stats {
    /// Values counted (finite ones only).
    pub n: usize,
    /// Mean.
    pub mean: Real,
    /// Standard deviation.
    pub sd: Real,
    /// Minimum.
    pub min: Real,
    /// Maximum.
    pub max: Real,
}

impl Stats {
    /// Over the finite values of `xs`.
    pub fn of(xs: impl Iterator<Item = Real>) -> Self {
        let (mut n, mut sum, mut sum2) = (0usize, 0.0, 0.0);
        let (mut min, mut max) = (Real::INFINITY, Real::NEG_INFINITY);
        for x in xs.filter(|x| x.is_finite()) {
            n += 1;
            sum += x;
            sum2 += x * x;
            min = min.min(x);
            max = max.max(x);
        }
        if n == 0 {
            return Self { n, mean: Real::NAN, sd: Real::NAN, min: Real::NAN, max: Real::NAN };
        }
        let mean = sum / n as Real;
        let sd = (sum2 / n as Real - mean * mean).max(0.0).sqrt();
        Self { n, mean, sd, min, max }
    }
}

/// The q-quantile (0..=1) of `xs` by nearest rank (sorts a copy; NaN when empty).
pub fn quantile(xs: &[Real], q: Real) -> Real {
    let mut v: Vec<Real> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return Real::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let i = ((q.clamp(0.0, 1.0) * v.len() as Real).ceil() as usize).clamp(1, v.len()) - 1;
    v[i]
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    #[test]
    fn a_rotation_about_the_marker_x_axis_is_an_x_error() {
        // Marker rotated 90° about camera z: its x axis is the camera's y.
        let m0 = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 1.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2),
        );
        let truth = m0;
        // Estimate: rotated 2° more about camera y (= marker x).
        let t_est = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 2f64.to_radians()),
        );
        let e = orientation_error_deg(&t_est, &m0, &truth);
        assert!((e[0] - 2.0).abs() < 1e-9 && e[1] < 1e-9 && e[2] < 1e-9, "{e:?}");
        assert_eq!(orientation_error_deg(&Isometry3::identity(), &m0, &truth), [0.0; 3]);
    }

    /// A back twisting about its spine (the y axis here) by ψ(s) = g·s: the skin of a plate
    /// 0.1 m in front of the axis shears, and the plate turns about its normal by about ½·r·g
    /// on top of the twist. Bands twisted by g·c_k blend into exactly that field (rotations about
    /// one axis line slerp linearly), so the plate's estimate must equal the rigid fit of the
    /// true motion, and the blended transform at the centre misses the shear's turn.
    #[test]
    fn the_plate_estimate_turns_with_the_twist_gradient() {
        use rt_core::segmented::{Axis, bands::Bands};
        let g: Real = 0.5; // rad per metre along the spine
        let axis = Axis::new(Point::origin(), Vector3::y()).unwrap();
        let bands = Bands::new(4, -0.3, 0.3).unwrap();
        let twist = |s: Real| {
            Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&Vector3::y_axis(), g * s),
            )
        };
        let ts: Vec<_> = (0..4).map(|k| twist(bands.centre(k))).collect();
        let local = SegmentedPose::from_transforms(&ts, &bands, &axis).unwrap();
        // The plate: a 7 cm square on the plane z = 0.1 (normal +z), centred at s = 0.05.
        let plate0: [Point; 25] = std::array::from_fn(|k| {
            let (i, j) = ((k / 5) as Real, (k % 5) as Real);
            Point::new(-0.035 + 0.0175 * i, 0.015 + 0.0175 * j, 0.1)
        });
        let truth = plate_motion(&plate0, &plate0.map(|p| twist(p.y) * p)).unwrap();
        let est = estimated_plate_motion(&local, &plate0);
        assert!(est.rotation.angle_to(&truth.rotation) < 1e-9, "{est:?} vs {truth:?}");
        assert!((est.translation.vector - truth.translation.vector).norm() < 1e-9);
        // The turn about the normal (z) the centre's transform leaves out: ≈ ½ r g = 1.43°.
        let centre = local.transform_at(local.axis_coordinate(&Point::new(0.0, 0.05, 0.1)));
        let about_z = (centre.rotation.inverse() * est.rotation).scaled_axis().z.to_degrees().abs();
        assert!((about_z - (0.5 * 0.1 * g).to_degrees()).abs() < 0.1, "{about_z}");
        // A rigid pose is its own plate motion.
        let t = twist(0.2) * Translation3::new(0.01, -0.02, 0.03);
        let rigid = SegmentedPose::uniform(&t, &bands, &axis);
        let e = estimated_plate_motion(&rigid, &plate0);
        assert!(
            e.rotation.angle_to(&t.rotation) < 1e-9
                && (e.translation.vector - t.translation.vector).norm() < 1e-9
        );
    }

    #[test]
    fn stats_skip_non_finite_and_quantiles_rank() {
        let s = Stats::of([1.0, 3.0, Real::NAN, 2.0].into_iter());
        assert_eq!((s.n, s.mean, s.min, s.max), (3, 2.0, 1.0, 3.0));
        assert!((s.sd - (2.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert!(Stats::of(std::iter::empty()).mean.is_nan());
        let xs: Vec<Real> = (1..=100).map(Real::from).collect();
        assert_eq!(quantile(&xs, 0.5), 50.0);
        assert_eq!(quantile(&xs, 1.0), 100.0);
        assert!(quantile(&[], 0.5).is_nan());
    }
}
