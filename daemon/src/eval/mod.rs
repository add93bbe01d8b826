//! `strokerd eval`: the paper's experiments in simulation, with the whole daemon stack in
//! lockstep with the simulator ([`lockstep`]), for the paper's method and ours side by side on
//! the same seeds ([`scenario`]): the success rate over Table I's nine patterns and the
//! fitness and orientation error of Table II's six conditions ([`summary`]), printed in the
//! paper's layout beside its numbers ([`tables`]), written as CSV/JSON ([`output`]) and drawn
//! as PNG plots ([`plots`]). Beside them, the fault campaign ([`campaign`]) and the robustness
//! sweep over the simulator's settings ([`sweep`]).

pub mod branch;
pub mod campaign;
pub mod faults;
pub mod fork;
pub mod frame_faults;
pub mod lockstep;
pub mod metrics;
pub mod output;
pub mod paper;
pub mod plots;
pub mod reach_oracle;
pub mod scenario;
pub mod stepper;
pub mod summary;
pub mod sweep;
pub mod sweep_config;
pub mod sweep_knob;
pub mod sweep_plot;
pub mod sweep_reach;
pub mod sweep_table;
pub mod tables;
pub mod trunk;

use crate::config::Config;
use crate::run::stack_cache::StackCache;
use lockstep::{TrialOptions, TrialResult, run_trial_cached};
use rt_core::Real;
use scenario::{Condition, Mode, Pattern, TrialKind, TrialSpec, seed_of, trial_config};
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// What to evaluate.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalOptions {
    /// Runs per Table I pattern and mode (the paper: 5).
    pub runs: u32,
    /// Runs per Table II condition and mode (the paper measured each once).
    pub condition_runs: u32,
    /// Seed of run 0 (run k uses [`seed_of`]).
    pub seed: u64,
    /// Modes to run.
    pub modes: Vec<Mode>,
    /// A completed stroke counts as a success only within this distance of the true path (m).
    pub tolerance_m: Real,
    /// Trial timing.
    pub trial: TrialOptions,
    /// Worker threads (trials are independent).
    pub jobs: usize,
    /// Output directory.
    pub out: PathBuf,
    /// Run only the trials whose pattern or condition is named here (e.g. "C4", "yaw/higher");
    /// empty = all.
    pub only: Vec<String>,
}

impl Default for EvalOptions {
    fn default() -> Self {
        Self {
            runs: 5,
            condition_runs: 1,
            seed: 1,
            modes: Mode::ALL.to_vec(),
            tolerance_m: 0.03,
            trial: TrialOptions::default(),
            jobs: 2,
            out: PathBuf::from("eval-out"),
            only: Vec::new(),
        }
    }
}

/// Why the evaluation could not run. Codes in the 1400 block.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// An option is out of range.
    #[error("eval: {what}: {value} (expected {allowed})")]
    Option {
        /// The option.
        what: &'static str,
        /// Its value.
        value: String,
        /// What is allowed.
        allowed: &'static str,
    },
    /// A trial could not start (its config was rejected or the model failed).
    #[error("eval: trial {trial}: {source}")]
    Trial {
        /// The trial's label.
        trial: String,
        /// Why.
        source: crate::run::RunError,
    },
    /// An output file could not be written.
    #[error("eval: cannot write {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A plot could not be drawn.
    #[error("eval: plot: {0}")]
    Plot(#[from] crate::plot::PlotError),
    /// A worker thread panicked (a bug).
    #[error("eval: a worker thread panicked")]
    Panicked,
}

impl EvalError {
    /// Stable numeric code.
    pub fn code(&self) -> u16 {
        match self {
            EvalError::Option { .. } => 1400,
            EvalError::Trial { .. } => 1401,
            EvalError::Write { .. } => 1402,
            EvalError::Plot(_) => 1403,
            EvalError::Panicked => 1404,
        }
    }
}

/// What the evaluation produced.
#[derive(Debug, Clone)]
pub struct EvalReport {
    /// Every trial.
    pub results: Vec<TrialResult>,
    /// The tables as Markdown.
    pub tables: String,
    /// Files written.
    pub files: Vec<PathBuf>,
    /// Wall time (s).
    pub wall_s: Real,
}

/// Every trial of an evaluation, success runs first.
pub fn trial_specs(opts: &EvalOptions) -> Vec<TrialSpec> {
    let mut specs = Vec::new();
    for run in 0..opts.runs {
        for pattern in Pattern::all() {
            for &mode in &opts.modes {
                let seed = seed_of(opts.seed, run);
                specs.push(TrialSpec { kind: TrialKind::Success(pattern), mode, run, seed });
            }
        }
    }
    for run in 0..opts.condition_runs {
        for condition in Condition::ALL {
            for &mode in &opts.modes {
                let seed = seed_of(opts.seed, run);
                specs.push(TrialSpec { kind: TrialKind::Condition(condition), mode, run, seed });
            }
        }
    }
    if !opts.only.is_empty() {
        specs.retain(|s| opts.only.iter().any(|o| *o == s.kind.name()));
    }
    specs
}

