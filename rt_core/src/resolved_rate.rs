//! Resolved-rate control of the ball (Whitney 1969): the joint velocities that move the ball
//! centre along its target's motion and close the remaining pose error, for the 8 whole-body
//! joints at once.
//!
//! Why not joint targets from full IK, each joint tracking its own: the joints respond at very
//! different speeds (the base accelerates at 0.05 m/s², the wrist ten times faster), so joints
//! chasing their own targets leave the ball off the path whenever the target turns. Here the
//! error is measured where it matters, at the ball, and every joint's share of closing it comes
//! from one weighted pseudo-inverse: a joint that lags shows up as ball error the others take up.
//!
//! q̇ = J⁺ [ṗ* + k·(p* − p); w_a·k·(a × a*)] + N·k_n·(q_n − q), with J⁺ = W⁻¹Jᵀ(JW⁻¹Jᵀ + λ²I)⁻¹
//! the weighted damped pseudo-inverse of the row-weighted task Jacobian J = S·J₀,
//! S = diag(1, 1, 1, w_a, w_a, w_a), and N = I − J⁺J its null-space projector (Siciliano &
//! Slotine 1991): the redundant joints are drawn toward a posture q_n without disturbing the ball.
//! The axis weight w_a (m/rad) decides the least-squares compromise when not all of the task can
//! be had (joints held at their caps or acceleration reach, the wrist near its flex-0
//! singularity): the ball's place is what the person feels and what a stroke is judged by, and
//! a sphere touches the same way whatever the hand's tilt.
//! Everything lives on the stack: no allocation.

use crate::error::{Error, check_range};
use crate::hsr_kinematics::HsrJoints;
use crate::whole_body_ik::{IkConfig, residual, task_jacobian, to_vec};
use crate::{Point, Real, Vector};
use nalgebra::{SMatrix, SVector};

/// Gains of the rate law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateGains {
    /// Pose-error gain k (1/s): the ball error decays as e^(−k·t) while no joint saturates.
    pub error: Real,
    /// Null-space gain k_n (1/s) toward the posture.
    pub posture: Real,
    /// Weight w_a of the approach-axis rows against the position rows (m/rad): 1 makes 1 rad of
    /// axis error cost as much as 1 m of ball error, 0.1 as much as 10 cm.
    pub axis_weight: Real,
}

impl RateGains {
    /// Checks both gains, naming the key.
    pub fn validate(&self) -> Result<(), Error> {
        check_range("robot.rate_error_gain", self.error, 0.0, 50.0, "0..=50 1/s")?;
        check_range("robot.rate_posture_gain", self.posture, 0.0, 50.0, "0..=50 1/s")?;
        check_range("robot.rate_axis_weight", self.axis_weight, 0.01, 10.0, "0.01..=10 m/rad")
    }
}

/// The joint velocities (whole-body order, m/s or rad/s) that move the ball from joints `q`
/// toward `target` with the palm along `axis`, the target centre itself moving at
/// `target_velocity` (m/s), with redundancy resolved toward `posture`.
pub fn joint_velocities(
    cfg: &IkConfig,
    q: &HsrJoints,
    target: &Point,
    axis: &Vector,
    target_velocity: &Vector,
    posture: &HsrJoints,
    gains: &RateGains,
) -> Result<[Real; 8], Error> {
    joint_velocities_with(cfg, q, target, axis, target_velocity, posture, gains, &[None; 8])
}

/// [`joint_velocities`] with some joints held at given velocities (`fixed[k]`, e.g. a joint
/// capped before its limit): their motion is moved to the task side, q̇_f, and the free joints
/// alone close what is left, J_free q̇_free = task − J_f q̇_f (the saturation step of Flacco,
/// De Luca & Khatib's SNS, 2012). Capping a joint after the solve instead leaves its share of
/// the motion undone: the ball stops short and a lift-off at the lower back never arrived.
#[allow(clippy::too_many_arguments)]
pub fn joint_velocities_with(
    cfg: &IkConfig,
    q: &HsrJoints,
    target: &Point,
    axis: &Vector,
    target_velocity: &Vector,
    posture: &HsrJoints,
    gains: &RateGains,
    fixed: &[Option<Real>; 8],
) -> Result<[Real; 8], Error> {
    Ok(rate_parts(cfg, q, target, axis, target_velocity, posture, gains, fixed)?.sum())
}

