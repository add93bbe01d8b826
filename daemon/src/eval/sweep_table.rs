//! The sweep's numbers per grid point and their Markdown and CSV forms: a function of the
//! trials alone (no wall time), so the same matrix gives the same bytes for any `--jobs`.

use super::lockstep::TrialResult;
use super::metrics::quantile;
use super::scenario::TrialSpec;
use super::sweep_config::{GridPoint, SweepPlan};
use crate::telemetry::record::Phase;
use rt_core::Real;
use rt_core::interlock::TripReason;
use std::fmt::Write as _;

/// How one stroke of the sweep went. A stroke the daemon's own code stops (a start-up it
/// refuses, a panic) is a finding of the sweep like a trip, so it is kept, not fatal.
#[derive(Debug, Clone, PartialEq)]
pub enum Stroke {
    /// It ran to its end (whatever the end: success, trip, off path, not done).
    Ran(TrialResult),
    /// An error ended it that is not the interlock's: the simulator, the model or the tracker
    /// refused to start (or failed on the way), with the run error's code and message.
    Error {
        /// The stroke.
        spec: TrialSpec,
        /// [`crate::run::RunError::code`].
        code: u16,
        /// Its message.
        message: String,
    },
    /// It panicked (a bug), with the panic's message.
    Panicked {
        /// The stroke.
        spec: TrialSpec,
        /// The panic's message.
        message: String,
    },
}

impl Stroke {
    /// The stroke's spec.
    pub fn spec(&self) -> &TrialSpec {
        match self {
            Stroke::Ran(r) => &r.spec,
            Stroke::Error { spec, .. } | Stroke::Panicked { spec, .. } => spec,
        }
    }

    /// Its result, if it ran.
    pub fn result(&self) -> Option<&TrialResult> {
        match self {
            Stroke::Ran(r) => Some(r),
            _ => None,
        }
    }
}

/// One grid point's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct PointRow {
    /// The point.
    pub point: GridPoint,
    /// Strokes run (0 when out of reach).
    pub strokes: usize,
    /// Reached G, never tripped, ball within the tolerance: the evaluation's success.
    pub successes: usize,
    /// Reached G without a trip (the paper's criterion).
    pub finished: usize,
    /// Trips by reason: (code, name, strokes), by code.
    pub trips: Vec<(u16, &'static str, usize)>,
    /// Strokes neither finished nor tripped by `max_s`.
    pub not_done: usize,
    /// Strokes an error ended, by run error code: (code, strokes), by code.
    pub errors: Vec<(u16, usize)>,
    /// Strokes that panicked.
    pub panics: usize,
    /// Largest follow-phase distance of the ball from the true path over every stroke, up to
    /// its end or its trip (m; 0 when none followed, NaN when none ran).
    pub worst_path_m: Real,
    /// Least visibility-aware fitness (the one strokerd's gate reads) over every frame.
    pub fitness_min: Real,
    /// Median of the same.
    pub fitness_median: Real,
    /// Simulated seconds of the strokes, each from start-up to its end (trip, lift-off at G,
    /// or `max_s`): the exposure the false trips are counted against.
    pub stroke_s: Real,
}

impl PointRow {
    /// Strokes that tripped.
    pub fn tripped(&self) -> usize {
        self.trips.iter().map(|t| t.2).sum()
    }

    /// Trips per hour of healthy stroking: nothing is injected in the sweep, so every trip is
    /// a false one. NaN when nothing ran.
    pub fn false_trips_per_h(&self) -> Real {
        if self.stroke_s > 0.0 { self.tripped() as Real / (self.stroke_s / 3600.0) } else { Real::NAN }
    }

    /// Share of the strokes that succeeded (%), NaN when nothing ran.
    pub fn success_pct(&self) -> Real {
        pct(self.successes, self.strokes)
    }

    /// Share of the strokes that finished (%), NaN when nothing ran.
    pub fn finished_pct(&self) -> Real {
        pct(self.finished, self.strokes)
    }

    /// Strokes an error ended.
    pub fn errored(&self) -> usize {
        self.errors.iter().map(|e| e.1).sum()
    }

    /// "fitness_low (1) ×2, pose_jump (4) ×1", "–" for none.
    pub fn trips_text(&self) -> String {
        if self.trips.is_empty() {
            return "–".into();
        }
        let t: Vec<String> = self.trips.iter().map(|(c, n, k)| format!("{n} ({c}) ×{k}")).collect();
        t.join(", ")
    }

    /// "error 1202 ×1, panic ×1", "–" for none.
    pub fn errors_text(&self) -> String {
        let mut t: Vec<String> = self.errors.iter().map(|(c, k)| format!("error {c} ×{k}")).collect();
        if self.panics > 0 {
            t.push(format!("panic ×{}", self.panics));
        }
        if t.is_empty() { "–".into() } else { t.join(", ") }
    }
}

fn pct(k: usize, n: usize) -> Real {
    if n == 0 { Real::NAN } else { 100.0 * k as Real / n as Real }
}

