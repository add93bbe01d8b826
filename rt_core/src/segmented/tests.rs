use super::*;
use crate::clock::NoClock;
use crate::icp::{Icp, IcpConfig};
use crate::interlock::rotation_angle;
use nalgebra::{Translation3, UnitQuaternion};

/// A curved back-like sheet z = 1 + 0.1 x², x ∈ [−0.2, 0.2], y ∈ [−0.3, 0.3] (y down: the
/// upper back at y = −0.3), on a grid of `step` m.
fn sheet(step: Real) -> Vec<Point> {
    let (nx, ny) = ((0.4 / step).round() as usize, (0.6 / step).round() as usize);
    let mut p = Vec::with_capacity((nx + 1) * (ny + 1));
    for j in 0..=ny {
        for i in 0..=nx {
            let (x, y) = (-0.2 + i as Real * step, -0.3 + j as Real * step);
            p.push(Point::new(x, y, 1.0 + 0.1 * x * x));
        }
    }
    p
}

fn normals(p: &[Point]) -> Vec<Vector> {
    p.iter().map(|q| Vector::new(-0.2 * q.x, 0.0, 1.0).normalize()).collect()
}

/// Twist about the spine axis (the line x = 0, z = 1 along y) by an angle growing linearly
/// from 0 at the top (y = −0.3) to `max_deg` at the bottom (y = 0.3).
fn twist(p: &Point, max_deg: Real) -> Point {
    let th = max_deg.to_radians() * (p.y + 0.3) / 0.6;
    let r = UnitQuaternion::from_axis_angle(&Vector::y_axis(), th);
    let c = Vector::new(0.0, 0.0, 1.0);
    Point::from(r * (p.coords - c) + c)
}

fn cfg(n: usize) -> SegmentedConfig {
    SegmentedConfig { max_points: n, ..Default::default() }
}

fn tracker(cfg: &SegmentedConfig, p: &[Point]) -> SegmentedTracker {
    let axis = (Point::new(0.0, -0.3, 1.0), Vector::new(0.0, 1.0, 0.0));
    SegmentedTracker::new(cfg, p, &normals(p), axis.0, axis.1, &IndexConfig::default()).unwrap()
}

fn rigid_icp(p: &[Point], q: &[Point]) -> Isometry3<Real> {
    let c = IcpConfig {
        max_points: q.len(),
        max_iterations: 200,
        relative_fitness: 0.0,
        relative_rmse: 0.0,
        ..Default::default()
    };
    let mut icp = Icp::new(&c, p, &normals(p)).unwrap();
    icp.step(q, &Isometry3::identity(), &NoClock).unwrap().transform
}

fn rms(err: impl Iterator<Item = Real>) -> Real {
    let (s, n) = err.fold((0.0, 0usize), |(s, n), e| (s + e * e, n + 1));
    (s / n as Real).sqrt()
}

#[test]
fn hat_weights_interpolate_and_clamp() {
    let b = bands::Bands::new(4, 0.0, 0.6).unwrap();
    assert!((b.centre(0) - 0.075).abs() < 1e-12 && (b.centre(3) - 0.525).abs() < 1e-12);
    assert_eq!(b.hat(0.0), (0, 0.0));
    assert_eq!(b.hat(0.6), (2, 1.0));
    let (k, f) = b.hat(0.3);
    assert_eq!(k, 1);
    assert!((f - 0.5).abs() < 1e-12);
    assert_eq!((b.band_of(0.14), b.band_of(0.16), b.band_of(0.59)), (0, 1, 3));
    assert!(b.hat(Real::NAN).1.is_nan());
}

