//! Turns [`Stats`] into the JSON bodies of `status`, `stats` and subscription samples, and into
//! the plain-text summary the daemon prints at exit.

use super::histogram::LatencyHistogram;
use super::record::{CycleRecord, RtStatus, TripRecord};
use super::stats::{PHASES, Stats};
use rt_core::degraded::DegradedTerm;
use rt_core::interlock::{NO_SEQ, TripReason};
use serde_json::{Map, Value, json};
use std::fmt::Write as _;

/// Counters of the socket server itself, reported under `stats.server`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ServerCounters {
    /// Clients accepted.
    pub accepted: u64,
    /// Connections refused because `max_clients` were connected.
    pub rejected_too_many: u64,
    /// Clients dropped because their unsent output exceeded the bound.
    pub dropped_slow: u64,
    /// Clients closed because they completed no request within their idle bound.
    pub dropped_idle: u64,
    /// Requests answered with an error.
    pub bad_requests: u64,
    /// Commands forwarded to the control thread.
    pub commands_forwarded: u64,
    /// arm/start refused for lack of authorisation (never forwarded).
    pub commands_unauthorised: u64,
    /// Commands the control thread did not answer in time.
    pub commands_timed_out: u64,
    /// Subscription samples skipped because the recent ring had moved on.
    pub samples_skipped: u64,
}

/// Name of a trip reason code ("none" for 0, "unknown" for a code rt_core does not know).
pub fn reason_name(code: u16) -> &'static str {
    if code == 0 { "none" } else { TripReason::from_code(code).map(|r| r.name()).unwrap_or("unknown") }
}

/// A trip record as JSON (`seq` null when no sample had arrived).
pub fn trip_json(t: &TripRecord) -> Value {
    json!({
        "reason": reason_name(t.reason_code),
        "code": t.reason_code,
        "value": finite_or_null(t.value),
        "limit": finite_or_null(t.limit),
        "cycle": t.cycle,
        "seq": if t.seq == NO_SEQ { Value::Null } else { json!(t.seq) },
    })
}

/// The names of the reasons set in a failing mask.
pub fn failing_names(mask: u32) -> Vec<&'static str> {
    TripReason::iter_mask(mask).map(|r| r.name()).collect()
}

/// The tracker terms switched off at start-up for want of data, each as {term, term_code,
/// reason, reason_code} (an empty array when every configured term is on): in `status` and in
/// the run summary.
pub fn disabled_terms_json(terms: &[DegradedTerm]) -> Value {
    terms
        .iter()
        .map(|d| {
            json!({"term": d.term.name(), "term_code": d.term.code(),
                   "reason": d.reason.name(), "reason_code": d.reason.code()})
        })
        .collect()
}

/// The `status` body; `disabled` are the tracker terms switched off at start-up.
pub fn status_json(stats: &Stats, rt: &RtStatus, uptime_s: f64, disabled: &[DegradedTerm]) -> Value {
    let last = stats.last;
    json!({
        "version": env!("CARGO_PKG_VERSION"),
        "uptime_s": uptime_s,
        "records": stats.records,
        "cycle": last.map(|r| r.cycle),
        "phase": last.map(|r| r.phase.name()).unwrap_or("unknown"),
        "interlock": last.map(|r| r.arm.name()).unwrap_or("unknown"),
        "failing": failing_names(last.map(|r| r.failing).unwrap_or(0)),
        "trip": stats.latched_trip().map(|t| trip_json(&t)),
        "trip_history": stats.trip_history().map(trip_json).collect::<Vec<_>>(),
        "deadline_misses": stats.deadline_misses,
        "fitness": finite_or_null(stats.last_fitness()),
        "disabled_terms": disabled_terms_json(disabled),
        "rt": {
            "memory_locked": rt.memory_locked,
            "control_fifo": rt.control_fifo,
            "tracker_fifo": rt.tracker_fifo,
            "capture_fifo": rt.capture_fifo,
            "affinity_applied": rt.affinity_applied,
        },
    })
}

/// JSON has no NaN or infinity: those become null.
fn finite_or_null(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1000.0
}

/// One histogram as {count, min, median, p99, p999, max, mean} in µs (nulls when empty).
pub fn histogram_json(h: &LatencyHistogram) -> Value {
    let s = h.summary();
    if s.count == 0 {
        return json!({"count": 0, "min": null, "median": null, "p99": null, "p999": null,
            "max": null, "mean": null, "clamped": 0});
    }
    json!({
        "count": s.count,
        "min": us(s.min),
        "median": us(s.median),
        "p99": us(s.p99),
        "p999": us(s.p999),
        "max": us(s.max),
        "mean": s.mean / 1000.0,
        "clamped": h.clamped(),
    })
}

/// The `stats` body.
pub fn stats_json(stats: &Stats, server: &ServerCounters) -> Value {
    let mut phases = Map::new();
    for (p, n) in PHASES.iter().zip(stats.phase_cycles) {
        phases.insert(p.name().into(), json!(n));
    }
    json!({
        "records": stats.records,
        "records_missed": stats.records_missed,
        "histograms_us": {
            "wake_latency": histogram_json(&stats.wake_latency),
            "compute": histogram_json(&stats.compute),
            "frame_latency": histogram_json(&stats.frame_latency),
            "extract": histogram_json(&stats.extract),
            "voxel": histogram_json(&stats.voxel),
            "icp": histogram_json(&stats.icp),
        },
        "deadline_misses": stats.deadline_misses,
        "frames": {
            "captured": stats.frames_captured,
            "dropped": stats.frames_dropped,
            "tracked": stats.frames_tracked,
        },
        "fitness": {
            "count": stats.fitness.count,
            "non_finite": stats.fitness.non_finite,
            "min": finite_or_null(stats.fitness.min),
            "mean": finite_or_null(stats.fitness.mean()),
            "last": finite_or_null(stats.fitness.last),
        },
        "phase_cycles": phases,
        "server": {
            "accepted": server.accepted,
            "rejected_too_many": server.rejected_too_many,
            "dropped_slow": server.dropped_slow,
            "dropped_idle": server.dropped_idle,
            "bad_requests": server.bad_requests,
            "commands_forwarded": server.commands_forwarded,
            "commands_unauthorised": server.commands_unauthorised,
            "commands_timed_out": server.commands_timed_out,
            "samples_skipped": server.samples_skipped,
        },
    })
}

