//! The one-line JSON summary `strokerd run` prints at exit: outcome, the latched trip, timing,
//! following accuracy and the tracker terms switched off at start-up.

use super::control_loop::LoopStats;
use crate::telemetry::record::{CycleRecord, Phase, RtStatus};
use crate::telemetry::render::disabled_terms_json;
use rt_core::degraded::DegradedTerm;
use rt_core::interlock::TripReason;
use serde_json::{Value, json};

/// Collects what the main thread drains from the record queue (not on a real-time thread).
#[derive(Debug, Default)]
pub struct Collector {
    wake_ns: Vec<f64>,
    frame_latency_ns: Vec<f64>,
    icp_ns: Vec<f64>,
    track_ns: Vec<f64>,
    track_cpu_ns: Vec<f64>,
    fitness_min: Option<f64>,
    fitness_sum: f64,
    frames: u64,
    trips: Vec<(u64, u16, f64, f64)>,
    phases: Vec<Phase>,
}

impl Collector {
    /// Adds one cycle.
    pub fn add(&mut self, r: &CycleRecord) {
        self.wake_ns.push(r.wake_latency_ns as f64);
        if let Some(f) = r.frame {
            self.frame_latency_ns.push(f.latency_ns as f64);
            self.icp_ns.push(f.icp_ns as f64);
            self.track_ns.push(f.track_ns as f64);
            self.track_cpu_ns.push(f.track_cpu_ns as f64);
            self.fitness_min = Some(self.fitness_min.map_or(f.fitness, |m: f64| m.min(f.fitness)));
            self.fitness_sum += f.fitness;
            self.frames += 1;
        }
        if r.tripped_now {
            self.trips.push((r.cycle, r.trip.reason_code, r.trip.value, r.trip.limit));
        }
        if self.phases.last() != Some(&r.phase) {
            self.phases.push(r.phase);
        }
    }

    /// The phases in the order they were entered.
    pub fn phases(&self) -> &[Phase] {
        &self.phases
    }
}

/// Quantile `q` of `v` (sorted copy; nearest rank), in µs.
fn quantile_us(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let i = ((q * s.len() as f64).ceil() as usize).clamp(1, s.len()) - 1;
    s[i] * 1e-3
}

fn latency_json(v: &[f64]) -> Value {
    json!({
        "count": v.len(),
        "median_us": quantile_us(v, 0.5),
        "p99_us": quantile_us(v, 0.99),
        "p999_us": quantile_us(v, 0.999),
        "max_us": quantile_us(v, 1.0),
    })
}

/// What the run did.
#[derive(Debug, Clone)]
pub struct RunSummary {
    /// The JSON document printed at exit.
    pub json: Value,
    /// A stroke reached Done.
    pub completed: bool,
    /// Ended by SIGTERM/SIGINT (after the jerk-limited stop): a normal service stop.
    pub signalled: bool,
}

impl RunSummary {
    /// Builds the summary.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        stats: &LoopStats,
        c: &Collector,
        rt: RtStatus,
        stroke_length_m: f64,
        frames_tracked: u64,
        tracker_errors: u64,
        signalled: bool,
        tracker_allocations: Option<u64>,
        disabled_terms: &[DegradedTerm],
    ) -> Self {
        let trips: Vec<Value> = c
            .trips
            .iter()
            .map(|&(cycle, code, value, limit)| {
                json!({"cycle": cycle, "code": code,
                       "reason": TripReason::from_code(code).map_or("unknown", |r| r.name()),
                       "value": value, "limit": limit})
            })
            .collect();
        let outcome = if stats.completed {
            "completed"
        } else if signalled {
            "stopped by signal"
        } else if !c.trips.is_empty() {
            "stopped by the interlock"
        } else {
            "stopped"
        };
        let json = json!({
            "outcome": outcome,
            "final_phase": stats.final_phase.name(),
            "ended_by": stats.ended_by.name(),
            "phases": c.phases.iter().map(|p| p.name()).collect::<Vec<_>>(),
            "stroke_length_m": stroke_length_m,
            "s_reached_m": stats.last.s_m,
            "trips": trips,
            "cycles": stats.cycles,
            "deadline_misses": stats.deadline_misses,
            "skipped_wakeups": stats.skipped,
            "wake_latency": latency_json(&c.wake_ns),
            "max_compute_us": stats.max_compute_ns as f64 * 1e-3,
            "frames": {"captured": stats.last.frames_captured_total, "dropped": stats.last.frames_dropped_total,
                       "tracked": frames_tracked, "tracker_errors": tracker_errors},
            "frame_latency": latency_json(&c.frame_latency_ns),
            "icp_time": latency_json(&c.icp_ns),
            "track_time": latency_json(&c.track_ns),
            "track_cpu_time": latency_json(&c.track_cpu_ns),
            "fitness": {"min": c.fitness_min, "mean": if c.frames > 0 { c.fitness_sum / c.frames as f64 } else { 0.0 }},
            "limits_used": {"velocity": stats.max_velocity_ratio, "acceleration": stats.max_acceleration_ratio,
                            "jerk": stats.max_jerk_ratio},
            "path_distance_m": {"max": stats.path_max_m,
                                "mean": if stats.truth_cycles > 0 { stats.path_sum_m / stats.truth_cycles as f64 } else { 0.0 }},
            "truth_error_m": {"max": stats.truth_max_m,
                              "mean": if stats.truth_cycles > 0 { stats.truth_sum_m / stats.truth_cycles as f64 } else { 0.0 },
                              "cycles": stats.truth_cycles},
            "max_contact_force_n": stats.max_force_n,
            "robot_send_errors": stats.send_errors,
            "disabled_terms": disabled_terms_json(disabled_terms),
            "allocations_after_warm_up": {"control": stats.allocations_after_warm_up, "tracker": tracker_allocations},
            "rt": {"memory_locked": rt.memory_locked, "control_fifo": rt.control_fifo,
                   "tracker_fifo": rt.tracker_fifo, "capture_fifo": rt.capture_fifo},
        });
        Self { json, completed: stats.completed, signalled }
    }
}
