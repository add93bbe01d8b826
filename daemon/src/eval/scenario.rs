//! What one evaluation trial is: a tracker mode, a waist motion (one of Table I's nine patterns
//! or one of Table II's conditions) and a seed, and the config it runs with.

use crate::camera::sim::{Axes, MotionProfile, SpeedLevel, WaistMotion};
use crate::config::Config;
use rt_core::interlock::FitnessGate;

/// Which tracker the trial runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Exactly the paper's method: rigid point-to-point ICP P → Q, gate on Eq. (2) fitness < 0.4
    /// at τ = 0.025 m, no robot self-filter.
    Paper,
    /// This daemon: self-filter, visibility-aware gate, the config's own tracker settings.
    Strokerd,
}

impl Mode {
    /// Both, in table order.
    pub const ALL: [Mode; 2] = [Mode::Paper, Mode::Strokerd];

    /// Stable name (CSV, JSON, file names).
    pub fn name(self) -> &'static str {
        match self {
            Mode::Paper => "paper",
            Mode::Strokerd => "strokerd",
        }
    }
}

/// One of Table I's nine success-rate patterns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pattern {
    /// Axes the waist turns about.
    pub axes: Axes,
    /// Table I column.
    pub level: SpeedLevel,
}

impl Pattern {
    /// The nine, in Table I order (pitch, yaw, both × lower, middle, higher).
    pub fn all() -> [Pattern; 9] {
        let mut out = [Pattern { axes: Axes::Pitch, level: SpeedLevel::Lower }; 9];
        for (i, axes) in [Axes::Pitch, Axes::Yaw, Axes::Both].into_iter().enumerate() {
            for (j, level) in
                [SpeedLevel::Lower, SpeedLevel::Middle, SpeedLevel::Higher].into_iter().enumerate()
            {
                out[i * 3 + j] = Pattern { axes, level };
            }
        }
        out
    }

    /// Row name, e.g. "pitch".
    pub fn axes_name(self) -> &'static str {
        axes_name(self.axes)
    }

    /// Column name, e.g. "lower".
    pub fn level_name(self) -> &'static str {
        match self.level {
            SpeedLevel::Lower => "lower",
            SpeedLevel::Middle => "middle",
            SpeedLevel::Higher => "higher",
        }
    }
}

/// Name of a set of axes.
pub fn axes_name(a: Axes) -> &'static str {
    match a {
        Axes::Pitch => "pitch",
        Axes::Yaw => "yaw",
        Axes::Both => "pitch+yaw",
    }
}

/// Table II's quantitative conditions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Condition {
    /// No stroke, still.
    C1,
    /// No stroke, pitch 0.45 deg/s.
    C2,
    /// No stroke, yaw 0.50 deg/s.
    C3,
    /// Stroke, still.
    C4,
    /// Stroke, pitch.
    C5,
    /// Stroke, yaw.
    C6,
}

impl Condition {
    /// All six, in table order.
    pub const ALL: [Condition; 6] =
        [Condition::C1, Condition::C2, Condition::C3, Condition::C4, Condition::C5, Condition::C6];

    /// "C1" … "C6".
    pub fn name(self) -> &'static str {
        ["C1", "C2", "C3", "C4", "C5", "C6"][self.index()]
    }

    /// 0..6.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The robot strokes (C4–C6) or only tracks (C1–C3).
    pub fn strokes(self) -> bool {
        self.index() >= 3
    }

    /// The waist's motion (Table II: pitch 0.45, yaw 0.50 deg/s).
    pub fn waist(self) -> WaistMotion {
        match self.index() % 3 {
            0 => WaistMotion::still(),
            1 => WaistMotion::evaluation(Axes::Pitch),
            _ => WaistMotion::evaluation(Axes::Yaw),
        }
    }
}

/// What a trial does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrialKind {
    /// A stroke under a Table I pattern (success rate).
    Success(Pattern),
    /// A Table II condition (fitness and orientation error per frame).
    Condition(Condition),
}

impl TrialKind {
    /// Its name, e.g. "pitch/lower" or "C4".
    pub fn name(&self) -> String {
        match self {
            TrialKind::Success(p) => format!("{}/{}", p.axes_name(), p.level_name()),
            TrialKind::Condition(c) => c.name().into(),
        }
    }
}

