//! Scripted motion of the waist, breathing and sudden moves, all as pure functions of time.
//!
//! Angles in configuration are degrees (the paper's unit); every function returns radians.
//! Pitch > 0 bows forward (the shoulders move away from the camera); yaw > 0 turns right-handed
//! about the body's +y axis (down), i.e. the right shoulder comes toward the camera.

/// Table I of the paper: pitch speeds (deg/s) at its lower, middle and higher levels.
pub const TABLE1_PITCH_DEG_S: [f64; 3] = [0.50, 0.65, 0.94];
/// Table I of the paper: yaw speeds (deg/s) at its lower, middle and higher levels.
pub const TABLE1_YAW_DEG_S: [f64; 3] = [0.55, 0.74, 1.06];
/// Pitch speed of the quantitative evaluation (Table II, conditions C2 and C5), deg/s.
pub const EVAL_PITCH_DEG_S: f64 = 0.45;
/// Yaw speed of the quantitative evaluation (Table II, conditions C3 and C6), deg/s.
pub const EVAL_YAW_DEG_S: f64 = 0.50;

/// One joint angle as a function of time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MotionProfile {
    /// Held at zero.
    Still,
    /// Turns steadily from zero, as the paper's android did.
    Constant {
        /// Angular speed (deg/s).
        speed_deg_s: f64,
    },
    /// Back and forth between ±amplitude at a constant speed, starting at 0 moving +.
    Triangle {
        /// Turning point (deg).
        amplitude_deg: f64,
        /// Angular speed (deg/s).
        speed_deg_s: f64,
    },
    /// Smooth back and forth: amplitude · sin(2π t / period).
    Sine {
        /// Peak angle (deg).
        amplitude_deg: f64,
        /// Period (s).
        period_s: f64,
    },
}

impl MotionProfile {
    /// The angle (rad) at time t (s).
    pub fn angle_rad(&self, t: f64) -> f64 {
        let deg = match *self {
            MotionProfile::Still => 0.0,
            MotionProfile::Constant { speed_deg_s } => speed_deg_s * t,
            MotionProfile::Triangle { amplitude_deg: a, speed_deg_s: s } => {
                if a <= 0.0 || s == 0.0 {
                    return 0.0;
                }
                let x = (s.abs() * t).rem_euclid(4.0 * a);
                let y = if x < a {
                    x
                } else if x < 3.0 * a {
                    2.0 * a - x
                } else {
                    x - 4.0 * a
                };
                y * s.signum()
            }
            MotionProfile::Sine { amplitude_deg, period_s } => {
                if period_s <= 0.0 {
                    return 0.0;
                }
                amplitude_deg * (std::f64::consts::TAU * t / period_s).sin()
            }
        };
        deg.to_radians()
    }

    /// The angular rate (rad/s) at time t, for tests and for the ground truth's velocity.
    pub fn rate_rad_s(&self, t: f64) -> f64 {
        match *self {
            MotionProfile::Still => 0.0,
            MotionProfile::Constant { speed_deg_s } => speed_deg_s.to_radians(),
            MotionProfile::Triangle { amplitude_deg: a, speed_deg_s: s } => {
                if a <= 0.0 {
                    return 0.0;
                }
                let x = (s.abs() * t).rem_euclid(4.0 * a);
                let dir = if (a..3.0 * a).contains(&x) { -1.0 } else { 1.0 };
                (dir * s).to_radians()
            }
            MotionProfile::Sine { amplitude_deg, period_s } => {
                if period_s <= 0.0 {
                    return 0.0;
                }
                let w = std::f64::consts::TAU / period_s;
                (amplitude_deg * w * (w * t).cos()).to_radians()
            }
        }
    }
}

/// Table I's speed levels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpeedLevel {
    /// "lower" column.
    Lower = 0,
    /// "middle" column.
    Middle = 1,
    /// "higher" column.
    Higher = 2,
}

/// Which of the waist's axes a Table I pattern moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axes {
    /// Bowing only.
    Pitch,
    /// Twisting only.
    Yaw,
    /// Both at once.
    Both,
}

