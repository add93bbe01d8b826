//! From trial results to the numbers of the paper's tables: success per pattern and mode,
//! fitness and orientation error per condition and mode, and the tracker's per-frame time.

use super::lockstep::TrialResult;
use super::metrics::{Stats, quantile};
use super::scenario::{Condition, Mode, Pattern, TrialKind};
use rt_core::Real;

/// Success of one pattern in one mode.
#[derive(Debug, Clone, PartialEq)]
pub struct SuccessCell {
    /// The pattern.
    pub pattern: Pattern,
    /// The mode.
    pub mode: Mode,
    /// Runs.
    pub runs: usize,
    /// Runs that succeeded.
    pub successes: usize,
    /// Runs that finished the stroke without a trip, the paper's own criterion (ours adds the
    /// path tolerance).
    pub finished: usize,
    /// Runs that completed the stroke but strayed beyond the tolerance.
    pub off_path: usize,
    /// Trips by reason name, in order of first appearance.
    pub trips: Vec<(&'static str, usize)>,
    /// Worst follow-phase distance from the true path over the completed runs (m).
    pub worst_path_m: Real,
}

/// Table III/IV numbers of one condition in one mode.
#[derive(Debug, Clone, PartialEq)]
pub struct ConditionCell {
    /// The condition.
    pub condition: Condition,
    /// The mode.
    pub mode: Mode,
    /// Frames measured.
    pub frames: usize,
    /// Eq. (2) fitness over the frames.
    pub fitness: Stats,
    /// Visibility-aware fitness over the frames.
    pub fitness_visible: Stats,
    /// |orientation error| about X, Y, Z (deg), against the marker as a rigid plate.
    pub orientation: [Stats; 3],
    /// The same against the marker's surface frame (the earlier truth).
    pub orientation_surface: [Stats; 3],
    /// Runs whose stroke tripped (C4–C6).
    pub tripped_runs: usize,
}

/// Per-frame tracker time of one mode (ms).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimingCell {
    /// The mode.
    pub mode: Mode,
    /// Frames timed.
    pub frames: usize,
    /// Median (ms).
    pub median_ms: Real,
    /// 99th percentile (ms).
    pub p99_ms: Real,
    /// Worst (ms).
    pub max_ms: Real,
    /// Worst over the frame period.
    pub max_over_period: Real,
}

/// Every table's numbers, computed once from the trials.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Success per pattern and mode.
    pub success: Vec<SuccessCell>,
    /// Tables III/IV per condition and mode.
    pub conditions: Vec<ConditionCell>,
    /// Per-frame tracker time per mode.
    pub timing: Vec<TimingCell>,
}

impl Summary {
    /// From the trials, with the success tolerance (m) and the frame period (s).
    pub fn of(results: &[TrialResult], tolerance_m: Real, frame_period_s: Real) -> Self {
        Self {
            success: success_cells(results, tolerance_m),
            conditions: condition_cells(results),
            timing: timing_cells(results, frame_period_s),
        }
    }
}

/// Success per pattern and mode, in Table I order.
pub fn success_cells(results: &[TrialResult], tolerance_m: Real) -> Vec<SuccessCell> {
    let mut out = Vec::new();
    for pattern in Pattern::all() {
        for mode in Mode::ALL {
            let runs: Vec<&TrialResult> = results
                .iter()
                .filter(|r| r.spec.mode == mode && r.spec.kind == TrialKind::Success(pattern))
                .collect();
            if runs.is_empty() {
                continue;
            }
            let mut trips: Vec<(&'static str, usize)> = Vec::new();
            for r in runs.iter().filter(|r| r.trip_code != 0) {
                let name =
                    rt_core::interlock::TripReason::from_code(r.trip_code).map_or("unknown", |t| t.name());
                match trips.iter_mut().find(|(n, _)| *n == name) {
                    Some((_, k)) => *k += 1,
                    None => trips.push((name, 1)),
                }
            }
            let timeouts = runs.iter().filter(|r| !r.completed && r.trip_code == 0).count();
            if timeouts > 0 {
                trips.push(("not_done_in_time", timeouts));
            }
            out.push(SuccessCell {
                pattern,
                mode,
                runs: runs.len(),
                successes: runs.iter().filter(|r| r.success(tolerance_m)).count(),
                finished: runs.iter().filter(|r| r.completed && r.trip_code == 0).count(),
                off_path: runs
                    .iter()
                    .filter(|r| r.completed && r.trip_code == 0 && r.path_max_m > tolerance_m)
                    .count(),
                trips,
                worst_path_m: runs.iter().filter(|r| r.completed).map(|r| r.path_max_m).fold(0.0, Real::max),
            });
        }
    }
    out
}

/// Table III/IV per condition and mode, in table order.
pub fn condition_cells(results: &[TrialResult]) -> Vec<ConditionCell> {
    let mut out = Vec::new();
    for condition in Condition::ALL {
        for mode in Mode::ALL {
            let runs: Vec<&TrialResult> = results
                .iter()
                .filter(|r| r.spec.mode == mode && r.spec.kind == TrialKind::Condition(condition))
                .collect();
            if runs.is_empty() {
                continue;
            }
            let frames = || runs.iter().flat_map(|r| r.frames.iter());
            let axis = |k: usize| Stats::of(frames().map(|f| f.orientation_err_deg[k]));
            let surface_axis = |k: usize| Stats::of(frames().map(|f| f.orientation_err_surface_deg[k]));
            out.push(ConditionCell {
                condition,
                mode,
                frames: frames().count(),
                fitness: Stats::of(frames().map(|f| f.fitness)),
                fitness_visible: Stats::of(frames().map(|f| f.fitness_visible)),
                orientation: [axis(0), axis(1), axis(2)],
                orientation_surface: [surface_axis(0), surface_axis(1), surface_axis(2)],
                tripped_runs: runs.iter().filter(|r| r.trip_code != 0).count(),
            });
        }
    }
    out
}

/// Per-frame tracker time per mode over every trial.
pub fn timing_cells(results: &[TrialResult], frame_period_s: Real) -> Vec<TimingCell> {
    Mode::ALL
        .iter()
        .filter_map(|&mode| {
            let ms: Vec<Real> = results
                .iter()
                .filter(|r| r.spec.mode == mode)
                .flat_map(|r| r.frames.iter().map(|f| f.track_ns as Real * 1e-6))
                .collect();
            if ms.is_empty() {
                return None;
            }
            let max_ms = quantile(&ms, 1.0);
            Some(TimingCell {
                mode,
                frames: ms.len(),
                median_ms: quantile(&ms, 0.5),
                p99_ms: quantile(&ms, 0.99),
                max_ms,
                max_over_period: max_ms * 1e-3 / frame_period_s,
            })
        })
        .collect()
}
