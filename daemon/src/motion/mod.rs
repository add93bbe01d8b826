//! Jerk-limited motion: the official ruckig C++ library behind an allocation-free C ABI shim.
//!
//! `limits` holds the per-joint limits and their `[motion]` config section; `jerk_limiter` streams
//! setpoints (and the jerk-limited stop) through `ffi`, the raw declarations of `cpp/ruckig_shim.h`;
//! `fallback_stop` is the closed-form jerk-limited stop used when ruckig's own stop fails.

pub mod fallback_stop;
mod ffi;
pub mod jerk_limiter;
pub mod limits;

#[cfg(test)]
mod tests;

pub use jerk_limiter::{JerkLimiter, MotionError, MotionState, StepReport, StepStatus};
pub use limits::{HARDWARE_VELOCITY, JOINT_NAMES, JointLimits, MotionSection};
