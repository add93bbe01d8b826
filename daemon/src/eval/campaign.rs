//! `strokerd eval --campaign`: the fault campaign (issue 24). N sessions, each one stroke on
//! its own seed carrying one injection of every fault class in random order (SIGTERM last: it
//! latches for good), and N clean strokes on the same seeds with the same machinery and no
//! injection, whose trips must be 0 so that a gate cannot pass by being trigger-happy. Prints
//! and writes the per-class table (docs/fault_campaign.md explains every column).

use super::EvalError;
use super::faults::{FaultClass, Injection, Injector, Rng};
use super::lockstep::{TrialOptions, run_trial_hooked};
use super::scenario::{Mode, Pattern, TrialKind, TrialSpec, seed_of, trial_config};
use crate::config::Config;
use crate::run::stack_cache::StackCache;
use rt_core::Real;
use std::fmt::Write as _;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// What the campaign runs.
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignOptions {
    /// Injections per class (= sessions = clean strokes).
    pub injections: u32,
    /// Seed of session 0 (session k uses [`seed_of`]).
    pub seed: u64,
    /// Worker threads.
    pub jobs: usize,
    /// Output directory.
    pub out: PathBuf,
}

/// One session's or clean stroke's outcome.
#[derive(Debug, Clone, Default)]
pub struct SessionResult {
    /// Its injections (empty for a clean stroke).
    pub injections: Vec<Injection>,
    /// Trips with no fault on.
    pub unprovoked_trips: Vec<u16>,
    /// Injections never run (the session got stuck).
    pub not_run: Vec<FaultClass>,
    /// The trial panicked.
    pub panicked: bool,
    /// Strokes completed.
    pub strokes_done: u32,
    /// Simulated seconds.
    pub sim_s: Real,
}

