//! The robustness sweep (`strokerd eval --sweep`): a tiny matrix end to end (its table, CSVs
//! and PNG have the right rows and sane numbers, the same bytes for one worker or two, and the
//! baseline's stroke is the evaluation's own trial), the shipped matrix parses, and invalid
//! sweep files are refused with a code naming the key and the value, never a panic.
//!
//! Nothing here times anything: the strokes are cut to 5 simulated seconds, so no stroke
//! finishes and the numbers are only checked for range and consistency.

use std::path::PathBuf;
use strokerd::config::Config;
use strokerd::eval::lockstep::{TrialOptions, run_trial};
use strokerd::eval::scenario::trial_config;
use strokerd::eval::sweep::{SweepOptions, run_sweep};
use strokerd::eval::sweep_config::{PointKind, load_sweep, parse_sweep, point_config};
use strokerd::eval::sweep_knob::Knob;
use strokerd::eval::sweep_table::Stroke;

fn repo_file(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").join(rel)
}

fn out_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("strokerd-sweep-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn base() -> Config {
    Config::load(&repo_file("config/sim.toml")).expect("config/sim.toml")
}

fn read(p: &std::path::Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn a_tiny_sweep_has_the_right_rows_sane_numbers_and_the_same_bytes_for_any_jobs() {
    let cfg = base();
    let plan = load_sweep(&repo_file("daemon/tests/sweep_smoke.toml"), &cfg).expect("smoke sweep parses");
    assert_eq!(plan.points.len(), 3, "baseline, one dropout value, one distance");
    assert_eq!(plan.points[0].kind, PointKind::Baseline);
    assert_eq!(plan.points[1].kind, PointKind::Axis(Knob::Dropout));
    assert!(plan.points[1].out_of_reach.is_none());
    let far = plan.points[2].out_of_reach.as_deref().expect("2.1 m is beyond [mask] max_depth_m");
    assert!(far.contains("max_depth_m"), "{far}");

    let (one, two) = (out_dir("j1"), out_dir("j2"));
    let r1 = run_sweep(&cfg, &plan, &SweepOptions { jobs: 1, out: one.clone(), ..SweepOptions::default() })
        .expect("sweep runs");
    let r2 = run_sweep(&cfg, &plan, &SweepOptions { jobs: 2, out: two.clone(), ..SweepOptions::default() })
        .expect("sweep runs");
    println!("{}\n{}", r1.table, r1.cost);
    assert_eq!(r1.table, r2.table, "the table depends on --jobs");
    for f in ["sweep.md", "sweep.csv", "sweep_strokes.csv"] {
        assert_eq!(read(&one.join(f)), read(&two.join(f)), "{f} depends on --jobs");
    }

    // The table: one row per point, the out-of-reach one marked, not failed.
    let t = &r1.table;
    assert!(t.contains("| 0 | baseline | defaults | 1 |"), "{t}");
    assert!(t.contains("| 1 | dropout | 0.04 | 1 |"), "{t}");
    assert!(t.contains("| 2 | distance_m | 2.1 m | 0 | out of reach |"), "{t}");
    assert!(t.contains("1 out of reach"), "{t}");

    // The CSV: a header and one line per point, with numbers in range.
    let csv = read(&one.join("sweep.csv"));
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 4, "{csv}");
    assert!(lines[0].starts_with("point,axis,value,out_of_reach,strokes,successes,finished"));
    assert!(lines[1].starts_with("0,baseline,defaults,,1,"), "{}", lines[1]);
    assert!(lines[2].starts_with("1,dropout,0.04,,1,"), "{}", lines[2]);
    assert!(lines[3].starts_with("2,distance_m,2.1 m,\"back at 2.1 m"), "{}", lines[3]);
    for r in &r1.rows {
        let ran = r.point.out_of_reach.is_none();
        assert_eq!(r.strokes, if ran { 1 } else { 0 }, "{r:?}");
        assert!(r.successes <= r.finished && r.finished <= r.strokes, "{r:?}");
        assert_eq!(r.finished + r.tripped() + r.not_done + r.errored() + r.panics, r.strokes, "{r:?}");
        assert_eq!((r.errored(), r.panics), (0, 0), "{r:?}");
        if ran {
            assert!(r.fitness_min >= 0.0 && r.fitness_min <= r.fitness_median && r.fitness_median <= 1.0);
            assert!(r.worst_path_m >= 0.0 && r.worst_path_m < 0.5, "{r:?}");
            assert!((r.stroke_s - 5.0).abs() < 0.05 || r.tripped() > 0, "{r:?}");
            let f = r.false_trips_per_h();
            assert!(f.is_finite() && f >= 0.0, "{r:?}");
            assert_eq!(f, r.tripped() as f64 * 3600.0 / r.stroke_s);
        } else {
            assert!(r.false_trips_per_h().is_nan() && r.success_pct().is_nan());
        }
    }
    let strokes = read(&one.join("sweep_strokes.csv"));
    assert_eq!(strokes.lines().count(), 3, "a header and the two strokes run:\n{strokes}");
    assert!(
        strokes.lines().nth(1).is_some_and(|l| l.starts_with("0,baseline,defaults,pitch/lower,0,900001,"))
    );

    let png = one.join("sweep.png");
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png).expect("png")));
    let info = decoder.read_info().expect("a valid PNG").info().clone();
    assert!(info.width >= 300 && info.height >= 100, "{}x{}", info.width, info.height);

    // The baseline stroke is the evaluation's own trial on the same seed, frame for frame.
    let (point, Stroke::Ran(swept)) = &r1.strokes[0] else { panic!("the baseline stroke did not run") };
    assert_eq!(*point, 0);
    let eval = run_trial(
        &trial_config(&cfg, &swept.spec),
        &swept.spec,
        &TrialOptions { max_s: 5.0, ..TrialOptions::default() },
    )
    .expect("trial runs");
    assert_eq!(
        (eval.completed, eval.trip_code, eval.path_max_m, eval.sim_s, eval.frames.len()),
        (swept.completed, swept.trip_code, swept.path_max_m, swept.sim_s, swept.frames.len())
    );
    for (a, b) in eval.frames.iter().zip(&swept.frames) {
        assert_eq!((a.t_s, a.fitness, a.fitness_visible), (b.t_s, b.fitness, b.fitness_visible));
    }
    let _ = std::fs::remove_dir_all(&one);
    let _ = std::fs::remove_dir_all(&two);
}

