//! Tests of the Ball-Pivoting mesher on analytic surfaces and on bad input.
//!
//! Surfaces are sampled on jittered grids whose boundary samples lie exactly on the region
//! boundary, so the mesh area can be compared with the analytic area of the region.

use super::*;
use std::collections::HashMap;
use std::f64::consts::PI;

/// splitmix64 → uniform in [-1, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> Real {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        2.0 * ((z >> 11) as Real / (1u64 << 53) as Real) - 1.0
    }
}

pub(super) struct Sample {
    pub pts: Vec<Point>,
    pub nrm: Vec<Vector>,
    pub area: Real,
}

/// Grid over `[0, w] × [0, h]` in parameter space with spacing ≈ `step`; boundary samples stay on
/// the boundary, interior ones move by up to `jitter × step` per axis. `map` lifts (u, v) to a
/// point and its unit normal.
fn grid(
    w: Real,
    h: Real,
    step: Real,
    jitter: Real,
    seed: u64,
    map: impl Fn(Real, Real) -> (Point, Vector),
) -> (Vec<Point>, Vec<Vector>) {
    let (nu, nv) = ((w / step).round() as usize, (h / step).round() as usize);
    let (du, dv) = (w / nu as Real, h / nv as Real);
    let mut rng = Rng(seed);
    let (mut pts, mut nrm) = (Vec::new(), Vec::new());
    for j in 0..=nv {
        for i in 0..=nu {
            let (mut u, mut v) = (i as Real * du, j as Real * dv);
            if i > 0 && i < nu {
                u += jitter * du * rng.next();
            }
            if j > 0 && j < nv {
                v += jitter * dv * rng.next();
            }
            let (p, n) = map(u, v);
            pts.push(p);
            nrm.push(n);
        }
    }
    (pts, nrm)
}

/// A 10 cm × 8 cm plane at 0.5 m, slightly tilted, facing the camera.
pub(super) fn plane(step: Real, seed: u64) -> Sample {
    let n = Vector::new(0.1, -0.2, -1.0).normalize();
    let e1 = Vector::new(1.0, 0.0, 0.0).cross(&n).normalize();
    let e2 = n.cross(&e1);
    let o = Point::new(-0.05, -0.04, 0.5);
    let (pts, nrm) = grid(0.1, 0.08, step, 0.3, seed, |u, v| (o + u * e1 + v * e2, n));
    Sample { pts, nrm, area: 0.1 * 0.08 }
}

/// A patch of a cylinder of radius 8 cm (axis along y, 0.6 m away), 120° wide, 8 cm tall.
pub(super) fn cylinder(step: Real, seed: u64) -> Sample {
    let (r, half) = (0.08, PI / 3.0);
    let (pts, nrm) = grid(2.0 * half * r, 0.08, step, 0.3, seed, |s, y| {
        let phi = s / r - half;
        let n = Vector::new(phi.sin(), 0.0, -phi.cos());
        (Point::new(0.0, y - 0.04, 0.6) + r * n, n)
    });
    Sample { pts, nrm, area: 2.0 * half * r * 0.08 }
}

/// A spherical cap of radius 10 cm facing the camera, polar angle ≤ 60°, sampled on rings whose
/// outermost ring lies on the cap border.
pub(super) fn sphere_cap(step: Real, seed: u64) -> Sample {
    let (r, tmax) = (0.1, PI / 3.0);
    let c = Point::new(0.0, 0.0, 0.6);
    let rings = (r * tmax / step).round() as usize;
    let mut rng = Rng(seed);
    let (mut pts, mut nrm) = (Vec::new(), Vec::new());
    let mut push = |t: Real, a: Real| {
        let n = Vector::new(t.sin() * a.cos(), t.sin() * a.sin(), -t.cos());
        pts.push(c + r * n);
        nrm.push(n);
    };
    push(0.0, 0.0);
    for j in 1..=rings {
        let t0 = j as Real * tmax / rings as Real;
        let count = (2.0 * PI * r * t0.sin() / step).round().max(3.0) as usize;
        let phase = rng.next() * PI;
        for i in 0..count {
            let (mut t, mut a) = (t0, phase + 2.0 * PI * i as Real / count as Real);
            if j < rings {
                t += 0.3 * step / r * rng.next();
                a += 0.3 * 2.0 * PI / count as Real * rng.next();
            }
            push(t, a);
        }
    }
    Sample { pts, nrm, area: 2.0 * PI * r * r * (1.0 - tmax.cos()) }
}

