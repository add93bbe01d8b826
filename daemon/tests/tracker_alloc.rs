//! Zero heap allocations per tracked frame after warm-up, through the whole tracker path the
//! daemon will run: depth frame + part labels → mask → deprojection → voxel → cap → ICP, plus
//! the trajectory update and stroke progress. 1000 frames of the synthetic back (four noise
//! variants, cycled) are counted on this thread by the shared counting allocator.

use rt_core::clock::NoClock;
use rt_core::cloud::PointCloud;
use rt_core::extract::{DepthFrame, Extractor};
use rt_core::model::{ModelBuilder, ModelConfig};
use rt_core::progress::{StrokeConfig, StrokeProgress};
use rt_core::tracker::{Tracker, TrackerConfig};
use rt_core::trajectory::TrackedPath;
use strokerd::synth::{SynthBack, SynthConfig};

#[global_allocator]
static GLOBAL: alloc_counter::Counting = alloc_counter::Counting;

#[test]
fn a_thousand_frames_allocate_nothing() {
    let frame = SynthBack::new(&SynthConfig { seed: 3, ..Default::default() }).render();
    let tcfg = TrackerConfig {
        extract: rt_core::extract::ExtractConfig { depth_scale: frame.depth_scale, ..Default::default() },
        ..Default::default()
    };
    // The model, as `strokerd model` builds it.
    let mut ex = Extractor::new(&frame.intrinsics, &tcfg.extract).unwrap();
    let mut raw = PointCloud::with_capacity(frame.depth.len());
    ex.step(&frame.depth_frame(), &mut raw).unwrap();
    let (mut b, mut m) = ModelBuilder::new(&ModelConfig::default()).unwrap();
    b.voxelize(raw.points(), &mut m).unwrap();
    b.estimate_normals(&mut m).unwrap();
    b.mesh(&mut m).unwrap();
    b.stroke(&mut m).unwrap();
    let mut tracker = Tracker::new(&tcfg, Some(&frame.intrinsics), m.points.points(), &m.normals).unwrap();
    // Four frames that differ by ±1 mm of depth noise (a fixed pattern per variant).
    let variants: Vec<Vec<u16>> = (0..4u32)
        .map(|k| {
            frame
                .depth
                .iter()
                .enumerate()
                .map(|(i, &d)| {
                    if d == 0 {
                        0
                    } else {
                        d.saturating_add(
                            ((i as u32).wrapping_mul(2654435761).wrapping_add(k * 97) >> 30) as u16,
                        )
                        .saturating_sub(1)
                    }
                })
                .collect()
        })
        .collect();
    let mut path = TrackedPath::new(m.path.len());
    let mut progress = StrokeProgress::new(&StrokeConfig::default()).unwrap();
    progress.reset(m.path.last().unwrap().arc_length).unwrap();
    let mut run = |n: usize| {
        let before = alloc_counter::this_thread();
        let mut worst_fitness: f64 = 1.0;
        for i in 0..n {
            let f = DepthFrame { depth: &variants[i % 4], labels: Some(&frame.labels) };
            let rep = tracker.step(&f, &NoClock).unwrap();
            worst_fitness = worst_fitness.min(rep.icp.fitness);
            path.update(&m.path, &m.poses, &rep.icp.transform).unwrap();
            let _ = progress.advance(1.0 / 30.0).unwrap();
            progress.target(&path).unwrap();
        }
        (alloc_counter::this_thread() - before, worst_fitness)
    };
    run(3); // warm-up
    let (allocs, fit) = run(1000);
    println!("1000 frames: {allocs} allocations, worst fitness {fit:.3}");
    assert!(fit > 0.9, "the tracker must actually track the frames (fitness {fit})");
    assert_eq!(allocs, 0);
}