/// The two parts of the rate law's joint velocities: what moves the ball (the fixed joints'
/// velocities included) and the null-space pull toward the posture, which does not.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateParts {
    /// J⁺ [ṗ* + k·e; k·(a × a*)] (free joints) and the held velocities (fixed joints).
    pub task: [Real; 8],
    /// N·k_n·(q_n − q) (zero on the fixed joints).
    pub posture: [Real; 8],
}

impl RateParts {
    /// task + posture: the rate law's joint velocities.
    pub fn sum(&self) -> [Real; 8] {
        std::array::from_fn(|k| self.task[k] + self.posture[k])
    }

    /// task + α·posture with the largest α in [0, 1] that keeps every joint within `limit`; when
    /// the task alone does not fit, the task scaled down uniformly (α = 0). The posture is what
    /// gives way first: scaling their sum slows the ball on its path for the sake of a posture
    /// the null space can still reach later. (Measured only together with the banded model
    /// support: 43 of 48 strokes within 3 cm against 41 of 48, runs 0-5 of the 9 patterns.)
    pub fn combine(&self, limit: &[Real; 8]) -> [Real; 8] {
        let mut alpha: Real = 1.0;
        for ((&t, &p), l) in self.task.iter().zip(&self.posture).zip(limit) {
            let l = l.max(1e-12);
            if (t + p).abs() <= l {
                continue;
            }
            if t.abs() >= l {
                alpha = 0.0;
                break;
            }
            // |t + α p| = l on the side p pushes toward.
            alpha = alpha.min(((l.copysign(p) - t) / p).clamp(0.0, 1.0));
        }
        let mut v: [Real; 8] = std::array::from_fn(|k| self.task[k] + alpha * self.posture[k]);
        scale_into(&mut v, limit);
        v
    }
}

/// [`joint_velocities_with`], its task and posture parts apart ([`RateParts::combine`]).
#[allow(clippy::too_many_arguments)]
pub fn rate_parts(
    cfg: &IkConfig,
    q: &HsrJoints,
    target: &Point,
    axis: &Vector,
    target_velocity: &Vector,
    posture: &HsrJoints,
    gains: &RateGains,
    fixed: &[Option<Real>; 8],
) -> Result<RateParts, Error> {
    gains.validate()?;
    let finite = |v: &Vector| v.iter().all(|x| x.is_finite());
    if !(crate::cloud::is_finite(target) && finite(axis) && finite(target_velocity) && axis.norm() > 1e-9) {
        return Err(Error::NonFinite { what: "rate target" });
    }
    if fixed.iter().flatten().any(|v| !v.is_finite()) {
        return Err(Error::NonFinite { what: "fixed joint velocity" });
    }
    let axis = axis.normalize();
    let qv = to_vec(q);
    let (e, jac) = weighted_task(cfg, q, &qv, target, &axis, gains.axis_weight);
    let (mut w, mut q_fixed) = (cfg.weights.map(|w| 1.0 / w), SVector::<Real, 8>::zeros());
    for (k, f) in fixed.iter().enumerate() {
        if let Some(v) = f {
            (w[k], q_fixed[k]) = (0.0, *v);
        }
    }
    let w_inv = SMatrix::<Real, 8, 8>::from_diagonal(&SVector::from(w));
    let a = jac * w_inv * jac.transpose() + SMatrix::<Real, 6, 6>::identity() * (cfg.damping * cfg.damping);
    let chol = a.cholesky().ok_or(Error::NonFinite { what: "rate Jacobian" })?;
    let mut task = e * gains.error - jac * q_fixed;
    for i in 0..3 {
        task[i] += target_velocity[i];
    }
    let qdot_task = w_inv * jac.transpose() * chol.solve(&task);
    let null = SMatrix::<Real, 8, 8>::identity() - w_inv * jac.transpose() * chol.solve(&jac);
    let mut pull = (to_vec(posture) - qv) * gains.posture;
    for (k, f) in fixed.iter().enumerate() {
        if f.is_some() {
            pull[k] = 0.0;
        }
    }
    let mut task = qdot_task;
    let mut pull = null * pull;
    for (k, f) in fixed.iter().enumerate() {
        if let Some(v) = f {
            (task[k], pull[k]) = (*v, 0.0);
        }
    }
    if task.iter().chain(pull.iter()).any(|v| !v.is_finite()) {
        return Err(Error::NonFinite { what: "rate joint velocities" });
    }
    Ok(RateParts { task: task.into(), posture: pull.into() })
}

