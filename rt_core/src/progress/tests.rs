use super::*;
use crate::interlock::rotation_angle;
use crate::trajectory::tests::base;
use nalgebra::{Isometry3, Translation3, Vector3};

fn tracked() -> TrackedPath {
    let (path, poses) = base();
    let mut tp = TrackedPath::new(4096);
    let r = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.2);
    tp.update(&path, &poses, &Isometry3::from_parts(Translation3::new(0.0, 0.01, 0.02), r)).unwrap();
    tp
}

#[test]
fn speed_is_limited_to_the_pleasant_range() {
    for bad in [0.005, 0.2, Real::NAN, -0.05] {
        match StrokeProgress::new(&StrokeConfig { speed_m_s: bad, ..StrokeConfig::default() }) {
            Err(Error::InvalidConfig { key, .. }) => assert_eq!(key, "stroke.speed_m_s"),
            other => panic!("{bad}: {other:?}"),
        }
    }
    for ok in [0.01, 0.05, 0.10] {
        assert!(StrokeProgress::new(&StrokeConfig { speed_m_s: ok, ..StrokeConfig::default() }).is_ok());
    }
}

/// The default speed without the ramp: s = v·t exactly.
fn constant() -> StrokeConfig {
    StrokeConfig { ramp_s: 0.0, ..StrokeConfig::default() }
}

#[test]
fn advance_saturates_and_finishes() {
    let mut p = StrokeProgress::new(&constant()).unwrap();
    assert!(p.finished(), "no stroke before reset");
    p.reset(0.1).unwrap();
    assert_eq!(p.advance(1.0).unwrap(), Advance { s_m: 0.05, finished: false });
    assert_eq!(p.advance(1.5).unwrap(), Advance { s_m: 0.1, finished: true });
    assert_eq!(p.advance(10.0).unwrap(), Advance { s_m: 0.1, finished: true });
    p.reset(0.1).unwrap();
    assert_eq!((p.s_m(), p.finished()), (0.0, false));
    assert!(p.reset(-1.0).is_err() && p.reset(Real::INFINITY).is_err());
}

#[test]
fn bad_time_steps_are_rejected_and_change_nothing() {
    let mut p = StrokeProgress::new(&constant()).unwrap();
    p.reset(1.0).unwrap();
    p.advance(0.5).unwrap();
    assert!(matches!(p.advance(-0.01), Err(Error::OutOfRange { .. })));
    assert!(matches!(p.advance(Real::NAN), Err(Error::NonFinite { .. })));
    assert!(matches!(p.advance(Real::INFINITY), Err(Error::NonFinite { .. })));
    assert_eq!(p.s_m(), 0.025);
    assert_eq!(p.advance(0.0).unwrap().s_m, 0.025);
}

#[test]
fn pause_holds_and_resume_continues() {
    let mut p = StrokeProgress::new(&StrokeConfig { speed_m_s: 0.1, ramp_s: 0.0 }).unwrap();
    p.reset(1.0).unwrap();
    p.advance(1.0).unwrap();
    p.pause();
    assert!(p.is_paused());
    assert_eq!(p.advance(5.0).unwrap().s_m, 0.1);
    p.resume();
    assert!((p.advance(1.0).unwrap().s_m - 0.2).abs() < 1e-15);
}

#[test]
fn the_speed_ramps_up_from_rest_and_down_into_g() {
    let cfg = StrokeConfig { speed_m_s: 0.05, ramp_s: 2.0 };
    assert!(StrokeProgress::new(&StrokeConfig { ramp_s: 5.5, ..cfg }).is_err());
    assert!(StrokeProgress::new(&StrokeConfig { ramp_s: Real::NAN, ..cfg }).is_err());
    let mut p = StrokeProgress::new(&cfg).unwrap();
    p.reset(0.3).unwrap();
    let dt = 0.01;
    let mut speeds = Vec::new();
    let mut t = 0.0;
    while !p.finished() && t < 60.0 {
        let s0 = p.s_m();
        p.advance(dt).unwrap();
        speeds.push((t, p.s_m(), (p.s_m() - s0) / dt));
        t += dt;
    }
    assert!(p.finished(), "reaches G");
    // Starts near rest, reaches the set speed after the ramp, never exceeds it, and arrives at G
    // slowly; the speed changes by at most 1.5·v/ramp per second (+ rounding) on the way up and
    // v/ramp (the constant deceleration) on the way down.
    let (v, a_up) = (0.05, 1.5 * 0.05 / 2.0);
    assert!(speeds[0].2 < 0.01 * v, "{:?}", speeds[0]);
    assert!(speeds.iter().all(|x| x.2 <= v * (1.0 + 1e-12)));
    assert!(speeds.iter().any(|x| (x.2 - v).abs() < 1e-12), "the set speed is reached");
    let last = speeds.last().unwrap().2;
    assert!(last <= 0.2 * v, "arrives slowly: {last}");
    // (The last step ends at G: it stops from the floor speed, 0.125 mm short of G.)
    for w in speeds[..speeds.len() - 1].windows(2) {
        assert!((w[1].2 - w[0].2).abs() <= a_up * dt * 1.01 + 1e-9, "{w:?}");
    }
    // The stroke takes about L/v + ramp: the ramps cost one ramp time in all.
    assert!((t - (0.3 / v + 2.0)).abs() < 0.3, "{t}");
    // After a pause the stroke resumes from rest; a resume while running changes nothing.
    p.reset(0.3).unwrap();
    p.advance(3.0).unwrap();
    p.resume();
    let s0 = p.s_m();
    assert!((p.advance(dt).unwrap().s_m - s0 - v * dt).abs() < 1e-12, "still at speed");
    p.pause();
    p.resume();
    let s0 = p.s_m();
    assert!(p.advance(dt).unwrap().s_m - s0 < 0.01 * v * dt, "from rest again");
    assert_eq!(speed_fraction(0.5, 1.0, v, 0.0), 1.0, "no ramp");
}

