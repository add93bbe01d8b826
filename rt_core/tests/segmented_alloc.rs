//! The segmented refinement's two-phase rule and cost: after `new()`, `step` performs zero heap
//! allocations (counted on this thread by tests/alloc_counter); and the time of one step for a
//! 6 000-point P and a 6 000-point Q (printed with --nocapture, a figure, not an assertion).

use nalgebra::{Isometry3, UnitQuaternion};
use rt_core::clock::NoClock;
use rt_core::icp::{Icp, IcpConfig, Kernel, Objective};
use rt_core::nn_index::IndexConfig;
use rt_core::segmented::{SegmentedConfig, SegmentedPose, SegmentedTracker};
use rt_core::{Point, Real, Vector};
use std::time::Instant;

#[global_allocator]
static GLOBAL: alloc_counter::Counting = alloc_counter::Counting;

/// 6 000 points of the sheet z = 1 + 0.1 x² (x ∈ [−0.2, 0.2], y ∈ [−0.3, 0.3], ~6.2 mm grid).
fn sheet() -> Vec<Point> {
    let (nx, ny) = (66, 91);
    let mut p = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let (x, y) =
                (-0.2 + 0.4 * i as Real / (nx - 1) as Real, -0.3 + 0.6 * j as Real / (ny - 1) as Real);
            p.push(Point::new(x, y, 1.0 + 0.1 * x * x));
        }
    }
    p.truncate(6_000);
    p
}

/// A frame: P twisted about the spine (0° at the top to 6° at the bottom), moved, with
/// deterministic ±1 mm depth noise.
fn frame(p: &[Point], t: &Isometry3<Real>) -> Vec<Point> {
    p.iter()
        .enumerate()
        .map(|(i, x)| {
            let th = 6f64.to_radians() * (x.y + 0.3) / 0.6;
            let c = Vector::new(0.0, 0.0, 1.0);
            let y = UnitQuaternion::from_axis_angle(&Vector::y_axis(), th) * (x.coords - c) + c;
            let noise = 1e-3 * (((i * 7919) % 201) as Real / 100.0 - 1.0);
            t * Point::from(y + Vector::new(0.0, 0.0, noise))
        })
        .collect()
}

#[test]
fn step_allocates_nothing_and_its_time_is_printed() {
    let p = sheet();
    let t = Isometry3::new(Vector::new(0.005, -0.01, 0.01), Vector::new(0.01, -0.02, 0.015));
    let q = frame(&p, &t);
    let normals: Vec<Vector> = p.iter().map(|x| Vector::new(-0.2 * x.x, 0.0, 1.0).normalize()).collect();
    let mut icp = Icp::new(&IcpConfig::default(), &p, &normals).unwrap();
    let c = Instant::now();
    let icp_rep = icp.step(&q, &Isometry3::identity(), &NoClock).unwrap();
    let icp_ms = c.elapsed().as_secs_f64() * 1e3;
    let global = icp_rep.transform;
    // For scale: one warm-started rigid ICP on the same frame.
    let c = Instant::now();
    let warm = icp.step(&q, &global, &NoClock).unwrap();
    let warm_ms = c.elapsed().as_secs_f64() * 1e3;
    println!(
        "rigid ICP for scale: cold {icp_ms:.3} ms ({} iterations), warm {warm_ms:.3} ms ({} iterations)",
        icp_rep.iterations, warm.iterations
    );
    for objective in [Objective::PointToPoint, Objective::PointToPlane] {
        let kernel = Kernel::GemanMcClure { sigma: 0.01 };
        let cfg = SegmentedConfig { objective, kernel, spine_tie: 0.1, ..SegmentedConfig::default() };
        let (o, d) = (Point::new(0.0, -0.3, 1.0), Vector::y());
        let mut seg = SegmentedTracker::new(&cfg, &p, &normals, o, d, &IndexConfig::default()).unwrap();
        let mut pose = SegmentedPose::default();
        let (rep, n) = alloc_counter::count_in(|| seg.step(&q, &global, &mut pose).unwrap());
        assert_eq!(n, 0, "{objective:?} step allocated {n} times");
        let (_, n) = alloc_counter::count_in(|| pose.transform_point(&p[0]));
        assert_eq!(n, 0);
        let reps = 50;
        let (mut total, mut worst) = (0.0, 0.0f64);
        for _ in 0..reps {
            let c = Instant::now();
            std::hint::black_box(seg.step(&q, &global, &mut pose).unwrap());
            let dt = c.elapsed().as_secs_f64() * 1e3;
            total += dt;
            worst = worst.max(dt);
        }
        println!(
            "segmented step ({objective:?}), |P| = {}, |Q| = {}, K = {}, {} iterations: mean {:.3} ms, max {:.3} ms over {reps} runs; {rep:?}",
            p.len(),
            q.len(),
            cfg.segments,
            rep.iterations,
            total / reps as Real,
            worst
        );
    }
}