/// The task residual [p* − p; a × a*] and its Jacobian with the axis rows scaled by `w_a`
/// (S·e, S·J₀ of the module's rate law).
fn weighted_task(
    cfg: &IkConfig,
    q: &HsrJoints,
    qv: &SVector<Real, 8>,
    target: &Point,
    axis: &Vector,
    w_a: Real,
) -> (SVector<Real, 6>, SMatrix<Real, 6, 8>) {
    let mut e = residual(q, cfg, target, axis);
    let mut jac = task_jacobian(qv, q, cfg, target, axis);
    for i in 3..6 {
        e[i] *= w_a;
        jac.row_mut(i).scale_mut(w_a);
    }
    (e, jac)
}

/// Scales `qdot` down uniformly until every joint is within `limit` (per joint, > 0): the ball
/// keeps its direction of motion, only slower.
pub fn scale_into(qdot: &mut [Real; 8], limit: &[Real; 8]) -> Real {
    let worst = qdot.iter().zip(limit).fold(1.0, |m: Real, (v, l)| m.max(v.abs() / l.max(1e-12)));
    for v in qdot.iter_mut() {
        *v /= worst;
    }
    1.0 / worst
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::whole_body_ik::ball_pose;

    fn stroke_pose() -> HsrJoints {
        HsrJoints {
            odom_x: 0.3,
            arm_lift: 0.4,
            arm_flex: -1.2,
            arm_roll: 0.1,
            wrist_flex: -0.5,
            ..Default::default()
        }
    }

    /// Integrating the rate law at 100 Hz brings the ball onto a target 3 cm away and keeps it
    /// on a target moving at 5 cm/s (the feed-forward), with the error decaying at the gain.
    #[test]
    fn converges_and_follows_a_moving_target() {
        let cfg = IkConfig::default();
        let gains = RateGains { error: 5.0, posture: 1.0, axis_weight: 1.0 };
        let mut q = stroke_pose();
        let (p0, a0) = ball_pose(&q, &cfg.ball_in_hand);
        let vel = Vector::new(0.0, 0.0, -0.05);
        let start = p0 + Vector::new(0.0, 0.03, 0.0);
        let dt = 0.01;
        let mut errs = Vec::new();
        for k in 0..200 {
            let target = start + vel * (k as Real * dt);
            let qdot = joint_velocities(&cfg, &q, &target, &a0, &vel, &stroke_pose(), &gains).unwrap();
            let mut w = q.whole_body();
            for i in 0..8 {
                w[i] += qdot[i] * dt;
            }
            q = q.with_whole_body(&w);
            let target_next = start + vel * ((k + 1) as Real * dt);
            errs.push((ball_pose(&q, &cfg.ball_in_hand).0 - target_next).norm());
        }
        assert!(errs[0] < 0.03 && errs[0] > 0.02, "first step closes k·dt of the error: {}", errs[0]);
        assert!(errs[100] < 0.03 * (-4.0f64).exp(), "decays at about the gain: {}", errs[100]);
        assert!(errs[199] < 1e-3, "follows the moving target: {}", errs[199]);
        let (_, a) = ball_pose(&q, &cfg.ball_in_hand);
        assert!(a.angle(&a0) < 0.01, "keeps the approach axis");
    }

    /// A joint held at a velocity (here the lift, stopped before its limit) keeps it, and the
    /// free joints still move the ball as asked; the lift's share is not lost.
    #[test]
    fn a_held_joint_keeps_its_velocity_and_the_others_take_its_share() {
        let cfg = IkConfig::default();
        let gains = RateGains { error: 0.0, posture: 1.0, axis_weight: 1.0 };
        let q = stroke_pose();
        let (p, a) = ball_pose(&q, &cfg.ball_in_hand);
        let vel = Vector::new(0.0, 0.0, -0.05); // straight down: the lift's own direction
        let moved = |qdot: &[Real; 8]| {
            let dt = 1e-4;
            let mut w = q.whole_body();
            for i in 0..8 {
                w[i] += qdot[i] * dt;
            }
            (ball_pose(&q.with_whole_body(&w), &cfg.ball_in_hand).0 - p) / dt
        };
        let free = joint_velocities(&cfg, &q, &p, &a, &vel, &q, &gains).unwrap();
        assert!(free[3] < -1e-3, "unheld, the lift goes down: {free:?}");
        for hold in [0.0, -0.005] {
            let mut fixed = [None; 8];
            fixed[3] = Some(hold);
            let held = joint_velocities_with(&cfg, &q, &p, &a, &vel, &q, &gains, &fixed).unwrap();
            assert_eq!(held[3], hold);
            let v = moved(&held);
            assert!((v - vel).norm() < 0.05 * vel.norm(), "hold {hold}: ball moves at {v:?}, want {vel:?}");
            // Capping after the solve instead leaves the ball short of it.
            let mut capped = free;
            capped[3] = hold;
            assert!((moved(&capped) - vel).norm() > 2.0 * (v - vel).norm(), "hold {hold}");
        }
        let mut bad = [None; 8];
        bad[1] = Some(Real::NAN);
        assert!(joint_velocities_with(&cfg, &q, &p, &a, &vel, &q, &gains, &bad).is_err());
    }

    /// The null-space term moves the redundant joints toward the posture and leaves the ball.
    #[test]
    fn posture_term_does_not_move_the_ball() {
        let cfg = IkConfig::default();
        let q = stroke_pose();
        let (p, a) = ball_pose(&q, &cfg.ball_in_hand);
        let posture = HsrJoints { arm_roll: 0.4, ..q };
        let gains = RateGains { error: 0.0, posture: 1.0, axis_weight: 1.0 };
        let qdot = joint_velocities(&cfg, &q, &p, &a, &Vector::zeros(), &posture, &gains).unwrap();
        assert!(qdot.iter().any(|v| v.abs() > 1e-3), "something moves: {qdot:?}");
        let mut w = q.whole_body();
        for i in 0..8 {
            w[i] += qdot[i] * 1e-3;
        }
        let (p1, a1) = ball_pose(&q.with_whole_body(&w), &cfg.ball_in_hand);
        assert!((p1 - p).norm() < 1e-6 && a1.angle(&a) < 1e-5, "ball still: {}", (p1 - p).norm());
    }

    #[test]
    fn rejects_bad_input_and_scales_uniformly() {
        let cfg = IkConfig::default();
        let q = stroke_pose();
        let (p, a) = ball_pose(&q, &cfg.ball_in_hand);
        let g = RateGains { error: 1.0, posture: 0.0, axis_weight: 1.0 };
        let nan = Point::new(Real::NAN, 0.0, 0.0);
        assert!(matches!(
            joint_velocities(&cfg, &q, &nan, &a, &Vector::zeros(), &q, &g),
            Err(Error::NonFinite { .. })
        ));
        let bad = RateGains { error: -1.0, ..g };
        assert!(matches!(
            joint_velocities(&cfg, &q, &p, &a, &Vector::zeros(), &q, &bad),
            Err(Error::InvalidConfig { .. })
        ));
        let mut v = [0.2, -0.1, 0.0, 0.0, 0.6, 0.0, 0.0, 0.0];
        let f = scale_into(&mut v, &[0.1; 8]);
        assert!(
            (f - 1.0 / 6.0).abs() < 1e-12 && (v[4] - 0.1).abs() < 1e-12 && (v[0] - 0.2 / 6.0).abs() < 1e-12
        );
        let mut slow = [0.01; 8];
        assert_eq!(scale_into(&mut slow, &[0.1; 8]), 1.0);
    }

    /// With joints held, the 5-D task cannot all be had; a light axis weight spends the free
    /// joints on the ball's place (what the person feels), a heavy one on the palm's tilt. With
    /// every joint free both do the whole task.
    #[test]
    fn a_light_axis_weight_keeps_the_ball_when_not_all_of_the_task_fits() {
        let cfg = IkConfig::default();
        let q = stroke_pose();
        let (p, a) = ball_pose(&q, &cfg.ball_in_hand);
        let target = p + Vector::new(0.01, 0.02, -0.01);
        let perp = nalgebra::Unit::new_normalize(a.cross(&Vector::y()));
        let tilted = nalgebra::Rotation3::from_axis_angle(&perp, 0.1) * a;
        let mut held = [None; 8];
        for k in [0, 1, 2, 3, 6, 7] {
            held[k] = Some(0.0);
        }
        // How far the step's change of the position and axis errors misses what the rate law
        // asks of them, ė = −k·e (per second).
        let miss = |w_a: Real, fixed: &[Option<Real>; 8]| {
            let g = RateGains { error: 1.0, posture: 0.0, axis_weight: w_a };
            let qdot =
                joint_velocities_with(&cfg, &q, &target, &tilted, &Vector::zeros(), &q, &g, fixed).unwrap();
            let dt = 1e-4;
            let mut w = q.whole_body();
            for i in 0..8 {
                w[i] += qdot[i] * dt;
            }
            let e0 = residual(&q, &cfg, &target, &tilted);
            let e1 = residual(&q.with_whole_body(&w), &cfg, &target, &tilted);
            let d = (e1 - e0) / dt + e0 * g.error;
            (d.fixed_rows::<3>(0).norm(), d.fixed_rows::<3>(3).norm())
        };
        let (heavy_p, heavy_a) = miss(1.0, &held);
        let (light_p, light_a) = miss(0.1, &held);
        assert!(light_p < 0.8 * heavy_p, "the ball's error closes as asked: {light_p} vs {heavy_p}");
        assert!(heavy_a < light_a, "the axis pays for it: {heavy_a} vs {light_a}");
        // All free: the ball's error closes as asked at either weight; the light axis closes at
        // 85 % of its rate (the damping λ weighs more against lighter rows).
        for (w_a, axis_share) in [(1.0, 0.02), (0.1, 0.2)] {
            let (fp, fa) = miss(w_a, &[None; 8]);
            assert!(fp < 0.02 * 0.0245 && fa < axis_share * 0.1, "all free, w_a {w_a}: {fp} {fa}");
        }
        let bad = RateGains { error: 1.0, posture: 0.0, axis_weight: 0.0 };
        assert!(matches!(bad.validate(), Err(Error::InvalidConfig { key: "robot.rate_axis_weight", .. })));
    }

    /// The posture gives way before the task: a saturating sum keeps the whole task part and as
    /// much posture as fits; a task that alone exceeds a limit is scaled uniformly, no posture.
    #[test]
    fn the_posture_yields_before_the_task_is_slowed() {
        let limit = [0.1; 8];
        let fits = RateParts { task: [0.05; 8], posture: [0.01; 8] };
        assert!(fits.combine(&limit).iter().all(|v| (v - 0.06).abs() < 1e-12));
        // Joint 3's sum 0.05 + 0.1 exceeds 0.1: α = 0.5 keeps it at the limit; joint 4 pulls the
        // other way and is not what binds.
        let mut task = [0.0; 8];
        let mut posture = [0.0; 8];
        (task[3], posture[3], task[4], posture[4]) = (0.05, 0.1, 0.02, -0.5);
        let v = RateParts { task, posture }.combine(&limit);
        // Joint 4: 0.02 − 0.5 α must fit too: α ≤ 0.24, the tighter one.
        assert!((v[4] + 0.1).abs() < 1e-12 && (v[3] - (0.05 + 0.1 * 0.24)).abs() < 1e-12, "{v:?}");
        // The task alone too fast: scaled down, the posture dropped.
        task[3] = 0.2;
        let v = RateParts { task, posture }.combine(&limit);
        assert!((v[3] - 0.1).abs() < 1e-12 && (v[4] - 0.01).abs() < 1e-12, "{v:?}");
    }
}