/// One trial.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TrialSpec {
    /// What it does.
    pub kind: TrialKind,
    /// Tracker mode.
    pub mode: Mode,
    /// Run index within its pattern (0-based); the seed derives from it.
    pub run: u32,
    /// Seed of the back's shape, sensor noise and label noise.
    pub seed: u64,
}

impl TrialSpec {
    /// The waist motion.
    pub fn waist(&self) -> WaistMotion {
        match self.kind {
            TrialKind::Success(p) => WaistMotion::table1(p.axes, p.level),
            TrialKind::Condition(c) => c.waist(),
        }
    }

    /// The robot strokes in this trial.
    pub fn strokes(&self) -> bool {
        match self.kind {
            TrialKind::Success(_) => true,
            TrialKind::Condition(c) => c.strokes(),
        }
    }

    /// Short label for logs, e.g. "paper yaw/higher #3".
    pub fn label(&self) -> String {
        match self.kind {
            TrialKind::Success(p) => {
                format!("{} {}/{} #{}", self.mode.name(), p.axes_name(), p.level_name(), self.run)
            }
            TrialKind::Condition(c) => format!("{} {} #{}", self.mode.name(), c.name(), self.run),
        }
    }
}

/// The seed of run `run`: the same for both modes and every pattern, so that the modes are
/// compared on the same backs and the patterns differ only in the motion.
pub fn seed_of(base: u64, run: u32) -> u64 {
    base.wrapping_add(u64::from(run).wrapping_mul(7919))
}

/// The config a trial runs with: the base config with the trial's seed, motion and mode.
/// Seeds vary the back's shape (`[sim] seed`), the sensor noise (derived from it) and the
/// segmenter's noise (label boundary ±1 px, a few stray blobs).
pub fn trial_config(base: &Config, spec: &TrialSpec) -> Config {
    let mut c = base.clone();
    c.sim.seed = spec.seed;
    let waist = spec.waist();
    c.sim.pitch_deg_s = speed_of(&waist.pitch);
    c.sim.yaw_deg_s = speed_of(&waist.yaw);
    c.sim.label_grow_px = (spec.seed % 3) as i32 - 1;
    c.sim.label_blobs = c.sim.label_blobs.max((spec.seed % 4) as u32);
    c.control.control.auto_arm = true;
    c.control.control.auto_start = spec.strokes();
    match spec.mode {
        Mode::Paper => paper_mode(&mut c),
        Mode::Strokerd => c.interlock.fitness_gate = FitnessGate::Visible,
    }
    c
}

/// The paper's method (Section II-D and its safety mode): rigid point-to-point ICP without a
/// robust kernel, τ = 0.025 m, no self-filter, stop on fitness < 0.4 alone.
fn paper_mode(c: &mut Config) {
    c.self_filter_margin_px = None;
    c.tracker.support.enabled = false;
    c.tracker.segmented.enabled = false;
    c.reacquire = false;
    c.tracker.visibility.enabled = true; // reported beside Eq. (2), never gated on
    c.tracker.icp.objective = rt_core::icp::Objective::PointToPoint;
    c.tracker.icp.kernel = rt_core::icp::Kernel::None;
    c.tracker.icp.index.max_distance_m = 0.025;
    c.interlock.fitness_min = 0.4;
    c.interlock.fitness_gate = FitnessGate::Raw;
    // The paper's safety mode looks at fitness only: the other tracking gates are opened wide
    // (to the widest values rt_core's interlock accepts, wider than a config file may set: see
    // daemon/src/interlock_ceilings.rs; the robot's own limits, force, camera and link checks
    // stay as they are).
    c.interlock.rmse_max_m = 0.1;
    c.interlock.max_unconverged_frames = 100;
    c.interlock.max_speed_m_s = 5.0;
    c.interlock.max_angular_speed_deg_s = 720.0;
    // No model support, so no share in front to judge: 1 never trips.
    c.interlock.front_share_max = 1.0;
}

/// Constant speed (deg/s) of a profile (0 when still).
fn speed_of(p: &MotionProfile) -> f64 {
    match *p {
        MotionProfile::Constant { speed_deg_s } => speed_deg_s,
        _ => 0.0,
    }
}