#[test]
fn the_shipped_sweep_parses_and_its_knobs_land_in_the_sim_config() {
    let cfg = base();
    let plan = load_sweep(&repo_file("config/sweep.toml"), &cfg).expect("config/sweep.toml");
    assert!(plan.points.len() >= 20, "{} points", plan.points.len());
    assert!(plan.seed >= 900_000, "a seed the tuning never used");
    assert!(plan.points.iter().all(|p| p.out_of_reach.is_none()), "0.7-1.5 m are all within reach");
    let corners = plan.points.iter().filter(|p| p.kind == PointKind::Corner).count();
    assert!(corners >= 2, "{corners} corners");
    // The body's pose: its yaw (about the spine, the camera's y) and roll (about the optical
    // axis) go into body_pose's pitch and yaw slots around the back's centre at its distance.
    let find = |k: Knob, v: f64| {
        plan.points
            .iter()
            .find(|p| p.kind == PointKind::Axis(k) && p.settings[0].value == v)
            .unwrap_or_else(|| panic!("no {} = {v}", k.name()))
    };
    let spec = plan.specs(&plan.points[0])[0];
    let yawed = point_config(&cfg, find(Knob::BodyYawDeg, 15.0), &spec);
    assert_eq!(yawed.sim.body_pose, Some([0.0, 0.0, 1.0, 0.0, 15.0, 0.0]));
    let rolled = point_config(&cfg, find(Knob::BodyRollDeg, -10.0), &spec);
    assert_eq!(rolled.sim.body_pose, Some([0.0, 0.0, 1.0, 0.0, 0.0, -10.0]));
    let near = plan.points.iter().find(|p| p.name.starts_with("near")).expect("the near corner");
    let c = point_config(&cfg, near, &plan.specs(near)[0]);
    assert_eq!(c.sim.body_pose.map(|p| (p[2], p[5])), Some((0.7, 10.0)));
    assert_eq!((c.sim.breathing_m, c.sim.breathing_hz), (0.008, 0.4));
    // The segmenter knobs replace the noise the evaluation derives from the seed.
    let grown = point_config(&cfg, find(Knob::LabelGrowPx, 4.0), &spec);
    assert_eq!((grown.sim.label_grow_px, trial_config(&cfg, &spec).sim.label_grow_px), (4, 0));
    // The seed axis moves the point's seeds, nothing else.
    let seeded = find(Knob::Seed, 1_900_003.0);
    assert_eq!(plan.specs(seeded)[0].seed, 1_900_003);
    assert_eq!(point_config(&cfg, seeded, &plan.specs(seeded)[0]).sim.seed, 1_900_003);
}

