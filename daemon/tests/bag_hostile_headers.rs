//! Recordings whose image headers lie about their size (issue 24, hole 1): `strokerd model
//! --input` and the library reader must refuse them with an error naming the file, before any
//! buffer is sized from the header — never a panic (width 0 made `chunks_exact(0)` panic) or an
//! abort on a multi-terabyte allocation (width or height 0xFFFFFFFF).
//!
//! librealsense writes LZ4 chunks, so the test first rewrites the real D435 recording with every
//! chunk stored uncompressed (`strokerd::input::uncompressed_bag`: a valid bag, same messages),
//! then patches the first depth image's header in place.

use std::path::{Path, PathBuf};
use std::process::Command;

fn shared() -> PathBuf {
    std::env::var_os("STROKERD_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("strokerd-hostile-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn u32_at(b: &[u8], at: usize) -> usize {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap()) as usize
}

/// Byte offset of the first 640x480 depth image's width field (sensor_msgs/Image: height,
/// width, then the encoding string; the stream-info message before it also names mono16).
fn depth_width_at(bag: &[u8]) -> usize {
    let is_image = |at: &usize| *at >= 8 && u32_at(bag, at - 8) == 480 && u32_at(bag, at - 4) == 640;
    let enc = bag.windows(10).enumerate().filter(|(_, w)| *w == b"\x06\x00\x00\x00mono16").map(|(i, _)| i);
    enc.into_iter().find(is_image).unwrap() - 4
}

#[test]
fn lying_image_sizes_are_refused_before_allocating() {
    let real = std::fs::read(shared().join("data/d435_single_depth_color_640x480.bag")).unwrap();
    let plain = strokerd::input::uncompressed_bag(&real).expect("the recording is a well-formed bag");
    let dir = tmp("sizes");
    let clean = dir.join("plain.bag");
    std::fs::write(&clean, &plain).unwrap();
    // The rewrite is itself a good recording: same frame, same pixels.
    let a = strokerd::input::read_bag_depth(shared().join("data/d435_single_depth_color_640x480.bag"), 0)
        .unwrap();
    let b = strokerd::input::read_bag_depth(&clean, 0).unwrap();
    assert_eq!(a, b);
    let w_at = depth_width_at(&plain);
    assert_eq!(u32_at(&plain, w_at), 640);
    assert_eq!(u32_at(&plain, w_at - 4), 480);
    let cases: [(&str, usize, u32, &str); 4] = [
        ("width0", w_at, 0, "image is 0x480: width and height must be at least 1"),
        ("height0", w_at - 4, 0, "image is 640x0: width and height must be at least 1"),
        ("widthmax", w_at, u32::MAX, "needs"),
        ("heightmax", w_at - 4, u32::MAX, "needs"),
    ];
    for (name, at, value, says) in cases {
        let mut bytes = plain.clone();
        bytes[at..at + 4].copy_from_slice(&value.to_le_bytes());
        let path = dir.join(format!("{name}.bag"));
        std::fs::write(&path, &bytes).unwrap();
        // The library: an error naming the file and what was wrong.
        let e = strokerd::input::read_bag_depth(&path, 0).unwrap_err();
        let msg = e.to_string();
        assert!(msg.starts_with(&path.display().to_string()) && msg.contains(says), "{name}: {msg}");
        // The command a user runs: exit status 1 with the message, not a panic (101) or an abort.
        let out = dir.join(format!("{name}-model"));
        let o = Command::new(env!("CARGO_BIN_EXE_strokerd"))
            .args(["model", "--input"])
            .arg(&path)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{name}: {stderr}");
        assert!(stderr.contains(says) && !stderr.contains("panicked"), "{name}: {stderr}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}
