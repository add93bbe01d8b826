//! Limits of the interlock, validated before anything moves.

use crate::error::{Error, check_range};

/// Which fitness the `fitness_low` gate compares with `fitness_min`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FitnessGate {
    /// Eq. (2) of the paper, N_K / N_Q ([`crate::track_sample::TrackSample::fitness`]): the
    /// default.
    #[default]
    Raw,
    /// The visibility-aware fitness ([`crate::track_sample::TrackSample::fitness_visible`]):
    /// only the part of P that should be visible in the frame is scored, so a correctly tracked
    /// back that the arm (self-filtered) or the model's own holes hide does not trip.
    Visible,
}

/// Every limit of the interlock; keys are `interlock.<field>`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InterlockConfig {
    /// Lowest acceptable fitness: Eq. (2) N_K / N_Q, or the visibility-aware score when
    /// `fitness_gate` is [`FitnessGate::Visible`]. Default 0.4: the paper's stop rule. (The
    /// arm occluding the back brings fitness down to ~0.5, so a higher gate would stop every stroke.)
    pub fitness_min: f64,
    /// Highest acceptable inlier RMSE (m). Default 0.012: inliers lie within the 0.025 m
    /// correspondence threshold, so even random pairs give only ~0.019 (uniform in the ball:
    /// 0.025·√(3/5)); a good fit with D435 noise at 1 m and 5 mm voxels is ~0.007.
    pub rmse_max_m: f64,
    /// Oldest acceptable sample (s, capture time to now). Default 0.2 = 6 frames at 30 fps:
    /// the back moves at most 0.1 m (at `max_speed_m_s`) before the robot starts stopping.
    pub stale_max_s: f64,
    /// Fastest plausible translation of the back between two samples (m/s), measured at the
    /// interlock's reference point on the back. Default 0.5: far above a seated person's sway and
    /// breathing (mm/s to cm/s), below an ICP flip to a wrong local minimum (cm in one frame).
    pub max_speed_m_s: f64,
    /// Fastest plausible rotation of the back between two samples (deg/s). Default 90: the
    /// paper's waist moves at ≤ 1.06 deg/s; 90 deg/s is 3° per frame at 30 fps.
    pub max_angular_speed_deg_s: f64,
    /// Standard deviations of the two estimates' own rotation noise (each sample's covariance)
    /// the pose-jump gate allows on top of the angular limit, at most doubling it
    /// (`checks::pose_jump`). Default 5: a Gaussian tail of 3·10⁻⁷ a sample (0.03 an hour at
    /// 30 fps); the measured tail is heavier (docs/gates.md). 0 = the limit alone.
    pub pose_noise_sigmas: f64,
    /// Highest acceptable contact force magnitude (N). Default 20: a firm stroke with a soft ball,
    /// an order of magnitude below the ISO/TS 15066 body-region limits for the back.
    pub contact_force_max_n: f64,
    /// Deadline misses tolerated within the last `deadline_window` cycles. Default 5.
    pub deadline_overrun_budget: u32,
    /// Length of the deadline-miss window (cycles, ≤ 1024). Default 100 = 1 s at 100 Hz.
    pub deadline_window: u32,
    /// Consecutive all-healthy cycles required before an arm or re-arm is accepted. Default 50 =
    /// 0.5 s at 100 Hz (15 camera frames: one good frame is not enough to trust the tracking).
    pub rearm_healthy_cycles: u64,
    /// Consecutive new samples on which ICP stopped at its iteration cap before the robot stops.
    /// Default 3 (0.1 s at 30 fps): one capped frame with a good fitness and RMSE is ICP still
    /// sliding along the smooth back, not a lost track — those other checks judge the result;
    /// a cap that persists is a registration that no longer settles. 1 = stop on the first.
    pub max_unconverged_frames: u32,
    /// A capped frame counts towards `max_unconverged_frames` only when its last ICP update
    /// still moved the model by more than this (m, [`crate::icp::IcpReport::last_step_m`]).
    /// Default 0.002: under half the ~4.5 mm residual the D435 leaves at 1 m, so an update
    /// below it cannot be told from the noise. On a twisting back the rigid stage stops at the
    /// cap in runs of frames (the bands fit the twist) with last updates of 0.2–1.1 mm
    /// (measured); a registration that does not settle moves by more.
    pub unconverged_step_m: f64,
    /// Which fitness `fitness_min` applies to. Default [`FitnessGate::Raw`] (the paper's).
    pub fitness_gate: FitnessGate,
    /// Highest acceptable share of the masked points on the model's support that lie in front
    /// of the model's back by more than the support's depth margin
    /// ([`crate::track_sample::TrackSample::front_share`], 0..=1; 1 never trips). Default 0.10:
    /// the share is counted beyond a margin of 4σ of the depth noise measured on the model's
    /// first frames (at least 2 cm, at most the support's 5 cm) and has the noise's expected
    /// share taken off ([`crate::front_noise`]), so a clean back gives ~0 at any noise (healthy
    /// maxima 0.0013 at Intel's floor, 0.003 at 2.5× it: docs/gates.md). The smallest towel the
    /// fault campaign draws (60 % of the back's box per side, 3–5 cm in front) read 0.18–0.25
    /// on the seeds that 0.25 missed (docs/fault_campaign.md). The noise argument
    /// holds for the points judged along their camera ray too
    /// ([`crate::support::ModelSupport::classify_along_ray`]: an object near the camera, off the
    /// model's mask by parallax): such a point is in front only when the back the model saw
    /// lies farther along its ray by more than the same margin.
    pub front_share_max: f64,
}

