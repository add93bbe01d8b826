//! The evaluation's measures: orientation error against the simulated AR marker (the paper's
//! Table IV) and the summary statistics of a series.

use nalgebra::Isometry3;
use rt_core::Real;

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
