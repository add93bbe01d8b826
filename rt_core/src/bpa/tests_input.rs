//! Tests of the Ball-Pivoting mesher on bad input and full tables: errors, skipped points,
//! truncation, and no panic on degenerate or extreme data.

use super::tests::{plane, run};
use super::*;

#[test]
fn invalid_configs_are_rejected_with_the_radii_key() {
    let mut c = BpaConfig::for_voxel(0.005);
    assert!(c.validate().is_ok());
    for bad in
        [&[][..], &[0.0], &[-0.01], &[Real::NAN], &[0.01, 0.01], &[0.02, 0.01], &[0.01, Real::INFINITY]]
    {
        c.radii = heapless::Vec::from_slice(bad).unwrap();
        match c.validate() {
            Err(Error::InvalidConfig { key, .. }) => assert_eq!(key, "model.bpa.radii"),
            other => panic!("{bad:?} gave {other:?}"),
        }
        assert!(BallPivoting::new(&c, 10).is_err());
    }
    let mut c = BpaConfig::for_voxel(0.005);
    c.max_neighbours = 2;
    assert!(matches!(c.validate(), Err(Error::InvalidConfig { key: "model.bpa.max_neighbours", .. })));
}

#[test]
fn input_sizes_and_capacity_are_checked() {
    let s = plane(0.01, 4);
    let n = s.pts.len();
    let mut bp = BallPivoting::new(&BpaConfig::for_voxel(0.01), n).unwrap();
    let mut out = TriMesh::with_capacity(4 * n);
    let valid = vec![true; n];
    let e = bp.step(&s.pts, &s.nrm[1..], &valid, &mut out).unwrap_err();
    assert!(matches!(e, Error::InputSize { what: "bpa normals", .. }));
    let e = bp.step(&s.pts, &s.nrm, &valid[1..], &mut out).unwrap_err();
    assert!(matches!(e, Error::InputSize { what: "bpa valid flags", .. }));
    let mut small = BallPivoting::new(&BpaConfig::for_voxel(0.01), n - 1).unwrap();
    let e = small.step(&s.pts, &s.nrm, &valid, &mut out).unwrap_err();
    assert!(matches!(e, Error::Capacity { .. }));
}

#[test]
fn non_finite_points_are_skipped_and_counted() {
    let mut s = plane(0.005, 5);
    s.pts[17].x = Real::NAN;
    s.pts[40].z = Real::INFINITY;
    s.nrm[99].y = Real::NAN;
    let (out, rep) = run(&s, 0.005);
    assert_eq!(rep.skipped_non_finite, 3);
    assert!(rep.triangles > s.pts.len());
    for t in out.triangles() {
        assert!(!t.iter().any(|&v| v == 17 || v == 40 || v == 99));
    }
}

#[test]
fn invalid_points_never_become_vertices() {
    let s = plane(0.005, 6);
    let n = s.pts.len();
    let valid: Vec<bool> = (0..n).map(|i| i % 7 != 3).collect();
    let mut bp = BallPivoting::new(&BpaConfig::for_voxel(0.005), n).unwrap();
    let mut out = TriMesh::with_capacity(4 * n);
    let rep = bp.step(&s.pts, &s.nrm, &valid, &mut out).unwrap();
    assert_eq!(rep.skipped_invalid, valid.iter().filter(|v| !**v).count());
    assert!(rep.triangles > 0);
    assert!(out.triangles().iter().flatten().all(|&v| valid[v as usize]));
    let none = vec![false; n];
    let rep = bp.step(&s.pts, &s.nrm, &none, &mut out).unwrap();
    assert_eq!((rep.triangles, out.len(), rep.vertices_used), (0, 0, 0));
    assert_eq!(rep.skipped_invalid, n);
}

#[test]
fn degenerate_inputs_do_not_panic() {
    let mut bp = BallPivoting::new(&BpaConfig::for_voxel(0.005), 200).unwrap();
    let mut out = TriMesh::with_capacity(400);
    let rep = bp.step(&[], &[], &[], &mut out).unwrap();
    assert_eq!(rep.triangles, 0);
    let n = Vector::new(0.0, 0.0, -1.0);
    // Duplicates, collinear points, zero and NaN normals, all mixed.
    let mut pts = vec![Point::new(0.0, 0.0, 0.5); 20];
    pts.extend((0..50).map(|i| Point::new(0.002 * i as Real, 0.0, 0.5)));
    pts.extend((0..50).map(|i| Point::new(0.001 * (i % 5) as Real, 0.001 * (i / 5) as Real, 0.5)));
    let mut nrm = vec![n; pts.len()];
    nrm[3] = Vector::zeros();
    nrm[60] = -n;
    nrm[61] = Vector::new(Real::NAN, 0.0, 0.0);
    let valid = vec![true; pts.len()];
    let rep = bp.step(&pts, &nrm, &valid, &mut out).unwrap();
    assert_eq!(rep.skipped_non_finite, 1);
    assert_eq!(rep.triangles, out.len());
}

#[test]
fn extreme_coordinates_do_not_panic() {
    let n = Vector::new(0.0, 0.0, -1.0);
    let mut bp = BallPivoting::new(&BpaConfig::for_voxel(0.005), 64).unwrap();
    let mut out = TriMesh::with_capacity(200);
    for scale in [1e200, 1e-200, 1e12] {
        let mut s = plane(0.005, 11);
        s.pts.truncate(60);
        s.nrm.truncate(60);
        s.pts[0] = Point::new(scale, -scale, scale);
        s.pts[1] = Point::new(-scale, scale, 0.5);
        s.pts[2] *= scale;
        s.nrm[3] = n * scale;
        let rep = bp.step(&s.pts, &s.nrm, &[true; 60], &mut out).unwrap();
        assert_eq!(rep.triangles, out.len());
    }
}

#[test]
fn neighbour_overflow_is_counted_and_reported() {
    let s = plane(0.005, 12);
    let mut cfg = BpaConfig::for_voxel(0.005);
    cfg.max_neighbours = 6;
    let mut bp = BallPivoting::new(&cfg, s.pts.len()).unwrap();
    let mut out = TriMesh::with_capacity(4 * s.pts.len());
    let rep = bp.step(&s.pts, &s.nrm, &vec![true; s.pts.len()], &mut out).unwrap();
    assert!(rep.neighbour_overflows > 0 && rep.truncated, "{rep:?}");
}

#[test]
fn small_output_is_reported_as_truncated() {
    let s = plane(0.005, 7);
    let mut bp = BallPivoting::new(&BpaConfig::for_voxel(0.005), s.pts.len()).unwrap();
    let mut out = TriMesh::with_capacity(50);
    let valid = vec![true; s.pts.len()];
    let rep = bp.step(&s.pts, &s.nrm, &valid, &mut out).unwrap();
    assert!(rep.truncated);
    assert_eq!((rep.triangles, out.len()), (50, 50));
}