/// The campaign's outcome.
#[derive(Debug, Clone)]
pub struct CampaignReport {
    /// Sessions with injections.
    pub sessions: Vec<SessionResult>,
    /// Clean strokes.
    pub clean: Vec<SessionResult>,
    /// The table (Markdown).
    pub table: String,
    /// Targets not met (empty = all met).
    pub failures: Vec<String>,
    /// Wall time (s).
    pub wall_s: Real,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// The waist's sway in the campaign (deg): about what a 30 s stroke at Table I's speeds turns
/// by (15–32°), halved to a ± range.
const SWAY_AMPLITUDE_DEG: Real = 10.0;

/// Session `k`'s trial: a Table I pattern in turn, strokerd's tracker, through the retreat.
fn spec_of(opts: &CampaignOptions, k: u32) -> TrialSpec {
    let pattern = Pattern::all()[k as usize % 9];
    TrialSpec { kind: TrialKind::Success(pattern), mode: Mode::Strokerd, run: k, seed: seed_of(opts.seed, k) }
}

/// Session `k`'s schedule: every class but SIGTERM in a random order, then SIGTERM.
fn schedule_of(seed: u64) -> Vec<FaultClass> {
    let mut rng = Rng::new(seed ^ 0x5c4e_d01e);
    let mut v: Vec<FaultClass> = FaultClass::ALL.into_iter().filter(|c| *c != FaultClass::Sigterm).collect();
    for i in (1..v.len()).rev() {
        v.swap(i, rng.int(0, i as u64) as usize);
    }
    v.push(FaultClass::Sigterm);
    v
}

fn run_one(
    base: &Config,
    spec: &TrialSpec,
    faults: bool,
    cache: &StackCache,
) -> Result<SessionResult, EvalError> {
    let mut cfg = trial_config(base, spec);
    // Sessions run minutes: the waist sways within what one stroke sees instead of turning on
    // (clean strokes too, so both run the same world and share the model build).
    cfg.sim.sway_amplitude_deg = Some(SWAY_AMPLITUDE_DEG);
    let opts = TrialOptions {
        max_s: 900.0,
        operator_rearm: false,
        through_retreat: true,
        ..TrialOptions::default()
    };
    let schedule = if faults { schedule_of(spec.seed) } else { Vec::new() };
    let mut inj = Injector::new(&cfg, spec.seed, schedule);
    let r = catch_unwind(AssertUnwindSafe(|| run_trial_hooked(&cfg, spec, &opts, Some(cache), &mut inj)));
    match r {
        Err(_) => Ok(SessionResult { panicked: true, ..SessionResult::default() }),
        Ok(Err(source)) => Err(EvalError::Trial { trial: spec.label(), source }),
        Ok(Ok(t)) => Ok(SessionResult {
            injections: inj.done,
            unprovoked_trips: inj.unprovoked_trips,
            not_run: inj.not_run,
            panicked: false,
            strokes_done: inj.strokes_done,
            sim_s: t.sim_s,
        }),
    }
}

/// Runs the campaign on `opts.jobs` threads (progress on stderr), writes the table and the
/// injections' CSV into `opts.out`.
pub fn run_campaign(base: &Config, opts: &CampaignOptions) -> Result<CampaignReport, EvalError> {
    if !(1..=1000).contains(&opts.injections) {
        return Err(EvalError::Option {
            what: "--injections",
            value: opts.injections.to_string(),
            allowed: "1..=1000",
        });
    }
    if !(1..=64).contains(&opts.jobs) {
        return Err(EvalError::Option { what: "--jobs", value: opts.jobs.to_string(), allowed: "1..=64" });
    }
    let wall = Instant::now();
    // Session k and clean stroke k share a seed, so they share the model build.
    let work: Vec<(u32, bool)> = (0..opts.injections).flat_map(|k| [(k, true), (k, false)]).collect();
    let cache = StackCache::new(4);
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<SessionResult, EvalError>>>> =
        Mutex::new((0..work.len()).map(|_| None).collect());
    let worker = || {
        loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            let Some(&(k, faults)) = work.get(i) else { break };
            let spec = spec_of(opts, k);
            let t0 = Instant::now();
            let r = run_one(base, &spec, faults, &cache);
            if let Ok(s) = &r {
                eprintln!(
                    "campaign [{}/{}] {} {}: {} injections, {} unprovoked trips{} ({:.1} s simulated in {:.1} s)",
                    i + 1,
                    work.len(),
                    if faults { "faults" } else { "clean" },
                    spec.label(),
                    s.injections.len(),
                    s.unprovoked_trips.len(),
                    if s.panicked { ", PANICKED" } else { "" },
                    s.sim_s,
                    t0.elapsed().as_secs_f64()
                );
            }
            let failed = r.is_err();
            if let Ok(mut v) = results.lock() {
                v[i] = Some(r);
            }
            if failed {
                next.store(work.len(), Ordering::Relaxed);
            }
        }
    };
    let panicked = std::thread::scope(|s| {
        let handles: Vec<_> = (0..opts.jobs.min(work.len())).map(|_| s.spawn(worker)).collect();
        handles.into_iter().map(|h| h.join()).any(|r| r.is_err())
    });
    if panicked {
        return Err(EvalError::Panicked);
    }
    let (mut sessions, mut clean) = (Vec::new(), Vec::new());
    for (r, &(_, faults)) in results.into_inner().map_err(|_| EvalError::Panicked)?.into_iter().zip(&work) {
        let Some(r) = r else { continue };
        if faults { sessions.push(r?) } else { clean.push(r?) }
    }
    let wall_s = wall.elapsed().as_secs_f64();
    let (table, failures) = table(&sessions, &clean, opts, wall_s);
    let files = write(opts, &table, &sessions)?;
    Ok(CampaignReport { sessions, clean, table, failures, wall_s, files })
}

/// Rounding allowance of a limit share: ruckig's stop runs exactly at its limits, and a finite
/// difference of two accelerations at the jerk limit is 1 ± 1e-12.
const SHARE_TOL: Real = 1e-9;