/// A subscription sample body. `fitness` is this record's frame's, else the newest known.
pub fn sample_json(r: &CycleRecord, fitness: f64) -> Value {
    json!({
        "cycle": r.cycle,
        "t_s": r.scheduled_ns as f64 * 1e-9,
        "phase": r.phase.name(),
        "arm": r.arm.name(),
        "fitness": finite_or_null(r.frame.map(|f| f.fitness).unwrap_or(fitness)),
        "s_m": finite_or_null(r.s_m),
        "length_m": finite_or_null(r.length_m),
        "contact_force_n": finite_or_null(r.contact_force_n),
        "q_cmd": r.q_cmd.map(finite_or_null),
        "v_cmd": r.v_cmd.map(finite_or_null),
        "tracking_error_m": finite_or_null(r.tracking_error_m),
        "rate_held": r.rate_held,
    })
}

/// The plain-text summary the daemon prints at exit: loop jitter, compute time, tracker stages,
/// deadline misses, frames, fitness and the latched trip.
pub fn render_summary(stats: &Stats) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "telemetry summary: {} cycles ({} lost by the queue)",
        stats.records, stats.records_missed
    );
    let rows = [
        ("wake latency", &stats.wake_latency),
        ("cycle compute", &stats.compute),
        ("frame latency", &stats.frame_latency),
        ("extract", &stats.extract),
        ("voxel", &stats.voxel),
        ("icp", &stats.icp),
    ];
    let _ = writeln!(
        out,
        "  {:<14} {:>8} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "(µs)", "count", "median", "p99", "p99.9", "max", "mean"
    );
    for (name, h) in rows {
        let s = h.summary();
        let _ = writeln!(
            out,
            "  {:<14} {:>8} {:>10.1} {:>10.1} {:>10.1} {:>10.1} {:>10.1}",
            name,
            s.count,
            us(s.median),
            us(s.p99),
            us(s.p999),
            us(s.max),
            s.mean / 1000.0
        );
    }
    let _ = writeln!(
        out,
        "  deadline misses {}; frames captured {}, dropped {}, tracked {}",
        stats.deadline_misses, stats.frames_captured, stats.frames_dropped, stats.frames_tracked
    );
    let f = &stats.fitness;
    let _ = writeln!(
        out,
        "  fitness min {:.3} mean {:.3} last {:.3} ({} frames)",
        f.min,
        f.mean(),
        f.last,
        f.count
    );
    let _ = match stats.latched_trip() {
        Some(t) => writeln!(
            out,
            "  latched trip: {} (code {}) value {} limit {} at cycle {}",
            reason_name(t.reason_code),
            t.reason_code,
            t.value,
            t.limit,
            t.cycle
        ),
        None => writeln!(out, "  no trip latched"),
    };
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::telemetry::record::Phase;

    #[test]
    fn status_names_the_trip_and_failing_reasons() {
        let mut s = Stats::new();
        let r = CycleRecord {
            phase: Phase::Hold,
            failing: TripReason::FitnessLow.bit() | TripReason::FrameStale.bit(),
            trip: TripRecord { reason_code: 1, value: 0.3, limit: 0.4, cycle: 9, seq: NO_SEQ },
            tripped_now: true,
            ..Default::default()
        };
        s.ingest(&r);
        let v = status_json(&s, &RtStatus::default(), 1.5, &[]);
        assert_eq!(v["phase"], "hold");
        assert_eq!(v["failing"], json!(["fitness_low", "frame_stale"]));
        assert_eq!(v["trip"]["reason"], "fitness_low");
        assert_eq!(v["trip"]["seq"], Value::Null);
        assert_eq!(v["trip_history"].as_array().map(|a| a.len()), Some(1));
        assert_eq!(reason_name(999), "unknown");
    }

    #[test]
    fn status_lists_the_terms_switched_off_with_their_codes() {
        use rt_core::degraded::{Reason, Term};
        let off = [DegradedTerm { term: Term::Outline, reason: Reason::NoOutline }];
        let v = status_json(&Stats::new(), &RtStatus::default(), 0.0, &off);
        assert_eq!(
            v["disabled_terms"],
            json!([{"term": "outline", "term_code": 1, "reason": "no_outline", "reason_code": 1}])
        );
        assert_eq!(status_json(&Stats::new(), &RtStatus::default(), 0.0, &[])["disabled_terms"], json!([]));
    }

    #[test]
    fn empty_stats_render_without_panicking() {
        let s = Stats::new();
        let v = stats_json(&s, &ServerCounters::default());
        assert_eq!(v["histograms_us"]["icp"]["count"], 0);
        assert_eq!(v["fitness"]["min"], Value::Null);
        assert!(render_summary(&s).contains("no trip latched"));
        assert_eq!(status_json(&s, &RtStatus::default(), 0.0, &[])["phase"], "unknown");
        let r = CycleRecord { s_m: f64::NAN, ..Default::default() };
        assert_eq!(sample_json(&r, f64::NAN)["s_m"], Value::Null);
    }
}
