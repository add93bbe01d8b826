//! Tests of the moving body: determinism, twist, bow, breathing, sudden moves, marker, contact.

use nalgebra::{Isometry3, UnitQuaternion};
use rt_core::{Point, Vector};

use super::*;

fn quiet() -> BodyConfig {
    BodyConfig { breathing: Breathing { amplitude_m: 0.0, ..Breathing::default() }, ..BodyConfig::default() }
}

fn rot_y(psi: f64, x: Vector) -> Vector {
    UnitQuaternion::from_axis_angle(&Vector::y_axis(), psi) * x
}

#[test]
fn same_seed_and_config_give_identical_points() {
    let cfg = BodyConfig {
        seed: 11,
        motion: WaistMotion::table1(Axes::Both, SpeedLevel::Middle),
        sudden: vec![SuddenMove::lean(2.0, 3.0)],
        ..BodyConfig::default()
    };
    let (a, b) = (Body::new(&cfg), Body::new(&cfg));
    let other = Body::new(&BodyConfig { seed: 12, ..cfg.clone() });
    let (pa, pb, po) = (a.surface_at(2.2), b.surface_at(2.2), other.surface_at(2.2));
    let mut differs = false;
    for i in 0..20 {
        for j in 0..20 {
            let (u, v) = (-0.18 + 0.018 * i as f64, 0.02 + 0.025 * j as f64);
            assert_eq!(pa.point(u, v).coords.map(f64::to_bits), pb.point(u, v).coords.map(f64::to_bits));
            assert_eq!(pa.normal(u, v).map(f64::to_bits), pb.normal(u, v).map(f64::to_bits));
            differs |= (pa.point(u, v) - po.point(u, v)).norm() > 1e-4;
        }
    }
    assert!(differs);
    assert_eq!(a.marker_pose(2.2), b.marker_pose(2.2));
}

#[test]
fn default_placement_marker_and_labels() {
    let body = Body::new(&quiet());
    let pose = body.surface_at(0.0);
    let c = pose.point(0.0, 0.5 * body.shape.height);
    assert!((c - Point::new(0.0, 0.0, 1.0)).norm() < 1e-12);
    assert!(pose.normal(0.0, 0.5 * body.shape.height).z < -0.99);
    // Marker on the spine between the blades, facing the camera, x to the right.
    assert_eq!(body.marker_uv, [0.0, body.shape.blade_v]);
    let m = body.marker_pose(0.0);
    let r = m.rotation.to_rotation_matrix();
    assert!(r.matrix().column(2).z < -0.99 && r.matrix().column(0).x > 0.99);
    assert!((m.translation.vector - pose.point(0.0, body.shape.blade_v).coords).norm() < 1e-12);
    assert_eq!(body.part_label(0.0, 0.3), 13);
    assert_eq!(body.part_label(0.0, body.shape.height + 0.01), -1);
    assert_eq!(body.part_label(body.shape.half_width, 0.3), -1);
}

#[test]
fn tangents_and_normals_match_finite_differences_under_motion() {
    let body = Body::new(&BodyConfig { seed: 5, ..BodyConfig::default() });
    let pose = body.surface_with(0.12, 0.2, 0.0);
    let h = 1e-6;
    for &(u, v) in &[(0.0, 0.1), (0.07, 0.3), (-0.15, 0.45), (0.12, 0.02)] {
        let s = pose.eval(u, v);
        let fu = (pose.point(u + h, v) - pose.point(u - h, v)) / (2.0 * h);
        let fv = (pose.point(u, v + h) - pose.point(u, v - h)) / (2.0 * h);
        assert!((s.du - fu).norm() < 1e-6 && (s.dv - fv).norm() < 1e-6, "{u} {v}");
    }
}