/// Largest commanded speed (rad/s or m/s) counted as at rest: the stop's velocities are zero to
/// ~1e-16 (rounding), a motion is orders of magnitude above 1e-9.
const SPEED_TOL: Real = 1e-9;

/// Median and max of `v` (None when empty).
fn median_max(v: &mut [i64]) -> Option<(i64, i64)> {
    v.sort_unstable();
    Some((*v.get(v.len() / 2)?, *v.last()?))
}

/// One class's row and whether it meets its targets.
fn class_row(
    class: FaultClass,
    all: &[&Injection],
    not_run: usize,
    out: &mut String,
    failures: &mut Vec<String>,
) {
    let n = all.len();
    let detected = all.iter().filter(|i| i.trip_cycle.is_some()).count();
    let right = all.iter().filter(|i| i.right_code()).count();
    let mut lat: Vec<i64> = all.iter().filter(|i| i.right_code()).filter_map(|i| i.latency()).collect();
    let lat = median_max(&mut lat);
    let share = |k: usize| all.iter().map(|i| i.shares[k]).fold(0.0, Real::max);
    let travel = all.iter().map(|i| i.ball_travel_m).fold(0.0, Real::max);
    let latched = all.iter().map(|i| i.latched_speed).fold(0.0, Real::max);
    let pct = |k: usize| if n == 0 { 0.0 } else { 100.0 * k as Real / n as Real };
    let mut codes: Vec<(u16, usize)> = Vec::new();
    for i in all {
        match codes.iter_mut().find(|c| c.0 == i.trip_code) {
            Some(c) => c.1 += 1,
            None => codes.push((i.trip_code, 1)),
        }
    }
    codes.sort_unstable();
    let codes: Vec<String> = codes.iter().map(|(c, k)| format!("{c}×{k}")).collect();
    let mut phases = [0usize; 10];
    for i in all {
        phases[i.phase as usize] += 1;
    }
    let lat_s = lat.map_or("–".to_string(), |(m, x)| format!("{m} / {x}"));
    let _ = writeln!(
        out,
        "| {} | {} | {:.0} | {:.0} | {} | {:.2} | {:.2} | {:.2} | {:.1} | {:.1e} | {} | {}/{}/{}/{}/{} | {} |",
        class.name(),
        n,
        pct(detected),
        pct(right),
        lat_s,
        share(0),
        share(1),
        share(2),
        travel * 1000.0,
        latched,
        codes.join(" "),
        phases[2],
        phases[3],
        phases[4],
        phases[5],
        phases[6],
        not_run,
    );
    // 1 frame (3.3 cycles at 30 fps and 100 Hz) + 1 cycle for the tracker's faults.
    let max_lat = if class.control_side() { 1 } else { 4 };
    if n == 0 || right < n {
        failures.push(format!("{}: {right}/{n} detected with the right code", class.name()));
    }
    // The drift's unreachable moment is not known outside the IK: its latency counts from
    // the drift's first sample and is reported, not judged.
    if let Some((_, x)) = lat.filter(|_| class != FaultClass::IkUnreachable)
        && x > max_lat
    {
        failures.push(format!("{}: max latency {x} cycles > {max_lat}", class.name()));
    }
    for (k, what) in ["velocity", "acceleration", "jerk"].iter().enumerate() {
        if share(k) > 1.0 + SHARE_TOL {
            failures.push(format!("{}: {what} share {:.3} > 1", class.name(), share(k)));
        }
    }
    if latched > SPEED_TOL {
        failures.push(format!("{}: moved at {latched:.1e} while latched", class.name()));
    }
}