/// The waist's two scripted angles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WaistMotion {
    /// Bow about the body's x axis through the waist joint.
    pub pitch: MotionProfile,
    /// Total twist commanded at the waist (see `WaistJoint::twist_gain` for how it spreads).
    pub yaw: MotionProfile,
}

impl Default for WaistMotion {
    fn default() -> Self {
        Self::still()
    }
}

impl WaistMotion {
    /// No waist motion (condition C1/C4).
    pub fn still() -> Self {
        Self { pitch: MotionProfile::Still, yaw: MotionProfile::Still }
    }

    /// One of Table I's nine patterns: constant speed(s) on the chosen axes.
    pub fn table1(axes: Axes, level: SpeedLevel) -> Self {
        let i = level as usize;
        let pitch = MotionProfile::Constant { speed_deg_s: TABLE1_PITCH_DEG_S[i] };
        let yaw = MotionProfile::Constant { speed_deg_s: TABLE1_YAW_DEG_S[i] };
        match axes {
            Axes::Pitch => Self { pitch, yaw: MotionProfile::Still },
            Axes::Yaw => Self { pitch: MotionProfile::Still, yaw },
            Axes::Both => Self { pitch, yaw },
        }
    }

    /// The quantitative evaluation's motion on one axis (C2/C5: Pitch, C3/C6: Yaw); `Both` moves both.
    pub fn evaluation(axes: Axes) -> Self {
        let pitch = MotionProfile::Constant { speed_deg_s: EVAL_PITCH_DEG_S };
        let yaw = MotionProfile::Constant { speed_deg_s: EVAL_YAW_DEG_S };
        match axes {
            Axes::Pitch => Self { pitch, yaw: MotionProfile::Still },
            Axes::Yaw => Self { pitch: MotionProfile::Still, yaw },
            Axes::Both => Self { pitch, yaw },
        }
    }
}

/// A quick extra movement of the waist (a lean, a scratch), a raised-cosine bump over its duration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SuddenMove {
    /// When it starts (s).
    pub start_s: f64,
    /// Out and back again (s); the peak is at the middle.
    pub duration_s: f64,
    /// Extra pitch at the peak (deg).
    pub pitch_deg: f64,
    /// Extra waist yaw at the peak (deg), spread over the back like the scripted yaw.
    pub yaw_deg: f64,
}

impl SuddenMove {
    /// A quick lean: `pitch_deg` extra bow reached in 0.3 s, back after another 0.3 s.
    pub fn lean(start_s: f64, pitch_deg: f64) -> Self {
        Self { start_s, duration_s: 0.6, pitch_deg, yaw_deg: 0.0 }
    }

    /// A "scratch": a yaw jerk of `yaw_deg` out and back in 0.4 s.
    pub fn scratch(start_s: f64, yaw_deg: f64) -> Self {
        Self { start_s, duration_s: 0.4, pitch_deg: 0.0, yaw_deg }
    }

    /// Extra (pitch, yaw) in rad at time t: zero outside [start, start + duration].
    pub fn offset_rad(&self, t: f64) -> (f64, f64) {
        let tau = (t - self.start_s) / self.duration_s;
        if !(self.duration_s > 0.0 && (0.0..=1.0).contains(&tau)) {
            return (0.0, 0.0);
        }
        let b = 0.5 * (1.0 - (std::f64::consts::TAU * tau).cos());
        (b * self.pitch_deg.to_radians(), b * self.yaw_deg.to_radians())
    }
}

/// Breathing as a uniform offset of the back along its normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Breathing {
    /// Peak offset (m); the surface moves ±amplitude about its rest shape. Default 0.002: the
    /// posterior chest wall moves a few mm in quiet breathing.
    pub amplitude_m: f64,
    /// Breaths per second; default 0.25 Hz = 15 breaths/min, a resting adult's rate.
    pub rate_hz: f64,
    /// Phase at t = 0 (rad).
    pub phase_rad: f64,
}

impl Default for Breathing {
    fn default() -> Self {
        Self { amplitude_m: 0.002, rate_hz: 0.25, phase_rad: 0.0 }
    }
}

