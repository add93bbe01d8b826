//! The tracker step's own worst case, told apart from the machine's stalls: one evaluation trial
//! (default C6 — stroke, waist yaw, the arm in view — strokerd mode) with the whole stack in
//! lockstep, where every frame's tracker step (extraction, voxel, support, ICP, bands,
//! visibility-aware fitness) is run `--reps` extra times from the same saved state before the
//! step that counts. The repeats are identical work, so per frame the least of them is the
//! step's cost and any spread above it is the machine (a vCPU stall counts as the thread's CPU
//! time too). Prints, in one process: the single-step distribution as the daemon sees it, the
//! per-frame least-of-repeats distribution (its maximum is the worst case of the step's own
//! work), the stall distribution (repeat − least of the same frame), and both worst cases as a
//! ratio of the 30 fps frame period.
//!
//! `cargo bench -p strokerd --bench tracker_repeat -- [--condition C6] [--mode strokerd]
//! [--seconds 30] [--reps 4]`

use std::path::PathBuf;
use strokerd::config::Config;
use strokerd::eval::lockstep::{TrialOptions, run_trial};
use strokerd::eval::scenario::{Condition, Mode, TrialKind, TrialSpec, trial_config};

fn arg(name: &str) -> Option<String> {
    let a: Vec<String> = std::env::args().collect();
    a.iter().position(|x| x == name).and_then(|i| a.get(i + 1).cloned())
}

/// Median, p99 and max of `v` (ms), sorted in place.
fn quantiles(v: &mut [f64]) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    let q = |f: f64| v[((v.len() - 1) as f64 * f).round() as usize];
    (q(0.5), q(0.99), q(1.0))
}

fn main() {
    let condition = arg("--condition").unwrap_or_else(|| "C6".into());
    let Some(c) = Condition::ALL.iter().copied().find(|c| c.name() == condition) else {
        eprintln!("--condition {condition}: expected C1..C6");
        std::process::exit(2);
    };
    let mode = match arg("--mode").as_deref().unwrap_or("strokerd") {
        "paper" => Mode::Paper,
        "strokerd" => Mode::Strokerd,
        other => {
            eprintln!("--mode {other}: expected paper or strokerd");
            std::process::exit(2);
        }
    };
    let seconds: f64 = arg("--seconds").and_then(|s| s.parse().ok()).unwrap_or(30.0);
    let reps: usize = arg("--reps").and_then(|s| s.parse().ok()).unwrap_or(4).max(1);
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/sim.toml");
    let base = Config::load(&path).expect("config/sim.toml");
    let spec = TrialSpec { kind: TrialKind::Condition(c), mode, run: 0, seed: 1 };
    let cfg = trial_config(&base, &spec);
    let opts =
        TrialOptions { track_only_s: seconds, max_s: seconds, timing_reps: reps, ..TrialOptions::default() };
    let res = run_trial(&cfg, &spec, &opts).expect("trial runs");
    let period_ms = 1e3 / cfg.sim.fps;
    let ms = |ns: u64| ns as f64 * 1e-6;
    let mut single: Vec<f64> = res.frames.iter().map(|f| ms(f.track_ns)).collect();
    let mut least: Vec<f64> = res.frames.iter().map(|f| ms(f.repeat_ns[0].min(f.track_ns))).collect();
    // Every timed step's excess over its frame's least: identical work, so this is the machine.
    let mut stall: Vec<f64> = res
        .frames
        .iter()
        .flat_map(|f| {
            let lo = f.repeat_ns[0].min(f.track_ns);
            [ms(f.track_ns - lo), ms(f.repeat_ns[1] - lo)]
        })
        .collect();
    println!(
        "{condition} {} mode, {} frames over {:.1} simulated s, each step timed {} times",
        mode.name(),
        res.frames.len(),
        res.sim_s,
        reps + 1
    );
    println!("{:<44} {:>9} {:>8} {:>8} {:>11}", "", "median ms", "p99 ms", "max ms", "max/period");
    for (name, v) in [
        ("tracker step, one run per frame (as run)", &mut single),
        ("tracker step, least of the repeats (work)", &mut least),
        ("repeat − least of its frame (machine)", &mut stall),
    ] {
        let (m, p, x) = quantiles(v);
        println!("{name:<44} {m:>9.2} {p:>8.2} {x:>8.2} {:>11.2}", x / period_ms);
    }
    let worst_work = least.last().copied().unwrap_or(f64::NAN);
    let worst_single = single.last().copied().unwrap_or(f64::NAN);
    println!(
        "worst case of the step's own work: {worst_work:.2} ms = {:.2} of the {period_ms:.1} ms frame period; \
         as run once: {worst_single:.2} ms (ratio {:.1}x)",
        worst_work / period_ms,
        worst_single / worst_work
    );
}
