//! `strokerd eval --campaign`: the fault campaign (issue 24). Clean strokes on their own seeds
//! (the trunks, [`super::trunk`]), each with a few injections of every fault class forked off
//! it at random points of its phases ([`super::fork`], [`super::branch`]): `--injections` per
//! class in all, over ⌈injections / per_stroke⌉ trunks, whose trips must be 0 so that a gate
//! cannot pass by being trigger-happy. Prints and writes the per-class table
//! (docs/fault_campaign.md explains every column) and, apart from it, what the run cost.

use super::EvalError;
use super::faults::{FaultClass, Injection};
use super::lockstep::TrialOptions;
use super::scenario::{Mode, Pattern, TrialKind, TrialSpec, seed_of, trial_config};
use super::trunk::{TrunkResult, draw_points, run_trunk};
use crate::config::Config;
use rt_core::Real;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Injections of every class forked off one clean stroke by default: one, so 100 per class run
/// 100 clean strokes, as many fault-free strokes as injections of a class (the false-trip
/// check). That costs ~1 900 CPU-s, about the 15 minutes on two cores the issue allows;
/// `--per-stroke 5` fits well inside with 20 clean strokes (docs/fault_campaign.md, "Budget").
pub const DEFAULT_PER_STROKE: u32 = 1;

/// What the campaign runs.
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignOptions {
    /// Injections per class.
    pub injections: u32,
    /// Injections per class forked off one clean stroke (the last stroke may carry fewer).
    pub per_stroke: u32,
    /// Seed of clean stroke 0 (stroke k uses [`seed_of`]).
    pub seed: u64,
    /// Worker threads (one clean stroke and its branches each).
    pub jobs: usize,
    /// Output directory.
    pub out: PathBuf,
    /// Only these classes are injected (empty: all). The points of every class are still
    /// drawn, so a class's injections are the same with or without the filter.
    pub classes: Vec<FaultClass>,
}

impl CampaignOptions {
    /// Clean strokes run: ⌈injections / per_stroke⌉.
    pub fn strokes(&self) -> u32 {
        self.injections.div_ceil(self.per_stroke.max(1))
    }

    /// The class is injected in this run.
    fn runs_class(&self, class: FaultClass) -> bool {
        self.classes.is_empty() || self.classes.contains(&class)
    }

    /// Injections per class forked off stroke `k`.
    fn per_class(&self, k: u32) -> u32 {
        self.per_stroke.min(self.injections.saturating_sub(k * self.per_stroke))
    }
}

