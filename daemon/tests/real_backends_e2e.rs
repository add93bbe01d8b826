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

fn testdata_value(key: &str) -> String {
    let dir = std::env::var_os("STROKERD_TESTDATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/testdata"));
    let text = std::fs::read_to_string(dir.join("READY"))
        .expect("run scripts/test-setup.sh (the README's test command does)");
    text.lines().find_map(|l| l.strip_prefix(key)?.strip_prefix('=').map(str::to_string)).expect(key)
}

/// A still back, 10 s at 640x480@30, depth only, written by librealsense.
fn recording(dir: &Path) -> PathBuf {
    let sim = dir.join("sim");
    let cfg = dir.join("rec.toml");
    std::fs::write(&cfg, "[sim]\nresolution = \"640x480\"\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_strokerd"))
        .args(["sim", "--seconds", "10", "--motion", "still", "--config"])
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

#[test]
fn a_recording_and_the_hsr_over_ros1_stop_through_the_brake_when_the_camera_is_lost() {
    let dir = temp_dir("real-backends");
    std::fs::create_dir_all(dir.join("log")).unwrap();
    let bag = recording(&dir);
    let (_master, master) = start_master(&dir);
    let report = dir.join("report.json");
    let _fake = start_fake_hsr(&dir, &master, &report);

    let socket = dir.join("telemetry.sock");
    let cfg = dir.join("real.toml");
    std::fs::write(
        &cfg,
        format!(
            "[camera]\nbackend = \"bag\"\nbag = \"{}\"\n[robot]\nbackend = \"ros1\"\nhead_tilt_rad = -0.35\n\
             [ros1]\nmaster_uri = \"{master}\"\nconnect_timeout_s = 20.0\n[telemetry]\nsocket_path = \"{}\"\n\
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
    let out = daemon.wait_with_output().unwrap();
    let log = std::fs::read_to_string(dir.join("strokerd.log")).unwrap_or_default();
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}\n{log}", String::from_utf8_lossy(&out.stdout)));
    println!("summary: {summary}");
    assert_eq!(out.status.code(), Some(3), "a stopped stroke exits 3: {log}");
    let rows = read_rows(&csv);
    let trip = rows.iter().position(|r| r.tripped_now).expect("the interlock tripped");
    assert_eq!(rows[trip].trip_code, 12, "camera_lost: {:?}", rows[trip]);
    assert!(rows[..trip].iter().any(|r| r.phase == "approach"), "the stroke had started");
    assert_brakes_from(&rows, trip, DT);
    assert_within_limits(&rows, DT);
    assert_eq!(summary["trips"].as_array().unwrap().len(), 1, "one trip, latched");

    // What the HSR's controllers received: every message well-formed and within the limits,
    // and the last point the one the stream came to rest at.
    std::thread::sleep(Duration::from_millis(500));
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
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
