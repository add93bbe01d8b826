//! Every fuzz target, one module per input format, and the registry.

pub mod bag;
pub mod config;
pub mod mask;
pub mod ros1;
pub mod ros_msg;
pub mod telemetry;

use crate::engine::Target;

/// All targets, in the order the script runs them.
pub fn all() -> Vec<Target> {
    [bag::TARGETS, ros_msg::TARGETS, mask::TARGETS, telemetry::TARGETS, config::TARGETS, ros1::TARGETS]
        .concat()
}

/// The target called `name`.
pub fn by_name(name: &str) -> Option<Target> {
    all().into_iter().find(|t| t.name == name)
}
