use super::*;
use crate::hand_pose::{ContactConfig, contact_poses};
use crate::path::{PathBuilder, PathConfig};
use crate::{Point, Vector};
use nalgebra::{Quaternion, Translation3, UnitQuaternion, Vector4};

/// A curved stroke (a 0.3 m radius arc, like a back's profile) sampled by the path builder.
pub(crate) fn base() -> (Vec<PathSample>, Vec<ContactPose>) {
    let n = 60;
    let v: Vec<Point> = (0..n)
        .map(|i| {
            let a = -0.6 + 1.2 * i as Real / (n - 1) as Real;
            Point::new(0.01 * a, 0.3 * a.sin(), 1.0 - 0.3 * a.cos())
        })
        .collect();
    let nn: Vec<Vector> = v.iter().map(|p| Vector::new(0.0, p.y, p.z - 1.3).normalize()).collect();
    let chain: Vec<u32> = (0..n as u32).collect();
    let mut path = Vec::with_capacity(4096);
    PathBuilder::new(&PathConfig::default()).unwrap().build(&v, &nn, &chain, &mut path).unwrap();
    let mut poses = Vec::with_capacity(path.len());
    contact_poses(&path, &ContactConfig::default(), &mut poses).unwrap();
    (path, poses)
}

fn some_t() -> Isometry3<Real> {
    let r = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(Vector::new(0.3, -1.0, 0.2)), 0.4);
    Isometry3::from_parts(Translation3::new(0.05, -0.02, 0.1), r)
}

#[test]
fn identity_reproduces_the_base_path() {
    let (path, poses) = base();
    let mut tp = TrackedPath::new(4096);
    tp.update(&path, &poses, &Isometry3::identity()).unwrap();
    assert_eq!(tp.samples(), &path[..]);
    assert_eq!(tp.poses(), &poses[..]);
    assert!((tp.step_m() - 0.005).abs() < 1e-6, "{}", tp.step_m());
    assert_eq!(tp.length_m(), path.last().unwrap().arc_length);
}

#[test]
fn rotation_and_translation_move_everything_as_by_hand() {
    let (path, poses) = base();
    let t = some_t();
    let (h, rm) = (t.to_homogeneous(), t.rotation.to_rotation_matrix().into_inner());
    let by_hand = |p: &Point| Point::from_homogeneous(h * p.to_homogeneous()).unwrap();
    let mut tp = TrackedPath::new(4096);
    tp.update(&path, &poses, &t).unwrap();
    for (k, (s, b)) in tp.samples().iter().zip(&path).enumerate() {
        assert!((s.position - by_hand(&b.position)).norm() < 1e-12, "sample {k}");
        assert!((s.normal - rm * b.normal).norm() < 1e-12);
        assert_eq!(s.arc_length, b.arc_length);
    }
    for (p, b) in tp.poses().iter().zip(&poses) {
        assert!((p.centre - by_hand(&b.centre)).norm() < 1e-12);
        assert!((p.contact - by_hand(&b.contact)).norm() < 1e-12);
        assert!((p.rotation.matrix() - rm * b.rotation.matrix()).norm() < 1e-12);
        // The tool frame still presses along the (moved) normal.
        let i = tp.poses().iter().position(|q| q.arc_length == p.arc_length).unwrap();
        assert!((p.rotation.matrix().column(2) + tp.samples()[i].normal).norm() < 1e-9);
    }
}

#[test]
fn invalid_t_is_an_error_and_leaves_the_previous_path() {
    let (path, poses) = base();
    let mut tp = TrackedPath::new(4096);
    tp.update(&path, &poses, &some_t()).unwrap();
    let before = (tp.samples().to_vec(), tp.poses().to_vec());
    let mut scaled = some_t();
    scaled.rotation = UnitQuaternion::new_unchecked(Quaternion::from(scaled.rotation.coords * 1.001));
    assert!(matches!(tp.update(&path, &poses, &scaled), Err(Error::NotRigid { .. })));
    let mut nan = some_t();
    nan.translation.y = Real::NAN;
    assert!(matches!(tp.update(&path, &poses, &nan), Err(Error::NonFinite { .. })));
    let mut nan_q = some_t();
    nan_q.rotation = UnitQuaternion::new_unchecked(Quaternion::from(Vector4::new(Real::NAN, 0.0, 0.0, 1.0)));
    assert!(matches!(tp.update(&path, &poses, &nan_q), Err(Error::NonFinite { .. })));
    assert!(matches!(tp.update(&path, &poses[1..], &some_t()), Err(Error::InputSize { .. })));
    let mut small = TrackedPath::new(10);
    assert!(matches!(small.update(&path, &poses, &some_t()), Err(Error::Capacity { .. })));
    assert!(small.is_empty());
    assert_eq!((tp.samples(), tp.poses()), (&before.0[..], &before.1[..]));
}

#[test]
fn rigid_check_accepts_rotations_and_rejects_scaled_ones() {
    assert!(rigid_rotation(&some_t()).is_ok());
    let q = UnitQuaternion::new_unchecked(Quaternion::new(1.0 + 1e-6, 0.0, 0.0, 0.0));
    match rigid_rotation(&Isometry3::from_parts(Translation3::identity(), q)) {
        Err(Error::NotRigid { deviation, .. }) => {
            assert!((deviation - 6e-6).abs() < 1e-9, "det = |q|⁶: {deviation}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn uneven_or_short_paths_are_rejected() {
    let (mut path, mut poses) = base();
    let mut tp = TrackedPath::new(4096);
    assert!(matches!(tp.update(&path[..1], &poses[..1], &some_t()), Err(Error::Empty { .. })));
    path[10].arc_length += 0.004;
    poses[10].arc_length = path[10].arc_length;
    assert!(matches!(tp.update(&path, &poses, &some_t()), Err(Error::OutOfRange { .. })));
    let (path, mut poses) = base();
    poses[3].arc_length += 1e-6;
    assert!(matches!(tp.update(&path, &poses, &some_t()), Err(Error::OutOfRange { .. })));
    assert!(tp.is_empty());
}