impl Breathing {
    /// Offset (m, + = outward toward the camera) at time t.
    pub fn offset_m(&self, t: f64) -> f64 {
        self.amplitude_m * (std::f64::consts::TAU * self.rate_hz * t + self.phase_rad).sin()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table1_and_evaluation_presets_have_the_papers_speeds() {
        let m = WaistMotion::table1(Axes::Both, SpeedLevel::Higher);
        assert!((m.pitch.rate_rad_s(3.0).to_degrees() - 0.94).abs() < 1e-12);
        assert!((m.yaw.rate_rad_s(3.0).to_degrees() - 1.06).abs() < 1e-12);
        assert!((m.yaw.angle_rad(10.0).to_degrees() - 10.6).abs() < 1e-9);
        for (lvl, p, y) in [(SpeedLevel::Lower, 0.50, 0.55), (SpeedLevel::Middle, 0.65, 0.74)] {
            let m = WaistMotion::table1(Axes::Pitch, lvl);
            assert!((m.pitch.angle_rad(20.0).to_degrees() - 20.0 * p).abs() < 1e-9);
            assert_eq!(m.yaw, MotionProfile::Still);
            let m = WaistMotion::table1(Axes::Yaw, lvl);
            assert!((m.yaw.angle_rad(20.0).to_degrees() - 20.0 * y).abs() < 1e-9);
            assert_eq!(m.pitch.angle_rad(20.0), 0.0);
        }
        let e = WaistMotion::evaluation(Axes::Pitch);
        assert!((e.pitch.angle_rad(35.0).to_degrees() - 0.45 * 35.0).abs() < 1e-9);
        let e = WaistMotion::evaluation(Axes::Yaw);
        assert!((e.yaw.angle_rad(35.0).to_degrees() - 0.50 * 35.0).abs() < 1e-9);
    }

    #[test]
    fn back_and_forth_profiles() {
        let tri = MotionProfile::Triangle { amplitude_deg: 5.0, speed_deg_s: 1.0 };
        for (t, deg) in
            [(0.0, 0.0), (2.5, 2.5), (5.0, 5.0), (7.0, 3.0), (15.0, -5.0), (19.0, -1.0), (20.0, 0.0)]
        {
            assert!((tri.angle_rad(t).to_degrees() - deg).abs() < 1e-9, "t={t}");
        }
        assert!(tri.rate_rad_s(6.0) < 0.0 && tri.rate_rad_s(16.0) > 0.0);
        let sine = MotionProfile::Sine { amplitude_deg: 3.0, period_s: 8.0 };
        assert!((sine.angle_rad(2.0).to_degrees() - 3.0).abs() < 1e-9);
        assert!(sine.angle_rad(8.0).abs() < 1e-12);
        assert!((sine.rate_rad_s(0.0).to_degrees() - 3.0 * std::f64::consts::TAU / 8.0).abs() < 1e-9);
    }

    #[test]
    fn sudden_moves_peak_mid_way_and_vanish() {
        let lean = SuddenMove::lean(5.0, 4.0);
        assert_eq!(lean.offset_rad(4.999), (0.0, 0.0));
        assert!((lean.offset_rad(5.3).0.to_degrees() - 4.0).abs() < 1e-9);
        assert!(lean.offset_rad(5.15).0.to_degrees() > 1.0);
        assert_eq!(lean.offset_rad(5.601), (0.0, 0.0));
        let s = SuddenMove::scratch(1.0, -3.0);
        assert!((s.offset_rad(1.2).1.to_degrees() + 3.0).abs() < 1e-9 && s.offset_rad(1.2).0 == 0.0);
    }

    #[test]
    fn breathing_amplitude_and_period() {
        let b = Breathing::default();
        assert!((b.offset_m(1.0) - 0.002).abs() < 1e-12 && (b.offset_m(3.0) + 0.002).abs() < 1e-12);
        for t in [0.3, 1.7, 2.9] {
            assert!((b.offset_m(t) - b.offset_m(t + 4.0)).abs() < 1e-12);
        }
    }
}
