//! `strokerd model` and `strokerd check-config` as a user runs them: outputs that open again,
//! and clear errors naming the file for bad input.

use std::path::{Path, PathBuf};
use std::process::Command;

fn strokerd() -> Command {
    Command::new(env!("CARGO_BIN_EXE_strokerd"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("strokerd-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn shared() -> PathBuf {
    std::env::var_os("STROKERD_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared"))
}

#[test]
fn synthetic_model_writes_files_that_read_back() {
    let out = tmp("synth");
    let o = strokerd().args(["model", "--synthetic", "--seed", "4", "--out"]).arg(&out).output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    for word in ["label mask", "triangles", "path", "ms:"] {
        assert!(stdout.contains(word), "summary lacks {word:?}: {stdout}");
    }
    let p = strokerd::input::read_ply_cloud(out.join("P.ply")).unwrap();
    let n = p.normals.expect("P.ply carries normals");
    assert!(p.points.len() > 5000 && n.iter().all(|v| v.z <= 0.0));
    let path = strokerd::input::read_ply_points(out.join("path.ply")).unwrap();
    assert!(path.len() > 20);
    let csv = std::fs::read_to_string(out.join("contact_poses.csv")).unwrap();
    assert_eq!(csv.lines().count(), path.len() + 1, "one pose per path sample plus the header");
    assert!(std::fs::metadata(out.join("mesh.ply")).unwrap().len() > 1000);
}

#[test]
fn real_bag_builds_a_model() {
    let bag = shared().join("data/d435_single_depth_color_640x480.bag");
    let out = tmp("bag");
    let o = strokerd()
        .args(["model", "--input"])
        .arg(&bag)
        .args(["--frame", "1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("no labels"), "{stdout}");
}

#[test]
fn bad_inputs_are_clear_errors_naming_the_file() {
    let dir = tmp("bad");
    let bag = shared().join("data/d435_single_depth_color_640x480.bag");
    let bytes = std::fs::read(&bag).unwrap();
    let cut = dir.join("cut.bag");
    std::fs::write(&cut, &bytes[..bytes.len() / 3]).unwrap();
    let ply = dir.join("short.ply");
    std::fs::write(&ply, b"ply\nformat binary_little_endian 1.0\nelement vertex 100\nproperty float x\nproperty float y\nproperty float z\nend_header\n\0\0\0\0").unwrap();
    let txt = dir.join("cloud.xyz");
    std::fs::write(&txt, b"1 2 3\n").unwrap();
    for (input, expect) in [(&cut, "truncated"), (&ply, "100"), (&txt, "unknown input type")] {
        let o = strokerd()
            .args(["model", "--input"])
            .arg(input)
            .args(["--out"])
            .arg(dir.join("o"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success());
        assert!(err.contains(&*input.display().to_string()) && err.contains(expect), "{err}");
        assert!(err.starts_with("strokerd: error "), "{err}");
    }
    assert!(!dir.join("o").exists(), "a failed run must not leave a half-written model");
}

#[test]
fn check_config_accepts_the_shipped_file_and_names_bad_keys() {
    let good = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/strokerd.toml");
    assert!(strokerd().arg("check-config").arg(&good).status().unwrap().success());
    let dir = tmp("cfg");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[model.normals]\nk = 1000\n").unwrap();
    let o = strokerd().arg("check-config").arg(&bad).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert!(err.contains("model.normals.k") && err.contains("1000") && err.contains("3..=256"), "{err}");
}

#[test]
fn a_closed_stdout_ends_the_output_not_the_process() {
    // `strokerd check-config FILE | head` panicked on the broken pipe (exit 101).
    use std::process::Stdio;
    let good = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/strokerd.toml");
    let mut child = strokerd()
        .arg("check-config")
        .arg(&good)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader goes away before anything is written
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(o.status.code(), Some(0), "{err}");
}