#[test]
fn invalid_sweep_files_are_refused_naming_the_key_and_the_value() {
    let cfg = base();
    let axis = |key: &str, values: &str| format!("[[axis]]\nkey = \"{key}\"\nvalues = {values}\n");
    let cases: Vec<(&str, String, u16, Vec<&str>)> = vec![
        ("empty file", String::new(), 1604, vec!["no [[axis]] and no [[corner]]"]),
        ("only [sweep]", "[sweep]\nruns = 2\n".into(), 1604, vec!["nothing to sweep"]),
        ("axis without values", axis("dropout", "[]"), 1604, vec!["dropout", "empty"]),
        ("unknown axis", axis("noise", "[2.0]"), 1602, vec!["\"noise\"", "noise_factor"]),
        (
            "unknown corner key",
            "[[corner]]\nname = \"x\"\ndistance = 1.2\n".into(),
            1602,
            vec!["corner \"x\"", "\"distance\""],
        ),
        (
            "noise out of range",
            axis("noise_factor", "[2.0, 25.0]"),
            1603,
            vec!["noise_factor", "25", "0..=20"],
        ),
        ("dropout out of range", axis("dropout", "[0.6]"), 1603, vec!["dropout", "0.6", "0..=0.5"]),
        ("fps not a D435 mode", axis("fps", "[45]"), 1603, vec!["fps", "45", "30, 60 or 90"]),
        ("yaw beyond 60", axis("body_yaw_deg", "[75]"), 1603, vec!["body_yaw_deg", "75", "-60..=60"]),
        (
            "distance past the wall",
            axis("distance_m", "[2.4]"),
            1603,
            vec!["distance_m", "2.4", "sim.wall_m"],
        ),
        ("distance below the sim's", axis("distance_m", "[0.1]"), 1603, vec!["distance_m", "0.1", "0.3..=3"]),
        ("fractional pixels", axis("label_grow_px", "[1.5]"), 1603, vec!["label_grow_px", "1.5", "whole"]),
        ("negative blobs", axis("label_blobs", "[-2]"), 1603, vec!["label_blobs", "-2", "0..=100"]),
        ("too many blobs", axis("label_blobs", "[101]"), 1603, vec!["label_blobs", "101", "0..=100"]),
        ("negative seed", axis("seed", "[-5]"), 1603, vec!["seed", "-5", "≥ 0"]),
        ("a string value", axis("twist_gain", "[\"big\"]"), 1603, vec!["twist_gain", "big", "a number"]),
        (
            "corner out of range",
            "[[corner]]\nname = \"far\"\nbreathing_m = 0.05\ndropout = 0.01\n".into(),
            1603,
            vec!["corner \"far\".breathing_m", "0.05", "0..=0.02 m"],
        ),
        ("corner without knobs", "[[corner]]\nname = \"x\"\n".into(), 1604, vec!["sets no knob"]),
        ("corner without a name", "[[corner]]\ndropout = 0.02\n".into(), 1604, vec!["no name"]),
        ("axis twice", axis("dropout", "[0.02]") + &axis("dropout", "[0.03]"), 1603, vec!["each axis once"]),
        (
            "unknown pattern",
            "[sweep]\npatterns = [\"yaw/fastest\"]\n".to_string() + &axis("dropout", "[0.02]"),
            1603,
            vec!["sweep.patterns[0]", "yaw/fastest"],
        ),
        (
            "no patterns",
            "[sweep]\npatterns = []\n".to_string() + &axis("dropout", "[0.02]"),
            1604,
            vec!["patterns is empty"],
        ),
        (
            "zero runs",
            "[sweep]\nruns = 0\n".to_string() + &axis("dropout", "[0.02]"),
            1603,
            vec!["sweep.runs", "0"],
        ),
        (
            "short max_s",
            "[sweep]\nmax_s = 1.0\n".to_string() + &axis("dropout", "[0.02]"),
            1603,
            vec!["max_s", "1"],
        ),
        ("unknown [sweep] key", "[sweep]\njobs = 2\n".into(), 1601, vec!["jobs"]),
        (
            "too many points",
            axis("dropout", &format!("[{}]", vec!["0.02"; 200].join(", "))),
            1603,
            vec!["201 grid points", "at most 200"],
        ),
        ("malformed", "[[axis]\nkey = ".into(), 1601, vec!["sweep.toml"]),
    ];
    for (what, text, code, needles) in cases {
        let e = parse_sweep(&text, "sweep.toml", &cfg).expect_err(what);
        let msg = e.to_string();
        println!("{what}: error {}: {msg}", e.code());
        assert_eq!(e.code(), code, "{what}: {msg}");
        assert!(msg.starts_with("sweep.toml: "), "{what}: names the file: {msg}");
        for n in needles {
            assert!(msg.contains(n), "{what}: {msg:?} lacks {n:?}");
        }
    }
}

#[test]
fn the_command_refuses_a_bad_sweep_file_with_exit_2_and_its_code() {
    let dir = out_dir("cli");
    std::fs::create_dir_all(&dir).expect("temp dir");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[[axis]]\nkey = \"fps\"\nvalues = [45]\n").expect("write");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_strokerd"))
        .args(["eval", "--config"])
        .arg(repo_file("config/sim.toml"))
        .arg("--sweep")
        .arg(&bad)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .expect("strokerd runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("error 1603") && stderr.contains("axis fps") && stderr.contains("45"),
        "{stderr}"
    );
    assert!(!dir.join("out").exists(), "nothing ran");
    let _ = std::fs::remove_dir_all(&dir);
}