#[test]
fn blend_hits_both_ends_and_the_midpoint() {
    let a = Isometry3::new(Vector::new(0.1, 0.0, 0.0), Vector::new(0.0, 0.1, 0.0));
    let b = Isometry3::new(Vector::new(0.0, 0.2, 0.0), Vector::new(0.0, 0.3, 0.0));
    let pivot = Point::new(0.0, 0.0, 1.0);
    for (f, want) in [(0.0, a), (1.0, b)] {
        let got = blend::blend(&a, &b, f, &pivot);
        assert!((got.translation.vector - want.translation.vector).norm() < 1e-12);
        assert!(rotation_angle(&(got.rotation.inverse() * want.rotation)) < 1e-12);
    }
    let mid = blend::blend(&a, &b, 0.5, &pivot);
    assert!((mid.rotation.angle() - 0.2).abs() < 1e-12);
    assert!((mid * pivot - Point::from(0.5 * ((a * pivot).coords + (b * pivot).coords))).norm() < 1e-12);
}

#[test]
fn a_rigid_motion_gives_the_same_transform_in_every_band() {
    let p = sheet(0.005);
    let t = Isometry3::new(Vector::new(0.01, -0.02, 0.015), Vector::new(0.03, -0.05, 0.04));
    let q: Vec<Point> = p.iter().map(|x| t * x).collect();
    let mut seg = tracker(&cfg(q.len()), &p);
    let mut pose = SegmentedPose::default();
    let rep = seg.step(&q, &t, &mut pose).unwrap();
    assert_eq!(pose.len(), 4);
    assert!(rep.fitness > 0.999 && rep.sparse_bands == 0, "{rep:?}");
    for b in pose.transforms() {
        assert!((b.translation.vector - t.translation.vector).norm() < 1e-6, "{b:?}");
        assert!(rotation_angle(&(b.rotation.inverse() * t.rotation)) < 1e-6);
    }
    for x in &p {
        assert!((pose.transform_point(x) - t * x).norm() < 1e-6);
    }
    assert!(rep.max_deviation_m < 1e-6 && rep.max_deviation_deg < 1e-4, "{rep:?}");
}

#[test]
fn a_twist_is_followed_better_than_by_the_rigid_fit() {
    let p = sheet(0.005);
    let q: Vec<Point> = p.iter().map(|x| twist(x, 6.0)).collect();
    let global = rigid_icp(&p, &q);
    let mut seg = tracker(&cfg(q.len()), &p);
    let mut pose = SegmentedPose::default();
    let rep = seg.step(&q, &global, &mut pose).unwrap();
    let rigid = rms(p.iter().map(|x| (global * x - twist(x, 6.0)).norm()));
    let piecewise = rms(p.iter().map(|x| (pose.transform_point(x) - twist(x, 6.0)).norm()));
    println!(
        "twist 0→6°, {} points: RMS error rigid {:.3} mm, segmented {:.3} mm; {rep:?}",
        p.len(),
        rigid * 1e3,
        piecewise * 1e3
    );
    assert!(piecewise < rigid / 2.0);
    // Both ends (shoulder and lower back corners) individually.
    for x in [
        Point::new(0.2, -0.3, 1.004),
        Point::new(-0.2, -0.3, 1.004),
        Point::new(0.2, 0.3, 1.004),
        Point::new(-0.2, 0.3, 1.004),
    ] {
        let truth = twist(&x, 6.0);
        assert!((pose.transform_point(&x) - truth).norm() < (global * x - truth).norm(), "{x:?}");
    }
}

/// A back-like sheet, as curved across as a back (z = 1 + 2.5 x²: 10 cm deeper at the sides,
/// 0.2 m radius at the spine), with its normals.
fn curved_back(step: Real) -> (Vec<Point>, Vec<Vector>) {
    let p: Vec<Point> = sheet(step).iter().map(|q| Point::new(q.x, q.y, 1.0 + 2.5 * q.x * q.x)).collect();
    let n = p.iter().map(|q| Vector::new(-5.0 * q.x, 0.0, 1.0).normalize()).collect();
    (p, n)
}

/// The simulator's twist: about a vertical line 10 cm behind the sheet (x = 0, z = 1.1), by an
/// angle growing from 0 at the lower back (y = 0.3) to `max_deg` at the top: a lateral shear.
fn shear(p: &Point, max_deg: Real) -> Point {
    let th = max_deg.to_radians() * (0.3 - p.y) / 0.6;
    let r = UnitQuaternion::from_axis_angle(&Vector::y_axis(), th);
    let c = Vector::new(0.0, 0.0, 1.1);
    Point::from(r * (p.coords - c) + c)
}