/// The campaign's outcome.
#[derive(Debug, Clone)]
pub struct CampaignReport {
    /// Each clean stroke with its injections, in stroke order.
    pub trunks: Vec<TrunkResult>,
    /// The table (Markdown): a function of the options' seed and counts alone.
    pub table: String,
    /// What the run cost (wall clock, CPU, forks): this machine's, not part of the table.
    pub cost: String,
    /// Targets not met (empty = all met).
    pub failures: Vec<String>,
    /// Wall time (s).
    pub wall_s: Real,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// The waist's sway in the campaign (deg): about what a 30 s stroke at Table I's speeds turns
/// by (15–32°), halved to a ± range (the campaign's strokes have always swayed, so that a
/// long run sees the same world as a short one).
const SWAY_AMPLITUDE_DEG: Real = 10.0;

/// Clean stroke `k`'s trial: a Table I pattern in turn, strokerd's tracker, through the retreat.
fn spec_of(opts: &CampaignOptions, k: u32) -> TrialSpec {
    let pattern = Pattern::all()[k as usize % 9];
    TrialSpec { kind: TrialKind::Success(pattern), mode: Mode::Strokerd, run: k, seed: seed_of(opts.seed, k) }
}

fn run_one(base: &Config, opts: &CampaignOptions, k: u32) -> Result<TrunkResult, EvalError> {
    let spec = spec_of(opts, k);
    let mut cfg = trial_config(base, &spec);
    cfg.sim.sway_amplitude_deg = Some(SWAY_AMPLITUDE_DEG);
    let trial = TrialOptions {
        max_s: 900.0,
        operator_rearm: false,
        through_retreat: true,
        ..TrialOptions::default()
    };
    let mut points = draw_points(spec.seed, opts.per_class(k));
    points.retain(|p| opts.runs_class(p.class));
    run_trunk(&cfg, &spec, &trial, points).map_err(|source| EvalError::Trial { trial: spec.label(), source })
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
    if !(1..=100).contains(&opts.per_stroke) {
        return Err(EvalError::Option {
            what: "--per-stroke",
            value: opts.per_stroke.to_string(),
            allowed: "1..=100",
        });
    }
    if !(1..=64).contains(&opts.jobs) {
        return Err(EvalError::Option { what: "--jobs", value: opts.jobs.to_string(), allowed: "1..=64" });
    }
    let wall = Instant::now();
    let cpu0 = cpu_s();
    let n = opts.strokes() as usize;
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<TrunkResult, EvalError>>>> =
        Mutex::new((0..n).map(|_| None).collect());
    let worker = || {
        loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            if i >= n {
                break;
            }
            let r = run_one(base, opts, i as u32);
            if let Ok(t) = &r {
                eprintln!(
                    "campaign [{}/{n}] seed {}: {} injections, {} trips{}{}, {} not run ({:.1} s + {:.1} s of branches simulated in {:.1} s)",
                    i + 1,
                    t.seed,
                    t.injections.len(),
                    t.trips.len(),
                    if t.panicked { ", PANICKED" } else { "" },
                    if t.stuck { ", gave up" } else { "" },
                    t.not_run.len(),
                    t.trunk_sim_s,
                    t.branch_sim_s,
                    t.wall_s
                );
            }
            let failed = r.is_err();
            if let Ok(mut v) = results.lock() {
                v[i] = Some(r);
            }
            if failed {
                next.store(n, Ordering::Relaxed);
            }
        }
    };
    let panicked = std::thread::scope(|s| {
        let handles: Vec<_> = (0..opts.jobs.min(n)).map(|_| s.spawn(worker)).collect();
        handles.into_iter().map(|h| h.join()).any(|r| r.is_err())
    });
    if panicked {
        return Err(EvalError::Panicked);
    }
    let mut trunks = Vec::with_capacity(n);
    for r in results.into_inner().map_err(|_| EvalError::Panicked)?.into_iter().flatten() {
        trunks.push(r?);
    }
    let wall_s = wall.elapsed().as_secs_f64();
    let (table, failures) = table(&trunks, opts);
    let cost = cost(&trunks, opts, wall_s, cpu_s() - cpu0);
    let files = write(opts, &format!("{table}\n{cost}"), &trunks)?;
    Ok(CampaignReport { trunks, table, cost, failures, wall_s, files })
}

/// CPU seconds this process used so far (user + system, every thread).
pub(crate) fn cpu_s() -> Real {
    // SAFETY: getrusage writes one plain struct we own; RUSAGE_SELF is always valid.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) } != 0 {
        return Real::NAN;
    }
    let s = |t: libc::timeval| t.tv_sec as Real + t.tv_usec as Real * 1e-6;
    s(u.ru_utime) + s(u.ru_stime)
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
    // The code is judged on the injections whose fault became observable: a drifting target
    // that never left the reach before another gate stopped the robot (the arm in front of the
    // camera: depth_lost) presented no unreachable target to name. Every other class's fault
    // is observable from its first affected cycle; the rest are counted in `observable`.
    let observable: Vec<&&Injection> = all.iter().filter(|i| i.observable_cycle.is_some()).collect();
    let right = observable.iter().filter(|i| i.right_code()).count();
    let mut lat: Vec<i64> = all.iter().filter(|i| i.right_code()).filter_map(|i| i.latency()).collect();
    let lat = median_max(&mut lat);
    let share = |k: usize| all.iter().map(|i| i.shares[k]).fold(0.0, Real::max);
    let travel = all.iter().map(|i| i.ball_travel_m).fold(0.0, Real::max);
    let latched = all.iter().map(|i| i.latched_speed).fold(0.0, Real::max);
    let pct = |k: usize| if n == 0 { 0.0 } else { 100.0 * k as Real / n as Real };
    let pct_of = |k: usize, m: usize| if m == 0 { 0.0 } else { 100.0 * k as Real / m as Real };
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
        "| {} | {} | {} | {:.0} | {:.0} | {} | {:.2} | {:.2} | {:.2} | {:.1} | {:.1e} | {} | {}/{}/{}/{}/{} | {} |",
        class.name(),
        n,
        observable.len(),
        pct(detected),
        pct_of(right, observable.len()),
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
    // 1 frame (3.3 cycles at 30 fps and 100 Hz) + 1 cycle for the tracker's faults; the
    // unreachable target is judged by the controller in the cycle it computes it (its
    // observable cycle is the oracle's, `reach_oracle`): 1.
    let max_lat = if class.control_side() || class == FaultClass::IkUnreachable { 1 } else { 4 };
    let judged = observable.len();
    if judged == 0 || right < judged {
        failures.push(format!("{}: {right}/{judged} observable detected with the right code", class.name()));
    }
    if let Some((_, x)) = lat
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