#[test]
fn sample_at_the_samples_returns_the_samples() {
    let tp = tracked();
    for (k, (s, pose)) in tp.samples().iter().zip(tp.poses()).enumerate() {
        let (p, q) = sample_at(&tp, s.arc_length).unwrap();
        assert!((q.position - s.position).norm() < 1e-12, "sample {k}");
        assert!((q.normal - s.normal).norm() < 1e-12);
        assert!((p.centre - pose.centre).norm() < 1e-12 && (p.contact - pose.contact).norm() < 1e-12);
        assert!((p.rotation.matrix() - pose.rotation.matrix()).norm() < 1e-12);
        assert_eq!((p.arc_length, q.arc_length), (s.arc_length, s.arc_length));
    }
}

#[test]
fn sample_at_is_continuous_and_stays_between_the_samples() {
    let tp = tracked();
    let (l, ds) = (tp.length_m(), 1e-4);
    let mut prev = sample_at(&tp, 0.0).unwrap();
    let mut s = ds;
    while s <= l + ds {
        let cur = sample_at(&tp, s).unwrap();
        let moved = (cur.1.position - prev.1.position).norm();
        assert!(moved <= ds * 1.01, "jump of {moved} m at s = {s}");
        let dq = UnitQuaternion::from_rotation_matrix(&(prev.0.rotation.inverse() * cur.0.rotation));
        assert!(rotation_angle(&dq) < 1e-3, "frame jump at s = {s}");
        assert!((cur.1.normal.norm() - 1.0).abs() < 1e-12);
        prev = cur;
        s += ds;
    }
    // Clamped to [0, L]; the end is the last sample.
    let end = *tp.samples().last().unwrap();
    assert!((sample_at(&tp, 10.0).unwrap().1.position - end.position).norm() < 1e-12);
    assert_eq!(sample_at(&tp, -1.0).unwrap().1.position, tp.samples()[0].position);
}

#[test]
fn midpoint_interpolates_linearly_and_by_slerp() {
    let tp = tracked();
    let (a, b) = (tp.poses()[7], tp.poses()[8]);
    let (p, q) = sample_at(&tp, 0.5 * (a.arc_length + b.arc_length)).unwrap();
    assert!(
        (q.position.coords - 0.5 * (tp.samples()[7].position.coords + tp.samples()[8].position.coords))
            .norm()
            < 1e-12
    );
    let (qa, qb, qp) = (
        UnitQuaternion::from_rotation_matrix(&a.rotation),
        UnitQuaternion::from_rotation_matrix(&b.rotation),
        UnitQuaternion::from_rotation_matrix(&p.rotation),
    );
    assert!((qa.angle_to(&qp) - qp.angle_to(&qb)).abs() < 1e-9, "equal angles to both ends");
}

#[test]
fn segment_lookup_handles_the_short_last_segment() {
    let tp = tracked();
    let n = tp.len();
    let last = tp.samples()[n - 1].arc_length - tp.samples()[n - 2].arc_length;
    assert!(last < tp.step_m(), "the test path must end on a short segment ({last})");
    for (i, s) in tp.samples().iter().enumerate() {
        let seg = segment_of(tp.samples(), tp.step_m(), s.arc_length + 1e-7);
        assert_eq!(seg, i.min(n - 2), "sample {i}");
    }
}

#[test]
fn empty_path_and_nan_s_are_errors() {
    let empty = TrackedPath::new(16);
    assert!(matches!(sample_at(&empty, 0.0), Err(Error::Empty { .. })));
    assert!(matches!(sample_at(&tracked(), Real::NAN), Err(Error::NonFinite { .. })));
}