/// The rigid point-to-plane fit of P (normals `n`) to `q`, run to convergence.
fn rigid_plane_fit(p: &[Point], n: &[Vector], q: &[Point]) -> Isometry3<Real> {
    let c = IcpConfig {
        max_points: q.len(),
        max_iterations: 200,
        relative_fitness: 0.0,
        relative_rmse: 0.0,
        objective: crate::icp::Objective::PointToPlane,
        ..Default::default()
    };
    Icp::new(&c, p, n).unwrap().step(q, &Isometry3::identity(), &NoClock).unwrap().transform
}

/// The daemon's refinement: six untied point-to-plane bands with its kernel.
fn daemon_like(max_points: usize) -> SegmentedConfig {
    SegmentedConfig {
        objective: crate::icp::Objective::PointToPlane,
        kernel: crate::icp::Kernel::GemanMcClure { sigma: 0.01 },
        segments: 6,
        smoothness: 0.0,
        ..cfg(max_points)
    }
}

/// What the evaluation showed (yaw/higher: the tracked path 4–5 cm off at the lower back): on a
/// shear, point-to-plane bands carried over frames converge on the bend, and a foreign frame
/// drops what was carried.
#[test]
fn point_to_plane_bands_carried_over_frames_follow_a_shear() {
    let (p, n) = curved_back(0.005);
    let q: Vec<Point> = p.iter().map(|x| shear(x, 12.0)).collect();
    let global = rigid_plane_fit(&p, &n, &q);
    let plane = daemon_like(q.len());
    let axis = (Point::new(0.0, -0.3, 1.0), Vector::new(0.0, 1.0, 0.0));
    let tracker = |c: &SegmentedConfig, p: &[Point]| {
        SegmentedTracker::new(c, p, &n, axis.0, axis.1, &IndexConfig::default()).unwrap()
    };
    let mut seg = tracker(&plane, &p);
    let mut pose = SegmentedPose::default();
    let err = |pose: &SegmentedPose| rms(p.iter().map(|x| (pose.transform_point(x) - shear(x, 12.0)).norm()));
    seg.step(&q, &global, &mut pose).unwrap();
    let first = err(&pose);
    for _ in 0..20 {
        seg.step(&q, &global, &mut pose).unwrap();
    }
    let carried = err(&pose);
    let rigid = rms(p.iter().map(|x| (global * x - shear(x, 12.0)).norm()));
    println!(
        "shear 0→12°: RMS error rigid {:.2} mm, 1 frame {:.2} mm, 21 frames {:.2} mm",
        rigid * 1e3,
        first * 1e3,
        carried * 1e3
    );
    // Damped, one frame goes part of the way; carried, the bands settle at the piecewise-rigid
    // approximation of the shear (6 bands of 2° each).
    assert!(carried <= first && carried < 0.55 * rigid, "{rigid} {first} {carried}");
    // Along the spine, the worst point is far nearer than the rigid fit's. (The ends are where
    // the bands do worst: along the surface's slide, which this featureless sheet leaves
    // unobserved, an end band is held by its one neighbour, and follows the shear less.)
    let (mut worst_rigid, mut worst_bands) = (0.0f64, 0.0f64);
    for y in [-0.28, -0.15, 0.0, 0.15, 0.28] {
        let x = Point::new(0.0, y, 1.0);
        worst_rigid = worst_rigid.max((global * x - shear(&x, 12.0)).norm());
        worst_bands = worst_bands.max((pose.transform_point(&x) - shear(&x, 12.0)).norm());
    }
    println!("spine worst point: rigid {:.2} mm, bands {:.2} mm", worst_rigid * 1e3, worst_bands * 1e3);
    assert!(worst_bands < 0.6 * worst_rigid, "{worst_bands} {worst_rigid}");

    // Low-passed (a share of 0.3 a frame), the bend settles at the same fit.
    let mut smooth = tracker(&SegmentedConfig { bend_smoothing: 0.3, ..plane }, &p);
    for _ in 0..40 {
        smooth.step(&q, &global, &mut pose).unwrap();
    }
    assert!((err(&pose) - carried).abs() < 0.1 * carried, "{} {carried}", err(&pose));

    // The lower half hidden (the arm in front of it) on a rigid motion: over 20 carried frames
    // the bands there stay with the rigid fit, they do not wander along the smooth back.
    let t = Isometry3::new(Vector::new(0.01, -0.02, 0.005), Vector::new(0.0, 0.03, 0.0));
    let upper: Vec<Point> = p.iter().filter(|x| x.y < 0.0).map(|x| t * x).collect();
    let mut hidden = tracker(&plane, &p);
    for _ in 0..20 {
        hidden.step(&upper, &t, &mut pose).unwrap();
    }
    for x in [Point::new(0.15, 0.25, 1.056), Point::new(-0.15, 0.25, 1.056), Point::new(0.0, 0.28, 1.0)] {
        assert!((pose.transform_point(&x) - t * x).norm() < 1e-3, "{x:?}");
    }

    // A frame of something else (nothing within τ): the carried bend is dropped, the next frame
    // starts from the rigid fit exactly as a fresh tracker does.
    let far: Vec<Point> = q.iter().map(|x| x + Vector::new(0.0, 0.0, 0.5)).collect();
    seg.step(&far, &global, &mut pose).unwrap();
    let mut fresh = tracker(&plane, &p);
    let (mut a, mut b) = (SegmentedPose::default(), SegmentedPose::default());
    seg.step(&q, &global, &mut a).unwrap();
    fresh.step(&q, &global, &mut b).unwrap();
    assert_eq!(a.transforms(), b.transforms());
}

