//! Recordings whose image headers lie about their size (issue 24, hole 1): `strokerd model
//! --input` and the library reader must refuse them with an error naming the file, before any
//! buffer is sized from the header — never a panic (width 0 made `chunks_exact(0)` panic) or an
//! abort on a multi-terabyte allocation (width or height 0xFFFFFFFF).
//!
//! librealsense writes LZ4 chunks, so the test first rewrites the real D435 recording with every
//! chunk stored uncompressed (a valid bag: `compression=none`, same messages), then patches the
//! first depth image's header in place.

use std::io::Read;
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

/// A record header's `len name=value` fields.
fn fields(h: &[u8]) -> Vec<(Vec<u8>, Vec<u8>)> {
    let mut out = Vec::new();
    let mut at = 0;
    while at < h.len() {
        let len = u32_at(h, at);
        let f = &h[at + 4..at + 4 + len];
        let eq = f.iter().position(|&c| c == b'=').unwrap();
        out.push((f[..eq].to_vec(), f[eq + 1..].to_vec()));
        at += 4 + len;
    }
    out
}

fn record(header: &[(Vec<u8>, Vec<u8>)], data: &[u8]) -> Vec<u8> {
    let mut h = Vec::new();
    for (k, v) in header {
        h.extend_from_slice(&((k.len() + 1 + v.len()) as u32).to_le_bytes());
        h.extend_from_slice(k);
        h.push(b'=');
        h.extend_from_slice(v);
    }
    let mut r = (h.len() as u32).to_le_bytes().to_vec();
    r.extend_from_slice(&h);
    r.extend_from_slice(&(data.len() as u32).to_le_bytes());
    r.extend_from_slice(data);
    r
}

/// The bag with each LZ4 chunk decompressed and stored as `compression=none`; the bag header's
/// index_pos moves with the chunks (the reader walks chunks in file order).
fn uncompressed(bag: &[u8]) -> Vec<u8> {
    let magic = b"#ROSBAG V2.0\n".len();
    let head_len = 4 + u32_at(bag, magic);
    let head_end = magic + head_len + 4 + u32_at(bag, magic + head_len);
    let head = fields(&bag[magic + 4..magic + head_len]);
    let index_pos = head
        .iter()
        .find(|(k, _)| k == b"index_pos")
        .map(|(_, v)| u64::from_le_bytes(v[..8].try_into().unwrap()))
        .unwrap() as usize;
    let mut body = Vec::new();
    let mut at = head_end;
    while at < index_pos {
        let hl = u32_at(bag, at);
        let h = fields(&bag[at + 4..at + 4 + hl]);
        let dl = u32_at(bag, at + 4 + hl);
        let data = &bag[at + 8 + hl..at + 8 + hl + dl];
        let lz4 = h.iter().any(|(k, v)| k == b"compression" && v == b"lz4");
        if lz4 {
            let mut plain = Vec::new();
            lz4::Decoder::new(data).unwrap().read_to_end(&mut plain).unwrap();
            let h: Vec<_> = h
                .into_iter()
                .map(|(k, v)| if k == b"compression" { (k, b"none".to_vec()) } else { (k, v) })
                .collect();
            body.extend(record(&h, &plain));
        } else {
            body.extend_from_slice(&bag[at..at + 8 + hl + dl]);
        }
        at += 8 + hl + dl;
    }
    let mut out = bag[..head_end].to_vec();
    let new_index = (head_end + body.len()) as u64;
    let field = out.windows(10).position(|w| w == b"index_pos=").unwrap() + 10;
    out[field..field + 8].copy_from_slice(&new_index.to_le_bytes());
    out.extend(body);
    out.extend_from_slice(&bag[index_pos..]);
    out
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
    let plain = uncompressed(&real);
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