/// The campaign's table (Markdown) and the targets it misses: nothing in it depends on the
/// machine, the load or `--jobs`.
fn table(trunks: &[TrunkResult], opts: &CampaignOptions) -> (String, Vec<String>) {
    let mut out = String::new();
    let mut failures = Vec::new();
    let _ = writeln!(
        out,
        "Fault campaign: {} injections per class from seed {}, forked off {} clean strokes ({} per class each).\n",
        opts.injections,
        opts.seed,
        trunks.len(),
        opts.per_class(0),
    );
    let _ = writeln!(
        out,
        "| class | injections | observable | detected % | right code % of observable | latency median / max (cycles) | v share | a share | jerk share | ball travel max (mm) | latched speed | codes | phase A/D/F/L/R | not run |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for class in FaultClass::ALL.into_iter().filter(|c| opts.runs_class(*c)) {
        let all: Vec<&Injection> =
            trunks.iter().flat_map(|s| &s.injections).filter(|i| i.class == class).collect();
        let not_run = trunks.iter().flat_map(|s| &s.not_run).filter(|c| **c == class).count();
        class_row(class, &all, not_run, &mut out, &mut failures);
    }
    let branches: usize = trunks.iter().map(|t| t.injections.len()).sum();
    let panics = trunks.iter().filter(|t| t.panicked).count()
        + trunks.iter().map(|t| t.branch_panics as usize).sum::<usize>();
    let clean_trips: Vec<u16> = trunks.iter().flat_map(|t| t.trips.iter().copied()).collect();
    let done = trunks.iter().filter(|t| t.completed).count();
    let stuck = trunks.iter().filter(|t| t.stuck).count();
    let trunk_s: Real = trunks.iter().map(|t| t.trunk_sim_s).sum();
    let branch_s: Real = trunks.iter().map(|t| t.branch_sim_s).sum();
    let _ = writeln!(out);
    let _ = writeln!(out, "Panics: {panics} (of {} clean strokes and {branches} branches).", trunks.len());
    let _ = writeln!(
        out,
        "Clean strokes: {} run, {done} completed, {} trips {:?}, {stuck} gave up ({trunk_s:.0} s simulated).",
        trunks.len(),
        clean_trips.len(),
        clean_trips
    );
    let _ = writeln!(
        out,
        "Branches: {branches} run, {branch_s:.0} s simulated ({:.2} s a branch).",
        if branches > 0 { branch_s / branches as Real } else { 0.0 }
    );
    if panics > 0 {
        failures.push(format!("{panics} panics"));
    }
    if !clean_trips.is_empty() {
        failures.push(format!("{} trips in clean strokes: {clean_trips:?}", clean_trips.len()));
    }
    if done < trunks.len() {
        failures.push(format!("only {done} of {} clean strokes completed", trunks.len()));
    }
    let _ = writeln!(
        out,
        "\nTargets: {}",
        if failures.is_empty() { "all met".into() } else { failures.join("; ") }
    );
    (out, failures)
}