#[test]
fn a_sparse_band_follows_its_neighbours() {
    let p = sheet(0.005);
    let q_all: Vec<Point> = p.iter().map(|x| twist(x, 6.0)).collect();
    let global = rigid_icp(&p, &q_all);
    // Band 1 (y ∈ [−0.15, 0]) nearly emptied: every 200th point kept, then none at all.
    for keep in [40, 200, usize::MAX] {
        let q: Vec<Point> = q_all
            .iter()
            .enumerate()
            .filter(|(i, x)| !(-0.155..0.005).contains(&x.y) || i % keep == 0)
            .map(|(_, x)| *x)
            .collect();
        let mut seg = tracker(&cfg(q.len()), &p);
        let mut pose = SegmentedPose::default();
        let rep = seg.step(&q, &global, &mut pose).unwrap();
        println!("band 1 kept 1/{keep}: {rep:?}");
        assert!(rep.max_deviation_deg < 6.0 && rep.max_deviation_m < 0.01, "{rep:?}");
        let t = pose.transforms();
        let c = pose.centres();
        let f = (c[1] - c[0]) / (c[2] - c[0]);
        let want = blend::blend(&t[0], &t[2], f, &pose.axis().point_at(c[1]));
        let off = rotation_angle(&(t[1].rotation.inverse() * want.rotation)).to_degrees();
        if rep.pairs_per_band[1] < seg.config().min_points {
            // Too few pairs: the neighbours' blend exactly.
            assert_eq!(rep.sparse_bands, 1, "{rep:?}");
            assert!(off < 1e-9, "{off}°");
        } else {
            // Solved from a handful of pairs, held by the smoothness anchors.
            assert_eq!(rep.sparse_bands, 0, "{rep:?}");
            assert!(off < 0.5, "{off}°");
        }
        let rigid = rms(p.iter().map(|x| (global * x - twist(x, 6.0)).norm()));
        let piecewise = rms(p.iter().map(|x| (pose.transform_point(x) - twist(x, 6.0)).norm()));
        assert!(piecewise < rigid, "{piecewise} vs {rigid}");
    }
}

