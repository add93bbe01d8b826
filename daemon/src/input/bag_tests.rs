//! Tests of the bag reader on librealsense's own one-frame D435 recording, and on truncated and
//! corrupted copies of it (every result must be Ok or Err, never a panic).

use std::path::PathBuf;

use rt_core::camera::Distortion;

use super::{InputError, read_bag_depth};

/// `shared/data/d435_single_depth_color_640x480.bag`, from STROKERD_SHARED or the workspace's
/// sibling `shared/`; None (test skipped with a note) when neither has it.
fn real_bag() -> Option<PathBuf> {
    let shared = std::env::var_os("STROKERD_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared"));
    let p = shared.join("data/d435_single_depth_color_640x480.bag");
    if p.exists() {
        Some(p)
    } else {
        eprintln!("skipping: {} not found (set STROKERD_SHARED)", p.display());
        None
    }
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("strokerd-bag-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn real_d435_recording_decodes() {
    let Some(path) = real_bag() else { return };
    let f = read_bag_depth(&path, 0).unwrap();
    let i = f.intrinsics;
    assert_eq!((i.width, i.height), (640, 480));
    assert!((i.fx - 390.431).abs() < 1e-3 && (i.fy - 390.431).abs() < 1e-3, "{i:?}");
    assert!((i.ppx - 331.388).abs() < 1e-3 && (i.ppy - 242.187).abs() < 1e-3, "{i:?}");
    assert_eq!(i.model, Distortion::BrownConrady);
    assert_eq!(i.coeffs, [0.0; 5]);
    assert_eq!(f.depth_scale, 0.001);
    assert!(f.depth_scale_from_file);
    assert_eq!(f.depth.len(), 640 * 480);
    assert_eq!(f.device_name.as_deref(), Some("Intel RealSense D435"));
    assert_eq!(f.topic, "/device_0/sensor_0/Depth_0/image/data");
    // The file holds two depth frames (seq 169 and 170, 1/6 s apart); librealsense's pipeline
    // drops the first on playback, so the "one frame" it shows is frame 1 here.
    assert_eq!(f.frame_count, 2);
    assert_eq!(f.frame_number, 169);
    assert!((f.timestamp_s - 360.815089).abs() < 1e-6, "{}", f.timestamp_s);
    let stats = |d: &[u16]| {
        let valid: Vec<u16> = d.iter().copied().filter(|&d| d != 0).collect();
        (valid.len(), *valid.iter().min().unwrap(), *valid.iter().max().unwrap())
    };
    assert_eq!(stats(&f.depth), (286_520, 341, 3182));
    let g = read_bag_depth(&path, 1).unwrap();
    assert_eq!((g.frame_number, g.frame_count, g.intrinsics), (170, 2, i));
    assert!((g.timestamp_s - 360.981765).abs() < 1e-6, "{}", g.timestamp_s);
    assert_eq!(stats(&g.depth), (286_603, 341, 3073));
    let frac = 286_603.0 / (640.0 * 480.0);
    assert!((0.93..0.94).contains(&frac));
    assert_eq!(f.depth_frame().depth.len(), 640 * 480);
}

#[test]
fn frame_index_past_the_end_names_the_frame_count() {
    let Some(path) = real_bag() else { return };
    let e = read_bag_depth(&path, 2).unwrap_err();
    assert!(matches!(e, InputError::BagFrameIndex { requested: 2, frames: 2, .. }), "{e}");
    assert!(e.to_string().contains("depth frame 2 requested but the file has 2 depth frames"), "{e}");
}

