//! Zero allocations on the control and tracker threads after warm-up, with the whole daemon
//! running against the simulator in this process (counting global allocator, per thread).

#[global_allocator]
static A: alloc_counter::Counting = alloc_counter::Counting;

#[path = "common_run.rs"]
mod common_run;

use strokerd::config::Config;
use strokerd::run::{RunOptions, run};

#[test]
fn control_and_tracker_threads_allocate_nothing_after_warm_up() {
    let dir = common_run::temp_dir("alloc");
    let cfg = Config::load(&common_run::sim_config(&dir, &[])).unwrap();
    let opts = RunOptions {
        max_seconds: Some(10.0),
        alloc_probe: Some(alloc_counter::this_thread),
        ..RunOptions::default()
    };
    let s = run(&cfg, &opts).unwrap();
    println!("summary: {}", s.json);
    let a = &s.json["allocations_after_warm_up"];
    let cycles = s.json["cycles"].as_u64().unwrap();
    let frames = s.json["frames"]["tracked"].as_u64().unwrap();
    // Enough past the warm-up (100 cycles, 30 frames) to mean something, with room for a loaded
    // machine (a debug build tracked 137 frames in the 10 s with two campaigns running beside it).
    assert!(cycles > 500 && frames > 100, "ran long enough: {cycles} cycles, {frames} frames");
    assert_eq!(a["control"].as_u64(), Some(0), "control thread, after 100 cycles, over {cycles}");
    assert_eq!(a["tracker"].as_u64(), Some(0), "tracker thread, after 30 frames, over {frames}");
}
