//! `Tracker::step` allocates nothing after warm-up with every stage on, the visibility-aware
//! fitness included: 200 frames of a synthetic back (a curved patch 1 m in front of a
//! quarter-resolution D435), alternately whole and with a rectangle cleared as the self-filter
//! clears the arm, counted on this thread; and the same with the model-support filter on.

use nalgebra::Isometry3;
use rt_core::camera::{Distortion, Intrinsics};
use rt_core::clock::NoClock;
use rt_core::extract::{DepthFrame, TORSO_BACK};
use rt_core::support::SupportConfig;
use rt_core::synthetic_depth::raycast;
use rt_core::tracker::{Tracker, TrackerConfig};
use rt_core::{Point, Real, Vector};

#[global_allocator]
static GLOBAL: alloc_counter::Counting = alloc_counter::Counting;

fn surface(x: Real, y: Real) -> Real {
    1.0 + 0.8 * x * x - 0.15 * y
}

/// The synthetic back: intrinsics, depth (mm), labels, the depth with the arm's rectangle
/// cleared, and P (a 1 cm grid on the back) with its normals.
struct Scene {
    intr: Intrinsics,
    depth: Vec<u16>,
    labels: Vec<i8>,
    occluded: Vec<u16>,
    p: Vec<Point>,
    normals: Vec<Vector>,
}

fn scene() -> Scene {
    let intr = Intrinsics {
        width: 212,
        height: 120,
        ppx: 105.5,
        ppy: 59.5,
        fx: 106.25,
        fy: 106.25,
        model: Distortion::BrownConrady,
        coeffs: [0.0; 5],
    };
    let n = (intr.width * intr.height) as usize;
    let (mut depth, mut labels) = (vec![0u16; n], vec![-1i8; n]);
    let inside = |x: Real, y: Real| x.abs() <= 0.2 && y.abs() <= 0.25;
    raycast(&intr, surface, inside, TORSO_BACK, &mut depth, &mut labels);
    let mut occluded = depth.clone();
    for y in 20..100 {
        for x in 96..112 {
            occluded[y * intr.width as usize + x] = 0;
        }
    }
    let mut p = Vec::new();
    for j in 0..51 {
        for i in 0..41 {
            let (x, y) = (-0.2 + 0.01 * i as Real, -0.25 + 0.01 * j as Real);
            p.push(Point::new(x, y, surface(x, y)));
        }
    }
    let normals = vec![Vector::new(0.0, 0.0, -1.0); p.len()];
    Scene { intr, depth, labels, occluded, p, normals }
}

#[test]
fn tracker_step_with_visibility_allocates_nothing() {
    let Scene { intr, depth, labels, occluded, p, normals } = scene();
    let cfg = TrackerConfig::default();
    assert!(cfg.visibility.enabled, "on by default");
    let mut tracker = Tracker::new(&cfg, Some(&intr), &p, &normals).unwrap();
    let frames = [
        DepthFrame { depth: &depth, labels: Some(&labels) },
        DepthFrame { depth: &occluded, labels: Some(&labels) },
    ];
    for f in &frames {
        tracker.step(f, &NoClock).unwrap(); // warm-up
    }
    tracker.reset(Isometry3::identity());
    let mut worst: Real = 1.0;
    let ((), allocs) = alloc_counter::count_in(|| {
        for k in 0..200 {
            let rep = tracker.step(&frames[k % 2], &NoClock).unwrap();
            worst = worst.min(rep.visibility.map_or(0.0, |v| v.fitness));
        }
    });
    println!("200 frames with visibility: {allocs} allocations, worst visibility fitness {worst:.3}");
    assert!(worst > 0.95, "tracked, and the cleared rectangle is not held against it: {worst}");
    assert_eq!(allocs, 0);
}

