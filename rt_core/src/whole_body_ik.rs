//! Whole-body inverse kinematics of the HSR-B for the ball contact pose: the 8 joints the
//! controllers move (odom_x, odom_y, odom_t, arm_lift, arm_flex, arm_roll, wrist_flex,
//! wrist_roll) so that the ball centre is at a target point and the palm's approach axis
//! (hand_palm_link z) along a target direction — 5 constraints, 8 unknowns.
//!
//! Damped least squares (Wampler 1986 / Nakamura 1986) with joint weights W:
//! Δq = W⁻¹Jᵀ (J W⁻¹ Jᵀ + λ² I)⁻¹ e, where e stacks the position error and the axis error
//! a × a*; heavier weights on the base make the arm do the small motions. Joint limits are
//! enforced by projection after each step; the Jacobian is by central differences of
//! [`hand_palm_pose`] (16 forward kinematics per iteration). Bounded: at most `max_iterations`.
//! A target that cannot be reached within tolerance is an error carrying the residual, never a
//! silently clamped solution. Everything lives on the stack: no allocation.

use crate::error::{Error, check_range};
use crate::hsr_kinematics::{HsrJoints, WHOLE_BODY_LIMITS, hand_palm_pose};
use crate::{Point, Real, Vector};
use nalgebra::{Isometry3, SMatrix, SVector};

/// IK parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkConfig {
    /// Ball centre in hand_palm_link (m): where the ball sits in the hand.
    pub ball_in_hand: [Real; 3],
    /// Per-joint weights (base x, y, θ, arm lift, flex, roll, wrist flex, roll): larger = moves
    /// less. Defaults prefer the arm over the base (the HSR's own pseudo end-effector
    /// controller weighs the base 30–200 against the arm's 1–5).
    pub weights: [Real; 8],
    /// Damping λ.
    pub damping: Real,
    /// Iteration cap.
    pub max_iterations: usize,
    /// Position tolerance (m).
    pub position_tolerance_m: Real,
    /// Approach-axis tolerance (rad).
    pub axis_tolerance_rad: Real,
}

impl Default for IkConfig {
    fn default() -> Self {
        Self {
            ball_in_hand: [0.0, 0.0, 0.06],
            weights: [30.0, 30.0, 30.0, 5.0, 1.0, 1.0, 1.0, 1.0],
            damping: 0.02,
            max_iterations: 60,
            position_tolerance_m: 5e-4,
            axis_tolerance_rad: 0.5f64.to_radians(),
        }
    }
}

impl IkConfig {
    /// Checks every value, naming the key.
    pub fn validate(&self) -> Result<(), Error> {
        for w in self.weights {
            check_range("ik.weights", w, 1e-3, 1e6, "1e-3..=1e6")?;
        }
        check_range("ik.damping", self.damping, 1e-6, 10.0, "1e-6..=10")?;
        check_range("ik.max_iterations", self.max_iterations as f64, 1.0, 1000.0, "1..=1000")?;
        check_range("ik.position_tolerance_m", self.position_tolerance_m, 1e-6, 0.05, "1e-6..=0.05 m")?;
        check_range("ik.axis_tolerance_rad", self.axis_tolerance_rad, 1e-6, 0.5, "1e-6..=0.5 rad")?;
        for c in self.ball_in_hand {
            check_range("ik.ball_in_hand", c, -0.5, 0.5, "-0.5..=0.5 m")?;
        }
        Ok(())
    }
}

/// A solution and how good it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkReport {
    /// The joints.
    pub joints: HsrJoints,
    /// Remaining position error (m).
    pub position_error_m: Real,
    /// Remaining approach-axis error (rad).
    pub axis_error_rad: Real,
    /// Iterations used.
    pub iterations: usize,
}

pub(crate) fn to_vec(j: &HsrJoints) -> SVector<Real, 8> {
    SVector::from(j.whole_body())
}

fn from_vec(q: &SVector<Real, 8>, head: &HsrJoints) -> HsrJoints {
    head.with_whole_body(&(*q).into())
}