#[test]
fn twist_grows_with_height_as_g_specifies() {
    let body = Body::new(&quiet());
    let (hgt, vj) = (body.shape.height, body.joint_v());
    let theta = 10f64.to_radians();
    let (rest, tw) = (body.surface_with(0.0, 0.0, 0.0), body.surface_with(0.0, theta, 0.0));
    // The marker's +u axis turns by θ·g(h_marker) about the vertical axis.
    let vm = body.marker_uv[1];
    let psi = theta * (vj - vm) / vj;
    let x = |p: &BodyPose| body.marker_pose_on(p).rotation * Vector::x();
    assert!((x(&tw) - rot_y(psi, x(&rest))).norm() < 1e-9);
    assert!(psi > 0.5 * theta && psi < theta);
    // The marker's normal is tilted a little more by the shear: a twisted back is not rigid.
    let z = |p: &BodyPose| body.marker_pose_on(p).rotation * Vector::z();
    let tilt = (z(&tw) - rot_y(psi, z(&rest))).norm();
    assert!(tilt > 1e-3 && tilt < 0.06, "{tilt}");
    // Nothing moves at the waist; the top turns by the full θ about the axis.
    let axis = Vector::new(0.0, 0.0, 1.0 + body.joint.axis_depth_m);
    for u in [-0.15, 0.0, 0.1] {
        assert!((tw.point(u, hgt) - rest.point(u, hgt)).norm() < 1e-12);
        let (a, b) = (rest.point(u, 0.06).coords - axis, tw.point(u, 0.06).coords - axis);
        assert!((b - rot_y(theta * (vj - 0.06) / vj, a)).norm() < 1e-12);
    }
    // twist_gain 0: a rigid turn by θ everywhere.
    let rigid =
        Body::new(&BodyConfig { joint: WaistJoint { twist_gain: 0.0, ..WaistJoint::default() }, ..quiet() });
    let (r0, r1) = (rigid.surface_with(0.0, 0.0, 0.0), rigid.surface_with(0.0, theta, 0.0));
    let xr = |p: &BodyPose| rigid.marker_pose_on(p).rotation * Vector::x();
    assert!((xr(&r1) - rot_y(theta, xr(&r0))).norm() < 1e-9);
    let (a, b) = (r0.point(0.1, hgt).coords - axis, r1.point(0.1, hgt).coords - axis);
    assert!((b - rot_y(theta, a)).norm() < 1e-12);
    // Power profile: g(h) = h².
    let joint = WaistJoint { twist_profile: TwistProfile::Power(2.0), ..WaistJoint::default() };
    let sq = Body::new(&BodyConfig { joint, ..quiet() });
    let (s0, s1) = (sq.surface_with(0.0, 0.0, 0.0), sq.surface_with(0.0, theta, 0.0));
    let xs = |p: &BodyPose| sq.marker_pose_on(p).rotation * Vector::x();
    let h = (vj - vm) / vj;
    assert!((xs(&s1) - rot_y(theta * h * h, xs(&s0))).norm() < 1e-9);
}

#[test]
fn pitch_is_rigid_about_the_waist_and_bows_away() {
    let body = Body::new(&quiet());
    let theta = 8f64.to_radians();
    let (rest, bow) = (body.surface_with(0.0, 0.0, 0.0), body.surface_with(theta, 0.0, 0.0));
    let j = Point::new(0.0, body.joint_v() - 0.5 * body.shape.height, 1.0 + body.joint.axis_depth_m);
    let r = UnitQuaternion::from_axis_angle(&Vector::x_axis(), -theta);
    for &(u, v) in &[(0.0, 0.0), (0.1, 0.2), (-0.17, 0.5), (0.05, body.shape.height)] {
        let expect = j + r * (rest.point(u, v) - j);
        assert!((bow.point(u, v) - expect).norm() < 1e-12);
        assert!((bow.normal(u, v) - r * rest.normal(u, v)).norm() < 1e-12);
    }
    assert!(bow.point(0.0, 0.0).z > rest.point(0.0, 0.0).z + 0.05);
    let rel = body.marker_pose_on(&bow).rotation * body.marker_pose_on(&rest).rotation.inverse();
    assert!(rel.angle_to(&r) < 1e-9);
}

#[test]
fn breathing_moves_along_the_normal_with_its_amplitude_and_period() {
    let body = Body::new(&BodyConfig::default());
    let (u, v) = (0.05, 0.25);
    let rest = body.surface_with(0.0, 0.0, 0.0);
    let n = rest.normal(u, v);
    let disp = |t: f64| body.surface_at(t).point(u, v) - rest.point(u, v);
    assert!((disp(1.0) - 0.002 * n).norm() < 1e-12);
    assert!(disp(0.0).norm() < 1e-12 && (disp(2.3) - disp(6.3)).norm() < 1e-12);
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for i in 0..400 {
        let d = disp(i as f64 * 0.01).dot(&n);
        (lo, hi) = (lo.min(d), hi.max(d));
    }
    assert!((hi - 0.002).abs() < 1e-6 && (lo + 0.002).abs() < 1e-6);
    // The breathing offset leaves the normal unchanged (a parallel surface).
    assert!((body.surface_at(1.0).normal(u, v) - n).norm() < 1e-3);
}

