//! `strokerd run` on the real-robot backends, as a process: the camera a RealSense recording
//! (librealsense wrote it; replayed by the pure-Rust reader, labelled by the geometric
//! segmenter) and the robot the HSR over ROS 1 (Debian's rosmaster and the rospy stand-in for
//! the HSR's controllers, which checks every command). An operator arms and starts with
//! strokectl; when the recording ends the camera is lost, and the command stream the robot
//! received brakes from the first command after the trip, never beyond the limits, and stays
//! stopped.
#![cfg(feature = "ros1")]

mod common_run;
mod ros1_support;

use common_run::*;
use ros1_support::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

const DT: f64 = 0.01;

/// A still back, `seconds` at 640x480@30, depth only, written by librealsense. Short where the
/// recording's end is the fault: a recording
/// does not see the robot move its head camera (the base and the lift carry it), so the longer
/// the approach runs on it, the further the camera's measured motion and the recorded scene
/// disagree — after ~5 s of approach that tripped pose_jump, correctly, before the recording
/// ended.
fn recording(dir: &Path, seconds: &str) -> PathBuf {
    let sim = dir.join("sim");
    let cfg = dir.join("rec.toml");
    std::fs::write(&cfg, "[sim]\nresolution = \"640x480\"\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_strokerd"))
        .args(["sim", "--seconds", seconds, "--motion", "still", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&sim)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let bag = dir.join("still.bag");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/write_rs_bag.py");
    let out = Command::new(testdata_value("rsbag_python"))
        .arg(script)
        .arg(&sim)
        .arg(&bag)
        .arg("--no-colour")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    bag
}

fn strokectl(socket: &Path, cmd: &str) -> bool {
    Command::new(env!("CARGO_BIN_EXE_strokectl"))
        .arg("--socket")
        .arg(socket)
        .arg(cmd)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

struct Rig {
    dir: PathBuf,
    _master: Proc,
    fake: Proc,
    socket: PathBuf,
    csv: PathBuf,
    report: PathBuf,
    daemon: Option<std::process::Child>,
}

/// rosmaster, the stand-in HSR, and `strokerd run` on the recording and ROS 1, armed and started.
fn rig(name: &str, seconds: &str) -> Rig {
    let dir = temp_dir(name);
    std::fs::create_dir_all(dir.join("log")).unwrap();
    let bag = recording(&dir, seconds);
    let (master_proc, master) = start_master(&dir);
    let report = dir.join("report.json");
    let fake = start_fake_hsr(&dir, &master, &report);
    let socket = dir.join("telemetry.sock");
    let cfg = dir.join("real.toml");
    // This shared machine stalls a process for up to ~270 ms at times (the rospy node's 100 Hz
    // publisher among them): the link and staleness timeouts are widened from the robot's
    // 0.1 s / 0.2 s so that only the fault a test injects trips.
    std::fs::write(
        &cfg,
        format!(
            "[camera]\nbackend = \"bag\"\nbag = \"{}\"\n[robot]\nbackend = \"ros1\"\nhead_tilt_rad = -0.35\njoint_state_timeout_s = 0.5\n\
             [interlock]\nstale_max_s = 0.4\n[ros1]\nmaster_uri = \"{master}\"\nconnect_timeout_s = 20.0\n[telemetry]\nsocket_path = \"{}\"\n\
             [rt]\nlock_memory = false\n",
            bag.display(),
            socket.display()
        ),
    )
    .unwrap();
    let csv = dir.join("rec.csv");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_strokerd"));
    cmd.args([
        "run",
        "--config",
        cfg.to_str().unwrap(),
        "--max-seconds",
        "25",
        "--record",
        csv.to_str().unwrap(),
    ])
    .stdout(Stdio::piped())
    .stderr(std::fs::File::create(dir.join("strokerd.log")).unwrap());
    ros_env(&mut cmd, &master, &dir);
    let daemon = cmd.spawn().unwrap();
    // The operator: arm as soon as the interlock allows (a healthy tracker for 0.5 s), then start.
    let armed = wait_for(20.0, || strokectl(&socket, "arm").then_some(()));
    assert!(
        armed.is_some(),
        "could not arm: {}",
        std::fs::read_to_string(dir.join("strokerd.log")).unwrap_or_default()
    );
    assert!(strokectl(&socket, "start"), "start refused");
    Rig { dir, _master: master_proc, fake, socket, csv, report, daemon: Some(daemon) }
}

impl Rig {
    /// Waits for the daemon to exit; its exit code, summary and recorded stream.
    fn finish(&mut self) -> (Option<i32>, serde_json::Value, Vec<Row>, String) {
        let out = self.daemon.take().unwrap().wait_with_output().unwrap();
        let log = std::fs::read_to_string(self.dir.join("strokerd.log")).unwrap_or_default();
        let summary: serde_json::Value = serde_json::from_slice(&out.stdout)
            .unwrap_or_else(|e| panic!("{e}: {}\n{log}", String::from_utf8_lossy(&out.stdout)));
        println!("summary: {summary}");
        (out.status.code(), summary, read_rows(&self.csv), log)
    }
}

/// The recorded phase at the daemon's telemetry socket, via strokectl status --json.
fn phase(socket: &Path) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_strokectl"))
        .arg("--socket")
        .arg(socket)
        .args(["--json", "status"])
        .output();
    out.map(|o| String::from_utf8_lossy(&o.stdout).to_string()).unwrap_or_default()
}

