//! Per-joint velocity, acceleration and jerk limits for the HSR's whole body, and their config section.
//!
//! Defaults are deliberately below the robot's own limits: this robot touches a person.

use serde::Deserialize;

/// Joints in the order of every `[f64; 8]` state vector: the base's virtual joints, then the arm.
pub const JOINT_NAMES: [&str; 8] =
    ["odom_x", "odom_y", "odom_t", "arm_lift", "arm_flex", "arm_roll", "wrist_flex", "wrist_roll"];

/// The HSR-B's velocity limits (URDF and MoveIt, facts §2.3): a configured limit may not exceed them.
pub const HARDWARE_VELOCITY: [f64; 8] = [0.2, 0.2, 1.0, 0.2, 1.2, 2.0, 1.5, 1.5];

/// Ceiling of a configured acceleration per joint (m/s², rad/s²). The base's odom_x/odom_y are
/// MoveIt's 0.05 m/s² for the HSR-B (hsrb_moveit_config joint_limits.yaml, the only acceleration
/// limits the HSR publishes). For the other joints the HSR publishes none; assumed: twice the
/// hardware velocity per second, i.e. the hardware's top speed reached in no less than 0.5 s.
pub const ACCELERATION_CEILING: [f64; 8] = [0.05, 0.05, 2.0, 0.4, 2.4, 4.0, 3.0, 3.0];

/// Ceiling of a configured jerk per joint (m/s³, rad/s³), assumed: the acceleration ceiling
/// built up in no less than one 100 Hz control cycle (100 × [`ACCELERATION_CEILING`]). Beyond
/// it the stream is a step in acceleration to the robot, and 1e308 overflows ruckig's sums.
pub const JERK_CEILING: [f64; 8] = [5.0, 5.0, 200.0, 40.0, 240.0, 400.0, 300.0, 300.0];

/// Shortest time (s) a joint's configured acceleration may take to build up (jerk ≥ a / this):
/// a stop takes about v/a + a/j, so a tiny jerk (1e-300) would make every stop endless.
pub const JERK_RAMP_MAX_S: f64 = 1.0;

/// Symmetric kinematic limits per joint (m or rad, per s, s², s³), in `JOINT_NAMES` order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Maximum |velocity|, m/s or rad/s.
    pub velocity: [f64; 8],
    /// Maximum |acceleration|, m/s² or rad/s².
    pub acceleration: [f64; 8],
    /// Maximum |jerk|, m/s³ or rad/s³.
    pub jerk: [f64; 8],
}

/// Default velocities: half the hardware limit for the base and the lift (0.1 m/s, 0.3 rad/s for
/// odom_t), a quarter to a third of it for the rotary arm joints. Stroking a back needs a slow hand,
/// and a low velocity is what keeps a jerk-limited stop short (stop time ≈ v/a + a/j).
const DEFAULT_VELOCITY: [f64; 8] = [0.1, 0.1, 0.3, 0.1, 0.3, 0.5, 0.5, 0.5];

/// Default accelerations: the base at MoveIt's own 0.05 m/s² (the only acceleration limits the HSR
/// publishes), odom_t 0.2 rad/s², the lift 0.1 m/s², the rotary arm joints 0.4–0.6 rad/s². With the
/// default velocities every arm joint stops within about 1 s (arm_flex: 0.75 s + 0.25 s).
const DEFAULT_ACCELERATION: [f64; 8] = [0.05, 0.05, 0.2, 0.1, 0.4, 0.5, 0.6, 0.6];

/// Default jerks: four times the acceleration, so full acceleration builds up over 0.25 s: smooth
/// enough not to jolt a person, quick enough not to lengthen a stop much. The HSR publishes none.
const DEFAULT_JERK: [f64; 8] = [0.2, 0.2, 0.8, 0.4, 1.6, 2.0, 2.4, 2.4];

impl Default for JointLimits {
    fn default() -> Self {
        Self { velocity: DEFAULT_VELOCITY, acceleration: DEFAULT_ACCELERATION, jerk: DEFAULT_JERK }
    }
}

/// The `[motion]` config section: one number per joint in `JOINT_NAMES` order for each limit.
/// A missing key keeps its default; an unknown key is an error.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotionSection {
    /// `motion.velocity`: maximum |velocity| per joint (m/s, rad/s), at most the hardware limit.
    pub velocity: [f64; 8],
    /// `motion.acceleration`: maximum |acceleration| per joint (m/s², rad/s²).
    pub acceleration: [f64; 8],
    /// `motion.jerk`: maximum |jerk| per joint (m/s³, rad/s³).
    pub jerk: [f64; 8],
}

impl Default for MotionSection {
    fn default() -> Self {
        let l = JointLimits::default();
        Self { velocity: l.velocity, acceleration: l.acceleration, jerk: l.jerk }
    }
}