#[test]
fn truncated_copies_error_and_never_panic() {
    let Some(path) = real_bag() else { return };
    let bytes = std::fs::read(&path).unwrap();
    let dir = scratch("trunc");
    let copy = dir.join("cut.bag");
    let n = bytes.len();
    // Dense near the start (headers), then a spread over the whole file, then the tail (index).
    let mut cuts: Vec<usize> = (0..200).collect();
    cuts.extend((0..150).map(|k| k * n / 150));
    cuts.extend((n - 300)..n);
    let mut ok = 0;
    let mut truncated = 0;
    for &cut in &cuts {
        std::fs::write(&copy, &bytes[..cut]).unwrap();
        match read_bag_depth(&copy, 0) {
            Ok(f) => {
                ok += 1;
                assert_eq!(f.depth.len(), 640 * 480);
            }
            Err(e) => {
                assert!(e.to_string().starts_with(&copy.display().to_string()), "{e}");
                if matches!(e, InputError::BagTruncated { .. }) {
                    truncated += 1;
                }
            }
        }
    }
    eprintln!("{} cuts: {ok} Ok (index section cut only), {truncated} BagTruncated", cuts.len());
    assert!(truncated > 100);
    std::fs::write(&copy, b"").unwrap();
    assert!(matches!(read_bag_depth(&copy, 0), Err(InputError::Empty { .. })));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn corrupted_copies_error_and_never_panic() {
    let Some(path) = real_bag() else { return };
    let bytes = std::fs::read(&path).unwrap();
    let dir = scratch("corrupt");
    let copy = dir.join("bad.bag");
    // Flip bytes in the headers and spread over the file; deterministic positions.
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    for k in 0..200 {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let at = if k < 100 { k * 7 % 4200 } else { (state >> 33) as usize % bytes.len() };
        let mut b = bytes.clone();
        b[at] ^= 0xFF;
        if k % 3 == 0 && at + 4 <= b.len() {
            b[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        }
        std::fs::write(&copy, &b).unwrap();
        if let Err(e) = read_bag_depth(&copy, 0) {
            assert!(e.to_string().starts_with(&copy.display().to_string()), "{e}");
        }
    }
    std::fs::write(&copy, b"#ROSBAG V2.0\nnot a bag").unwrap();
    assert!(read_bag_depth(&copy, 0).is_err());
    std::fs::write(&copy, b"ply\nformat ascii 1.0\n").unwrap();
    assert!(matches!(read_bag_depth(&copy, 0), Err(InputError::BagFormat { .. })));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn missing_file_is_an_io_error() {
    let e = read_bag_depth("/nonexistent/strokerd/x.bag", 0).unwrap_err();
    assert_eq!(e.code(), 300);
    assert!(e.to_string().starts_with("/nonexistent/strokerd/x.bag: cannot open"), "{e}");
}

#[test]
fn hostile_chunk_size_is_rejected_before_decompression() {
    let Some(path) = real_bag() else { return };
    let mut bytes = std::fs::read(&path).unwrap();
    // The first chunk header's `size=` field (4-byte value after the name).
    let at = bytes.windows(5).position(|w| w == b"size=").unwrap() + 5;
    bytes[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    let dir = scratch("size");
    let copy = dir.join("size.bag");
    std::fs::write(&copy, &bytes).unwrap();
    let e = read_bag_depth(&copy, 0).unwrap_err();
    assert!(matches!(e, InputError::BagFormat { .. }) && e.to_string().contains("claims 4294967295"), "{e}");
    std::fs::remove_dir_all(dir).unwrap();
}

/// A bag truncated by someone else while it is being read: the reader works on its sealed copy,
/// so it reads every frame of the file as it was opened (before `bag_snapshot`, the mapped file
/// shrank under the reader and the next access ended the process with SIGBUS).
#[test]
fn bag_truncated_while_streamed_is_read_from_the_copy() {
    let Some(path) = real_bag() else { return };
    let dir = scratch("shrink");
    let copy = dir.join("shrinking.bag");
    std::fs::copy(&path, &copy).unwrap();
    let streams = super::probe_bag(&copy).unwrap();
    let (w, h) = (streams.intrinsics.width as usize, streams.intrinsics.height as usize);
    let mut depth = vec![0u16; w * h];
    let mut frames = Vec::new();
    super::stream_bag_images(&copy, &streams, &mut depth, None, |img| {
        if let super::BagImage::Depth { seq, .. } = img {
            frames.push(seq);
        }
        // After the first frame, cut the file to its first 100 bytes, under the reader.
        std::fs::OpenOptions::new().write(true).open(&copy).unwrap().set_len(100).unwrap();
        std::ops::ControlFlow::Continue(())
    })
    .unwrap();
    assert_eq!(frames, [169, 170]);
    assert_eq!(std::fs::metadata(&copy).unwrap().len(), 100);
    // The cut file, read afresh, is named as truncated.
    let e = read_bag_depth(&copy, 0).unwrap_err();
    assert!(matches!(e, InputError::BagTruncated { .. }), "{e}");
    std::fs::remove_dir_all(dir).unwrap();
}