/// Ball centre and approach axis (palm z) for joints `j`.
pub fn ball_pose(j: &HsrJoints, ball_in_hand: &[Real; 3]) -> (Point, Vector) {
    let hand: Isometry3<Real> = hand_palm_pose(j);
    (hand * Point::new(ball_in_hand[0], ball_in_hand[1], ball_in_hand[2]), hand.rotation * Vector::z())
}

/// The residual e = [p* − p; a × a*] (6).
pub(crate) fn residual(j: &HsrJoints, cfg: &IkConfig, target: &Point, axis: &Vector) -> SVector<Real, 6> {
    let (p, a) = ball_pose(j, &cfg.ball_in_hand);
    let dp = target - p;
    let da = a.cross(axis);
    SVector::from([dp.x, dp.y, dp.z, da.x, da.y, da.z])
}

fn clamp_to_limits(q: &mut SVector<Real, 8>) {
    for (k, (_, lo, hi, _)) in WHOLE_BODY_LIMITS.iter().enumerate() {
        q[k] = q[k].clamp(*lo, *hi);
    }
}

/// Solves for the ball at `target` with the palm's approach axis along `axis`, starting from
/// `seed` (usually the current joints; its head pan/tilt are kept).
pub fn solve(cfg: &IkConfig, seed: &HsrJoints, target: &Point, axis: &Vector) -> Result<IkReport, Error> {
    solve_inner(cfg, seed, target, axis, None)
}

/// A secondary task for the 3 redundant degrees of freedom: pull toward a nominal posture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Posture {
    /// The posture the redundant joints return to (only its whole-body joints are used).
    pub nominal: HsrJoints,
    /// Fraction of the distance to `nominal` closed per iteration, in the null space (0..=1).
    pub gain: Real,
}

/// As [`solve`], for a target that moves a little every call: seeded at the previous solution
/// so that the joint target is a continuous function of the Cartesian one, with at least one
/// Newton step per call (a target that moved less than the tolerance still moves the joints,
/// so their velocity is not quantised), and the redundant joints pulled toward
/// `posture.nominal` through the null-space projector N = I − J⁺J (Siciliano & Slotine 1991),
/// which keeps them from drifting along the null space over many calls without disturbing the
/// task to first order.
pub fn solve_tracking(
    cfg: &IkConfig,
    previous: &HsrJoints,
    target: &Point,
    axis: &Vector,
    posture: &Posture,
) -> Result<IkReport, Error> {
    check_range("ik posture gain", posture.gain, 0.0, 1.0, "0..=1")?;
    solve_inner(cfg, previous, target, axis, Some(posture))
}

fn solve_inner(
    cfg: &IkConfig,
    seed: &HsrJoints,
    target: &Point,
    axis: &Vector,
    posture: Option<&Posture>,
) -> Result<IkReport, Error> {
    cfg.validate()?;
    if !(crate::cloud::is_finite(target) && axis.iter().all(|v| v.is_finite()) && axis.norm() > 1e-9) {
        return Err(Error::NonFinite { what: "IK target" });
    }
    let axis = axis.normalize();
    let mut q = to_vec(seed);
    clamp_to_limits(&mut q);
    let w_inv = SMatrix::<Real, 8, 8>::from_diagonal(&SVector::from(cfg.weights.map(|w| 1.0 / w)));
    let mut iterations = 0;
    let errors = |q: &SVector<Real, 8>| {
        let e = residual(&from_vec(q, seed), cfg, target, &axis);
        let pos = SVector::<Real, 3>::new(e[0], e[1], e[2]).norm();
        let (_, a) = ball_pose(&from_vec(q, seed), &cfg.ball_in_hand);
        (e, pos, a.angle(&axis))
    };
    let min_iterations = usize::from(posture.is_some());
    let (mut e, mut pos, mut ang) = errors(&q);
    while iterations < cfg.max_iterations
        && (iterations < min_iterations || pos > cfg.position_tolerance_m || ang > cfg.axis_tolerance_rad)
    {
        iterations += 1;
        let jac = task_jacobian(&q, seed, cfg, target, &axis);
        let Some(dq) = limited_step(&jac, &w_inv, &q, &e, cfg.damping, posture.filter(|_| iterations == 1))
        else {
            break;
        };
        q += dq;
        clamp_to_limits(&mut q);
        (e, pos, ang) = errors(&q);
    }
    let joints = from_vec(&q, seed);
    if pos > cfg.position_tolerance_m || ang > cfg.axis_tolerance_rad {
        return Err(Error::IkInfeasible { position_error_m: pos, axis_error_rad: ang });
    }
    Ok(IkReport { joints, position_error_m: pos, axis_error_rad: ang, iterations })
}

