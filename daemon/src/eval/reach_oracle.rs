//! The campaign's reachability oracle for `ik_unreachable`: whether a ball target can be
//! reached at all, decided outside the controller, so that the drift's detection latency counts
//! from the cycle its target left the arm's reach rather than from its first sample.
//!
//! Reachable means: inside the configured workspace box (the controller's own
//! `workspace_limit` is that box, so the box is the definition, not a second opinion) and a
//! whole-body IK solution within tolerance exists. Existence is judged by solving from several
//! seeds with [`ORACLE_ITERATION_FACTOR`] times the controller's iteration cap: the controller
//! solves once per cycle from its previous solution, so a target it gives up on that some seed
//! still reaches is an early (conservative) trip, not a late one, and shows as such.

use crate::control::targets::{BallTarget, in_box};
use rt_core::Real;
use rt_core::hsr_kinematics::HsrJoints;
use rt_core::whole_body_ik::{IkConfig, solve};

/// The oracle's iteration cap as a multiple of the controller's (`[robot] ik_max_iterations`):
/// a solve that has not converged by then is a target out of reach, not a slow solve (the
/// damped least-squares step converges in a few iterations inside the reach).
pub const ORACLE_ITERATION_FACTOR: usize = 10;

/// What the oracle needs of the controller's configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachOracle {
    ik: IkConfig,
    workspace: ([Real; 3], [Real; 3]),
    home: HsrJoints,
}

impl ReachOracle {
    /// The oracle for the controller's IK settings, workspace box and home posture.
    pub fn new(ik: &IkConfig, workspace: ([Real; 3], [Real; 3]), home: HsrJoints) -> Self {
        let ik =
            IkConfig { max_iterations: ik.max_iterations.saturating_mul(ORACLE_ITERATION_FACTOR), ..*ik };
        Self { ik, workspace, home }
    }

    /// Whether `target` is reachable (see the module doc), seeding the IK at `measured` (the
    /// robot's joints now) and at home.
    pub fn reachable(&self, target: &BallTarget, measured: &HsrJoints) -> bool {
        if !in_box(&target.centre, &self.workspace) {
            return false;
        }
        [*measured, self.home].iter().any(|seed| solve(&self.ik, seed, &target.centre, &target.axis).is_ok())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use rt_core::Point;
    use rt_core::whole_body_ik::ball_pose;

    fn oracle() -> (ReachOracle, HsrJoints) {
        let text = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../config/sim.toml"));
        let cfg = Config::from_toml(text, "sim.toml").unwrap();
        let c = &cfg.control;
        (ReachOracle::new(&c.ik, c.workspace, c.home), c.home)
    }

    #[test]
    fn the_hands_own_pose_is_reachable_and_a_target_out_of_the_box_is_not() {
        let (o, home) = oracle();
        let (centre, axis) = ball_pose(&home, &o.ik.ball_in_hand);
        assert!(o.reachable(&BallTarget { centre, axis }, &home));
        let far = BallTarget { centre: Point::new(50.0, 0.0, 0.8), axis };
        assert!(!o.reachable(&far, &home), "outside the workspace box");
    }

    #[test]
    fn a_target_above_the_arm_lift_range_is_out_of_reach() {
        // Inside the box, but 3 m up: no joint configuration puts the ball there.
        let (mut o, home) = oracle();
        o.workspace = ([-100.0; 3], [100.0; 3]);
        let (centre, axis) = ball_pose(&home, &o.ik.ball_in_hand);
        let high = BallTarget { centre: Point::new(centre.x, centre.y, 3.0), axis };
        assert!(!o.reachable(&high, &home));
    }
}