#[test]
fn sudden_lean_shows_at_its_time_and_is_gone_after() {
    let cfg =
        BodyConfig { sudden: vec![SuddenMove::lean(5.0, 4.0), SuddenMove::scratch(8.0, 3.0)], ..quiet() };
    let body = Body::new(&cfg);
    let before = body.marker_pose(4.9);
    let angle = |m: Isometry3<f64>| m.rotation.angle_to(&before.rotation).to_degrees();
    assert!((angle(body.marker_pose(5.3)) - 4.0).abs() < 1e-6);
    assert_eq!(body.marker_pose(5.7), before);
    let scratch = angle(body.marker_pose(8.2));
    assert!(scratch > 1.0 && scratch < 3.0, "{scratch}");
    assert_eq!(body.marker_pose(8.5), before);
    assert_eq!(body.waist_angles(5.3).1, 0.0);
}

#[test]
fn contact_on_a_flat_back_is_an_exact_spring() {
    let body = Body::with_shape(BackShape::flat(0.2, 0.5), &quiet());
    let pose = body.surface_at(0.0);
    let spring = SpringModel::default();
    for d in [0.0, 0.001, 0.005, 0.02] {
        let c = contact(&pose, &Point::new(0.02, -0.03, 1.0 - 0.05 + d), 0.05, 0.0, &spring);
        assert!((c.penetration_m + d).abs() < 1e-12, "{d}: {}", c.penetration_m);
        assert!((c.force_n - 300.0 * d).abs() < 1e-9);
        assert!((c.force - Vector::new(0.0, 0.0, -300.0 * d)).norm() < 1e-9);
        assert!((c.nearest - Point::new(0.02, -0.03, 1.0)).norm() < 1e-12 && !c.at_edge);
    }
    let apart = contact(&pose, &Point::new(0.0, 0.0, 0.94), 0.05, 0.0, &spring);
    assert!(
        (apart.penetration_m - 0.01).abs() < 1e-12 && apart.force_n == 0.0 && apart.force == Vector::zeros()
    );
    // Damping adds while pressing in and never makes the ball stick while pulling out.
    let damped = SpringModel { damping_n_s_m: 10.0, ..spring };
    let c = contact(&pose, &Point::new(0.0, 0.0, 0.96), 0.05, -0.01, &damped);
    assert!((c.force_n - (3.0 + 0.1)).abs() < 1e-9);
    let c = contact(&pose, &Point::new(0.0, 0.0, 0.96), 0.05, 1.0, &damped);
    assert_eq!(c.force_n, 0.0);
    // Beside the back.
    assert!(contact(&pose, &Point::new(0.4, 0.0, 1.0), 0.05, 0.0, &spring).at_edge);
    // Far beside and behind the back's plane (x half-width 0.2): no contact — the distance is
    // to the rim, not along its normal. Within a radius of the rim it touches.
    let behind = contact(&pose, &Point::new(0.4, 0.0, 1.3), 0.05, 0.0, &spring);
    assert!(behind.at_edge && behind.force_n == 0.0 && behind.penetration_m > 0.3, "{behind:?}");
    let rim = contact(&pose, &Point::new(0.23, 0.0, 1.0), 0.05, 0.0, &spring);
    let gap = (Point::new(0.23, 0.0, 1.0) - rim.nearest).norm();
    assert!(rim.at_edge && (rim.penetration_m - (gap - 0.05)).abs() < 1e-12 && rim.force_n > 0.0, "{rim:?}");
    assert!(rim.force.x > 0.0 && rim.force.z.abs() < 1e-9, "pushed away from the rim: {rim:?}");
}

#[test]
fn contact_on_a_moving_curved_back_finds_the_analytic_point() {
    let cfg =
        BodyConfig { motion: WaistMotion::table1(Axes::Both, SpeedLevel::Higher), ..BodyConfig::default() };
    let body = Body::new(&cfg);
    let pose = body.surface_at(12.0);
    // Off the spine groove: its ~2 cm radius of curvature is narrower than the 5 cm ball, which
    // then touches the groove's flanks, nearer than the analytic point below its centre.
    let near = contact(
        &pose,
        &(pose.point(0.0, 0.2) + 0.046 * pose.normal(0.0, 0.2)),
        0.05,
        0.0,
        &SpringModel::default(),
    );
    assert!(near.penetration_m < -0.004 && near.uv[0].abs() > 1e-3);
    for &(u, v, d) in &[(0.05, 0.15, 0.004), (0.1, 0.35, 0.01), (-0.08, 0.45, 0.0), (0.06, 0.1, -0.02)] {
        let (p, n) = (pose.point(u, v), pose.normal(u, v));
        let c = contact(&pose, &(p + (0.05 - d) * n), 0.05, 0.0, &SpringModel::default());
        assert!((c.penetration_m + d).abs() < 1e-7, "{u} {v}: {}", c.penetration_m);
        assert!((c.nearest - p).norm() < 1e-6 && (c.uv[0] - u).abs() < 1e-5 && (c.uv[1] - v).abs() < 1e-5);
        assert!((c.force_n - 300.0 * d.max(0.0)).abs() < 1e-4);
    }
}

