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

/// The target called `name` (the harness's own self-test target included).
pub fn by_name(name: &str) -> Option<Target> {
    all().into_iter().chain([SELFTEST_ABORT]).find(|t| t.name == name)
}

/// Not a parser: aborts on inputs starting with `abort`, so the tests can check that the
/// supervisor keeps an aborting input and carries on. Not in [`all`].
pub const SELFTEST_ABORT: Target = Target {
    name: "selftest_abort",
    about: "the harness's abort self-test",
    run: |b| {
        if b.starts_with(b"abort") {
            std::process::abort();
        }
        crate::outcome::ok("fine")
    },
    max_len: 64,
    structured: None,
    seeds: || vec![b"fine".to_vec(), b"abort: the second seed".to_vec()],
};
