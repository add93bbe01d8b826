//! Per-joint velocity, acceleration and jerk limits for the HSR's whole body, and their config section.
//!
//! Defaults are deliberately below the robot's own limits: this robot touches a person.

use serde::Deserialize;

/// Joints in the order of every `[f64; 8]` state vector: the base's virtual joints, then the arm.
pub const JOINT_NAMES: [&str; 8] =
    ["odom_x", "odom_y", "odom_t", "arm_lift", "arm_flex", "arm_roll", "wrist_flex", "wrist_roll"];

/// The HSR-B's velocity limits (URDF and MoveIt, facts §2.3): a configured limit may not exceed them.
pub const HARDWARE_VELOCITY: [f64; 8] = [0.2, 0.2, 1.0, 0.2, 1.2, 2.0, 1.5, 1.5];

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
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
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

impl MotionSection {
    /// Validates the section: every value finite and positive, velocities within the hardware's.
    pub fn to_limits(&self) -> Result<JointLimits, rt_core::Error> {
        for i in 0..8 {
            let v = self.velocity[i];
            if !(v.is_finite() && v > 0.0 && v <= HARDWARE_VELOCITY[i]) {
                return Err(rt_core::Error::InvalidConfig {
                    key: VELOCITY_KEYS[i],
                    value: v,
                    allowed: VELOCITY_ALLOWED[i],
                });
            }
        }
        positive(&self.acceleration, &ACCELERATION_KEYS)?;
        positive(&self.jerk, &JERK_KEYS)?;
        Ok(JointLimits { velocity: self.velocity, acceleration: self.acceleration, jerk: self.jerk })
    }
}

fn positive(values: &[f64; 8], keys: &[&'static str; 8]) -> Result<(), rt_core::Error> {
    for (&value, &key) in values.iter().zip(keys) {
        if !(value.is_finite() && value > 0.0) {
            return Err(rt_core::Error::InvalidConfig { key, value, allowed: "finite and > 0" });
        }
    }
    Ok(())
}