/// `key` for element `i` of a limit array, e.g. "motion.jerk[4] (arm_flex)": errors name the joint.
macro_rules! keys {
    ($base:literal) => {
        [
            concat!($base, "[0] (odom_x)"),
            concat!($base, "[1] (odom_y)"),
            concat!($base, "[2] (odom_t)"),
            concat!($base, "[3] (arm_lift)"),
            concat!($base, "[4] (arm_flex)"),
            concat!($base, "[5] (arm_roll)"),
            concat!($base, "[6] (wrist_flex)"),
            concat!($base, "[7] (wrist_roll)"),
        ]
    };
}

const VELOCITY_KEYS: [&str; 8] = keys!("motion.velocity");
const ACCELERATION_KEYS: [&str; 8] = keys!("motion.acceleration");
const JERK_KEYS: [&str; 8] = keys!("motion.jerk");

/// Allowed range of each velocity, in words (matches `HARDWARE_VELOCITY`).
const VELOCITY_ALLOWED: [&str; 8] = [
    "finite, > 0 and <= 0.2 m/s (hardware limit)",
    "finite, > 0 and <= 0.2 m/s (hardware limit)",
    "finite, > 0 and <= 1.0 rad/s (hardware limit)",
    "finite, > 0 and <= 0.2 m/s (hardware limit)",
    "finite, > 0 and <= 1.2 rad/s (hardware limit)",
    "finite, > 0 and <= 2.0 rad/s (hardware limit)",
    "finite, > 0 and <= 1.5 rad/s (hardware limit)",
    "finite, > 0 and <= 1.5 rad/s (hardware limit)",
];

/// Allowed range of each acceleration, in words (matches `ACCELERATION_CEILING`).
const ACCELERATION_ALLOWED: [&str; 8] = [
    "finite, > 0 and <= 0.05 m/s^2 (the HSR-B's MoveIt limit)",
    "finite, > 0 and <= 0.05 m/s^2 (the HSR-B's MoveIt limit)",
    "finite, > 0 and <= 2 rad/s^2 (top speed in no less than 0.5 s)",
    "finite, > 0 and <= 0.4 m/s^2 (top speed in no less than 0.5 s)",
    "finite, > 0 and <= 2.4 rad/s^2 (top speed in no less than 0.5 s)",
    "finite, > 0 and <= 4 rad/s^2 (top speed in no less than 0.5 s)",
    "finite, > 0 and <= 3 rad/s^2 (top speed in no less than 0.5 s)",
    "finite, > 0 and <= 3 rad/s^2 (top speed in no less than 0.5 s)",
];

/// Allowed range of each jerk, in words (matches `JERK_CEILING` and `JERK_RAMP_MAX_S`).
const JERK_ALLOWED: [&str; 8] = [
    "motion.acceleration[0] x 1/s (full acceleration within 1 s) ..= 5 m/s^3",
    "motion.acceleration[1] x 1/s (full acceleration within 1 s) ..= 5 m/s^3",
    "motion.acceleration[2] x 1/s (full acceleration within 1 s) ..= 200 rad/s^3",
    "motion.acceleration[3] x 1/s (full acceleration within 1 s) ..= 40 m/s^3",
    "motion.acceleration[4] x 1/s (full acceleration within 1 s) ..= 240 rad/s^3",
    "motion.acceleration[5] x 1/s (full acceleration within 1 s) ..= 400 rad/s^3",
    "motion.acceleration[6] x 1/s (full acceleration within 1 s) ..= 300 rad/s^3",
    "motion.acceleration[7] x 1/s (full acceleration within 1 s) ..= 300 rad/s^3",
];

impl MotionSection {
    /// Validates the section: every value finite and positive, velocities within the hardware's,
    /// accelerations and jerks within their ceilings.
    pub fn to_limits(&self) -> Result<JointLimits, rt_core::Error> {
        let check = |key, value: f64, lo: f64, hi: f64, allowed| {
            if value.is_finite() && value > 0.0 && value >= lo && value <= hi {
                Ok(())
            } else {
                Err(rt_core::Error::InvalidConfig { key, value, allowed })
            }
        };
        for i in 0..8 {
            check(VELOCITY_KEYS[i], self.velocity[i], 0.0, HARDWARE_VELOCITY[i], VELOCITY_ALLOWED[i])?;
        }
        for i in 0..8 {
            let a = self.acceleration[i];
            check(ACCELERATION_KEYS[i], a, 0.0, ACCELERATION_CEILING[i], ACCELERATION_ALLOWED[i])?;
        }
        for i in 0..8 {
            let lo = self.acceleration[i] / JERK_RAMP_MAX_S;
            check(JERK_KEYS[i], self.jerk[i], lo, JERK_CEILING[i], JERK_ALLOWED[i])?;
        }
        Ok(JointLimits { velocity: self.velocity, acceleration: self.acceleration, jerk: self.jerk })
    }
}
