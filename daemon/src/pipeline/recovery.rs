//! Re-acquisition after a transient: when the visibility-aware fitness has been low for a few
//! frames in a row (a hand passed in front, the person scratched), the warm start the tracker
//! keeps following is no longer the back: ICP from there can lock onto the wrong surface and
//! never come back. The tracker then restarts from the last pose it trusted (moved by the
//! camera's own motion since), so that it reports the back healthy again once the transient
//! has passed. The interlock's stop stays latched meanwhile: motion resumes only when an
//! operator re-arms and starts (the interlock refuses a re-arm until it has seen enough healthy
//! cycles).
//!
//! The trusted pose is kept with the camera's pose when it was seen (looked up while the
//! tracker's pose history still held it): after an outage longer than that history (the camera
//! or the segmenter delivered nothing while the robot braked from its approach), the warm start
//! still takes out all of the camera's motion since, not only the history's last 0.64 s.

use nalgebra::Isometry3;
use rt_core::Real;
use rt_core::interlock::FitnessGate;
use rt_core::track_sample::TrackSample;

/// Frames in a row below the healthy fitness after which the warm start is reset.
pub const RESET_AFTER_FRAMES: u32 = 3;

/// The tracker's memory of the last pose it trusted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recovery {
    enabled: bool,
    healthy_min: Real,
    gate: FitnessGate,
    last_good: Option<(u64, Isometry3<Real>)>,
    /// world ← camera when `last_good` was captured, when known.
    last_good_cam: Option<Isometry3<Real>>,
    bad_streak: u32,
    resets: u64,
}

/// What the tracker should start the next frame from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WarmStart {
    /// The previous frame's T (tracking normally).
    Previous,
    /// The last trusted T, captured at that time (re-acquiring).
    LastGood(u64, Isometry3<Real>),
}

impl Recovery {
    /// Frames scoring below `healthy_min` on the fitness `gate` reads (the interlock's gate)
    /// count as bad; `enabled` = false never resets (the paper's method).
    pub fn new(healthy_min: Real, gate: FitnessGate, enabled: bool) -> Self {
        Self { enabled, healthy_min, gate, last_good: None, last_good_cam: None, bad_streak: 0, resets: 0 }
    }

    /// The recovery `cfg` asks for: the interlock's fitness gate, `[tracker] reacquire`.
    pub fn for_config(cfg: &crate::config::Config) -> Self {
        Self::new(cfg.interlock.fitness_min, cfg.interlock.fitness_gate, cfg.reacquire)
    }

    /// Records one tracked frame (its camera pose unknown).
    pub fn observe(&mut self, s: &TrackSample) {
        self.observe_with_camera(s, None);
    }

    /// Records one tracked frame and world ← camera at its capture time, when known.
    pub fn observe_with_camera(&mut self, s: &TrackSample, world_from_cam: Option<&Isometry3<Real>>) {
        let fitness = match self.gate {
            FitnessGate::Raw => s.fitness,
            FitnessGate::Visible => s.fitness_visible,
        };
        if s.finite && fitness.is_finite() && fitness >= self.healthy_min {
            self.last_good = Some((s.t_capture_ns, s.transform));
            self.last_good_cam = world_from_cam.copied();
            self.bad_streak = 0;
        } else {
            self.bad_streak = self.bad_streak.saturating_add(1);
        }
    }

    /// Where the next frame starts; a reset is counted when it is not the previous T. Called
    /// once per frame, before tracking it.
    pub fn warm_start(&mut self) -> WarmStart {
        match self.last_good {
            Some((t_ns, t)) if self.enabled && self.bad_streak >= RESET_AFTER_FRAMES => {
                // Keep resetting every RESET_AFTER_FRAMES bad frames, not every frame: ICP gets
                // a few frames to converge from the trusted pose.
                if self.bad_streak.is_multiple_of(RESET_AFTER_FRAMES) {
                    self.resets += 1;
                    return WarmStart::LastGood(t_ns, t);
                }
                WarmStart::Previous
            }
            _ => WarmStart::Previous,
        }
    }

    /// world ← camera when the last trusted pose was captured, when it was given.
    pub fn last_good_camera(&self) -> Option<Isometry3<Real>> {
        self.last_good_cam
    }

    /// Warm-start resets so far.
    pub fn resets(&self) -> u64 {
        self.resets
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resets_to_the_last_good_pose_after_a_bad_streak_and_only_then() {
        let good = Isometry3::translation(0.01, 0.0, 0.0);
        let lost = Isometry3::translation(0.3, 0.0, 0.0);
        let at = |t_ns: u64, fitness_visible: f64, t: &Isometry3<Real>| TrackSample {
            transform: *t,
            fitness: 0.1, // the raw Eq. (2): not what this gate reads
            fitness_visible,
            ..TrackSample::identity(t_ns, t_ns)
        };
        let mut off = Recovery::new(0.4, FitnessGate::Visible, false);
        off.observe(&at(1, 0.9, &good));
        for k in 0..2 * RESET_AFTER_FRAMES {
            off.observe(&at(2 + u64::from(k), 0.1, &lost));
            assert_eq!(off.warm_start(), WarmStart::Previous, "disabled: never resets");
        }
        let mut r = Recovery::new(0.4, FitnessGate::Visible, true);
        assert_eq!(r.warm_start(), WarmStart::Previous, "nothing trusted yet");
        r.observe(&at(10, 0.95, &good));
        assert_eq!(r.warm_start(), WarmStart::Previous);
        for k in 0..RESET_AFTER_FRAMES {
            r.observe(&at(20 + u64::from(k), 0.1, &lost));
        }
        assert_eq!(r.warm_start(), WarmStart::LastGood(10, good));
        r.observe(&at(30, 0.1, &lost));
        assert_eq!(r.warm_start(), WarmStart::Previous, "ICP gets frames to converge");
        r.observe(&at(40, f64::NAN, &lost));
        r.observe(&TrackSample { finite: false, ..at(41, 0.9, &lost) });
        assert_eq!(r.warm_start(), WarmStart::LastGood(10, good), "NaN or non-finite is a bad frame");
        assert_eq!(r.resets(), 2);
        r.observe(&at(50, 0.9, &good));
        assert_eq!(r.warm_start(), WarmStart::Previous, "healthy again");
        assert_eq!(r.last_good_camera(), None, "observed without a camera pose");
    }

    #[test]
    fn the_trusted_pose_keeps_its_camera_pose_and_a_bad_frame_does_not_replace_it() {
        let cam = Isometry3::translation(0.0, 0.0, 0.2);
        let s = |fitness_visible: f64| TrackSample { fitness_visible, ..TrackSample::identity(1, 1) };
        let mut r = Recovery::new(0.4, FitnessGate::Visible, true);
        r.observe_with_camera(&s(0.9), Some(&cam));
        assert_eq!(r.last_good_camera(), Some(cam));
        r.observe_with_camera(&s(0.1), Some(&Isometry3::identity()));
        assert_eq!(r.last_good_camera(), Some(cam), "a bad frame's camera is not the trusted one's");
    }
}
