//! The evaluation end to end, short: every table and plot is produced for both modes and the
//! numbers are finite and in range (not that they hit a target: that is what the full
//! evaluation measures). And the recovery path: a transient trips the interlock, the tracker
//! re-acquires, and motion resumes only after an operator's re-arm.

use std::path::PathBuf;
use strokerd::config::Config;
use strokerd::eval::lockstep::{TrialOptions, run_trial, run_trial_cached};
use strokerd::eval::scenario::{Condition, Mode, TrialKind, TrialSpec, trial_config};
use strokerd::eval::{EvalOptions, run_eval};
use strokerd::run::stack_cache::StackCache;

fn repo_file(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").join(rel)
}

fn out_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("strokerd-eval-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn a_short_evaluation_writes_every_table_and_plot_with_numbers_in_range() {
    let cfg = Config::load(&repo_file("config/sim.toml")).expect("config/sim.toml");
    let out = out_dir("short");
    // One run of every pattern and condition in both modes, each cut short: strokes end after
    // 5 simulated seconds (counted as not done), the track-only conditions after 3.
    let opts = EvalOptions {
        runs: 1,
        condition_runs: 1,
        trial: TrialOptions { track_only_s: 3.0, max_s: 5.0, ..TrialOptions::default() },
        out: out.clone(),
        ..EvalOptions::default()
    };
    let report = run_eval(&cfg, &opts).expect("evaluation runs");
    assert_eq!(report.results.len(), 2 * (9 + 6), "9 patterns and 6 conditions × 2 modes");

    for f in ["tables.md", "results.json", "trials.csv", "frames.csv"] {
        assert!(report.files.contains(&out.join(f)), "{f} written");
    }
    for png in ["fitness_paper", "fitness_strokerd", "orientation_paper", "orientation_strokerd", "success"] {
        let path = out.join(format!("{png}.png"));
        let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).expect("png")));
        let info = decoder.read_info().expect("a valid PNG").info().clone();
        assert!(info.width >= 300 && info.height >= 200, "{png}: {}x{}", info.width, info.height);
    }

    // Every table in the paper's layout, the paper's numbers beside ours.
    let t = &report.tables;
    let needles = [
        "### Success rate",
        "### Table III",
        "### Table IV",
        "### Table IV against the marker's surface frame",
        "### Tracker time",
        "0.560 (0.059)",
    ];
    for needle in needles {
        assert!(t.contains(needle), "tables lack {needle:?}:\n{t}");
    }
    for row in ["| pitch lower |", "| yaw higher |", "| pitch+yaw middle |"] {
        assert_eq!(t.matches(row).count(), 2, "{row} once per mode");
    }

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).expect("json"))
            .expect("parses");
    let success = json["success"].as_array().expect("success array");
    assert_eq!(success.len(), 18);
    for s in success {
        assert_eq!(s["runs"], 1);
        assert!(s["successes"].as_u64().expect("count") <= 1);
    }
    let conditions = json["conditions"].as_array().expect("conditions array");
    assert_eq!(conditions.len(), 12);
    for c in conditions {
        assert!(c["frames"].as_u64().expect("frames") > 40, "{c}");
        for key in ["fitness", "fitness_visible"] {
            for stat in ["mean", "min", "max"] {
                let v = c[key][stat].as_f64().expect("finite");
                assert!((0.0..=1.0).contains(&v), "{key}.{stat} = {v}");
            }
        }
        for (truth, axis) in ["orientation_deg", "orientation_surface_frame_deg"]
            .iter()
            .flat_map(|t| ["x", "y", "z"].map(|a| (t, a)))
        {
            let o = &c[truth][axis];
            let (mean, max) = (o["mean"].as_f64().expect("finite"), o["max"].as_f64().expect("finite"));
            assert!(mean >= 0.0 && max >= mean && max <= 180.0, "{truth}.{axis}: {o}");
        }
    }
    for t in json["tracker_time"].as_array().expect("timing") {
        let (median, max) = (t["median_ms"].as_f64().expect("median"), t["max_ms"].as_f64().expect("max"));
        assert!(median > 0.0 && max >= median, "{t}");
    }
    let csv = std::fs::read_to_string(out.join("frames.csv")).expect("frames.csv");
    assert!(csv.lines().count() > 12 * 40);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn after_a_transient_the_tracker_recovers_and_motion_resumes_only_on_a_re_arm() {
    let mut base = Config::load(&repo_file("config/sim.toml")).expect("config/sim.toml");
    // A towel held up in front of the back, taken for the back by the segmenter, from 12 s
    // (the robot is following) for 1 s.
    base.sim.drop_object = Some([12.0, 1.0, 0.0, 0.0, 0.65, 0.3, 13.0]);
    let spec = TrialSpec { kind: TrialKind::Condition(Condition::C4), mode: Mode::Strokerd, run: 0, seed: 1 };
    let cfg = trial_config(&base, &spec);
    let opts = TrialOptions { operator_rearm: true, max_s: 90.0, ..TrialOptions::default() };
    let r = run_trial(&cfg, &spec, &opts).expect("trial runs");
    let seen = format!(
        "trip {} at {:.2} s, re-arm refused {:.2} s, accepted {:.2} s, completed {}",
        r.trip_code, r.trip_t_s, r.rearm_refused_s, r.rearmed_s, r.completed
    );
    eprintln!("{seen}");
    let fitness_low = rt_core::interlock::TripReason::FitnessLow.code();
    assert_eq!(r.trip_code, fitness_low, "the object trips the fitness gate: {seen}");
    assert!((12.0..13.0).contains(&r.trip_t_s), "tripped at {:.2} s", r.trip_t_s);
    // At rest to rounding (ruckig's stop leaves ~1e-16 rad/s): no motion while latched.
    assert!(r.max_speed_while_latched < 1e-9, "moved while latched: {:e}", r.max_speed_while_latched);
    // The operator asks every 0.5 s once the robot holds: never accepted while the object was
    // there, accepted once the tracker had reported the back healthy again.
    assert!(r.rearmed_s > 13.0, "re-armed only after the object left: {seen}");
    if r.rearm_refused_s.is_finite() {
        assert!(r.rearm_refused_s < r.rearmed_s, "{seen}");
    }
    assert!(r.completed, "the stroke resumed and reached G: {seen}");
    let after: Vec<f64> =
        r.frames.iter().filter(|f| f.t_s > r.rearmed_s).map(|f| f.fitness_visible).collect();
    assert!(!after.is_empty() && after.iter().all(|&f| f >= 0.4), "healthy after the re-arm");
}