#[test]
fn a_ball_far_in_front_of_a_curved_back_touches_nothing() {
    // A retreating arm 30-60 cm in front of a bowed, twisted back: the projection can settle on
    // the back's flank, where the normal turns sideways and the ball lies "behind" it (a 20 N
    // spurious force tripped a stroke's retreat, the ball 60 cm from that point).
    let cfg =
        BodyConfig { motion: WaistMotion::table1(Axes::Both, SpeedLevel::Higher), ..BodyConfig::default() };
    let body = Body::new(&cfg);
    let spring = SpringModel::default();
    let mut checked = 0;
    for t in [0.0, 15.0, 30.0] {
        let pose = body.surface_at(t);
        for i in 0..=10 {
            for j in 0..=10 {
                for z in [0.45, 0.55, 0.65] {
                    let c = Point::new(-0.3 + 0.06 * i as f64, -0.3 + 0.06 * j as f64, z);
                    let hit = contact(&pose, &c, 0.05, 0.0, &spring);
                    assert_eq!(hit.force_n, 0.0, "t {t}: ball at {c:?}: {hit:?}");
                    checked += 1;
                }
            }
        }
    }
    assert_eq!(checked, 3 * 121 * 3);
    // The case seen: pitch+yaw/middle seed 118786 at 29.19 s, the ball retreating.
    use crate::eval::scenario::{Pattern, TrialKind, TrialSpec, trial_config};
    let spec = TrialSpec {
        kind: TrialKind::Success(Pattern { axes: Axes::Both, level: SpeedLevel::Middle }),
        mode: crate::eval::scenario::Mode::Strokerd,
        run: 15,
        seed: 118786,
    };
    let text = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../config/sim.toml"));
    let cfg = trial_config(&crate::config::Config::from_toml(text, "sim.toml").unwrap(), &spec);
    let world = crate::run::sim_setup::build_at(&cfg, 0, false).unwrap().world;
    // Along the ball's retreat from 29.10 s to 29.22 s (positions logged), 1 ms apart.
    let (a, b) = (Point::new(-0.05403, -0.036547, 0.604996), Point::new(-0.055479, -0.036468, 0.590609));
    let mut touched = Vec::new();
    for k in 0..=120 {
        let f = k as f64 / 120.0;
        let ball = a + (b - a) * f;
        let hit = contact(&world.body.surface_at(29.10 + 0.12 * f), &ball, world.ball_radius_m, 0.0, &spring);
        if hit.force_n > 0.0 {
            touched.push((k, hit.force_n, (ball - hit.nearest).norm()));
        }
    }
    assert!(touched.is_empty(), "force on a ball this far from the back (k, N, m): {touched:?}");
}

#[test]
fn the_body_renders_through_the_patch_interface() {
    use crate::camera::FrameSlot;
    use crate::camera::sim::render::{DepthRenderer, Patch, RenderConfig};
    let body = Body::new(&BodyConfig { seed: 4, ..BodyConfig::default() });
    let pose = body.surface_at(1.5);
    let mut r = DepthRenderer::new(&RenderConfig::d435_848x480());
    let mut slot = FrameSlot::new(848, 480);
    r.render(&[&pose as &dyn Patch], &[], 9, &mut slot.depth, &mut slot.labels);
    let intr = RenderConfig::d435_848x480().intrinsics;
    // The marker's centre projects onto a torso_back pixel at its depth (± noise and 1 mm steps).
    let m = body.marker_pose(1.5).translation.vector;
    let (px, py) =
        (intr.fx as f64 * m.x / m.z + intr.ppx as f64, intr.fy as f64 * m.y / m.z + intr.ppy as f64);
    let i = py as usize * 848 + px as usize;
    assert_eq!(slot.labels[i], 13);
    assert!(
        slot.depth[i] == 0 || (slot.depth[i] as f64 - 1000.0 * m.z).abs() < 8.0,
        "{} {}",
        slot.depth[i],
        m.z
    );
    let back = slot.labels.iter().filter(|&&l| l == 13).count();
    // About fx·fy·width·height/z² = 425² · 0.4 · 0.55 / 1² ≈ 40 k pixels.
    assert!((25_000..50_000).contains(&back), "{back}");
}

