//! One free function per interlock condition. Each returns the failing numbers or `None`.
//!
//! Every comparison is written so that NaN fails: `!(value >= min)`, never `value < min`.

use super::jump_noise;
use crate::track_sample::TrackSample;
use crate::{Point, Real};
use nalgebra::UnitQuaternion;

/// A failing condition's numbers (see [`super::Trip`] for their units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    /// The measured value.
    pub value: f64,
    /// The limit it crossed.
    pub limit: f64,
}

/// Fails when `value` is below `min` or NaN.
#[inline]
pub fn below(value: f64, min: f64) -> Option<Fault> {
    if value >= min { None } else { Some(Fault { value, limit: min }) }
}

/// Fails when `value` is above `max` or NaN.
#[inline]
pub fn above(value: f64, max: f64) -> Option<Fault> {
    if value <= max { None } else { Some(Fault { value, limit: max }) }
}

/// Fails when a boolean fault flag is raised (value 1, limit 0).
#[inline]
pub fn flag(raised: bool) -> Option<Fault> {
    raised.then_some(Fault { value: 1.0, limit: 0.0 })
}

/// Largest tolerated |‖q‖ − 1| of the sample's rotation quaternion.
pub const UNIT_QUATERNION_TOL: f64 = 1e-6;

/// The sample's numbers are usable: the tracker's own flag (value 1), every number finite (value:
/// the first NaN/∞ found), and a unit rotation quaternion (value: |‖q‖ − 1|).
pub fn sample_non_finite(s: &TrackSample) -> Option<Fault> {
    if !s.finite {
        return flag(true);
    }
    let q = s.transform.rotation.quaternion().coords;
    let t = s.transform.translation.vector;
    let numbers = [
        s.fitness,
        s.fitness_visible,
        s.rmse_m,
        s.front_share,
        s.no_depth_share,
        q.x,
        q.y,
        q.z,
        q.w,
        t.x,
        t.y,
        t.z,
    ];
    if let Some(&bad) = numbers.iter().find(|v| !v.is_finite()) {
        return Some(Fault { value: bad, limit: 0.0 });
    }
    above((q.norm() - 1.0).abs(), UNIT_QUATERNION_TOL)
}

/// Signed seconds from `from_ns` to `to_ns` (negative when time went backwards).
#[inline]
pub fn elapsed_s(from_ns: u64, to_ns: u64) -> f64 {
    (i128::from(to_ns) - i128::from(from_ns)) as f64 * 1e-9
}

/// Rotation angle of a unit quaternion (rad, 0..=π): 2·atan2(‖v‖, |w|), accurate for small angles
/// where acos(w) is not.
#[inline]
pub fn rotation_angle(q: &UnitQuaternion<Real>) -> Real {
    let c = q.quaternion().coords;
    2.0 * c.xyz().norm().atan2(c.w.abs())
}

/// The back's motion between two samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// Capture-time difference (s); ≤ 0 means the clock went backwards.
    pub dt_s: f64,
    /// Speed of the reference point on the back (m/s).
    pub speed_m_s: f64,
    /// Angular speed (deg/s).
    pub angular_speed_deg_s: f64,
    /// Standard deviation of the reference point's displacement along its own direction that
    /// the two estimates' noise alone gives (m; 0 without covariances: [`jump_noise`]).
    /// Reported for the gate's measurements, not gated ([`pose_jump`]).
    pub moved_sigma_m: f64,
    /// The same for the rotation angle, about the rotation's own axis (deg).
    pub turned_sigma_deg: f64,
}

/// Motion from `a` to `b` (by seq) of the relative transform D = T_b·T_a⁻¹: the reference point
/// (where the back is, at model time) moves by ‖T_b·p − T_a·p‖, and the back rotates by the angle
/// of R_b·R_aᵀ. Measuring at the back, not at the camera origin (T's own translation), keeps a
/// slow bow about the waist, 1 m from the camera, from reading as a fast translation.
pub fn motion(a: &TrackSample, b: &TrackSample, reference: &Point) -> Motion {
    let dt_s = elapsed_s(a.t_capture_ns, b.t_capture_ns);
    let moved = b.transform * reference - a.transform * reference;
    let turn = b.transform.rotation * a.transform.rotation.inverse();
    let turned = rotation_angle(&turn);
    let axis = turn.axis().map_or(nalgebra::Vector3::z(), |a| a.into_inner());
    let (moved_sigma_m, turned_sigma_rad) = jump_noise::sigmas(a, b, reference, &moved, &axis);
    Motion {
        dt_s,
        speed_m_s: moved.norm() / dt_s,
        angular_speed_deg_s: turned.to_degrees() / dt_s,
        moved_sigma_m,
        turned_sigma_deg: turned_sigma_rad.to_degrees(),
    }
}

/// Pose jump: the translational or angular speed above its limit (NaN fails). Reports the one
/// that exceeds its limit by the larger ratio. Only meaningful for dt > 0.
///
/// The angular limit is the physical one plus what the two estimates' own noise turns the back
/// by, `sigmas` standard deviations of it over dt ([`jump_noise`]), at most the physical limit
/// again: beyond twice the back's fastest plausible turn the data cannot tell a real turn from
/// noise, and a tracker that cannot is not one to follow. Measured (docs/gates.md): at 2.5× the
/// D435's noise, with the arm over the back, a still back's estimate turns 1–4° a frame about
/// the spine, 3–4 of its predicted σ; the 90 °/s limit alone tripped every such stroke. The
/// translation keeps its physical limit alone: the faults a pose jump must catch (a sudden
/// move, an ICP run-away) are translations, and the predicted translation noise at the
/// reference point (σ 1–4 mm) would allow up to 0.6 m/s more, more than a run-away's 2 cm/frame.
pub fn pose_jump(m: &Motion, max_speed_m_s: f64, max_angular_deg_s: f64, sigmas: f64) -> Option<Fault> {
    let noise = sigmas * m.turned_sigma_deg / m.dt_s;
    // NaN or negative noise allows nothing (f64::min would pass a NaN's partner through).
    let ang_limit = max_angular_deg_s + if noise > 0.0 { noise.min(max_angular_deg_s) } else { 0.0 };
    let lin = above(m.speed_m_s, max_speed_m_s);
    let ang = above(m.angular_speed_deg_s, ang_limit);
    match (lin, ang) {
        (Some(l), Some(a)) => Some(if a.value / a.limit > l.value / l.limit { a } else { l }),
        (l, a) => l.or(a),
    }
}