/// Within this share of a joint's range from a limit, the null-space pull also pushes it back …
const LIMIT_MARGIN_SHARE: Real = 0.08;
/// … by this fraction of its depth into that margin per call: the redundant joints (the base
/// above all) take over before the arm runs into a limit (a pinned arm_flex and arm_roll left
/// the approach axis 0.67° off, beyond tolerance, in pitch+yaw/higher).
const LIMIT_PUSH_GAIN: Real = 0.2;

/// How far each joint is inside its limit margin, signed away from the limit (0 outside it).
fn limit_push(q: &SVector<Real, 8>) -> SVector<Real, 8> {
    SVector::from_fn(|k, _| {
        let (_, lo, hi, _) = WHOLE_BODY_LIMITS[k];
        if !(lo.is_finite() && hi.is_finite()) {
            return 0.0;
        }
        let m = LIMIT_MARGIN_SHARE * (hi - lo);
        if q[k] < lo + m {
            lo + m - q[k]
        } else if q[k] > hi - m {
            hi - m - q[k]
        } else {
            0.0
        }
    })
}

/// One damped least-squares step Δq = J⁺e with J⁺ = W⁻¹Jᵀ(JW⁻¹Jᵀ + λ²I)⁻¹, plus the posture
/// pull N (q_nominal − q)·gain when given, with the clamping loop of Baerlocher & Boulic (2004):
/// a joint already at a limit that the step would push further out is locked (its column of
/// W⁻¹ zeroed) and the step solved again, so the other joints take over its share in the same
/// iteration. Clamping after an unlocked step instead throws that share away every iteration,
/// and with a cheap joint (arm_flex) pinned the residual shrinks too slowly to converge. At most
/// 8 re-solves (one per joint); None when the system is singular.
fn limited_step(
    jac: &SMatrix<Real, 6, 8>,
    w_inv: &SMatrix<Real, 8, 8>,
    q: &SVector<Real, 8>,
    e: &SVector<Real, 6>,
    damping: Real,
    posture: Option<&Posture>,
) -> Option<SVector<Real, 8>> {
    const AT_LIMIT: Real = 1e-9;
    let mut w = *w_inv;
    loop {
        let a = jac * w * jac.transpose() + SMatrix::<Real, 6, 6>::identity() * (damping * damping);
        let chol = a.cholesky()?;
        let mut dq = w * jac.transpose() * chol.solve(e);
        // The posture pull in the first step only (the caller decides): N is exact only without
        // damping, so pulling in every step would leave a residual of the pull's size in the task.
        if let Some(p) = posture {
            let null = SMatrix::<Real, 8, 8>::identity() - w * jac.transpose() * chol.solve(jac);
            // Locked joints take no part in the pull either.
            let pull = (to_vec(&p.nominal) - q) * p.gain + limit_push(q) * LIMIT_PUSH_GAIN;
            dq += null * pull.component_mul(&w.diagonal().map(|x| Real::from(x > 0.0)));
        }
        let mut locked = false;
        for (k, (_, lo, hi, _)) in WHOLE_BODY_LIMITS.iter().enumerate() {
            let out = (q[k] <= lo + AT_LIMIT && dq[k] < 0.0) || (q[k] >= hi - AT_LIMIT && dq[k] > 0.0);
            if out && w[(k, k)] > 0.0 {
                w[(k, k)] = 0.0;
                locked = true;
            }
        }
        if !locked {
            return Some(dq);
        }
    }
}

