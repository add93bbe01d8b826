//! The stroke path on analytic surfaces, through the whole model pipeline (normals → BPA → graph
//! → Dijkstra → resampled, smoothed path): its length must be within 3 % of the true geodesic,
//! it must stay on the surface, and S/G on different components must be a clear error.

use rt_core::model::{ModelBuilder, ModelConfig};
use rt_core::stroke_ends::StrokeEnds;
use rt_core::{Error, Point, Real};

fn splitmix(s: &mut u64) -> Real {
    *s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *s;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as Real / (1u64 << 53) as Real
}

const R: Real = 0.15;
const ZC: Real = 1.15;

/// A vertical cylinder (axis along camera y) facing the camera, sampled every `h` with jitter.
fn cylinder(h: Real, seed: u64) -> Vec<Point> {
    let mut s = seed;
    let mut pts = Vec::new();
    let n_theta = ((0.6 * R) / h) as i32; // θ ∈ [-0.6, 0.6] rad
    let n_y = (0.2 / h) as i32;
    for i in -n_theta..=n_theta {
        for j in -n_y..=n_y {
            let theta = (i as Real + 0.3 * (splitmix(&mut s) - 0.5)) * h / R;
            let y = (j as Real + 0.3 * (splitmix(&mut s) - 0.5)) * h;
            pts.push(cyl_point(theta, y));
        }
    }
    pts
}

fn cyl_point(theta: Real, y: Real) -> Point {
    Point::new(R * theta.sin(), y, ZC - R * theta.cos())
}

fn run(points: &[Point], ends: StrokeEnds) -> Result<(Real, Vec<Point>), Error> {
    let cfg = ModelConfig { ends, max_input_points: points.len(), ..Default::default() };
    let (mut b, mut m) = ModelBuilder::new(&cfg)?;
    b.set_points(points, &mut m)?;
    b.estimate_normals(&mut m)?;
    b.mesh(&mut m)?;
    let rep = b.stroke(&mut m)?;
    Ok((rep.path.length, m.path.iter().map(|s| s.position).collect()))
}

fn check_on_cylinder(path: &[Point]) {
    for p in path {
        let r = (p.x * p.x + (p.z - ZC) * (p.z - ZC)).sqrt();
        assert!((r - R).abs() < 1.5e-3, "sample {p:?} is {:.2} mm off the surface", (r - R) * 1e3);
    }
}

#[test]
fn helical_stroke_on_a_cylinder_matches_the_geodesic_within_3_percent() {
    let pts = cylinder(0.005, 11);
    for (t0, y0, t1, y1) in [(-0.4, -0.15, 0.3, 0.15), (0.0, -0.17, 0.0, 0.17), (-0.5, 0.0, 0.5, 0.02)] {
        let (s, g) = (cyl_point(t0, y0), cyl_point(t1, y1));
        let (len, path) = run(&pts, StrokeEnds::Points { start: s, goal: g }).unwrap();
        // The ends snap to the nearest vertex: measure the geodesic between the snapped ends.
        let (a, b) = (path[0], *path.last().unwrap());
        let (ta, tb) = (a.x.atan2(ZC - a.z), b.x.atan2(ZC - b.z));
        let geodesic = ((R * (tb - ta)).powi(2) + (b.y - a.y).powi(2)).sqrt();
        let err = (len - geodesic) / geodesic;
        println!(
            "θ {t0}→{t1}, y {y0}→{y1}: path {len:.4} m, geodesic {geodesic:.4} m ({:+.2} %)",
            100.0 * err
        );
        assert!(err.abs() < 0.03, "path {len} vs geodesic {geodesic}");
        check_on_cylinder(&path);
        for w in path.windows(2).take(path.len() - 2) {
            assert!(((w[1] - w[0]).norm() - 0.005).abs() < 5e-4, "uneven step");
        }
    }
}

#[test]
fn default_ends_lie_on_the_vertical_centre_line() {
    let pts = cylinder(0.005, 3);
    let (len, path) = run(&pts, StrokeEnds::default()).unwrap();
    let (a, b) = (path[0], *path.last().unwrap());
    assert!(a.y < b.y, "S must be above G (camera y points down)");
    assert!(a.x.abs() < 0.004 && b.x.abs() < 0.004, "ends off the centre line: {a:?} {b:?}");
    // 15 % from the top and the bottom of a 0.4 m tall patch: 0.28 m apart.
    assert!((b.y - a.y - 0.28).abs() < 0.01, "{}", b.y - a.y);
    assert!((len - (b.y - a.y)).abs() / len < 0.03);
}

#[test]
fn ends_on_different_components_are_a_clear_error() {
    let mut pts = cylinder(0.005, 5);
    let far: Vec<Point> = pts.iter().map(|p| Point::new(p.x + 0.6, p.y, p.z)).collect();
    pts.extend(far);
    let ends = StrokeEnds::Points { start: cyl_point(0.0, -0.1), goal: Point::new(0.6, 0.1, ZC - R) };
    match run(&pts, ends) {
        Err(Error::Disconnected { .. }) => {}
        other => panic!("expected Disconnected, got {other:?}"),
    }
}
