//! Hard ceilings on the `[interlock]` keys a configuration file may set: how far an operator
//! may loosen the safety gate next to a person.
//!
//! rt_core's `InterlockConfig::validate` keeps the algorithm's own, wider ranges (the
//! evaluation opens the tracking gates of the paper's method wider than this in the simulator,
//! where nobody is touched); a file run on the robot is held to these. Each ceiling says where
//! it comes from; "assumed" marks a choice of this project, not a published figure.

use crate::config::InterlockConfigSection;
use rt_core::Error;
use rt_core::error::check_range;

/// Lowest `fitness_min`: the paper's stop rule (Yuguchi et al., its safety mode after Eq. 2: the HSR stops when
/// fitness < 0.4). A looser gate keeps moving on a registration the paper already calls failed.
pub const FITNESS_MIN_FLOOR: f64 = 0.4;

/// Highest `rmse_max_m` (m): the paper's correspondence threshold τ = 0.025 m. Inliers lie
/// within τ, so their RMSE never exceeds it and a larger limit could never trip.
pub const RMSE_MAX_CEILING_M: f64 = 0.025;

/// Highest `stale_max_s` (s): 15 frame periods at the D435's 30 fps. While the newest sample
/// ages the ball follows a pose that may be wrong; at `[stroke]`'s fastest 0.1 m/s that is at
/// most 5 cm of travel on it (assumed tolerable: the ball is soft and pressed 1 cm).
pub const STALE_MAX_CEILING_S: f64 = 0.5;

/// Highest `max_speed_m_s` (m/s), assumed: twice the default 0.5 m/s. A back moving faster is a
/// person standing up or falling, not breathing or shifting; the HSR-B's own joints (base
/// 0.2 m/s, lift 0.2 m/s) could not follow it anyway.
pub const MAX_SPEED_CEILING_M_S: f64 = 1.0;

/// Highest `max_angular_speed_deg_s` (deg/s), assumed: twice the default 90 deg/s, over a hundred
/// times the paper's fastest waist motion (Table I: 1.06 deg/s).
pub const MAX_ANGULAR_SPEED_CEILING_DEG_S: f64 = 180.0;

/// Highest `contact_force_max_n` (N), assumed for the care setting: a gentle stroke presses a
/// few newtons (the default stops at 20 N). ISO/TS 15066's body-region limits (its Annex A; for
/// the back and shoulders about 210 N quasi-static, quoted from memory, not checked here) are
/// pain-onset thresholds for industrial contact, an order of magnitude above a stroke.
pub const CONTACT_FORCE_CEILING_N: f64 = 30.0;

/// Largest `deadline_overrun_budget` as a share of `deadline_window`, assumed: at most one
/// cycle in ten late before the robot stops (the default allows 5 in 100).
pub const OVERRUN_SHARE_CEILING: f64 = 0.1;

/// Fewest `rearm_healthy_cycles`: 0.1 s at the HSR controllers' 100 Hz (the default is 0.5 s),
/// so that a re-arm needs the tracker healthy for more than a few frames.
pub const REARM_CYCLES_FLOOR: f64 = 10.0;

/// Most `max_unconverged_frames`: a third of a second at 30 fps (the default is 3 frames).
pub const UNCONVERGED_FRAMES_CEILING: f64 = 10.0;

/// Largest `unconverged_step_m` (m): the correspondence threshold τ; a capped ICP frame still
/// moving the model by more than that has not found the back.
pub const UNCONVERGED_STEP_CEILING_M: f64 = 0.025;

/// Highest `front_share_max`, assumed: half of the masked points on the model's support in
/// front of the back. Beyond it an object may cover most of what the model sees of the back
/// while the fit holds on the uncovered rest, and the ball would press on the object (the
/// default, 0.25, is over twice the share the worst noise case gives: rt_core's
/// `InterlockConfig::front_share_max`).
pub const FRONT_SHARE_CEILING: f64 = 0.5;

/// Checks the section against the ceilings, naming the first key beyond one.
pub fn check(i: &InterlockConfigSection) -> Result<(), Error> {
    check_range(
        "interlock.fitness_min",
        i.fitness_min,
        FITNESS_MIN_FLOOR,
        1.0,
        "0.4..=1 (no looser than the paper's stop rule, fitness < 0.4)",
    )?;
    check_range(
        "interlock.rmse_max_m",
        i.rmse_max_m,
        1e-4,
        RMSE_MAX_CEILING_M,
        "1e-4..=0.025 m (the correspondence threshold: inliers never exceed it)",
    )?;
    check_range(
        "interlock.stale_max_s",
        i.stale_max_s,
        0.01,
        STALE_MAX_CEILING_S,
        "0.01..=0.5 s (15 frames at 30 fps)",
    )?;
    check_range("interlock.max_speed_m_s", i.max_speed_m_s, 0.01, MAX_SPEED_CEILING_M_S, "0.01..=1 m/s")?;
    check_range(
        "interlock.max_angular_speed_deg_s",
        i.max_angular_speed_deg_s,
        1.0,
        MAX_ANGULAR_SPEED_CEILING_DEG_S,
        "1..=180 deg/s",
    )?;
    check_range(
        "interlock.contact_force_max_n",
        i.contact_force_max_n,
        0.1,
        CONTACT_FORCE_CEILING_N,
        "0.1..=30 N (a gentle stroke presses a few newtons)",
    )?;
    check_range(
        "interlock.deadline_window",
        f64::from(i.deadline_window),
        1.0,
        f64::from(rt_core::interlock::MAX_DEADLINE_WINDOW),
        "1..=1024 cycles",
    )?;
    check_range(
        "interlock.deadline_overrun_budget",
        f64::from(i.deadline_overrun_budget),
        0.0,
        (f64::from(i.deadline_window) * OVERRUN_SHARE_CEILING).floor(),
        "0..=a tenth of interlock.deadline_window",
    )?;
    check_range(
        "interlock.rearm_healthy_cycles",
        i.rearm_healthy_cycles as f64,
        REARM_CYCLES_FLOOR,
        1e6,
        "10..=1000000 cycles (at least 0.1 s at 100 Hz)",
    )?;
    check_range(
        "interlock.max_unconverged_frames",
        f64::from(i.max_unconverged_frames),
        1.0,
        UNCONVERGED_FRAMES_CEILING,
        "1..=10 frames",
    )?;
    check_range(
        "interlock.unconverged_step_m",
        i.unconverged_step_m,
        0.0,
        UNCONVERGED_STEP_CEILING_M,
        "0..=0.025 m",
    )?;
    check_range(
        "interlock.front_share_max",
        i.front_share_max,
        0.0,
        FRONT_SHARE_CEILING,
        "0..=0.5 (a share: at most half the back covered)",
    )
}
