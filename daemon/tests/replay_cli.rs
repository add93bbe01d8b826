//! `strokerd replay` as a user runs it on the real D435 recording: the model from its first
//! frame, the second tracked through the capture and tracker threads, one CSV line for it; and
//! clear errors for a truncated file and bad arguments.

use std::path::{Path, PathBuf};
use std::process::Command;

fn strokerd() -> Command {
    Command::new(env!("CARGO_BIN_EXE_strokerd"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("strokerd-replay-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn real_bag() -> PathBuf {
    std::env::var_os("STROKERD_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared"))
        .join("data/d435_single_depth_color_640x480.bag")
}

/// The office scene spans 0.34-3 m; the near part of it is one smooth enough surface to track.
fn office_config(dir: &Path) -> PathBuf {
    let cfg = dir.join("office.toml");
    std::fs::write(&cfg, "[mask]\nmin_depth_m = 0.3\nmax_depth_m = 1.3\n").unwrap();
    cfg
}

#[test]
fn the_real_recording_replays_through_the_tracker() {
    let dir = tmp("real");
    let csv = dir.join("frames.csv");
    for speed in ["fast", "recorded"] {
        let o = strokerd()
            .arg("replay")
            .arg(real_bag())
            .arg("--config")
            .arg(office_config(&dir))
            .args(["--speed", speed, "--csv"])
            .arg(&csv)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
        for want in ["Intel RealSense D435", "2 depth frames", "1 delivered, 1 tracked, 0 dropped", "worst"] {
            assert!(stdout.contains(want), "summary lacks {want:?}: {stdout}");
        }
        let text = std::fs::read_to_string(&csv).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2, "{text}");
        assert!(lines[0].starts_with("seq,t_capture_s,fitness"));
        let fields: Vec<&str> = lines[1].split(',').collect();
        assert_eq!(fields[0], "170", "the second depth frame of the file");
        let fitness: f64 = fields[2].parse().unwrap();
        assert!(fitness > 0.9, "the office does not move between the two frames: fitness {fitness}");
        // The whole pose: translation and a unit quaternion (w, x, y, z), near identity.
        assert!(lines[0].ends_with(",tx,ty,tz,qw,qx,qy,qz"), "{}", lines[0]);
        assert_eq!(fields.len(), 16, "{}", lines[1]);
        let q: Vec<f64> = fields[12..16].iter().map(|f| f.parse().unwrap()).collect();
        let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-6, "not a unit quaternion: {q:?}");
        let angle_deg = 2.0 * q[0].abs().min(1.0).acos().to_degrees();
        assert!(angle_deg < 2.0, "the office does not turn between the two frames: {angle_deg}°");
    }
}

#[test]
fn a_truncated_recording_and_bad_arguments_are_clear_errors() {
    let dir = tmp("bad");
    let bytes = std::fs::read(real_bag()).unwrap();
    let cut = dir.join("cut.bag");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let o = strokerd().arg("replay").arg(&cut).output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("error 321") && stderr.contains("cut.bag") && stderr.contains("truncated"),
        "{stderr}"
    );

    let o = strokerd().arg("replay").arg(real_bag()).args(["--speed", "warp"]).output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--speed warp"), "{stderr}");

    let o = strokerd().arg("replay").arg(dir.join("missing.bag")).output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("missing.bag") && stderr.contains("error 300"), "{stderr}");
}
