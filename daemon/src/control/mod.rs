//! The control thread's logic: the stroke's phases, whole-body IK to the moving target, the
//! interlock, and the jerk-limited command stream, one fixed-rate cycle at a time.

pub mod braking;
pub mod config;
pub mod controller;
pub mod history;
pub mod limit_cap;
pub mod release;
pub mod targets;
pub mod world_sample;

pub use config::{ControlConfig, ControlSection, RobotSection};
pub use controller::{ControlError, ControlInputs, ControlOutput, Controller, WorldModel};

#[cfg(test)]
mod tests;