/// Largest `deadline_window`: the size of the fixed bit ring.
pub const MAX_DEADLINE_WINDOW: u32 = 1024;

impl Default for InterlockConfig {
    fn default() -> Self {
        Self {
            fitness_min: 0.4,
            rmse_max_m: 0.012,
            stale_max_s: 0.2,
            max_speed_m_s: 0.5,
            max_angular_speed_deg_s: 90.0,
            pose_noise_sigmas: 5.0,
            contact_force_max_n: 20.0,
            deadline_overrun_budget: 5,
            deadline_window: 100,
            rearm_healthy_cycles: 50,
            max_unconverged_frames: 3,
            unconverged_step_m: 0.002,
            fitness_gate: FitnessGate::Raw,
            front_share_max: 0.10,
        }
    }
}

impl InterlockConfig {
    /// Checks every value, naming the first bad key.
    pub fn validate(&self) -> Result<(), Error> {
        check_range("interlock.fitness_min", self.fitness_min, 0.0, 1.0, "0..=1")?;
        check_range("interlock.rmse_max_m", self.rmse_max_m, 1e-4, 0.1, "1e-4..=0.1 m")?;
        check_range("interlock.stale_max_s", self.stale_max_s, 0.01, 2.0, "0.01..=2 s")?;
        check_range("interlock.max_speed_m_s", self.max_speed_m_s, 0.01, 5.0, "0.01..=5 m/s")?;
        check_range(
            "interlock.max_angular_speed_deg_s",
            self.max_angular_speed_deg_s,
            1.0,
            720.0,
            "1..=720 deg/s",
        )?;
        check_range("interlock.pose_noise_sigmas", self.pose_noise_sigmas, 0.0, 8.0, "0..=8")?;
        check_range("interlock.contact_force_max_n", self.contact_force_max_n, 0.1, 150.0, "0.1..=150 N")?;
        let window = f64::from(self.deadline_window);
        check_range("interlock.deadline_window", window, 1.0, f64::from(MAX_DEADLINE_WINDOW), "1..=1024")?;
        check_range(
            "interlock.deadline_overrun_budget",
            f64::from(self.deadline_overrun_budget),
            0.0,
            window - 1.0,
            "0..interlock.deadline_window (less than the window)",
        )?;
        check_range(
            "interlock.rearm_healthy_cycles",
            self.rearm_healthy_cycles as f64,
            1.0,
            1e6,
            "1..=1000000",
        )?;
        check_range(
            "interlock.max_unconverged_frames",
            f64::from(self.max_unconverged_frames),
            1.0,
            100.0,
            "1..=100",
        )?;
        check_range("interlock.unconverged_step_m", self.unconverged_step_m, 0.0, 0.1, "0..=0.1")?;
        check_range("interlock.front_share_max", self.front_share_max, 0.0, 1.0, "0..=1 (a share)")
    }
}