/// Jacobian of the task (the residual's negative), by central differences.
pub(crate) fn task_jacobian(
    q: &SVector<Real, 8>,
    head: &HsrJoints,
    cfg: &IkConfig,
    target: &Point,
    axis: &Vector,
) -> SMatrix<Real, 6, 8> {
    let h = 1e-6;
    let mut jac = SMatrix::<Real, 6, 8>::zeros();
    for k in 0..8 {
        let (mut qp, mut qm) = (*q, *q);
        qp[k] += h;
        qm[k] -= h;
        let d = (residual(&from_vec(&qm, head), cfg, target, axis)
            - residual(&from_vec(&qp, head), cfg, target, axis))
            / (2.0 * h);
        jac.set_column(k, &d);
    }
    jac
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reachable(seed: u64) -> HsrJoints {
        let mut s = seed;
        let mut r = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 11) as Real) / ((1u64 << 53) as Real)
        };
        HsrJoints {
            odom_x: 0.3 * r() - 0.15,
            odom_y: 0.3 * r() - 0.15,
            odom_t: 0.6 * r() - 0.3,
            arm_lift: 0.1 + 0.5 * r(),
            arm_flex: -0.3 - 1.5 * r(),
            arm_roll: -0.5 + r(),
            wrist_flex: -1.2 + 1.6 * r(),
            wrist_roll: -0.5 + r(),
            ..Default::default()
        }
    }

    /// IK runs every control cycle from the current joints toward a nearby target: seeded
    /// within ±0.25 rad / ±5 cm of a reachable pose, it must reach it (a local solver is not
    /// asked to find far-away configurations).
    #[test]
    fn reaches_nearby_poses_the_robot_can_take() {
        let cfg = IkConfig::default();
        for k in 0..40 {
            let truth = reachable(k + 1);
            let (p, a) = ball_pose(&truth, &cfg.ball_in_hand);
            let d = reachable(1000 + k);
            let start = HsrJoints {
                odom_x: truth.odom_x + (d.odom_x / 3.0),
                odom_y: truth.odom_y + (d.odom_y / 3.0),
                odom_t: truth.odom_t + 0.8 * d.odom_t,
                arm_lift: (truth.arm_lift + 0.1 * (d.arm_lift - 0.35)).clamp(0.0, 0.69),
                arm_flex: (truth.arm_flex + 0.25 * (d.arm_flex + 1.05) / 0.75).clamp(-2.62, 0.0),
                arm_roll: truth.arm_roll + 0.25 * d.arm_roll * 2.0,
                wrist_flex: truth.wrist_flex + 0.25 * (d.wrist_flex + 0.4) / 0.8,
                wrist_roll: truth.wrist_roll + 0.25 * d.wrist_roll * 2.0,
                ..Default::default()
            };
            let rep = solve(&cfg, &start, &p, &a).unwrap_or_else(|e| panic!("case {k}: {e}"));
            assert!(rep.position_error_m <= 5e-4 && rep.axis_error_rad <= 0.5f64.to_radians());
            let (p2, a2) = ball_pose(&rep.joints, &cfg.ball_in_hand);
            assert!((p2 - p).norm() <= 5e-4 && a2.angle(&a) <= 0.5f64.to_radians());
            assert!(crate::hsr_kinematics::first_limit_violation(&rep.joints).is_none());
        }
    }

    #[test]
    fn small_moves_are_made_by_the_arm_not_the_base() {
        let cfg = IkConfig::default();
        let q0 = HsrJoints { arm_lift: 0.3, arm_flex: -1.0, wrist_flex: -0.5, ..Default::default() };
        let (p, a) = ball_pose(&q0, &cfg.ball_in_hand);
        let rep = solve(&cfg, &q0, &(p + Vector::new(0.0, 0.0, 0.03)), &a).unwrap();
        let base = (rep.joints.odom_x.powi(2) + rep.joints.odom_y.powi(2)).sqrt();
        let lift = (rep.joints.arm_lift - q0.arm_lift).abs();
        assert!(base < 0.3 * lift, "base moved {base} m, lift {lift} m");
    }

    #[test]
    fn unreachable_targets_are_reported_not_clamped() {
        let cfg = IkConfig::default();
        let q0 = HsrJoints::default();
        match solve(&cfg, &q0, &Point::new(0.3, 0.0, 3.0), &Vector::x()) {
            Err(Error::IkInfeasible { position_error_m, .. }) => assert!(position_error_m > 1.0),
            other => panic!("expected IkInfeasible, got {other:?}"),
        }
        assert!(matches!(
            solve(&cfg, &q0, &Point::new(Real::NAN, 0.0, 1.0), &Vector::x()),
            Err(Error::NonFinite { .. })
        ));
        let bad = IkConfig { damping: 0.0, ..cfg };
        assert!(matches!(
            solve(&bad, &q0, &Point::origin(), &Vector::x()),
            Err(Error::InvalidConfig { key: "ik.damping", .. })
        ));
    }

    /// Started from another configuration with the same ball pose (arm_roll turned 0.3 rad and
    /// re-solved), tracking a target back and forth along a 7 cm line: without the posture pull
    /// the redundant joints stay wherever they were; with it they return to the nominal
    /// posture, and every solution stays on target.
    #[test]
    fn tracking_with_a_posture_returns_the_redundant_joints() {
        let cfg = IkConfig::default();
        let start = HsrJoints {
            arm_lift: 0.3,
            arm_flex: -1.2,
            arm_roll: 0.2,
            wrist_flex: -0.4,
            ..Default::default()
        };
        let (p0, a) = ball_pose(&start, &cfg.ball_in_hand);
        let other = solve(&cfg, &HsrJoints { arm_roll: 0.5, ..start }, &p0, &a).unwrap().joints;
        let dist = |q: &HsrJoints| -> Real {
            q.whole_body().iter().zip(start.whole_body()).map(|(x, y)| (x - y).powi(2)).sum::<Real>().sqrt()
        };
        assert!(dist(&other) > 0.1, "a different configuration: {}", dist(&other));
        let run = |gain: Real| {
            let posture = Posture { nominal: start, gain };
            let mut q = other;
            for k in 0..1000 {
                let phase = (k % 100) as Real / 100.0;
                let tri = if phase < 0.5 { phase * 2.0 } else { 2.0 - phase * 2.0 };
                let target = p0 + Vector::new(0.0, 0.05, -0.05) * tri;
                let rep = solve_tracking(&cfg, &q, &target, &a, &posture).unwrap();
                assert!(rep.iterations >= 1 && rep.position_error_m <= cfg.position_tolerance_m);
                q = rep.joints;
            }
            dist(&q)
        };
        let (free, held) = (run(0.0), run(0.05));
        assert!(free > 0.5 * dist(&other), "no pull, no return: {free}");
        assert!(held < 0.01, "back at the nominal posture within 0.01: {held}");
        assert!(matches!(
            solve_tracking(&cfg, &start, &p0, &a, &Posture { nominal: start, gain: 1.5 }),
            Err(Error::InvalidConfig { .. })
        ));
    }

    /// The case that tripped `ik_infeasible` in the pitch + yaw evaluation (strokerd eval
    /// --only pitch+yaw/higher): the person bowed, the lower back's target far and low, arm_flex
    /// pinned at its −2.62 limit. Clamping after each step left 0.67 mm after 60 iterations; with
    /// the pinned joint locked, the base and the lift take over and the target is reached.
    #[test]
    fn a_joint_pinned_at_its_limit_hands_its_share_to_the_others() {
        let cfg = IkConfig { weights: [100.0, 100.0, 300.0, 10.0, 1.0, 1.0, 1.0, 1.0], ..Default::default() };
        let prev = HsrJoints {
            odom_x: 0.4371996767072592,
            odom_y: -0.10237014279350869,
            odom_t: -0.01834319301552443,
            arm_lift: 0.5860266997299994,
            arm_flex: -2.62,
            arm_roll: -0.5752864600705578,
            wrist_flex: 0.1320001042031883,
            wrist_roll: -0.13462245870213446,
            head_pan: 0.0,
            head_tilt: -0.5,
        };
        let target = Point::new(0.8578945075959141, -0.025554139940808223, 0.456970694749876);
        let axis = Vector::new(0.582701458800859, 0.06326254460184716, -0.8102202542283456);
        let posture = Posture { nominal: prev, gain: 0.05 };
        let rep = solve_tracking(&cfg, &prev, &target, &axis, &posture).unwrap();
        assert!(rep.position_error_m <= cfg.position_tolerance_m, "{rep:?}");
        assert!(rep.joints.arm_flex >= -2.62 && rep.joints.arm_flex <= 0.0);
        assert!(rep.joints.odom_x != prev.odom_x || rep.joints.arm_lift != prev.arm_lift);
    }
}
