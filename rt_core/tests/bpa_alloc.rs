//! Proof of the two-phase rule for Ball-Pivoting: after `BallPivoting::new` and one warm-up run,
//! `step` performs zero heap allocations — on a normal run (seeds, pivots, re-activated boundary
//! edges at the larger radii, invalid and non-finite points skipped) and on a run whose output
//! fills up. The shared counting allocator (tests/alloc_counter) counts this thread's allocations.

use rt_core::bpa::{BallPivoting, BpaConfig};
use rt_core::mesh::TriMesh;
use rt_core::{Point, Real, Vector};
#[global_allocator]
static GLOBAL: alloc_counter::Counting = alloc_counter::Counting;

/// A jittered 5 mm grid on a bumpy sheet facing the camera, with a hole (so boundary edges are
/// re-pivoted at the larger radii), some invalid flags and a few non-finite points.
fn cloud() -> (Vec<Point>, Vec<Vector>, Vec<bool>) {
    let mut s = 7u64;
    let mut rnd = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as Real / (1u64 << 53) as Real - 0.5
    };
    let (mut p, mut n, mut ok) = (Vec::new(), Vec::new(), Vec::new());
    for j in 0..40 {
        for i in 0..40 {
            let (x, y) = ((i as Real + 0.4 * rnd()) * 0.005, (j as Real + 0.4 * rnd()) * 0.005);
            if (x - 0.1).hypot(y - 0.1) < 0.012 {
                continue;
            }
            let z = 0.8 + 0.01 * (20.0 * x).sin() * (15.0 * y).cos();
            let g = Vector::new(
                0.2 * (20.0 * x).cos() * (15.0 * y).cos(),
                -0.15 * (20.0 * x).sin() * (15.0 * y).sin(),
                -1.0,
            );
            p.push(Point::new(x, y, z));
            n.push(g.normalize());
            ok.push((i * 7 + j) % 23 != 0);
        }
    }
    p[5].x = Real::NAN;
    n[9].z = Real::INFINITY;
    (p, n, ok)
}

#[test]
fn step_does_not_allocate_after_new() {
    let (p, n, ok) = cloud();
    let mut bp = BallPivoting::new(&BpaConfig::for_voxel(0.005), p.len()).unwrap();
    let mut out = TriMesh::with_capacity(3 * p.len());
    let mut small = TriMesh::with_capacity(100);
    let warm = bp.step(&p, &n, &ok, &mut out).unwrap();
    assert!(warm.triangles > p.len(), "{warm:?}");
    assert!(warm.per_radius_triangles.iter().skip(1).any(|&t| t > 0), "{warm:?}");
    let before = alloc_counter::this_thread();
    let again = bp.step(&p, &n, &ok, &mut out).unwrap();
    let full = bp.step(&p, &n, &ok, &mut small).unwrap();
    let after = alloc_counter::this_thread();
    assert_eq!(after - before, 0, "step allocated {} times", after - before);
    assert_eq!(again, warm);
    assert!(full.truncated && full.triangles == 100);
}