pub(super) fn run(s: &Sample, step: Real) -> (TriMesh, BpaReport) {
    let mut bp = BallPivoting::new(&BpaConfig::for_voxel(step), s.pts.len()).unwrap();
    let mut out = TriMesh::with_capacity(4 * s.pts.len());
    let valid = vec![true; s.pts.len()];
    let rep = bp.step(&s.pts, &s.nrm, &valid, &mut out).unwrap();
    (out, rep)
}

/// The acceptance checks of a mesh over an analytic sample.
fn check_surface(name: &str, s: &Sample, step: Real) {
    let (out, rep) = run(s, step);
    assert!(!rep.truncated, "{name}: {rep:?}");
    assert_eq!(rep.triangles, out.len());
    let used = rep.vertices_used as Real / s.pts.len() as Real;
    assert!(used >= 0.95, "{name}: only {:.1} % of points used ({rep:?})", 100.0 * used);
    let mut edges: HashMap<(u32, u32), usize> = HashMap::new();
    for t in out.triangles() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *edges.entry((a.min(b), a.max(b))).or_default() += 1;
        }
        let n = crate::mesh::triangle_normal(&s.pts, t);
        for &v in t {
            assert!(n.dot(&s.nrm[v as usize]) > 0.0, "{name}: triangle {t:?} faces away from vertex {v}");
        }
    }
    let worst = edges.values().max().copied().unwrap_or(0);
    assert!(worst <= 2, "{name}: an edge is shared by {worst} triangles");
    let area = out.area(&s.pts);
    let rel = (area - s.area).abs() / s.area;
    eprintln!(
        "{name}: {} points, {:.1} % used, {} triangles, area error {:.3} %",
        s.pts.len(),
        100.0 * used,
        out.len(),
        100.0 * rel
    );
    assert!(rel < 0.02, "{name}: area {area:.6} vs analytic {:.6} ({:.2} %)", s.area, 100.0 * rel);
}

#[test]
fn plane_is_meshed_completely() {
    check_surface("plane", &plane(0.005, 1), 0.005);
}

#[test]
fn cylinder_patch_is_meshed_completely() {
    check_surface("cylinder", &cylinder(0.005, 2), 0.005);
}

#[test]
fn sphere_cap_is_meshed_completely() {
    check_surface("sphere cap", &sphere_cap(0.005, 3), 0.005);
}

#[test]
fn coarser_spacing_and_other_seeds_also_pass() {
    for seed in 10..13 {
        check_surface("plane 8 mm", &plane(0.008, seed), 0.008);
        check_surface("cylinder 8 mm", &cylinder(0.008, seed), 0.008);
        check_surface("cap 8 mm", &sphere_cap(0.008, seed), 0.008);
    }
}

#[test]
fn runs_are_deterministic_and_reusable() {
    let s = cylinder(0.005, 8);
    let mut bp = BallPivoting::new(&BpaConfig::for_voxel(0.005), s.pts.len()).unwrap();
    let valid = vec![true; s.pts.len()];
    let (mut a, mut b) = (TriMesh::with_capacity(4000), TriMesh::with_capacity(4000));
    let ra = bp.step(&s.pts, &s.nrm, &valid, &mut a).unwrap();
    let other = plane(0.005, 9);
    bp.step(&other.pts, &other.nrm, &vec![true; other.pts.len()], &mut b).unwrap();
    let rb = bp.step(&s.pts, &s.nrm, &valid, &mut b).unwrap();
    assert_eq!(ra, rb);
    assert_eq!(a.triangles(), b.triangles());
    let total: usize = ra.per_radius_triangles.iter().sum();
    assert_eq!(total, ra.triangles);
}