/// Median and max of `v` (0 when empty).
fn median_max_f(v: &mut [Real]) -> (Real, Real) {
    v.sort_unstable_by(Real::total_cmp);
    (v.get(v.len() / 2).copied().unwrap_or(0.0), v.last().copied().unwrap_or(0.0))
}

/// What the run cost on this machine (wall clock and CPU: not deterministic, so apart from the
/// table).
fn cost(trunks: &[TrunkResult], opts: &CampaignOptions, wall_s: Real, cpu_s: Real) -> String {
    let forks: Vec<_> = trunks.iter().flat_map(|t| &t.forks).collect();
    let us = |f: &dyn Fn(&super::fork::ForkCost) -> u64| -> (Real, Real) {
        let mut v: Vec<Real> = forks.iter().map(|(c, _)| f(c) as Real * 1e-3).collect();
        median_max_f(&mut v)
    };
    let (save, save_x) = us(&|c| c.save_ns);
    let (replay, replay_x) = us(&|c| c.replay_ns);
    let (restore, restore_x) = us(&|c| c.restore_ns);
    let (cycles, cycles_x) = {
        let mut v: Vec<Real> = forks.iter().map(|(c, _)| c.replayed_cycles as Real).collect();
        median_max_f(&mut v)
    };
    let fork_s: Real =
        forks.iter().map(|(c, _)| (c.save_ns + c.replay_ns + c.restore_ns) as Real * 1e-9).sum();
    let branch_wall: Real = forks.iter().map(|(_, w)| *w).sum();
    let trunk_wall: Real = trunks.iter().map(|t| t.wall_s).sum::<Real>() - branch_wall;
    let bytes = forks.iter().map(|(c, _)| c.checkpoint_bytes).max().unwrap_or(0);
    let log = trunks.iter().map(|t| t.log_bytes).max().unwrap_or(0);
    let sim: Real = trunks.iter().map(|t| t.trunk_sim_s + t.branch_sim_s).sum();
    let mut out = String::new();
    let _ =
        writeln!(out, "Run cost (this machine, {} jobs; wall clock, so not part of the table):\n", opts.jobs);
    let _ = writeln!(
        out,
        "* {wall_s:.1} s wall, {cpu_s:.1} CPU-s ({:.2} CPU-s per simulated s over {sim:.0} s simulated).",
        cpu_s / sim.max(1e-9)
    );
    let _ = writeln!(
        out,
        "* Worker time: clean strokes {trunk_wall:.1} s, branches {branch_wall:.1} s (forks included)."
    );
    let _ = writeln!(
        out,
        "* A fork: checkpoint {:.1} KB saved in {save:.0} µs (max {save_x:.0}), put back in {restore:.0} µs (max {restore_x:.0}); the branch's controller rebuilt and replayed through {cycles:.0} cycles (max {cycles_x:.0}) in {:.1} ms (max {:.1}); {} forks, {fork_s:.1} s in all ({:.1} % of the branches' time).",
        bytes as Real / 1024.0,
        replay * 1e-3,
        replay_x * 1e-3,
        forks.len(),
        100.0 * fork_s / branch_wall.max(1e-9)
    );
    let _ = writeln!(
        out,
        "* Input log kept for the replays: {:.1} MB a clean stroke at most.",
        log as Real / 1e6
    );
    out
}

fn write(opts: &CampaignOptions, table: &str, trunks: &[TrunkResult]) -> Result<Vec<PathBuf>, EvalError> {
    let dir = &opts.out;
    std::fs::create_dir_all(dir).map_err(|source| EvalError::Write { path: dir.clone(), source })?;
    let mut csv = String::from(
        "class,seed,phase,start_cycle,cycles,magnitude,observable_cycle,trip_cycle,trip_code,right_code,latency,v_share,a_share,j_share,ball_travel_m,latched_speed,branch_cycles\n",
    );
    for i in trunks.iter().flat_map(|s| &s.injections) {
        let opt = |v: Option<u64>| v.map_or(String::new(), |v| v.to_string());
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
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
            i.latched_speed,
            i.branch_cycles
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
