//! `strokerd eval --sweep FILE`: the robustness sweep (issue 25). Every figure of the
//! evaluation comes from the simulator's default sensor, segmenter, distance and body; the
//! sweep strokes a matrix of grid points around those defaults instead — one knob at a time
//! ([`super::sweep_config`]: depth noise, dropout, segmenter boundary and blobs, distance, body
//! pose, twist, breathing, unseen body shapes, frame rate) plus a few combined corners — and
//! prints per point what the gates did: success, finished, trips by reason, worst path,
//! fitness, false trips per hour of healthy stroking ([`super::sweep_table`], a PNG by
//! [`super::sweep_plot`]). A stroke the daemon's own code ends (a start-up it refuses, a panic)
//! is a row's finding, not the end of the run. What the run cost is printed apart, being the
//! machine's.

use super::EvalError;
use super::lockstep::{TrialOptions, run_trial_cached};
use super::scenario::TrialSpec;
use super::sweep_config::{GridPoint, SweepPlan, point_config};
use super::sweep_table::{PointRow, Stroke, markdown, point_row, points_csv, strokes_csv};
use crate::config::Config;
use crate::run::stack_cache::StackCache;
use rt_core::Real;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// How the sweep's strokes run (the matrix itself is the [`SweepPlan`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SweepOptions {
    /// A completed stroke is a success only within this distance of the true path (m).
    pub tolerance_m: Real,
    /// Modelled capture → sample latency (s).
    pub latency_s: Real,
    /// Strokes run on through the retreat home (a trip there then counts).
    pub through_retreat: bool,
    /// Worker threads.
    pub jobs: usize,
    /// Output directory.
    pub out: PathBuf,
}

impl Default for SweepOptions {
    fn default() -> Self {
        Self {
            tolerance_m: 0.03,
            latency_s: TrialOptions::default().latency_s,
            through_retreat: false,
            jobs: 2,
            out: PathBuf::from("sweep-out"),
        }
    }
}

/// What the sweep produced.
#[derive(Debug, Clone)]
pub struct SweepReport {
    /// One row per grid point, in the plan's order.
    pub rows: Vec<PointRow>,
    /// Every stroke with its grid point's index, point by point in the plan's order.
    pub strokes: Vec<(usize, Stroke)>,
    /// The table (Markdown): a function of the plan alone, the same for any `--jobs`.
    pub table: String,
    /// What the run cost on this machine (wall, CPU): apart from the table.
    pub cost: String,
    /// Files written.
    pub files: Vec<PathBuf>,
    /// Wall time (s).
    pub wall_s: Real,
}

/// One stroke of the matrix.
struct Job {
    point: usize,
    spec: TrialSpec,
    cfg: Config,
}

fn check(plan: &SweepPlan, opts: &SweepOptions) -> Result<(), EvalError> {
    let bad = |what, value: String, allowed| Err(EvalError::Option { what, value, allowed });
    if !(1..=100).contains(&plan.runs) {
        return bad("--runs", plan.runs.to_string(), "1..=100 with --sweep");
    }
    if !(plan.max_s >= 5.0 && plan.max_s <= 600.0) {
        return bad("--max-s", plan.max_s.to_string(), "5..=600 s");
    }
    if !(opts.tolerance_m > 0.0 && opts.tolerance_m <= 0.5) {
        return bad("--tolerance-m", opts.tolerance_m.to_string(), "(0, 0.5] m");
    }
    if !(opts.latency_s >= 0.0 && opts.latency_s <= 0.5) {
        return bad("--latency-s", opts.latency_s.to_string(), "0..=0.5 s");
    }
    if !(1..=64).contains(&opts.jobs) {
        return bad("--jobs", opts.jobs.to_string(), "1..=64");
    }
    Ok(())
}

/// Every stroke of the plan, point by point (out-of-reach points have none).
fn jobs_of(base: &Config, plan: &SweepPlan) -> Vec<Job> {
    let mut jobs = Vec::new();
    for p in plan.points.iter().filter(|p| p.out_of_reach.is_none()) {
        for spec in plan.specs(p) {
            jobs.push(Job { point: p.index, spec, cfg: point_config(base, p, &spec) });
        }
    }
    jobs
}