/// As the daemon runs it: model support on, its frame (the model frame, with the arm's
/// rectangle cleared) given at start-up, then whole and occluded frames alternately; the whole
/// frames have Q points in the rectangle, which the filter drops in place.
#[test]
fn tracker_step_with_model_support_allocates_nothing() {
    let Scene { intr, depth, labels, occluded, p, normals } = scene();
    let cfg = TrackerConfig {
        support: SupportConfig { enabled: true, margin_px: 3, ..SupportConfig::default() },
        ..TrackerConfig::default()
    };
    let mut tracker = Tracker::new(&cfg, Some(&intr), &p, &normals).unwrap();
    let frames = [
        DepthFrame { depth: &depth, labels: Some(&labels) },
        DepthFrame { depth: &occluded, labels: Some(&labels) },
    ];
    tracker.set_support(&frames[1]).unwrap(); // start-up: allocates
    for f in &frames {
        tracker.step(f, &NoClock).unwrap(); // warm-up
    }
    tracker.reset(Isometry3::identity());
    let (mut dropped, mut worst) = (usize::MAX, Real::INFINITY);
    let ((), allocs) = alloc_counter::count_in(|| {
        for k in 0..200 {
            let rep = tracker.step(&frames[k % 2], &NoClock).unwrap();
            if k % 2 == 0 {
                dropped = dropped.min(rep.unsupported);
            }
            worst = worst.min(rep.icp.fitness);
        }
    });
    println!(
        "200 frames with model support: {allocs} allocations, >= {dropped} points dropped per whole frame, worst Eq. (2) fitness {worst:.3}"
    );
    assert!(dropped > 100, "the filter ran on every whole frame: {dropped}");
    assert!(worst > 0.9, "tracked: {worst}");
    assert_eq!(allocs, 0);
}

/// A saved state, restored, makes the next step repeat exactly (the timing benchmark's repeats
/// are identical work), while stepping on without it starts from the moved T and the carried
/// bend; saving and restoring allocate nothing.
#[test]
fn a_restored_state_repeats_the_step_exactly() {
    use rt_core::segmented::{Axis, SegmentedConfig};
    let Scene { intr, p, normals, .. } = scene();
    // The back 1 cm farther and 5 mm to the side: the step has something to fit.
    let shifted = |x: Real, y: Real| surface(x - 0.005, y) + 0.01;
    let inside = |x: Real, y: Real| (x - 0.005).abs() <= 0.2 && y.abs() <= 0.25;
    let n = (intr.width * intr.height) as usize;
    let (mut depth, mut shifted_labels) = (vec![0u16; n], vec![-1i8; n]);
    raycast(&intr, shifted, inside, TORSO_BACK, &mut depth, &mut shifted_labels);
    let cfg = TrackerConfig {
        segmented: SegmentedConfig { enabled: true, ..SegmentedConfig::default() },
        ..TrackerConfig::default()
    };
    let mut tracker = Tracker::new(&cfg, Some(&intr), &p, &normals).unwrap();
    let axis = Axis::new(Point::new(0.0, -0.25, 1.0), Vector::new(0.0, 1.0, 0.0)).unwrap();
    tracker.set_spine(&axis).unwrap();
    let frame = DepthFrame { depth: &depth, labels: Some(&shifted_labels) };
    let (saved, allocs) = alloc_counter::count_in(|| tracker.state());
    let first = tracker.step(&frame, &NoClock).unwrap();
    let ((), restore_allocs) = alloc_counter::count_in(|| tracker.restore(&saved));
    assert_eq!(tracker.state(), saved, "back where it was");
    let again = tracker.step(&frame, &NoClock).unwrap();
    assert_eq!(again.icp, first.icp, "the same ICP result and health");
    assert_eq!(again.segmented, first.segmented, "the same bands");
    assert!(first.icp.transform.translation.vector.norm() > 0.005, "it moved: {:?}", first.icp.transform);
    let on = tracker.step(&frame, &NoClock).unwrap();
    assert_ne!(on.icp, first.icp, "without a restore the step starts from the moved T");
    assert_eq!((allocs, restore_allocs), (0, 0));
}

/// With the bands and their outline term on (the daemon's default): the outline of every frame
/// (a wall behind the back gives it an edge against the room) costs no allocation either.
#[test]
fn tracker_step_with_bands_and_outline_allocates_nothing() {
    use rt_core::segmented::{Axis, SegmentedConfig};
    let Scene { intr, p, normals, .. } = scene();
    let n = (intr.width * intr.height) as usize;
    let (mut depth, mut labels) = (vec![2000u16; n], vec![-1i8; n]);
    let inside = |x: Real, y: Real| x.abs() <= 0.2 && y.abs() <= 0.25;
    raycast(&intr, surface, inside, TORSO_BACK, &mut depth, &mut labels);
    let cfg = TrackerConfig {
        segmented: SegmentedConfig { enabled: true, outline_weight: 10.0, ..SegmentedConfig::default() },
        ..TrackerConfig::default()
    };
    let mut tracker = Tracker::new(&cfg, Some(&intr), &p, &normals).unwrap();
    tracker.set_spine(&Axis::new(Point::new(0.0, -0.25, 1.0), Vector::new(0.0, 1.0, 0.0)).unwrap()).unwrap();
    let frame = DepthFrame { depth: &depth, labels: Some(&labels) };
    tracker.set_outline(&frame).unwrap(); // start-up: allocates
    tracker.step(&frame, &NoClock).unwrap(); // warm-up
    let mut worst: Real = 1.0;
    let ((), allocs) = alloc_counter::count_in(|| {
        for _ in 0..200 {
            let rep = tracker.step(&frame, &NoClock).unwrap();
            worst = worst.min(rep.segmented.map_or(0.0, |(_, s)| s.fitness));
        }
    });
    println!("200 frames with bands and outline: {allocs} allocations, worst band fitness {worst:.3}");
    assert!(worst > 0.9, "tracked: {worst}");
    assert_eq!(allocs, 0);
}