#[test]
fn non_finite_points_are_skipped_and_counted() {
    let p = sheet(0.01);
    let t = Isometry3::from_parts(Translation3::new(0.0, 0.01, 0.0), UnitQuaternion::identity());
    let mut q: Vec<Point> = p.iter().map(|x| t * x).collect();
    for i in (0..q.len()).step_by(10) {
        q[i] = Point::new(Real::NAN, 0.0, Real::INFINITY);
    }
    let nan = q.len().div_ceil(10);
    let mut seg = tracker(&cfg(q.len()), &p);
    let mut pose = SegmentedPose::default();
    let rep = seg.step(&q, &t, &mut pose).unwrap();
    assert_eq!((rep.non_finite, rep.q_points), (nan, q.len() - nan));
    assert!(rep.fitness > 0.99, "{rep:?}");
    assert!(pose.transforms().iter().all(|b| (b.translation.vector - t.translation.vector).norm() < 1e-6));
    let bad = Isometry3::from_parts(Translation3::new(Real::NAN, 0.0, 0.0), UnitQuaternion::identity());
    assert!(matches!(seg.step(&q, &bad, &mut pose), Err(Error::NonFinite { .. })));
    let too_many = vec![Point::origin(); q.len() + 1];
    assert!(matches!(seg.step(&too_many, &t, &mut pose), Err(Error::Capacity { .. })));
}

#[test]
fn bad_config_and_axis_are_errors_naming_the_key() {
    let d = SegmentedConfig::default();
    let cases: [(SegmentedConfig, &str); 9] = [
        (SegmentedConfig { segments: 1, ..d }, "segmented.segments"),
        (SegmentedConfig { segments: 9, ..d }, "segmented.segments"),
        (SegmentedConfig { iterations: 11, ..d }, "segmented.iterations"),
        (SegmentedConfig { smoothness: Real::NAN, ..d }, "segmented.smoothness"),
        (SegmentedConfig { min_points: 0, ..d }, "segmented.min_points"),
        (SegmentedConfig { threshold_m: 0.5, ..d }, "segmented.threshold_m"),
        (SegmentedConfig { spine_tie: -0.1, ..d }, "segmented.spine_tie"),
        (SegmentedConfig { spine_tie: Real::NAN, ..d }, "segmented.spine_tie"),
        (SegmentedConfig { spine_depth_m: 0.5, ..d }, "segmented.spine_depth_m"),
    ];
    let p = sheet(0.02);
    let (o, dir) = (Point::new(0.0, -0.3, 1.0), Vector::y());
    for (c, key) in cases {
        match SegmentedTracker::new(&c, &p, &[], o, dir, &IndexConfig::default()) {
            Err(Error::InvalidConfig { key: k, .. }) => assert_eq!(k, key),
            other => panic!("{key}: {other:?}"),
        }
    }
    let new = |o, dir| SegmentedTracker::new(&d, &p, &[], o, dir, &IndexConfig::default()).err();
    assert!(matches!(new(o, Vector::zeros()), Some(Error::OutOfRange { .. })));
    assert!(matches!(new(Point::new(Real::NAN, 0.0, 0.0), dir), Some(Error::NonFinite { .. })));
    // An axis along which P has no extent.
    let line: Vec<Point> = (0..10).map(|i| Point::new(i as Real * 0.01, 0.0, 1.0)).collect();
    let e = SegmentedTracker::new(&d, &line, &[], o, Vector::z(), &IndexConfig::default()).err();
    assert!(matches!(e, Some(Error::OutOfRange { .. })), "{e:?}");
}

#[test]
fn disabled_returns_the_rigid_pose() {
    let p = sheet(0.02);
    let t = Isometry3::new(Vector::new(0.01, 0.0, 0.0), Vector::new(0.0, 0.02, 0.0));
    let q: Vec<Point> = p.iter().map(|x| twist(&(t * x), 6.0)).collect();
    let mut seg = tracker(&SegmentedConfig { enabled: false, ..cfg(q.len()) }, &p);
    let mut pose = SegmentedPose::default();
    let rep = seg.step(&q, &t, &mut pose).unwrap();
    assert_eq!(rep.iterations, 0);
    assert_eq!(pose, seg.rigid_pose(&t));
    let mid = pose.transform_at(0.3);
    assert!((mid.translation.vector - t.translation.vector).norm() < 1e-12);
    assert!(rotation_angle(&(mid.rotation.inverse() * t.rotation)) < 1e-12);
}

