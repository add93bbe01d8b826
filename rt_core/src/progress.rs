//! Stroke progress: where along the (tracked) path the ball should be now.
//!
//! The parameter is the arc length s ∈ [0, L] of the base path, which the rigid trajectory update
//! preserves, so s keeps its meaning while the back moves. s advances at a constant speed after a
//! smooth ramp up from rest and before a ramp down into G ([`speed_fraction`]); pausing on a trip
//! is the daemon's. [`sample_at`] turns s into a target pose in O(1).
//!
//! Why ramp here and not leave it to the jerk-limited stream: the stream limits each joint on
//! its own, and the base accelerates at a tenth of the arm's rate. A stroke starting at full
//! speed turns the ball's velocity from the descent's into the path's at once; the arm did its
//! share, the base lagged by a second, and the ball pressed 3.5 cm into the back (13.8 N) in
//! the first 8 cm of the stroke (pitch/lower, seed 15839). A ramp in s keeps the ball's own
//! acceleration within what the slowest joint can give.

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
    /// Time (s) of the smooth ramp from rest to that speed at the start of the stroke (and of
    /// its resumption), and of the ramp down into G. 0 = a constant speed from the first cycle.
    pub ramp_s: Real,
}

impl Default for StrokeConfig {
    fn default() -> Self {
        Self { speed_m_s: 0.05, ramp_s: 2.0 }
    }
}

impl StrokeConfig {
    /// Checks the speed and the ramp, naming the key.
    pub fn validate(&self) -> Result<(), Error> {
        check_range("stroke.speed_m_s", self.speed_m_s, 0.01, 0.10, "0.01..=0.10 m/s")?;
        check_range("stroke.ramp_s", self.ramp_s, 0.0, 5.0, "0..=5 s")
    }
}

/// Below this share of the stroke speed the ramp down does not go, so that s reaches L.
pub const MIN_SPEED_FRACTION: Real = 0.05;

/// The share of the stroke speed at `elapsed` seconds since the stroke (re)started and `left`
/// metres before G, for a ramp of `ramp_s`: smoothstep 3u² − 2u³ of u = elapsed / ramp_s on the
/// way up (peak acceleration 1.5·v / ramp_s, zero at both ends), and on the way down the speed
/// of a constant deceleration v / ramp_s that stops at G, √(left / (v·ramp_s / 2)), floored at
/// [`MIN_SPEED_FRACTION`] (the ramp up starts from 0: time moves it on).
pub fn speed_fraction(elapsed: Real, left: Real, speed: Real, ramp_s: Real) -> Real {
    if ramp_s <= 0.0 {
        return 1.0;
    }
    let u = (elapsed / ramp_s).clamp(0.0, 1.0);
    let up = u * u * (3.0 - 2.0 * u);
    let down = (left.max(0.0) / (0.5 * speed * ramp_s)).sqrt().min(1.0);
    up.min(down.max(MIN_SPEED_FRACTION))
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
    ramp_s: Real,
    s_m: Real,
    length_m: Real,
    paused: bool,
    /// Time s has run since the stroke started or last resumed (s).
    running_s: Real,
}

impl StrokeProgress {
    /// Validates the config; the length is 0 (finished) until [`reset`](Self::reset).
    pub fn new(cfg: &StrokeConfig) -> Result<Self, Error> {
        cfg.validate()?;
        Ok(Self {
            speed_m_s: cfg.speed_m_s,
            ramp_s: cfg.ramp_s,
            s_m: 0.0,
            length_m: 0.0,
            paused: false,
            running_s: 0.0,
        })
    }

    /// Starts a stroke of length L (m) from s = 0, running.
    pub fn reset(&mut self, length_m: Real) -> Result<(), Error> {
        if !length_m.is_finite() {
            return Err(Error::NonFinite { what: "stroke length" });
        }
        if length_m < 0.0 {
            return Err(Error::OutOfRange { what: "stroke length (m)", value: length_m, allowed: "≥ 0 m" });
        }
        *self = Self { s_m: 0.0, length_m, paused: false, running_s: 0.0, ..*self };
        Ok(())
    }

    /// Moves s forward by speed·[`speed_fraction`]·dt (not while paused), saturating at L.
    pub fn advance(&mut self, dt_s: Real) -> Result<Advance, Error> {
        if !dt_s.is_finite() {
            return Err(Error::NonFinite { what: "stroke time step" });
        }
        if dt_s < 0.0 {
            return Err(Error::OutOfRange { what: "stroke time step (s)", value: dt_s, allowed: "≥ 0 s" });
        }
        if !self.paused {
            self.running_s += dt_s;
            let f = speed_fraction(self.running_s, self.length_m - self.s_m, self.speed_m_s, self.ramp_s);
            self.s_m = (self.s_m + self.speed_m_s * f * dt_s).min(self.length_m);
        }
        Ok(Advance { s_m: self.s_m, finished: self.finished() })
    }

    /// Holds s where it is (e.g. while the interlock is tripped).
    pub fn pause(&mut self) {
        self.paused = true;
    }

    /// Lets s advance again, ramping up from rest (the ball starts from rest after a
    /// descent).
    pub fn resume(&mut self) {
        if self.paused {
            self.running_s = 0.0;
        }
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