#[test]
fn a_success_trial_ends_at_the_lift_off_unless_asked_to_run_through_the_retreat() {
    let base = Config::load(&repo_file("config/sim.toml")).expect("config/sim.toml");
    let pattern = strokerd::eval::scenario::Pattern::all()[0];
    let spec = TrialSpec { kind: TrialKind::Success(pattern), mode: Mode::Strokerd, run: 0, seed: 1 };
    let cfg = trial_config(&base, &spec);
    let short = run_trial(&cfg, &spec, &TrialOptions::default()).expect("trial runs");
    let long = TrialOptions { through_retreat: true, ..TrialOptions::default() };
    let full = run_trial(&cfg, &spec, &long).expect("trial runs");
    let seen = format!(
        "short: completed {} trip {} {:.2} s; through the retreat: completed {} trip {} {:.2} s",
        short.completed, short.trip_code, short.sim_s, full.completed, full.trip_code, full.sim_s
    );
    eprintln!("{seen}");
    assert!(short.completed && full.completed && short.trip_code == 0 && full.trip_code == 0, "{seen}");
    // The retreat home is a time-synchronised move of seconds, all of it after the last frame
    // of the short run: the stroke itself is the same cycle for cycle (lockstep, same seed).
    let retreat = |r: &strokerd::eval::lockstep::TrialResult| {
        r.frames.iter().filter(|f| f.phase == strokerd::telemetry::record::Phase::Retreat).count()
    };
    assert_eq!(retreat(&short), 0, "{seen}");
    assert!(retreat(&full) > 30 && full.sim_s > short.sim_s + 1.0, "{seen}");
    assert_eq!((short.path_max_m, short.track_max_m), (full.path_max_m, full.track_max_m), "{seen}");
    assert_eq!(short.frames.len(), full.frames.iter().filter(|f| f.t_s <= short.sim_s).count());
}

#[test]
fn a_trial_that_reuses_its_seeds_start_up_build_runs_exactly_as_one_that_builds_it() {
    let base = Config::load(&repo_file("config/sim.toml")).expect("config/sim.toml");
    let [first, second] = [0, 4].map(|k| strokerd::eval::scenario::Pattern::all()[k]);
    let spec = |p| TrialSpec { kind: TrialKind::Success(p), mode: Mode::Strokerd, run: 0, seed: 1 };
    let opts = TrialOptions { max_s: 4.0, ..TrialOptions::default() };
    let cache = StackCache::new(4);
    let (a, b) = (spec(first), spec(second));
    run_trial_cached(&trial_config(&base, &a), &a, &opts, Some(&cache)).expect("first trial runs");
    assert_eq!(cache.counts(), (0, 1), "the first trial builds");
    let reused = run_trial_cached(&trial_config(&base, &b), &b, &opts, Some(&cache)).expect("second runs");
    assert_eq!(cache.counts(), (1, 1), "another pattern of the same seed reuses the build");
    let built = run_trial(&trial_config(&base, &b), &b, &opts).expect("uncached trial runs");
    assert!(!built.frames.is_empty());
    // Everything but the wall-clock time, to the bit.
    let strip = |r: &strokerd::eval::lockstep::TrialResult| {
        let frames: Vec<_> = r
            .frames
            .iter()
            .map(|f| {
                let (t, p, fit, vis) = (f.t_s, f.phase, f.fitness, f.fitness_visible);
                format!(
                    "{t:?} {p:?} {fit:?} {vis:?} {:?} {:?} {}",
                    f.orientation_err_deg, f.orientation_err_surface_deg, f.iterations
                )
            })
            .collect();
        format!(
            "{frames:?} {} {} {:?} {:?} {:?} {:?} {:?} {:?}",
            r.completed,
            r.trip_code,
            r.trip_t_s,
            r.path_max_m,
            r.path_mean_m,
            r.track_max_m,
            r.max_force_n,
            r.sim_s
        )
    };
    assert_eq!(strip(&reused), strip(&built));
    // A different seed is a different model frame: built, not reused.
    let c = TrialSpec { seed: 8, ..a };
    run_trial_cached(&trial_config(&base, &c), &c, &opts, Some(&cache)).expect("third runs");
    assert_eq!(cache.counts(), (1, 2));
}