/// A trip code's name ("unknown" for a code this build does not know).
pub fn trip_name(code: u16) -> &'static str {
    TripReason::from_code(code).map_or("unknown", |r| r.name())
}

/// The row of `point` from its strokes.
pub fn point_row(point: &GridPoint, strokes: &[&Stroke], tolerance_m: Real) -> PointRow {
    let results: Vec<&TrialResult> = strokes.iter().filter_map(|s| s.result()).collect();
    let mut errors: Vec<(u16, usize)> = Vec::new();
    for s in strokes {
        if let Stroke::Error { code, .. } = s {
            match errors.iter_mut().find(|e| e.0 == *code) {
                Some(e) => e.1 += 1,
                None => errors.push((*code, 1)),
            }
        }
    }
    errors.sort_unstable();
    let mut trips: Vec<(u16, &'static str, usize)> = Vec::new();
    for r in results.iter().filter(|r| r.trip_code != 0) {
        match trips.iter_mut().find(|t| t.0 == r.trip_code) {
            Some(t) => t.2 += 1,
            None => trips.push((r.trip_code, trip_name(r.trip_code), 1)),
        }
    }
    trips.sort_unstable_by_key(|t| t.0);
    let fitness: Vec<Real> =
        results.iter().flat_map(|r| r.frames.iter().map(|f| f.fitness_visible)).collect();
    PointRow {
        point: point.clone(),
        strokes: strokes.len(),
        successes: results.iter().filter(|r| r.success(tolerance_m)).count(),
        finished: results.iter().filter(|r| r.completed && r.trip_code == 0).count(),
        trips,
        not_done: results.iter().filter(|r| !r.completed && r.trip_code == 0).count(),
        errors,
        panics: strokes.iter().filter(|s| matches!(s, Stroke::Panicked { .. })).count(),
        worst_path_m: if results.is_empty() {
            Real::NAN
        } else {
            results.iter().map(|r| r.path_max_m).fold(0.0, Real::max)
        },
        fitness_min: quantile(&fitness, 0.0),
        fitness_median: quantile(&fitness, 0.5),
        stroke_s: results.iter().map(|r| r.sim_s).fold(0.0, |a, b| a + b),
    }
}

/// A number with `d` decimals, "–" when there is none.
fn num(x: Real, d: usize) -> String {
    if x.is_finite() { format!("{x:.d$}") } else { "–".into() }
}

/// The sweep's table (Markdown), with what it ran above and the totals below.
pub fn markdown(rows: &[PointRow], plan: &SweepPlan, tolerance_m: Real) -> String {
    let mut s = String::new();
    let patterns: Vec<String> =
        plan.patterns.iter().map(|p| format!("{}/{}", p.axes_name(), p.level_name())).collect();
    let _ = writeln!(
        s,
        "### Robustness sweep: {} grid points × {} stroke{} ({} × {} run{} from seed {}), strokerd mode\n",
        rows.len(),
        plan.strokes_per_point(),
        if plan.strokes_per_point() == 1 { "" } else { "s" },
        patterns.join(", "),
        plan.runs,
        if plan.runs == 1 { "" } else { "s" },
        plan.seed,
    );
    let _ = writeln!(
        s,
        "Success = reached G, never tripped, ball within {:.1} cm of the true path; finished = reached G \
         without a trip; not done = neither by max_s; errors = strokes the daemon's code ended, not the \
         interlock (a start-up refused: the run error's code). Nothing is injected: every trip is a false \
         one, counted per hour of the strokes' simulated time. Fitness is the visibility-aware one \
         strokerd's gate reads, over every frame.\n",
        tolerance_m * 100.0
    );
    let _ = writeln!(
        s,
        "| # | axis | value | strokes | success | finished | trips (reason (code) ×strokes) | not done | errors | worst path (cm) | fitness min | fitness median | false trips / h |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let p = &r.point;
        if let Some(why) = &p.out_of_reach {
            let _ = writeln!(
                s,
                "| {} | {} | {} | 0 | out of reach | – | {why} | – | – | – | – | – | – |",
                p.index,
                p.axis(),
                p.value()
            );
            continue;
        }
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {}/{} ({} %) | {}/{} ({} %) | {} | {} | {} | {} | {} | {} | {} |",
            p.index,
            p.axis(),
            p.value(),
            r.strokes,
            r.successes,
            r.strokes,
            num(r.success_pct(), 0),
            r.finished,
            r.strokes,
            num(r.finished_pct(), 0),
            r.trips_text(),
            r.not_done,
            r.errors_text(),
            num(r.worst_path_m * 100.0, 1),
            num(r.fitness_min, 3),
            num(r.fitness_median, 3),
            num(r.false_trips_per_h(), 1),
        );
    }
    let run: Vec<&PointRow> = rows.iter().filter(|r| r.point.out_of_reach.is_none()).collect();
    let strokes: usize = run.iter().map(|r| r.strokes).sum();
    let successes: usize = run.iter().map(|r| r.successes).sum();
    let finished: usize = run.iter().map(|r| r.finished).sum();
    let tripped: usize = run.iter().map(|r| r.tripped()).sum();
    let errored: usize = run.iter().map(|r| r.errored() + r.panics).sum();
    let hours: Real = run.iter().map(|r| r.stroke_s).fold(0.0, |a, b| a + b) / 3600.0;
    let failing: Vec<String> =
        run.iter().filter(|r| r.successes < r.strokes).map(|r| r.point.index.to_string()).collect();
    let _ = writeln!(
        s,
        "\nIn all: {strokes} strokes at {} points ({} out of reach), {successes} succeeded ({} %), {finished} finished, \
         {tripped} tripped in {:.2} h of stroking: {} false trips / h; {errored} ended by an error. Points below \
         100 % success: {}.",
        run.len(),
        rows.len() - run.len(),
        num(pct(successes, strokes), 0),
        hours,
        num(if hours > 0.0 { tripped as Real / hours } else { Real::NAN }, 1),
        if failing.is_empty() { "none".into() } else { failing.join(", ") },
    );
    s
}