/// Runs the plan's strokes on `opts.jobs` threads (progress on stderr), then writes the table,
/// the CSVs and the PNG into `opts.out`.
pub fn run_sweep(base: &Config, plan: &SweepPlan, opts: &SweepOptions) -> Result<SweepReport, EvalError> {
    check(plan, opts)?;
    let wall = Instant::now();
    let cpu0 = super::campaign::cpu_s();
    let trial = TrialOptions {
        latency_s: opts.latency_s,
        max_s: plan.max_s,
        through_retreat: opts.through_retreat,
        ..TrialOptions::default()
    };
    let jobs = jobs_of(base, plan);
    // Longest first, so the workers finish together: a stroke's cost grows with its frame
    // rate; then point by point and run by run, so the strokes of one seed at one point,
    // which start from one model frame, run close together and share its start-up build.
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    order.sort_by_key(|&i| (std::cmp::Reverse(jobs[i].cfg.sim.fps as u32), jobs[i].point, jobs[i].spec.run));
    let cache = StackCache::new(8);
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Stroke>>> = Mutex::new((0..jobs.len()).map(|_| None).collect());
    let worker = || {
        loop {
            let k = next.fetch_add(1, Ordering::Relaxed);
            let Some(&i) = order.get(k) else { break };
            let job = &jobs[i];
            let stroke = run_stroke(job, &trial, &cache);
            eprintln!(
                "sweep [{}/{}] point {} {}: {}",
                k + 1,
                jobs.len(),
                job.point,
                job.spec.label(),
                outcome(&stroke, opts.tolerance_m)
            );
            if let Ok(mut v) = results.lock() {
                v[i] = Some(stroke);
            }
        }
    };
    let panicked = std::thread::scope(|s| {
        let handles: Vec<_> = (0..opts.jobs.min(jobs.len().max(1))).map(|_| s.spawn(worker)).collect();
        handles.into_iter().map(|h| h.join()).any(|r| r.is_err())
    });
    if panicked {
        return Err(EvalError::Panicked);
    }
    let done: Vec<Stroke> =
        results.into_inner().map_err(|_| EvalError::Panicked)?.into_iter().flatten().collect();
    if done.len() != jobs.len() {
        return Err(EvalError::Panicked);
    }
    let rows: Vec<PointRow> = plan
        .points
        .iter()
        .map(|p| {
            let mine: Vec<&Stroke> =
                jobs.iter().zip(&done).filter(|(j, _)| j.point == p.index).map(|(_, r)| r).collect();
            point_row(p, &mine, opts.tolerance_m)
        })
        .collect();
    let table = markdown(&rows, plan, opts.tolerance_m);
    let wall_s = wall.elapsed().as_secs_f64();
    let (reused, built) = cache.counts();
    let cost = cost(&done, opts.jobs, wall_s, super::campaign::cpu_s() - cpu0, built, reused);
    let by_point: Vec<(&GridPoint, &Stroke)> =
        jobs.iter().zip(&done).map(|(j, r)| (&plan.points[j.point], r)).collect();
    let mut files = write(opts, &table, &cost, &rows, &by_point)?;
    files.extend(super::sweep_plot::success_png(&opts.out, &rows, opts.tolerance_m)?);
    let strokes = jobs.iter().map(|j| j.point).zip(done).collect();
    Ok(SweepReport { rows, strokes, table, cost, files, wall_s })
}

/// One stroke, with an error or a panic of the daemon's code kept as its outcome.
fn run_stroke(job: &Job, trial: &TrialOptions, cache: &StackCache) -> Stroke {
    let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        run_trial_cached(&job.cfg, &job.spec, trial, Some(cache))
    }));
    match run {
        Ok(Ok(r)) => Stroke::Ran(r),
        Ok(Err(e)) => Stroke::Error { spec: job.spec, code: e.code(), message: e.to_string() },
        Err(payload) => {
            let message = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "(no message)".into());
            Stroke::Panicked { spec: job.spec, message }
        }
    }
}

/// What the run cost on this machine: wall clock and CPU, not part of the table.
fn cost(done: &[Stroke], jobs: usize, wall_s: Real, cpu_s: Real, built: usize, reused: usize) -> String {
    let sim: Real = done.iter().filter_map(Stroke::result).map(|r| r.sim_s).fold(0.0, |a, b| a + b);
    let worker: Real = done.iter().filter_map(Stroke::result).map(|r| r.wall_s).fold(0.0, |a, b| a + b);
    let n = done.len().max(1) as Real;
    let mut s = String::new();
    let _ = writeln!(s, "Run cost (this machine, {jobs} jobs; wall clock, so not part of the table):\n");
    let _ = writeln!(
        s,
        "* {wall_s:.1} s wall, {cpu_s:.1} CPU-s for {} strokes: {:.1} CPU-s a stroke, {:.2} CPU-s per simulated s over {sim:.0} s simulated.",
        done.len(),
        cpu_s / n,
        cpu_s / sim.max(1e-9),
    );
    let _ = writeln!(
        s,
        "* Worker time {worker:.1} s in all ({:.1} s a stroke); start-up (model and tracker) built {built} times, reused {reused} times.",
        worker / n
    );
    s
}

fn write(
    opts: &SweepOptions,
    table: &str,
    cost: &str,
    rows: &[PointRow],
    strokes: &[(&GridPoint, &Stroke)],
) -> Result<Vec<PathBuf>, EvalError> {
    let dir = &opts.out;
    std::fs::create_dir_all(dir).map_err(|source| EvalError::Write { path: dir.clone(), source })?;
    let mut files = Vec::new();
    for (name, text) in [
        ("sweep.md", table.to_string()),
        ("sweep.csv", points_csv(rows)),
        ("sweep_strokes.csv", strokes_csv(strokes)),
        ("sweep_cost.md", cost.to_string()),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|source| EvalError::Write { path: path.clone(), source })?;
        files.push(path);
    }
    Ok(files)
}

/// One line on how a stroke ended (progress on stderr).
fn outcome(stroke: &Stroke, tolerance_m: Real) -> String {
    let t = match stroke {
        Stroke::Ran(t) => t,
        Stroke::Error { code, message, .. } => return format!("error {code}: {message}"),
        Stroke::Panicked { message, .. } => return format!("PANICKED: {message}"),
    };
    let path =
        format!("path max {:.1} cm ({:.1} s simulated in {:.1} s)", t.path_max_m * 100.0, t.sim_s, t.wall_s);
    if t.trip_code != 0 {
        format!("tripped {} at {:.1} s, {path}", super::sweep_table::trip_name(t.trip_code), t.trip_t_s)
    } else if t.success(tolerance_m) {
        format!("success, {path}")
    } else if t.completed {
        format!("completed off path, {path}")
    } else {
        "not done in time".into()
    }
}