#[test]
fn a_given_index_tracks_as_its_own_build_and_a_wrong_threshold_is_refused() {
    use crate::nn_index::ModelIndex;
    let p = sheet(0.01);
    let t = Isometry3::new(Vector::new(0.004, 0.0, 0.002), Vector::new(0.0, 0.01, 0.0));
    let q: Vec<Point> = p.iter().map(|x| twist(&(t * x), 4.0)).collect();
    let c = cfg(q.len());
    let (o, dir) = (Point::new(0.0, -0.3, 1.0), Vector::new(0.0, 1.0, 0.0));
    let built =
        ModelIndex::build(&IndexConfig { max_distance_m: c.threshold_m, ..IndexConfig::default() }, &p);
    let mut shared = SegmentedTracker::with_index(&c, &p, &normals(&p), o, dir, built.unwrap()).unwrap();
    let mut own = tracker(&c, &p);
    let (mut a, mut b) = (SegmentedPose::default(), SegmentedPose::default());
    let ra = shared.step(&q, &t, &mut a).unwrap();
    let rb = own.step(&q, &t, &mut b).unwrap();
    assert_eq!((ra, a), (rb, b), "the same index, the same fit");
    assert!(ra.fitness > 0.9, "{ra:?}");
    let other =
        ModelIndex::build(&IndexConfig { max_distance_m: 0.05, ..IndexConfig::default() }, &p).unwrap();
    match SegmentedTracker::with_index(&c, &p, &normals(&p), o, dir, other) {
        Err(Error::InvalidConfig { key, .. }) => assert_eq!(key, "segmented.threshold_m"),
        r => panic!("{:?}", r.err()),
    }
}

/// A sheet flat across (z = 1 + 0.5 y², curved only along the spine) slid 1 cm sideways: the
/// surface does not show the slide to point-to-plane bands at all, the outline does.
#[test]
fn the_outline_pins_a_slide_the_surface_cannot_show() {
    let p: Vec<Point> = sheet(0.01).iter().map(|q| Point::new(q.x, q.y, 1.0 + 0.5 * q.y * q.y)).collect();
    let n: Vec<Vector> = p.iter().map(|q| Vector::new(0.0, -q.y, 1.0).normalize()).collect();
    let rim = |x: &&Point| (x.x.abs() - 0.2).abs() < 1e-9 || (x.y.abs() - 0.3).abs() < 1e-9;
    let edges: Vec<Point> = p.iter().filter(rim).copied().collect();
    let slide = Vector::new(0.01, 0.0, 0.0);
    let q: Vec<Point> = p.iter().map(|x| x + slide).collect();
    let q_edges: Vec<Point> = edges.iter().map(|x| x + slide).collect();
    let c = SegmentedConfig {
        objective: Objective::PointToPlane,
        smoothness: 0.0,
        outline_weight: 10.0,
        ..cfg(q.len())
    };
    let (o, dir) = (Point::new(0.0, -0.3, 1.0), Vector::new(0.0, 1.0, 0.0));
    let mut with = SegmentedTracker::new(&c, &p, &n, o, dir, &IndexConfig::default()).unwrap();
    with.set_outline(&edges).unwrap();
    let mut without = SegmentedTracker::new(&c, &p, &n, o, dir, &IndexConfig::default()).unwrap();
    let mut pose = SegmentedPose::default();
    let t = Isometry3::identity();
    let (mut x_with, mut x_without) = (0.0, 0.0);
    for _ in 0..10 {
        with.step_outlined(&q, &q_edges, &t, &mut pose).unwrap();
        x_with = pose.transform_at(0.3).translation.vector.x;
        without.step_outlined(&q, &q_edges, &t, &mut pose).unwrap();
        x_without = pose.transform_at(0.3).translation.vector.x;
    }
    println!(
        "1 cm slide: bands moved {:.2} mm with the outline, {:.2} mm without",
        x_with * 1e3,
        x_without * 1e3
    );
    assert!((x_with - 0.01).abs() < 0.002, "{x_with}");
    assert!(x_without.abs() < 0.001, "{x_without}");
    // More outline points than the cap: refused, nothing changed.
    let many = vec![Point::origin(); c.outline_max_points + 1];
    let before = with.deformation();
    assert!(matches!(with.step_outlined(&q, &many, &t, &mut pose), Err(Error::Capacity { .. })));
    assert_eq!(with.deformation(), before);
}