fn check(opts: &EvalOptions) -> Result<(), EvalError> {
    let bad = |what, value: String, allowed| Err(EvalError::Option { what, value, allowed });
    if opts.runs > 1000 {
        return bad("--runs", opts.runs.to_string(), "0..=1000");
    }
    if opts.condition_runs > 100 {
        return bad("--condition-runs", opts.condition_runs.to_string(), "0..=100");
    }
    if opts.runs == 0 && opts.condition_runs == 0 {
        return bad("--runs", "0".into(), "at least one run of something");
    }
    for o in &opts.only {
        let known = Pattern::all().iter().any(|p| TrialKind::Success(*p).name() == *o)
            || Condition::ALL.iter().any(|c| TrialKind::Condition(*c).name() == *o);
        if !known {
            return bad(
                "--only",
                o.clone(),
                "C1..C6 or a pattern such as pitch/lower, yaw/higher, pitch+yaw/middle",
            );
        }
    }
    if opts.modes.is_empty() {
        return bad("--mode", "none".into(), "paper, strokerd or both");
    }
    if !(opts.tolerance_m > 0.0 && opts.tolerance_m <= 0.5) {
        return bad("--tolerance-m", opts.tolerance_m.to_string(), "(0, 0.5] m");
    }
    let t = &opts.trial;
    if !(t.track_only_s >= 1.0 && t.track_only_s <= 600.0) {
        return bad("--track-only-s", t.track_only_s.to_string(), "1..=600 s");
    }
    if !(t.max_s >= 5.0 && t.max_s <= 600.0) {
        return bad("--max-s", t.max_s.to_string(), "5..=600 s");
    }
    if !(t.latency_s >= 0.0 && t.latency_s <= 0.5) {
        return bad("--latency-s", t.latency_s.to_string(), "0..=0.5 s");
    }
    if !(1..=64).contains(&opts.jobs) {
        return bad("--jobs", opts.jobs.to_string(), "1..=64");
    }
    Ok(())
}

/// Runs every trial on `opts.jobs` threads (progress on stderr), then writes the tables, data
/// and plots into `opts.out`.
pub fn run_eval(base: &Config, opts: &EvalOptions) -> Result<EvalReport, EvalError> {
    check(opts)?;
    let wall = Instant::now();
    let specs = trial_specs(opts);
    // Every trial's config is checked before any runs, so a bad one fails in a second.
    let configs: Vec<Config> = specs.iter().map(|s| trial_config(base, s)).collect();
    // Longest first, so the workers finish together: the conditions (30 s and more of
    // simulated time), then the success-rate trials; strokerd's (the costlier tracker) before
    // the paper's. Run by run, so the trials of one seed, which start from one model frame,
    // run close together and reuse its model and tracker (built once per mode and seed).
    // Results keep the specs' order.
    let mut order: Vec<usize> = (0..specs.len()).collect();
    order.sort_by_key(|&i| {
        let s = &specs[i];
        (!matches!(s.kind, TrialKind::Condition(_)), s.run, s.mode != Mode::Strokerd)
    });
    let cache = StackCache::new(8);
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<TrialResult, EvalError>>>> =
        Mutex::new((0..specs.len()).map(|_| None).collect());
    let worker = || {
        loop {
            let k = next.fetch_add(1, Ordering::Relaxed);
            let Some(&i) = order.get(k) else { break };
            let spec = &specs[i];
            let r = run_trial_cached(&configs[i], spec, &opts.trial, Some(&cache))
                .map_err(|source| EvalError::Trial { trial: spec.label(), source });
            if let Ok(t) = &r {
                eprintln!(
                    "eval [{}/{}] {}: {} ({:.1} s simulated in {:.1} s)",
                    k + 1,
                    specs.len(),
                    spec.label(),
                    outcome(t, opts.tolerance_m),
                    t.sim_s,
                    t.wall_s
                );
            }
            let failed = r.is_err();
            if let Ok(mut v) = results.lock() {
                v[i] = Some(r);
            }
            if failed {
                // The first error ends the evaluation: stop handing out trials.
                next.store(specs.len(), Ordering::Relaxed);
            }
        }
    };
    let panicked = std::thread::scope(|s| {
        let handles: Vec<_> = (0..opts.jobs.min(specs.len().max(1))).map(|_| s.spawn(worker)).collect();
        handles.into_iter().map(|h| h.join()).any(|r| r.is_err())
    });
    if panicked {
        return Err(EvalError::Panicked);
    }
    let (reused, built) = cache.counts();
    eprintln!("eval: start-up (model and tracker) built {built} times, reused {reused} times");
    let mut done = Vec::with_capacity(specs.len());
    for r in results.into_inner().map_err(|_| EvalError::Panicked)?.into_iter().flatten() {
        done.push(r?);
    }
    let fps = base.sim.fps;
    let summary = summary::Summary::of(&done, opts.tolerance_m, 1.0 / fps);
    let tables = output::tables_text(&summary, opts, fps);
    let mut files = output::write_all(&done, &summary, opts, &tables, fps)?;
    files.extend(plots::draw_all(&done, &summary, opts)?);
    Ok(EvalReport { results: done, tables, files, wall_s: wall.elapsed().as_secs_f64() })
}

/// One word on how a trial ended.
fn outcome(t: &TrialResult, tolerance_m: Real) -> String {
    let path =
        format!("path max {:.1} cm (tracked path {:.1} cm)", t.path_max_m * 100.0, t.track_max_m * 100.0);
    if t.trip_code != 0 {
        let name = rt_core::interlock::TripReason::from_code(t.trip_code).map_or("unknown", |r| r.name());
        format!("tripped {name} at {:.1} s, {path}", t.trip_t_s)
    } else if !t.spec.strokes() {
        "tracked".into()
    } else if t.success(tolerance_m) {
        format!("success, {path}")
    } else if t.completed {
        format!("completed off path, {path}")
    } else {
        "not done in time".into()
    }
}