#[test]
fn the_row_path_equals_point_to_the_last_bit() {
    use super::body::ColumnTerms;
    let mut cfg = BodyConfig { seed: 7, ..BodyConfig::default() };
    cfg.motion =
        super::motion::WaistMotion::table1(super::motion::Axes::Both, super::motion::SpeedLevel::Higher);
    let body = Body::new(&cfg);
    let pose = body.surface_at(12.5);
    let ([u0, u1], [v0, v1]) = body.shape.uv_bounds();
    let us: Vec<f64> = (0..=40).map(|i| u0 + (u1 - u0) * i as f64 / 40.0).collect();
    let mut cols = vec![ColumnTerms::default(); us.len()];
    let mut out = vec![rt_core::Point::origin(); us.len()];
    for j in 0..=30 {
        let v = v0 + (v1 - v0) * j as f64 / 30.0;
        pose.point_row(&us, v, j == 0, &mut cols, &mut out);
        for (o, &u) in out.iter().zip(&us) {
            assert_eq!(*o, pose.point(u, v), "at ({u}, {v})");
        }
    }
}

/// RMS distance between the marker square's skin at `now` and `motion` applied to it at rest.
fn plate_rms(body: &Body, rest: &BodyPose, now: &BodyPose, motion: &Isometry3<f64>) -> f64 {
    let [u0, v0] = body.marker_uv;
    let mut sum = 0.0;
    for i in 0..7 {
        for j in 0..7 {
            let (u, v) = (u0 - 0.035 + 0.07 * i as f64 / 6.0, v0 - 0.035 + 0.07 * j as f64 / 6.0);
            sum += (now.point(u, v) - motion * rest.point(u, v)).norm_squared();
        }
    }
    (sum / 49.0).sqrt()
}

#[test]
fn the_marker_plate_follows_a_rigid_motion_as_the_surface_frame_and_a_twist_as_the_best_rigid_fit() {
    let body = Body::new(&quiet());
    let rest = body.surface_with(0.0, 0.0, 0.0);
    // A bow is rigid: the plate and the surface frame agree.
    let bow = body.surface_with(8f64.to_radians(), 0.0, 0.0);
    let (plate, frame) = (body.marker_plate_pose_on(&bow), body.marker_pose_on(&bow));
    assert!(plate.rotation.angle_to(&frame.rotation) < 1e-9, "{}", plate.rotation.angle_to(&frame.rotation));
    assert!((plate.translation.vector - frame.translation.vector).norm() < 1e-9);
    assert!(body.marker_plate_pose_on(&rest).rotation.angle_to(&body.marker_pose_on(&rest).rotation) < 1e-12);
    // A twist shears the skin under the marker: the plate turns about the normal by a fraction
    // of a degree against the surface frame, and it is the motion that fits the skin best.
    let tw = body.surface_with(0.0, 10f64.to_radians(), 0.0);
    let (plate, frame) = (body.marker_plate_pose_on(&tw), body.marker_pose_on(&tw));
    let r0 = body.marker_pose_on(&rest);
    let diff = (frame.rotation.inverse() * plate.rotation).scaled_axis().map(f64::to_degrees);
    println!("plate against surface frame at 10° of yaw: {diff:?} deg");
    assert!(diff.z.abs() > 0.2 && diff.z.abs() < 1.5, "about the normal: {diff:?}");
    assert!(diff.x.abs() < 0.5 * diff.z.abs() && diff.y.abs() < 0.5 * diff.z.abs(), "{diff:?}");
    let (plate_motion, frame_motion) = (plate * r0.inverse(), frame * r0.inverse());
    let (fit, surface) =
        (plate_rms(&body, &rest, &tw, &plate_motion), plate_rms(&body, &rest, &tw, &frame_motion));
    assert!(fit < surface, "plate {fit} m, surface frame {surface} m");
    assert!((body.marker_plate_pose(0.0).translation.vector - r0.translation.vector).norm() < 1e-3);
}
