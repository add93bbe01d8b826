//! The external segmenter interface end to end: the daemon against the simulator with
//! `[mask] segmenter = "external"`, its part labels coming only from a separate process — the
//! Node.js stand-in (`segmenter/standin.js`, the same protocol code as `bodypix.js`) reading the
//! simulator's true labels back from the colour frames and adding label noise. A segmenter that
//! stops answering leaves the frames untracked, and the interlock stops the robot on the stale
//! sample, braking from the first command after the trip.

mod common_run;

use common_run::*;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

const DT: f64 = 0.01;

struct Standin(Child);

impl Drop for Standin {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn standin(socket: &Path, extra: &[&str], log: &Path) -> Standin {
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../segmenter/standin.js");
    let child = Command::new("node")
        .arg(script)
        .arg(socket)
        .args(extra)
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(log).unwrap())
        .spawn()
        .expect("node is installed (scripts/test-setup.sh installs nodejs)");
    Standin(child)
}

/// `strokerd run` on the simulator with the external segmenter; `extra` as in `sim_config`.
fn run(
    dir: &Path,
    max_s: &str,
    extra: &[(&str, &str)],
) -> (Option<i32>, serde_json::Value, Vec<Row>, String) {
    let socket = dir.join("seg.sock");
    let mask = format!("segmenter = \"external\"\nexternal_socket = \"{}\"", socket.display());
    let mut all = vec![("mask", mask.as_str())];
    all.extend_from_slice(extra);
    let cfg = sim_config(dir, &all);
    let csv = dir.join("rec.csv");
    let out = Command::new(env!("CARGO_BIN_EXE_strokerd"))
        .args([
            "run",
            "--config",
            cfg.to_str().unwrap(),
            "--max-seconds",
            max_s,
            "--record",
            csv.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    let summary = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{e}: stdout {} stderr {stderr}", String::from_utf8_lossy(&out.stdout)));
    (out.status.code(), summary, read_rows(&csv), stderr)
}

#[test]
fn a_stroke_runs_on_masks_from_the_external_segmenter() {
    let dir = temp_dir("seg-ok");
    let _s = standin(
        &dir.join("seg.sock"),
        &["--flip", "0.2", "--grow", "1", "--seed", "3"],
        &dir.join("standin.log"),
    );
    // The stand-in labels 848x480 in JavaScript on this shared 2-core machine: frames wait up to
    // 0.3 s for their masks and the tracker may go 0.5 s (the ceiling a file may set) without a
    // sample before the interlock calls it stale, so that a stall of the machine does not stop
    // the stroke the test is about.
    let widened = [("mask", "external_wait_s = 0.3"), ("interlock", "stale_max_s = 0.5")];
    let (code, summary, rows, stderr) = run(&dir, "60", &widened);
    println!("summary: {summary}");
    assert_eq!(code, Some(0), "the stroke completes: {summary}\n{stderr}");
    assert!(summary["trips"].as_array().unwrap().is_empty(), "no trip: {}", summary["trips"]);
    assert!(rows.iter().any(|r| r.phase == "follow"), "the ball followed the back");
    assert_within_limits(&rows, DT);
    // Every tracked frame was labelled by the stand-in's masks (the simulator's own labels
    // never reach the tracker in this mode); at 30 fps for the length of a stroke.
    let tracked = summary["frames"]["tracked"].as_u64().unwrap_or(0);
    assert!(tracked > 300, "{tracked} frames tracked");
}

#[test]
fn a_segmenter_that_stops_answering_trips_the_interlock_on_the_stale_sample() {
    let dir = temp_dir("seg-hung");
    // 200 masks (~7 s of frames): past start-up and the auto-arm, into the approach.
    let _s = standin(&dir.join("seg.sock"), &["--stop-after", "200"], &dir.join("standin.log"));
    let (code, summary, rows, stderr) = run(&dir, "40", &[]);
    println!("summary: {summary}");
    assert_eq!(code, Some(3), "a stopped stroke exits 3: {stderr}");
    let trip = rows.iter().position(|r| r.tripped_now).expect("the interlock tripped");
    assert_eq!(rows[trip].trip_code, 3, "frame_stale: {:?}", rows[trip]);
    assert!(rows[..trip].iter().any(|r| r.phase == "approach"), "the stroke had started");
    assert_brakes_from(&rows, trip, DT);
    assert_within_limits(&rows, DT);
    assert_eq!(summary["trips"].as_array().unwrap().len(), 1, "one trip, latched");
}

#[test]
fn tracking_comes_back_after_a_segmenter_outage_mid_approach_and_rearm_resumes() {
    let dir = temp_dir("seg-outage");
    let socket = dir.join("seg.sock");
    let mask = format!("segmenter = \"external\"\nexternal_socket = \"{}\"", socket.display());
    let cfg = sim_config(&dir, &[("mask", mask.as_str())]);
    let mut seg = Some(standin(&socket, &[], &dir.join("standin-1.log")));
    let run = outage_then_rearm(&dir, &cfg, |telemetry| {
        // The fault: the segmenter dies while the robot is on its way to the back (the
        // auto-start's approach), and a new one comes up 2 s later.
        let approaching =
            poll_until(30.0, || (daemon_status(telemetry)["phase"] == "approach").then_some(()));
        assert!(approaching.is_some(), "never reached the approach");
        // Well into it (the approach from home takes ~8 s): the robot, and with it the head
        // camera, is moving fast when the masks stop, and brakes for a while after the trip.
        std::thread::sleep(std::time::Duration::from_millis(4500));
        drop(seg.take());
        std::thread::sleep(std::time::Duration::from_secs(2));
        seg = Some(standin(&socket, &[], &dir.join("standin-2.log")));
    });
    drop(seg);
    // frame_stale, or camera_lost (no frame leaves the backend without its mask).
    assert_recovered_stroke(&run, &[3, 12], DT);
}
