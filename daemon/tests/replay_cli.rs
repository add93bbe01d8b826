//! `strokerd replay` as a user runs it on the real D435 recording: the model from its first
//! frame, the second tracked through the capture and tracker threads, one CSV line for it; on a
//! librealsense-written recording of the simulated person before a wall in range, the back
//! tracked (not the wall) and the wall alone told in words; and clear errors for a truncated
//! file and bad arguments.

mod common_run;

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

/// The simulator's still person, back 1 m away, before a wall at 1.6 m (inside the default
/// 2 m range), 0.5 s at 640x480, written as a .bag by librealsense (scripts/write_rs_bag.py).
fn wall_recording(dir: &Path) -> PathBuf {
    let cfg = dir.join("wall.toml");
    std::fs::write(&cfg, "[sim]\nresolution = \"640x480\"\nwall_m = 1.6\n").unwrap();
    let sim = dir.join("sim");
    let o = strokerd()
        .args(["sim", "--seconds", "0.5", "--motion", "still", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&sim)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bag = dir.join("wall.bag");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/write_rs_bag.py");
    let o = Command::new(common_run::testdata_value("rsbag_python"))
        .arg(script)
        .arg(&sim)
        .arg(&bag)
        .arg("--no-colour")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    bag
}

#[test]
fn a_back_before_a_wall_in_range_is_tracked_and_a_wall_alone_is_told_in_words() {
    let dir = tmp("wall");
    let bag = wall_recording(&dir);
    // The defaults: the wall is the largest surface in range, the back is the back.
    let csv = dir.join("frames.csv");
    let o = strokerd().arg("replay").arg(&bag).args(["--speed", "fast", "--csv"]).arg(&csv).output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("14 delivered, 14 tracked, 0 dropped"), "{stdout}");
    let text = std::fs::read_to_string(&csv).unwrap();
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let (fitness, tz): (f64, f64) = (f[2].parse().unwrap(), f[11].parse().unwrap());
        assert!(fitness > 0.95 && tz.abs() < 0.01, "a still back: {line}");
    }
    // With the person out of range only the wall is left: said in words, with a code.
    let cfg = dir.join("far.toml");
    std::fs::write(&cfg, "[mask]\nmin_depth_m = 1.3\n").unwrap();
    let o = strokerd().arg("replay").arg(&bag).arg("--config").arg(&cfg).output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("error 611: model: no back-sized surface in range: largest region")
            && stderr.contains("at 1.60 m"),
        "{stderr}"
    );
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