/// With the bands' photometric term on (point to plane, the colour image of a printed back):
/// sampling the print and adding its rows costs no allocation either.
#[test]
fn tracker_step_with_the_photometric_term_allocates_nothing() {
    use rt_core::icp::{IcpConfig, Objective};
    use rt_core::segmented::{Axis, SegmentedConfig};
    let Scene { intr, depth, labels, p, normals, .. } = scene();
    // A print of a few pixels' waves (the camera is at quarter resolution).
    let rgb: Vec<u8> = (0..depth.len())
        .flat_map(|i| {
            let (u, v) = ((i % intr.width as usize) as Real, (i / intr.width as usize) as Real);
            let g = 128.0 + 60.0 * (u / 2.3).sin() * (v / 3.1).cos();
            [g as u8; 3]
        })
        .collect();
    let cfg = TrackerConfig {
        icp: IcpConfig { objective: Objective::PointToPlane, ..IcpConfig::default() },
        segmented: SegmentedConfig { enabled: true, photo_weight: 0.02, ..SegmentedConfig::default() },
        ..TrackerConfig::default()
    };
    let mut tracker = Tracker::new(&cfg, Some(&intr), &p, &normals).unwrap();
    tracker.set_spine(&Axis::new(Point::new(0.0, -0.25, 1.0), Vector::new(0.0, 1.0, 0.0)).unwrap()).unwrap();
    let frame = DepthFrame { depth: &depth, labels: Some(&labels) };
    tracker.set_appearance(&frame, Some(&rgb)).unwrap(); // start-up: allocates
    assert!(tracker.photo_points() > 100, "{}", tracker.photo_points());
    tracker.step_coloured(&frame, Some(&rgb), &NoClock).unwrap(); // warm-up
    let mut residuals = usize::MAX;
    let ((), allocs) = alloc_counter::count_in(|| {
        for _ in 0..200 {
            let rep = tracker.step_coloured(&frame, Some(&rgb), &NoClock).unwrap();
            residuals = residuals.min(rep.segmented.map_or(0, |(_, s)| s.photo.residuals));
        }
    });
    println!("200 frames with the photometric term: {allocs} allocations, fewest residuals {residuals}");
    assert!(residuals > 100, "the term was used: {residuals}");
    assert_eq!(allocs, 0);
}

/// Degraded (issue 25): a model frame with nothing behind the back switches the outline term
/// off at start-up; the bands then step without it, allocating nothing either.
#[test]
fn tracker_step_with_the_outline_switched_off_allocates_nothing() {
    use rt_core::degraded::{Reason, Term};
    use rt_core::segmented::{Axis, SegmentedConfig};
    let Scene { intr, depth, labels, p, normals, .. } = scene();
    let cfg = TrackerConfig {
        segmented: SegmentedConfig { enabled: true, outline_weight: 10.0, ..SegmentedConfig::default() },
        ..TrackerConfig::default()
    };
    let mut tracker = Tracker::new(&cfg, Some(&intr), &p, &normals).unwrap();
    tracker.set_spine(&Axis::new(Point::new(0.0, -0.25, 1.0), Vector::new(0.0, 1.0, 0.0)).unwrap()).unwrap();
    let frame = DepthFrame { depth: &depth, labels: Some(&labels) };
    tracker.set_outline(&frame).unwrap(); // start-up: no edge, the term goes off
    let off: Vec<_> = tracker.disabled_terms().iter().map(|d| (d.term, d.reason)).collect();
    assert_eq!(off, [(Term::Outline, Reason::NoOutline)]);
    tracker.step(&frame, &NoClock).unwrap(); // warm-up
    let mut worst: Real = 1.0;
    let ((), allocs) = alloc_counter::count_in(|| {
        for _ in 0..200 {
            let rep = tracker.step(&frame, &NoClock).unwrap();
            worst = worst.min(rep.segmented.map_or(0.0, |(_, s)| s.fitness));
        }
    });
    println!("200 frames with the outline off: {allocs} allocations, worst band fitness {worst:.3}");
    assert!(worst > 0.9, "tracked: {worst}");
    assert_eq!(allocs, 0);
}