#[test]
fn a_recording_and_the_hsr_over_ros1_stop_through_the_brake_when_the_camera_is_lost() {
    let mut rig = rig("real-backends", "4");
    let (code, summary, rows, log) = rig.finish();
    assert_eq!(code, Some(3), "a stopped stroke exits 3: {log}");
    let trip = rows.iter().position(|r| r.tripped_now).expect("the interlock tripped");
    assert_eq!(rows[trip].trip_code, 12, "camera_lost: {:?}", rows[trip]);
    assert!(rows[..trip].iter().any(|r| r.phase == "approach"), "the stroke had started");
    assert_brakes_from(&rows, trip, DT);
    assert_within_limits(&rows, DT);
    assert_eq!(summary["trips"].as_array().unwrap().len(), 1, "one trip, latched");

    // What the HSR's controllers received: every message well-formed and within the limits,
    // and the last point the one the stream came to rest at.
    std::thread::sleep(Duration::from_millis(500));
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&rig.report).unwrap()).unwrap();
    for kind in ["arm", "base"] {
        assert!(r[kind]["violations"].as_array().unwrap().is_empty(), "{kind}: {}", r[kind]["violations"]);
        let count = r[kind]["count"].as_u64().unwrap();
        assert!(count as usize >= rows.len() / 2, "{kind}: {count} messages for {} cycles", rows.len());
        let iv = &r[kind]["interval_ms"];
        eprintln!(
            "{kind}: {count} commands at {:.1} Hz, interval median {:.2} ms, p95 {:.2} ms",
            r[kind]["rate_hz"].as_f64().unwrap(),
            iv["median"].as_f64().unwrap(),
            iv["p95"].as_f64().unwrap()
        );
    }
    let last = rows.last().unwrap();
    let arm_last: Vec<f64> =
        r["arm"]["last"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    for (k, q) in arm_last.iter().enumerate() {
        assert!(
            (q - last.q[3 + k]).abs() < 1e-6,
            "arm joint {k}: robot got {q}, stream rests at {}",
            last.q[3 + k]
        );
    }
}

#[test]
fn joint_states_that_stop_trip_robot_link_lost_and_the_stream_brakes() {
    // A recording long enough to outlast the fault.
    let mut rig = rig("real-link-lost", "10");
    // Into the approach, then the robot's joint states stop (its driver hung, a cable).
    let approaching = wait_for(15.0, || phase(&rig.socket).contains("approach").then_some(()));
    assert!(approaching.is_some(), "never reached the approach: {}", phase(&rig.socket));
    std::thread::sleep(Duration::from_millis(500));
    signal(&rig.fake, libc::SIGUSR1);
    let (code, summary, rows, log) = rig.finish();
    assert_eq!(code, Some(3), "a stopped stroke exits 3: {log}");
    let trip = rows.iter().position(|r| r.tripped_now).expect("the interlock tripped");
    assert_eq!(rows[trip].trip_code, 13, "robot_link_lost: {:?}", rows[trip]);
    assert!(rows[..trip].iter().any(|r| r.phase == "approach"), "the stroke had started");
    assert_brakes_from(&rows, trip, DT);
    assert_within_limits(&rows, DT);
    assert_eq!(summary["trips"].as_array().unwrap().len(), 1, "one trip, latched");
}
