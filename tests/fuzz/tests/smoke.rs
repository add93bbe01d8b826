//! The CI smoke: every target for 10^4 inputs from a fixed seed (the same inputs every run),
//! no crash allowed. A failure prints the crash and where its input was saved
//! (target/fuzz-smoke-crashes/<target>/), ready to be committed as a regression input.

use std::path::PathBuf;
use strokerd_fuzz::engine::{RunConfig, run};
use strokerd_fuzz::targets;

const INPUTS: u64 = 10_000;
const SEED: u64 = 0x5EED_2024;

fn smoke(name: &str) {
    let t = targets::by_name(name).expect("target exists");
    let seeds = (t.seeds)();
    assert!(!seeds.is_empty(), "{name} has seeds");
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/fuzz-smoke-crashes");
    let r = run(&t, &seeds, &RunConfig { inputs: INPUTS, seed: SEED, crash_dir: Some(dir) });
    assert_eq!(r.inputs, INPUTS);
    let report: Vec<String> =
        r.crashes.iter().map(|c| format!("{} (input {:?})", c.message, c.saved)).collect();
    assert!(r.crashes.is_empty(), "{name}: {} crashing inputs:\n{}", r.crashing_inputs, report.join("\n"));
    assert!(
        r.outcomes >= 3,
        "{name}: only {} distinct outcomes: the mutations do not reach the parser",
        r.outcomes
    );
}

macro_rules! smoke_tests {
    ($($name:ident),* $(,)?) => {
        $( #[test] fn $name() { smoke(stringify!($name)); } )*

        #[test]
        fn every_target_has_a_smoke_test() {
            let mut listed = vec![$(stringify!($name)),*];
            let mut all: Vec<_> = targets::all().iter().map(|t| t.name).collect();
            listed.sort();
            all.sort();
            assert_eq!(listed, all);
        }
    };
}

smoke_tests!(
    bag_model,
    bag_replay,
    ros_image,
    ros_camera_info,
    ros_key_value,
    ros_float32,
    mask_stream,
    telemetry_request,
    telemetry_lines,
    config,
    xmlrpc_call,
    xmlrpc_response,
    http_message,
    tcpros_header,
    ros1_joint_state,
    ros1_wrench,
    ros1_odometry,
    ros1_trajectory,
);
