//! Stroke progress: where along the (tracked) path the ball should be now.
//!
//! The parameter is the arc length s ∈ [0, L] of the base path, which the rigid trajectory update
//! preserves, so s keeps its meaning while the back moves. s advances at a constant speed; the
//! jerk-limited ramp to and from it is the motion stage's job (ruckig), pausing on a trip the
//! daemon's. [`sample_at`] turns s into a target pose in O(1).

use crate::error::{Error, check_range};
use crate::hand_pose::ContactPose;
use crate::path::{PathSample, nlerp};
use crate::trajectory::TrackedPath;
use crate::{Point, Real};
use nalgebra::{Rotation3, UnitQuaternion};

/// Stroke timing; keys are `stroke.<field>`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrokeConfig {
    /// Speed of the ball along the path (m/s). Allowed 0.01..=0.10, default 0.05: affective-touch
    /// studies find gentle stroking pleasant at 1–10 cm/s, the range that C-tactile afferents
    /// respond to best (Löken et al. 2009); faster or slower feels less pleasant.
    pub speed_m_s: Real,
}

impl Default for StrokeConfig {
    fn default() -> Self {
        Self { speed_m_s: 0.05 }
    }
}

impl StrokeConfig {
    /// Checks the speed, naming the key.
    pub fn validate(&self) -> Result<(), Error> {
        check_range("stroke.speed_m_s", self.speed_m_s, 0.01, 0.10, "0.01..=0.10 m/s")
    }
}

/// Result of one [`StrokeProgress::advance`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Advance {
    /// Arc length reached (m).
    pub s_m: Real,
    /// s has reached L: the stroke is complete.
    pub finished: bool,
}

/// The arc-length parameter of the stroke and its clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrokeProgress {
    speed_m_s: Real,
    s_m: Real,
    length_m: Real,
    paused: bool,
}

impl StrokeProgress {
    /// Validates the config; the length is 0 (finished) until [`reset`](Self::reset).
    pub fn new(cfg: &StrokeConfig) -> Result<Self, Error> {
        cfg.validate()?;
        Ok(Self { speed_m_s: cfg.speed_m_s, s_m: 0.0, length_m: 0.0, paused: false })
    }

    /// Starts a stroke of length L (m) from s = 0, running.
    pub fn reset(&mut self, length_m: Real) -> Result<(), Error> {
        if !length_m.is_finite() {
            return Err(Error::NonFinite { what: "stroke length" });
        }
        if length_m < 0.0 {
            return Err(Error::OutOfRange { what: "stroke length (m)", value: length_m, allowed: "≥ 0 m" });
        }
        *self = Self { s_m: 0.0, length_m, paused: false, ..*self };
        Ok(())
    }

    /// Moves s forward by speed·dt (not while paused), saturating at L.
    pub fn advance(&mut self, dt_s: Real) -> Result<Advance, Error> {
        if !dt_s.is_finite() {
            return Err(Error::NonFinite { what: "stroke time step" });
        }
        if dt_s < 0.0 {
            return Err(Error::OutOfRange { what: "stroke time step (s)", value: dt_s, allowed: "≥ 0 s" });
        }
        if !self.paused {
            self.s_m = (self.s_m + self.speed_m_s * dt_s).min(self.length_m);
        }
        Ok(Advance { s_m: self.s_m, finished: self.finished() })
    }

    /// Holds s where it is (e.g. while the interlock is tripped).
    pub fn pause(&mut self) {
        self.paused = true;
    }

    /// Lets s advance again.
    pub fn resume(&mut self) {
        self.paused = false;
    }

    /// Whether s is held.
    pub fn is_paused(&self) -> bool {
        self.paused
    }

    /// s has reached L.
    pub fn finished(&self) -> bool {
        self.s_m >= self.length_m
    }

    /// Current arc length s (m).
    pub fn s_m(&self) -> Real {
        self.s_m
    }

    /// Stroke length L (m).
    pub fn length_m(&self) -> Real {
        self.length_m
    }

    /// The target at the current s on `path` (see [`sample_at`]).
    pub fn target(&self, path: &TrackedPath) -> Result<(ContactPose, PathSample), Error> {
        sample_at(path, self.s_m)
    }
}

/// The pose and path sample at arc length `s` (clamped to [0, L]) on `path`, in O(1): the
/// segment is floor(s / step), corrected by at most one (the path's arc lengths lie within half a
/// step of i·step, checked by the update), then position, normal and rotation are interpolated
/// between its two samples (linear, normalised linear, slerp).
pub fn sample_at(path: &TrackedPath, s: Real) -> Result<(ContactPose, PathSample), Error> {
    let (samples, poses) = (path.samples(), path.poses());
    if samples.len() < 2 || poses.len() != samples.len() {
        return Err(Error::Empty { what: "tracked path" });
    }
    if s.is_nan() {
        return Err(Error::NonFinite { what: "stroke arc length s" });
    }
    let s = s.clamp(0.0, path.length_m());
    let i = segment_of(samples, path.step_m(), s);
    let (a, b) = (&samples[i], &samples[i + 1]);
    let len = b.arc_length - a.arc_length;
    let t = if len > 0.0 { ((s - a.arc_length) / len).clamp(0.0, 1.0) } else { 0.0 };
    let (pa, pb) = (&poses[i], &poses[i + 1]);
    let pose = ContactPose {
        centre: lerp(&pa.centre, &pb.centre, t),
        rotation: interpolate_rotation(&pa.rotation, &pb.rotation, t),
        contact: lerp(&pa.contact, &pb.contact, t),
        arc_length: s,
    };
    let sample = PathSample {
        position: lerp(&a.position, &b.position, t),
        normal: nlerp(&a.normal, &b.normal, t),
        arc_length: s,
    };
    Ok((pose, sample))
}

/// Index i of the segment [i, i+1] holding arc length `s`: the guess floor(s / step), clamped to
/// the last segment, then one correction step either way (enough when every arc length is within
/// half a step of i·step: see [`crate::trajectory::uniform_step`]).
#[inline]
pub fn segment_of(samples: &[PathSample], step: Real, s: Real) -> usize {
    let last = samples.len() - 2;
    let mut i = ((s / step).floor().max(0.0) as usize).min(last);
    if i > 0 && samples[i].arc_length > s {
        i -= 1;
    } else if i < last && samples[i + 1].arc_length <= s {
        i += 1;
    }
    i
}

/// Linear interpolation of two points.
#[inline]
pub fn lerp(a: &Point, b: &Point, t: Real) -> Point {
    a + (b - a) * t
}

/// Slerp between two tool frames (the shorter way); exact at the ends, and the nearer end frame
/// where nalgebra's `try_slerp` declines (frames that coincide to 1e-9): never panics.
#[inline]
pub fn interpolate_rotation(a: &Rotation3<Real>, b: &Rotation3<Real>, t: Real) -> Rotation3<Real> {
    if t <= 0.0 {
        return *a;
    }
    if t >= 1.0 {
        return *b;
    }
    let (qa, qb) = (UnitQuaternion::from_rotation_matrix(a), UnitQuaternion::from_rotation_matrix(b));
    match qa.try_slerp(&qb, t, 1e-9) {
        Some(q) => q.to_rotation_matrix(),
        None if t < 0.5 => *a,
        None => *b,
    }
}

#[cfg(test)]
mod tests;
