//! Proof of the real-time rule for the control cycle's pure parts: after construction, 1000
//! cycles of interlock evaluate + trajectory update + stroke advance + sample_at (including a
//! trip and a re-arm on the way) perform zero heap allocations, counted on this thread.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rt_core::hand_pose::{ContactConfig, contact_poses};
use rt_core::interlock::{CycleInputs, Interlock, InterlockConfig, TripReason};
use rt_core::path::{PathBuilder, PathConfig};
use rt_core::progress::{StrokeConfig, StrokeProgress, sample_at};
use rt_core::track_sample::TrackSample;
use rt_core::trajectory::TrackedPath;
use rt_core::{Point, Vector};

#[global_allocator]
static GLOBAL: alloc_counter::Counting = alloc_counter::Counting;

#[test]
fn thousand_control_cycles_allocate_nothing() {
    // Setup (allocates): a 0.3 m curved stroke, its contact poses, every stage.
    let v: Vec<Point> =
        (0..80).map(|i| Point::new(0.0, 0.004 * i as f64, 1.0 + 0.0001 * (i * i) as f64)).collect();
    let n = vec![Vector::new(0.0, 0.0, -1.0); v.len()];
    let chain: Vec<u32> = (0..v.len() as u32).collect();
    let mut path = Vec::with_capacity(4096);
    PathBuilder::new(&PathConfig::default()).unwrap().build(&v, &n, &chain, &mut path).unwrap();
    let mut poses = Vec::with_capacity(path.len());
    contact_poses(&path, &ContactConfig::default(), &mut poses).unwrap();
    let mut il = Interlock::new(&InterlockConfig::default()).unwrap();
    let mut tracked = TrackedPath::new(4096);
    let mut progress = StrokeProgress::new(&StrokeConfig::default()).unwrap();
    progress.reset(path.last().unwrap().arc_length).unwrap();

    let (cycle_ns, mut now, mut seq) = (10_000_000u64, 1_000_000_000u64, 0u64);
    let (mut moved, mut trips, mut checksum) = (0, 0, 0.0);
    let mut cycle = |k: u64| {
        now += cycle_ns;
        if k.is_multiple_of(3) {
            seq += 1; // a camera frame every third cycle (33 Hz)
        }
        let angle = 0.001 * (k as f64 * 0.01).sin(); // a slow sway
        let t = Isometry3::from_parts(
            Translation3::new(0.0, 0.0005 * angle, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), angle),
        );
        let fitness = if (400..403).contains(&k) { 0.3 } else { 0.95 };
        let sample = TrackSample {
            transform: t,
            fitness,
            rmse_m: 0.006,
            ..TrackSample::identity(seq, now - 5_000_000)
        };
        let verdict = il.evaluate(&CycleInputs::healthy(now, Some(sample)));
        if verdict.tripped_now {
            assert_eq!(verdict.trip.unwrap().reason, TripReason::FitnessLow);
            trips += 1;
        }
        if verdict.may_move {
            progress.resume();
            moved += 1;
        } else {
            progress.pause();
            let _ = il.rearm(now); // refused until the healthy streak is long enough
        }
        tracked.update(&path, &poses, &sample.transform).unwrap();
        progress.advance(0.01).unwrap();
        let (pose, s) = sample_at(&tracked, progress.s_m()).unwrap();
        checksum += pose.centre.y + s.normal.z;
    };
    cycle(0); // warm-up
    let before = alloc_counter::this_thread();
    for k in 1..=1000 {
        cycle(k);
    }
    let allocations = alloc_counter::this_thread() - before;
    println!(
        "1000 cycles: {moved} moving, {trips} trip(s), checksum {checksum:.3}: {allocations} allocations"
    );
    assert_eq!(trips, 1, "the injected fitness drop must trip once");
    assert!(moved > 800, "the interlock must re-arm after the trip: moved {moved}");
    assert_eq!(allocations, 0, "heap allocations in 1000 control cycles");
}
