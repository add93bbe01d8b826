//! The live RealSense backend (feature `realsense`) on librealsense itself: realsense-rust
//! playing a recording that pyrealsense2 2.57's recorder wrote (`scripts/write_rs_bag.py`), the
//! SDK linked from the pyrealsense2 wheel (`scripts/realsense-wheel.sh`, the test setup). The
//! frames equal what was written, the intrinsics and depth unit are the device's (the file's),
//! colour comes aligned to depth, and when frames stop the camera is let go and opened again by
//! itself (the reconnect path: here the file plays again from its start).
#![cfg(feature = "realsense")]

mod common_run;

use common_run::testdata_value;

use std::path::{Path, PathBuf};
use std::process::Command;
use strokerd::camera::realsense_live::{RealSenseCamera, RealSenseSettings, RealSenseSource};
use strokerd::camera::{CameraBackend, CameraError, FrameSlot};
use strokerd::recording::FrameFileReader;

/// A 2 s yaw/higher recording at 640x480@30, written by librealsense.
fn recording(dir: &Path) -> (PathBuf, PathBuf) {
    let sim = dir.join("sim");
    let out = Command::new(env!("CARGO_BIN_EXE_strokerd"))
        .args(["sim", "--seconds", "2", "--motion", "yaw", "--speed", "higher", "--seed", "7920", "--out"])
        .arg(&sim)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let bag = dir.join("sim.bag");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/write_rs_bag.py");
    let out = Command::new(testdata_value("rsbag_python")).arg(script).arg(&sim).arg(&bag).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    (sim, bag)
}

#[test]
fn librealsense_plays_a_recording_through_the_live_backend() {
    let dir = std::env::temp_dir().join(format!("strokerd-rs-live-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (sim, bag) = recording(&dir);
    let mut rec = FrameFileReader::open(&sim.join("frames.bin")).unwrap();
    let (w, h) = (rec.width, rec.height);
    let settings =
        RealSenseSettings { source: RealSenseSource::File(bag.clone()), width: w, height: h, fps: 30 };
    let mut cam = RealSenseCamera::open(&settings).unwrap();
    let gt: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sim.join("ground_truth.json")).unwrap()).unwrap();
    let i = cam.intrinsics();
    assert_eq!((i.width, i.height), (w, h));
    for (k, v) in [("fx", i.fx), ("fy", i.fy), ("ppx", i.ppx), ("ppy", i.ppy)] {
        assert!((v as f64 - gt["camera"][k].as_f64().unwrap()).abs() < 1e-3, "{k} {v}");
    }
    assert_eq!(cam.depth_scale(), rec.depth_scale);
    assert!(cam.device_name().contains("strokerd simulator"), "{}", cam.device_name());

    // Every frame the SDK delivers is kept and compared afterwards with what was written (by
    // frame number): playback runs at recorded speed (realsense-rust exposes no way to turn
    // that off), so a slow consumer would make the SDK drop frames.
    let n = (w * h) as usize;
    let mut slot = FrameSlot::new(w, h);
    let mut got = Vec::new();
    let mut cost_ms = Vec::new();
    loop {
        match cam.next_frame(&mut slot) {
            Ok(info) => {
                cost_ms.push(cam.last_process_ns as f64 / 1e6);
                got.push((info, slot.depth.clone(), slot.colour.clone()));
            }
            Err(CameraError::Timeout { .. }) => break,
            Err(e) => panic!("{e}"),
        }
    }
    let (mut depth, mut labels) = (vec![0u16; n], vec![0i8; n]);
    let (mut colour_px, mut colour_same, mut colour_near) = (0usize, 0usize, 0usize);
    for (info, d, c) in &got {
        assert!(info.seq < rec.frames, "frame number {}", info.seq);
        rec.read(info.seq, &mut depth, &mut labels).unwrap();
        let differ = d.iter().zip(&depth).filter(|(a, b)| a != b).count();
        assert_eq!(differ, 0, "frame {}: {differ} depth pixels differ from what was written", info.seq);
        // A frame librealsense paired with another instant's colour arrives without colour
        // (the backend checks the timestamps); it is counted below, not compared.
        if !info.has_colour {
            continue;
        }
        // Aligned to depth, each depth pixel takes the colour its own 3-D point projects to:
        // with the recording's identical intrinsics and identity extrinsics that is the same
        // pixel, or a neighbour where librealsense's pixel-edge rounding lands next to it.
        let pattern =
            |k: usize| [(labels[k] as i16 + 1).clamp(0, 255) as u8, (depth[k] >> 8) as u8, depth[k] as u8];
        for k in (0..n).filter(|&k| depth[k] != 0) {
            colour_px += 1;
            let px = &c[3 * k..3 * k + 3];
            let (x, y) = (k % w as usize, k / w as usize);
            let near = [(0i64, 0i64), (-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (1, 1), (-1, 1), (1, -1)]
                .iter()
                .filter_map(|(dx, dy)| {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    (nx >= 0 && ny >= 0 && nx < w as i64 && ny < h as i64)
                        .then(|| (ny as usize) * w as usize + nx as usize)
                })
                .any(|j| px == pattern(j));
            colour_same += usize::from(px == pattern(k));
            colour_near += usize::from(near);
        }
    }
    let seen: Vec<u64> = got.iter().map(|(i, ..)| i.seq).collect();
    eprintln!(
        "librealsense delivered {} of {} frames (frame numbers {:?}..{:?}); aligned colour equal to what was written \
         at {colour_same} of {colour_px} pixels with depth, equal to it or a neighbour's at {colour_near}",
        seen.len(),
        rec.frames,
        seen.first(),
        seen.last()
    );
    assert!(seen.len() >= 5, "{} frames", seen.len());
    cost_ms.sort_by(f64::total_cmp);
    eprintln!(
        "per delivered frame, align + copies (this test build): median {:.1} ms, worst {:.1} ms",
        cost_ms[cost_ms.len() / 2],
        cost_ms[cost_ms.len() - 1]
    );

    assert!(seen.windows(2).all(|p| p[0] < p[1]), "in order: {seen:?}");
    let without = got.iter().filter(|(i, ..)| !i.has_colour).count();
    eprintln!("{without} of {} frames without colour (paired with another instant's)", got.len());
    assert_eq!(without as u64, cam.colour_mismatched, "every frame without colour is a mismatch");
    assert!(2 * without <= got.len(), "most frames come with their own colour: {without}");
    assert!(colour_near as f64 >= 0.99 * colour_px as f64, "{colour_near} of {colour_px}");

    // The file has ended: no frame for LOST_AFTER_MS, the backend lets the camera go and opens
    // it again — the file plays from its start — without anybody restarting it.
    let t0 = std::time::Instant::now();
    let again = loop {
        assert!(t0.elapsed().as_secs() < 20, "no frame after re-opening: {:?}", cam.last_error);
        match cam.next_frame(&mut slot) {
            Ok(info) => break info,
            Err(CameraError::Timeout { .. }) => {}
            Err(e) => panic!("{e}"),
        }
    };
    assert_eq!(cam.reconnects, 1);
    assert!(again.seq <= 2, "the file plays again from its start: frame {}", again.seq);
    eprintln!(
        "re-opened after {:.1} s ({:?}); first frame again: {}",
        t0.elapsed().as_secs_f64(),
        cam.last_error,
        again.seq
    );
}