/// One line per grid point.
pub fn points_csv(rows: &[PointRow]) -> String {
    let mut s = String::from(
        "point,axis,value,out_of_reach,strokes,successes,finished,success_pct,finished_pct,trips,trip_reasons,\
         not_done,errors,error_codes,panics,worst_path_m,fitness_min,fitness_median,stroke_s,false_trips_per_h\n",
    );
    for r in rows {
        let reasons: Vec<String> = r.trips.iter().map(|(c, n, k)| format!("{n}({c})x{k}")).collect();
        let codes: Vec<String> = r.errors.iter().map(|(c, k)| format!("{c}x{k}")).collect();
        let ran = r.point.out_of_reach.is_none();
        let f = |x: Real, d: usize| if ran && x.is_finite() { format!("{x:.d$}") } else { String::new() };
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.point.index,
            r.point.axis(),
            csv_field(&r.point.value()),
            csv_field(r.point.out_of_reach.as_deref().unwrap_or("")),
            r.strokes,
            r.successes,
            r.finished,
            f(r.success_pct(), 1),
            f(r.finished_pct(), 1),
            r.tripped(),
            reasons.join(";"),
            r.not_done,
            r.errored(),
            codes.join(";"),
            r.panics,
            f(r.worst_path_m, 5),
            f(r.fitness_min, 4),
            f(r.fitness_median, 4),
            f(r.stroke_s, 2),
            f(r.false_trips_per_h(), 2),
        );
    }
    s
}

/// One line per stroke, with the phase it tripped in (the gate work's starting point) and,
/// for a stroke an error ended, the error's code and message.
pub fn strokes_csv(strokes: &[(&GridPoint, &Stroke)]) -> String {
    let mut s = String::from(
        "point,axis,value,pattern,run,seed,completed,trip_code,trip_reason,trip_t_s,trip_phase,path_max_m,\
         track_max_m,fitness_min,frames,sim_s,error_code,error\n",
    );
    for (p, stroke) in strokes {
        let spec = stroke.spec();
        let _ = write!(
            s,
            "{},{},{},{},{},{},",
            p.index,
            p.axis(),
            csv_field(&p.value()),
            spec.kind.name(),
            spec.run,
            spec.seed
        );
        let r = match stroke {
            Stroke::Ran(r) => r,
            Stroke::Error { code, message, .. } => {
                let _ = writeln!(s, "false,0,,,,,,,0,,{code},{}", csv_field(message));
                continue;
            }
            Stroke::Panicked { message, .. } => {
                let _ = writeln!(s, "false,0,,,,,,,0,,,{}", csv_field(&format!("panic: {message}")));
                continue;
            }
        };
        let fitness: Vec<Real> = r.frames.iter().map(|f| f.fitness_visible).collect();
        let phase = if r.trip_code == 0 { "" } else { trip_phase(r).map_or("", Phase::name) };
        let _ = writeln!(
            s,
            "{},{},{},{:.3},{},{:.5},{:.5},{:.4},{},{:.2},,",
            r.completed,
            r.trip_code,
            if r.trip_code == 0 { "" } else { trip_name(r.trip_code) },
            r.trip_t_s,
            phase,
            r.path_max_m,
            r.track_max_m,
            quantile(&fitness, 0.0),
            r.frames.len(),
            r.sim_s,
        );
    }
    s
}

/// The controller's phase at the last frame captured by the trip.
fn trip_phase(r: &TrialResult) -> Option<Phase> {
    r.frames.iter().rev().find(|f| f.t_s <= r.trip_t_s).map(|f| f.phase)
}

/// A CSV field, quoted when it holds a comma or a quote.
fn csv_field(v: &str) -> String {
    if v.contains([',', '"', '\n']) { format!("\"{}\"", v.replace('"', "\"\"")) } else { v.to_string() }
}
