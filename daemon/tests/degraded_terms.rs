//! Degrade, never refuse (issue 25), as a user meets it: a librealsense recording of a back with
//! no room behind it (the simulated wall beyond the D435's 10 m range, so everything beyond the
//! back is invalid depth) has no outline in its model frame. `strokerd replay` and `strokerd
//! run` start on it anyway, track every frame without the outline term, and say so: in the log,
//! in the summary they print at exit and in `strokectl status`. The same scene with its wall
//! has every term on.

mod common_run;

use common_run::{sim_config, temp_dir, testdata_value};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// A still back, 1 s at 848x480@30 with the wall `wall_m` behind it, written by librealsense
/// (colour included).
fn recording(dir: &Path, wall_m: f64) -> PathBuf {
    let sim = dir.join("sim");
    let cfg = dir.join("scene.toml");
    std::fs::write(&cfg, format!("[sim]\nwall_m = {wall_m:.1}\n")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_strokerd"))
        .args(["sim", "--seconds", "1", "--motion", "still", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&sim)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let bag = dir.join("back.bag");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/write_rs_bag.py");
    let out = Command::new(testdata_value("rsbag_python")).arg(script).arg(&sim).arg(&bag).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    bag
}

/// `strokerd replay` with the shipped defaults: (exit status, stdout, stderr, CSV lines).
fn replay(dir: &Path, bag: &Path) -> (Option<i32>, String, String, usize) {
    let csv = dir.join("frames.csv");
    let o = Command::new(env!("CARGO_BIN_EXE_strokerd"))
        .arg("replay")
        .arg(bag)
        .args(["--speed", "fast", "--csv"])
        .arg(&csv)
        .output()
        .unwrap();
    let lines = std::fs::read_to_string(&csv).map_or(0, |t| t.lines().count());
    let text = |b: &[u8]| String::from_utf8_lossy(b).to_string();
    (o.status.code(), text(&o.stdout), text(&o.stderr), lines)
}

/// The lowest Eq. (2) fitness the replay line reports.
fn fitness_min(stdout: &str) -> f64 {
    let rest = stdout.split("fitness min ").nth(1).unwrap_or_else(|| panic!("no fitness: {stdout}"));
    rest.split_whitespace().next().and_then(|s| s.parse().ok()).unwrap_or_else(|| panic!("{stdout}"))
}

#[test]
fn a_recording_with_no_room_behind_the_back_replays_with_the_outline_term_off() {
    let dir = temp_dir("degraded-replay");
    let bag = recording(&dir, 20.0);
    let (code, stdout, stderr, lines) = replay(&dir, &bag);
    println!("{stdout}{stderr}");
    assert_eq!(code, Some(0), "it starts (it refused with error 1202 before): {stderr}");
    for want in ["30 depth frames", "29 delivered, 29 tracked, 0 dropped", "terms off: outline (no_outline)"]
    {
        assert!(stdout.contains(want), "summary lacks {want:?}: {stdout}");
    }
    assert_eq!(lines, 1 + 29, "one CSV line a tracked frame");
    assert!(fitness_min(&stdout) > 0.9, "the still back is tracked without the outline: {stdout}");
    assert!(
        stderr.contains("warning: tracker: the outline term is off (no_outline"),
        "the log says so: {stderr}"
    );

    // The same scene with its wall 2.5 m away: the model frame has an outline, every term is on.
    let walled = temp_dir("degraded-replay-walled");
    let (code, stdout, stderr, _) = replay(&walled, &recording(&walled, 2.5));
    assert_eq!(code, Some(0), "{stderr}");
    assert!(stdout.contains("terms off: none"), "{stdout}");
    assert!(!stderr.contains("term is off"), "{stderr}");
}

/// Polls `f` every 50 ms until it gives a value or the daemon has plainly failed to come up.
fn poll<T>(mut f: impl FnMut() -> Option<T>) -> Option<T> {
    for _ in 0..1200 {
        if let Some(v) = f() {
            return Some(v);
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    None
}

#[test]
fn the_daemon_on_that_recording_starts_and_reports_the_term_off_in_status_and_summary() {
    let dir = temp_dir("degraded-run");
    let bag = recording(&dir, 20.0);
    // The recording as the camera, the simulated HSR as the robot (config/sim.toml's auto arm).
    let camera = format!("backend = \"bag\"\nbag = \"{}\"", bag.display());
    let cfg = sim_config(&dir, &[("camera", camera.as_str())]);
    let socket = dir.join("telemetry.sock");
    let daemon = Command::new(env!("CARGO_BIN_EXE_strokerd"))
        .args(["run", "--config", cfg.to_str().unwrap(), "--max-seconds", "4"])
        .stdout(Stdio::piped())
        .stderr(std::fs::File::create(dir.join("strokerd.log")).unwrap())
        .spawn()
        .unwrap();
    let strokectl = |args: &[&str]| {
        let o =
            Command::new(env!("CARGO_BIN_EXE_strokectl")).arg("--socket").arg(&socket).args(args).output();
        o.ok().filter(|o| o.status.success()).map(|o| String::from_utf8_lossy(&o.stdout).to_string())
    };
    // In words and as the raw reply, both while it runs.
    let status = poll(|| Some((strokectl(&["status"])?, strokectl(&["--json", "status"])?)));
    let out = daemon.wait_with_output().unwrap();
    let log = std::fs::read_to_string(dir.join("strokerd.log")).unwrap_or_default();
    let (status, raw) = status.unwrap_or_else(|| panic!("no status from the daemon: {log}"));
    println!("{status}");
    assert!(status.contains("terms off:  outline (no_outline)"), "{status}");
    let raw: serde_json::Value = serde_json::from_str(raw.trim()).unwrap();
    let off =
        serde_json::json!([{"term": "outline", "term_code": 1, "reason": "no_outline", "reason_code": 1}]);
    assert_eq!(raw["disabled_terms"], off, "{raw}");

    let summary: serde_json::Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{e}: {} {log}", String::from_utf8_lossy(&out.stdout)));
    println!("summary: {summary}");
    assert_eq!(summary["disabled_terms"], off, "{summary}");
    let frames = &summary["frames"];
    assert!(frames["tracked"].as_u64().unwrap() > 0 && frames["tracker_errors"] == 0, "{frames}");
    assert!(summary["fitness"]["min"].as_f64().unwrap() > 0.9, "tracked: {summary}");
    assert!(log.contains("warning: tracker: the outline term is off (no_outline"), "{log}");
}