/// The evaluation's off-path strokes (the tracked lower back 1–3 cm beside the true path on a
/// twisting back): on a back nearly flat across, a band's slide along the skin is unobserved,
/// so bands left to the data turn with the twist but wander sideways; tied at the spine's depth
/// (here the twist axis, 10 cm behind the skin) each band's slide goes with its turn, and the
/// turns themselves come out right. A rigid motion stays exact with the tie on.
#[test]
fn tied_at_the_spine_the_bands_slide_with_the_twist() {
    let p = sheet(0.005);
    let n = normals(&p);
    let q: Vec<Point> = p.iter().map(|x| shear(x, 12.0)).collect();
    let global = rigid_plane_fit(&p, &n, &q);
    let free = daemon_like(q.len());
    let tied = SegmentedConfig { spine_tie: 0.1, spine_depth_m: 0.1, ..free };
    let axis = (Point::new(0.0, -0.3, 1.0), Vector::new(0.0, 1.0, 0.0));
    let track = |c: &SegmentedConfig, q: &[Point], global: &Isometry3<Real>| {
        let mut seg = SegmentedTracker::new(c, &p, &n, axis.0, axis.1, &IndexConfig::default()).unwrap();
        let mut pose = SegmentedPose::default();
        for _ in 0..30 {
            seg.step(q, global, &mut pose).unwrap();
        }
        pose
    };
    // Sideways error along the spine line, where the stroke runs, and each band's turn.
    let spine_worst = |pose: &SegmentedPose| {
        [-0.28, -0.15, 0.0, 0.15, 0.28]
            .iter()
            .map(|&y| {
                let x = Point::new(0.0, y, 1.0);
                (pose.transform_point(&x) - shear(&x, 12.0)).x.abs()
            })
            .fold(0.0, Real::max)
    };
    let turn_worst = |pose: &SegmentedPose| {
        [-0.25, -0.15, -0.05, 0.05, 0.15, 0.25]
            .iter()
            .map(|&y| {
                (pose.transform_at(y + 0.3).rotation.euler_angles().1.to_degrees() - 12.0 * (0.3 - y) / 0.6)
                    .abs()
            })
            .fold(0.0, Real::max)
    };
    let (a, b) = (track(&free, &q, &global), track(&tied, &q, &global));
    println!(
        "shear 0→12° about a line 10 cm deep: sideways error on the spine free {:.1} mm, tied {:.1} mm; worst turn error free {:.2}°, tied {:.2}°",
        spine_worst(&a) * 1e3,
        spine_worst(&b) * 1e3,
        turn_worst(&a),
        turn_worst(&b)
    );
    assert!(spine_worst(&b) < 0.3 * spine_worst(&a), "{} {}", spine_worst(&b), spine_worst(&a));
    assert!(turn_worst(&b) < 0.5 && turn_worst(&a) > 1.0, "{} {}", turn_worst(&b), turn_worst(&a));

    let t = Isometry3::new(Vector::new(0.01, -0.02, 0.005), Vector::new(0.02, 0.03, -0.01));
    let moved: Vec<Point> = p.iter().map(|x| t * x).collect();
    let pose = track(&tied, &moved, &t);
    for x in [Point::new(0.15, 0.25, 1.002), Point::new(-0.15, -0.25, 1.002), Point::new(0.0, 0.0, 1.0)] {
        assert!((pose.transform_point(&x) - t * x).norm() < 1e-4, "{x:?}");
    }
}