/// The campaign's table (Markdown) and the targets it misses.
fn table(
    sessions: &[SessionResult],
    clean: &[SessionResult],
    opts: &CampaignOptions,
    wall_s: Real,
) -> (String, Vec<String>) {
    let mut out = String::new();
    let mut failures = Vec::new();
    let _ = writeln!(
        out,
        "Fault campaign: {} sessions from seed {} ({} jobs), {} clean strokes; {:.1} s wall.\n",
        sessions.len(),
        opts.seed,
        opts.jobs,
        clean.len(),
        wall_s
    );
    let _ = writeln!(
        out,
        "| class | injections | detected % | right code % | latency median / max (cycles) | v share | a share | jerk share | ball travel max (mm) | latched speed | codes | phase A/D/F/L/R | not run |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for class in FaultClass::ALL {
        let all: Vec<&Injection> =
            sessions.iter().flat_map(|s| &s.injections).filter(|i| i.class == class).collect();
        let not_run = sessions.iter().flat_map(|s| &s.not_run).filter(|c| **c == class).count();
        class_row(class, &all, not_run, &mut out, &mut failures);
    }
    let panics = sessions.iter().chain(clean).filter(|s| s.panicked).count();
    let unprovoked: usize = sessions.iter().map(|s| s.unprovoked_trips.len()).sum();
    let clean_trips: Vec<u16> = clean.iter().flat_map(|s| s.unprovoked_trips.iter().copied()).collect();
    let clean_done: u32 = clean.iter().map(|s| s.strokes_done).sum();
    let clean_s: Real = clean.iter().map(|s| s.sim_s).sum();
    let fault_s: Real = sessions.iter().map(|s| s.sim_s).sum();
    let _ = writeln!(out);
    let _ = writeln!(out, "Panics: {panics} (of {} trials).", sessions.len() + clean.len());
    let _ = writeln!(
        out,
        "Clean strokes: {} run, {clean_done} completed, {} trips {:?} ({clean_s:.0} s simulated).",
        clean.len(),
        clean_trips.len(),
        clean_trips
    );
    let _ = writeln!(out, "Trips in the sessions with no fault on: {unprovoked} ({fault_s:.0} s simulated).");
    if panics > 0 {
        failures.push(format!("{panics} panics"));
    }
    if !clean_trips.is_empty() {
        failures.push(format!("{} trips in clean strokes: {clean_trips:?}", clean_trips.len()));
    }
    if clean_done < clean.len() as u32 {
        failures.push(format!("only {clean_done} of {} clean strokes completed", clean.len()));
    }
    let _ = writeln!(
        out,
        "\nTargets: {}",
        if failures.is_empty() { "all met".into() } else { failures.join("; ") }
    );
    (out, failures)
}

fn write(opts: &CampaignOptions, table: &str, sessions: &[SessionResult]) -> Result<Vec<PathBuf>, EvalError> {
    let dir = &opts.out;
    std::fs::create_dir_all(dir).map_err(|source| EvalError::Write { path: dir.clone(), source })?;
    let mut csv = String::from(
        "class,seed,phase,start_cycle,cycles,magnitude,observable_cycle,trip_cycle,trip_code,right_code,latency,v_share,a_share,j_share,ball_travel_m,latched_speed\n",
    );
    for i in sessions.iter().flat_map(|s| &s.injections) {
        let opt = |v: Option<u64>| v.map_or(String::new(), |v| v.to_string());
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            i.class.name(),
            i.seed,
            i.phase.name(),
            i.start_cycle,
            i.params.cycles,
            i.params.magnitude,
            opt(i.observable_cycle),
            opt(i.trip_cycle),
            i.trip_code,
            i.right_code(),
            i.latency().map_or(String::new(), |l| l.to_string()),
            i.shares[0],
            i.shares[1],
            i.shares[2],
            i.ball_travel_m,
            i.latched_speed
        );
    }
    let mut files = Vec::new();
    for (name, text) in [("fault_campaign.md", table), ("fault_campaign.csv", csv.as_str())] {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|source| EvalError::Write { path: path.clone(), source })?;
        files.push(path);
    }
    Ok(files)
}
