//! ICP's motion prior (`rt_core::icp::prior`) on the geometry it is for: a half-cylinder
//! "back" whose point-to-plane problem barely pins the slide about its own axis. Each frame
//! sees the same still surface with fresh depth noise (8 mm along the view ray, 2× the
//! D435's at 1 m) and is aligned from the previous estimate, as the tracker does. The prior
//! must hold the estimate where the surface is (a smaller frame-to-frame turn about the axis
//! than without it) and must leave a motion the data do pin (a 1 cm move toward the camera)
//! to the data.

use nalgebra::{Isometry3, Translation3};
use rt_core::clock::NoClock;
use rt_core::icp::prior::MotionPrior;
use rt_core::icp::{Icp, IcpConfig, Kernel, Objective};
use rt_core::{Point, Real, Vector};

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> Real {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as Real / (1u64 << 53) as Real
    }
    fn normal(&mut self) -> Real {
        let (u, v) = (self.next().max(1e-300), self.next());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// Nearly half a cylinder about the camera's y axis (the spine), its nearest line 1 m from the
/// camera, ±60° around and 0.3 m tall, every 5 mm: points and outward normals. The radius
/// grows 8 % a radian² away from the middle (a back is flatter than a cylinder) and the back
/// bows 0.3 m⁻¹ along the spine, so the turn about the axis is pinned, weakly: the direction
/// the prior is for.
fn cylinder() -> (Vec<Point>, Vec<Vector>) {
    let zc = 1.15;
    let r = |a: Real| 0.15 * (1.0 + 0.08 * a * a);
    let dr = |a: Real| 0.15 * 0.16 * a;
    let (mut p, mut n) = (Vec::new(), Vec::new());
    for i in 0..60 {
        let y = -0.15 + i as Real * 0.005;
        for j in 0..42 {
            let a = (-60.0 + j as Real * (120.0 / 41.0)).to_radians();
            let (s, c) = a.sin_cos();
            p.push(Point::new(r(a) * s, y, zc - r(a) * c + 0.3 * y * y));
            // ∂/∂a = (r' s + r c, 0, r s − r' c), ∂/∂y = (0, 1, 0.6 y): their cross product,
            // turned outward (toward the camera).
            let (tx, tz) = (dr(a) * s + r(a) * c, r(a) * s - dr(a) * c);
            n.push(Vector::new(tz, 0.6 * y * tx, -tx).normalize());
        }
    }
    (p, n)
}

/// The surface seen once: every point moved by `truth`, noise along its view ray.
fn observe(p: &[Point], truth: &Isometry3<Real>, sigma: Real, rng: &mut Rng) -> Vec<Point> {
    p.iter()
        .map(|x| {
            let y = truth * x;
            let ray = y.coords.normalize();
            y + ray * (sigma * rng.normal())
        })
        .collect()
}

fn icp(p: &[Point], n: &[Vector], prior: MotionPrior) -> Icp {
    let mut cfg = IcpConfig {
        objective: Objective::PointToPlane,
        kernel: Kernel::GemanMcClure { sigma: 0.01 },
        max_iterations: 10,
        prior,
        ..IcpConfig::default()
    };
    cfg.index.max_distance_m = 0.025;
    cfg.index.cell_m = 0.005;
    Icp::new(&cfg, p, n).expect("icp")
}

/// Frame-to-frame turns about the axis (deg) over `frames` noisy views of the still surface,
/// each aligned from the previous estimate, and the final estimate.
fn follow(prior: MotionPrior, frames: usize) -> (Vec<Real>, Isometry3<Real>) {
    let (p, n) = cylinder();
    let mut icp = icp(&p, &n, prior);
    let mut rng = Rng(7);
    let mut t = Isometry3::identity();
    let mut turns = Vec::new();
    for _ in 0..frames {
        let q = observe(&p, &Isometry3::identity(), 0.008, &mut rng);
        let next = icp.step(&q, &t, &NoClock).expect("step").transform;
        turns.push((next.rotation * t.rotation.inverse()).angle().to_degrees());
        t = next;
    }
    (turns, t)
}

fn rms(v: &[Real]) -> Real {
    (v.iter().map(|x| x * x).sum::<Real>() / v.len() as Real).sqrt()
}

#[test]
fn the_prior_steadies_the_slide_the_data_barely_pin() {
    let (off, t_off) = follow(MotionPrior::default(), 40);
    // 2 °/s and 2 cm/s at 30 fps (the default frame interval).
    let on_prior = MotionPrior { rad_s: 2.0_f64.to_radians(), m_s: 0.02 };
    let (on, t_on) = follow(on_prior, 40);
    let (a, b) = (rms(&off), rms(&on));
    println!(
        "frame-to-frame turn rms: {a:.4}° without, {b:.4}° with the prior; final turn {:.3}° / {:.3}°",
        t_off.rotation.angle().to_degrees(),
        t_on.rotation.angle().to_degrees()
    );
    // Measured: 8.55° without (the estimate slides 54° off in 40 frames), 0.014° with.
    assert!(b < 0.1 * a, "a tenth of the jitter at most: {b} vs {a}");
    assert!(t_on.rotation.angle().to_degrees() < 0.1, "and no slide: {t_on:?}");
}

#[test]
fn a_move_the_data_pin_is_followed_with_the_prior_on() {
    let (p, n) = cylinder();
    let prior = MotionPrior { rad_s: 2.0_f64.to_radians(), m_s: 0.02 };
    let mut icp = icp(&p, &n, prior);
    let mut rng = Rng(11);
    // 1 cm toward the camera in one frame (0.3 m/s: fifteen times the prior's σ).
    let truth = Isometry3::from_parts(Translation3::new(0.0, 0.0, -0.01), Default::default());
    let mut t = Isometry3::identity();
    for _ in 0..5 {
        let q = observe(&p, &truth, 0.002, &mut rng);
        t = icp.step(&q, &t, &NoClock).expect("step").transform;
    }
    let err = (t.translation.vector - truth.translation.vector).norm();
    println!("after 5 frames: {:.2} mm off the true 1 cm move", err * 1e3);
    assert!(err < 1e-3, "the data win where they pin the pose: {err}");
}
