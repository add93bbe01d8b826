//! The replay camera against recordings librealsense itself wrote and read.
//!
//! - Simulated backs recorded by pyrealsense2 2.57's software device and recorder
//!   (`scripts/write_rs_bag.py`, the venv from `scripts/test-setup.sh`): every replayed frame
//!   equals what was written, depth and colour, pixel for pixel, with the file's intrinsics,
//!   depth unit, frame numbers and timing.
//! - The real D435 recording: both depth frames equal what librealsense's own playback decoded
//!   (the `rs_deproject` fixture).
//! - Truncated and corrupted copies: an error naming the file, never a panic.
//! - `next_frame` allocates nothing on the capture thread once running.

#[global_allocator]
static ALLOC: alloc_counter::Counting = alloc_counter::Counting;

use scenario_tests::{read_json, read_u16, shared_dir, testdata_dir, testdata_value};
use std::path::{Path, PathBuf};
use std::process::Command;
use strokerd::camera::bag_replay::{BagReplay, ReplaySpeed};
use strokerd::camera::sim::{Axes, SpeedLevel};
use strokerd::camera::{CameraBackend, CameraError, FrameSlot};
use strokerd::config::Config;
use strokerd::recording::FrameFileReader;
use strokerd::sim_job::{SimMotion, run_sim};

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("strokerd-replay-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Renders `seconds` of a yaw/higher twist at `resolution`/`fps` and records it with
/// librealsense; returns the simulator's own recording directory and the bag.
fn librealsense_bag(tag: &str, resolution: &str, fps: f64, seconds: f64) -> (PathBuf, PathBuf) {
    let dir = scratch(tag);
    let mut sim = Config::defaults().sim;
    sim.resolution = resolution.into();
    sim.fps = fps;
    sim.seed = 7920;
    let mut scene = sim.to_config().unwrap();
    scene.body.motion = SimMotion::Table1(Axes::Yaw, SpeedLevel::Higher).waist();
    let sim_dir = dir.join("sim");
    run_sim(&scene, seconds, &sim_dir).unwrap();
    let bag = dir.join("sim.bag");
    let python = testdata_value("rsbag_python");
    let script = scenario_tests::repo_root().join("scripts/write_rs_bag.py");
    let out = Command::new(&python).arg(&script).arg(&sim_dir).arg(&bag).output().unwrap();
    assert!(
        out.status.success(),
        "write_rs_bag.py failed: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (sim_dir, bag)
}

/// The colour test pattern write_rs_bag.py records (R = part id + 1, G/B = depth bytes).
fn pattern(depth: &[u16], labels: &[i8]) -> Vec<u8> {
    depth
        .iter()
        .zip(labels)
        .flat_map(|(&d, &l)| [(l as i16 + 1).clamp(0, 255) as u8, (d >> 8) as u8, d as u8])
        .collect()
}

fn replays_pixel_for_pixel(tag: &str, resolution: &str, fps: f64, seconds: f64) {
    let (sim_dir, bag) = librealsense_bag(tag, resolution, fps, seconds);
    let mut rec = FrameFileReader::open(&sim_dir.join("frames.bin")).unwrap();
    let gt = read_json(&sim_dir.join("ground_truth.json"));
    let mut cam = BagReplay::open(&bag, ReplaySpeed::Fast).unwrap();
    let s = cam.streams().clone();
    assert_eq!(s.frame_count as u64, rec.frames);
    assert_eq!(s.device_name.as_deref(), Some("Intel RealSense D435 (strokerd simulator)"));
    let i = s.intrinsics;
    assert_eq!((i.width, i.height), (rec.width, rec.height));
    for (k, v) in [("fx", i.fx), ("fy", i.fy), ("ppx", i.ppx), ("ppy", i.ppy)] {
        let want = gt["camera"][k].as_f64().unwrap();
        assert!((v as f64 - want).abs() < 1e-4, "{k}: bag {v}, simulator {want}");
    }
    assert!(
        s.depth_scale_from_file && s.depth_scale == rec.depth_scale,
        "{} vs {}",
        s.depth_scale,
        rec.depth_scale
    );
    assert!(cam.colour_aligned(), "the recording's colour has the depth's intrinsics");
    let n = (rec.width * rec.height) as usize;
    let (mut depth, mut labels) = (vec![0u16; n], vec![0i8; n]);
    let mut slot = FrameSlot::new(rec.width, rec.height);
    let mut first: Option<(u64, u64)> = None;
    let mut allocs = 0;
    for k in 0..rec.frames {
        let before = alloc_counter::this_thread();
        let info = cam.next_frame(&mut slot).unwrap_or_else(|e| panic!("frame {k}: {e}"));
        if k > 0 {
            allocs += alloc_counter::this_thread() - before;
        }
        let (seq, t_ns) = rec.read(k, &mut depth, &mut labels).unwrap();
        assert_eq!(info.seq, seq, "frame {k}");
        assert!(slot.depth == depth, "frame {k}: depth differs in {} pixels", diff(&slot.depth, &depth));
        assert!(info.has_colour, "frame {k} has its colour");
        assert!(slot.colour == pattern(&depth, &labels), "frame {k}: colour differs");
        assert!(!info.has_labels, "a recording has no part labels");
        // Capture times keep the recorded spacing (stamps are stored in ns).
        let (t0_cam, t0_rec) = *first.get_or_insert((info.t_capture_ns, t_ns));
        let (dc, dr) = (info.t_capture_ns - t0_cam, t_ns - t0_rec);
        assert!(dc.abs_diff(dr) <= 1_000, "frame {k}: {dc} ns after the first, recorded {dr} ns");
    }
    assert_eq!(cam.next_frame(&mut slot), Err(CameraError::EndOfStream));
    assert_eq!(cam.next_frame(&mut slot), Err(CameraError::EndOfStream), "the end is reported again");
    assert_eq!(allocs, 0, "next_frame allocated {allocs} times after the first frame");
    eprintln!("{tag}: {} frames {}x{} replayed pixel for pixel", rec.frames, rec.width, rec.height);
}

fn diff<T: PartialEq>(a: &[T], b: &[T]) -> usize {
    a.iter().zip(b).filter(|(x, y)| x != y).count() + a.len().abs_diff(b.len())
}

#[test]
fn a_librealsense_recording_at_848x480_30fps_replays_pixel_for_pixel() {
    replays_pixel_for_pixel("848", "848x480", 30.0, 1.0);
}

#[test]
fn a_librealsense_recording_at_640x480_60fps_replays_pixel_for_pixel() {
    replays_pixel_for_pixel("640", "640x480", 60.0, 0.5);
}

#[test]
fn the_real_d435_recording_replays_as_librealsense_decodes_it() {
    let bag = shared_dir().join("data/d435_single_depth_color_640x480.bag");
    let fixture = testdata_dir().join("rs_deproject");
    let meta = read_json(&fixture.join("meta.json"));
    let mut cam = BagReplay::open(&bag, ReplaySpeed::Recorded).unwrap();
    let i = cam.intrinsics();
    let mi = &meta["intrinsics"];
    assert_eq!(
        (i.fx, i.ppx, i.ppy),
        (
            mi["fx"].as_f64().unwrap() as f32,
            mi["ppx"].as_f64().unwrap() as f32,
            mi["ppy"].as_f64().unwrap() as f32
        )
    );
    assert_eq!(cam.depth_scale(), meta["depth_scale"].as_f64().unwrap() as f32);
    assert!(!cam.colour_aligned(), "the D435's colour stream has its own intrinsics");
    let mut slot = FrameSlot::new(i.width, i.height);
    for want in [169u64, 170] {
        let info = cam.next_frame(&mut slot).unwrap();
        assert_eq!(info.seq, want);
        assert!(!info.has_colour);
        let sdk = read_u16(&fixture.join(format!("depth_f{want}.u16")));
        assert!(
            slot.depth == sdk,
            "frame {want}: {} pixels differ from librealsense's",
            diff(&slot.depth, &sdk)
        );
    }
    assert_eq!(cam.next_frame(&mut slot), Err(CameraError::EndOfStream));
}

/// Every frame until the end or an error; panics only if the reader does.
fn drain(path: &Path) -> Result<u64, String> {
    let mut cam =
        BagReplay::open(path, ReplaySpeed::Fast).map_err(|e| format!("open: {e} (code {})", e.code()))?;
    let i = cam.intrinsics();
    let mut slot = FrameSlot::new(i.width, i.height);
    let mut n = 0;
    loop {
        match cam.next_frame(&mut slot) {
            Ok(_) => n += 1,
            Err(CameraError::EndOfStream) => return Ok(n),
            Err(e) => return Err(format!("frame {n}: {e}")),
        }
    }
}

#[test]
fn truncated_and_corrupted_recordings_are_errors_naming_the_file() {
    let (_, bag) = librealsense_bag("bad", "640x480", 30.0, 0.4);
    let bytes = std::fs::read(&bag).unwrap();
    let dir = bag.parent().unwrap();
    assert_eq!(drain(&bag), Ok(12));
    for frac in [0.0, 0.001, 0.3, 0.5, 0.9, 0.999] {
        let cut = dir.join(format!("cut-{frac}.bag"));
        std::fs::write(&cut, &bytes[..(bytes.len() as f64 * frac) as usize]).unwrap();
        let e = drain(&cut).expect_err("a truncated bag is an error");
        assert!(e.contains(&cut.display().to_string()), "{e}");
        eprintln!("cut at {frac}: {e}");
    }
    // Bytes flipped inside the chunks (LZ4 data and message bytes): an error or, where the
    // damage hits pixel values only, fewer or equal frames — never a panic.
    for (k, at) in [0.2, 0.45, 0.7].into_iter().enumerate() {
        let mut b = bytes.clone();
        let p = (b.len() as f64 * at) as usize;
        for x in &mut b[p..p + 64] {
            *x ^= 0x5a;
        }
        let bad = dir.join(format!("corrupt-{k}.bag"));
        std::fs::write(&bad, &b).unwrap();
        match drain(&bad) {
            Ok(n) => assert!(n <= 12, "{n} frames from a 12-frame file"),
            Err(e) => {
                assert!(e.contains(&bad.display().to_string()), "{e}");
                eprintln!("corrupt at {at}: {e}");
            }
        }
    }
}

#[test]
fn a_librealsense_recording_replays_through_the_tracker_threads() {
    let (sim_dir, bag) = librealsense_bag("track", "848x480", 30.0, 1.0);
    let cfg = Config::defaults();
    let csv = sim_dir.join("replay.csv");
    let s = strokerd::replay_job::run_replay(&cfg, &bag, ReplaySpeed::Fast, Some(&csv)).unwrap();
    // The model takes frame 0; at fast speed every later frame is tracked, none dropped.
    assert_eq!((s.frames_in_file, s.delivered, s.tracked, s.dropped), (30, 29, 29, 0));
    assert!(s.colour);
    let (fit, vis) = s.fitness_min();
    assert!(fit > 0.95 && vis > 0.95, "fitness min {fit}, visible {vis}");
    let seqs: Vec<u64> = s.samples.iter().map(|f| f.sample.seq).collect();
    assert_eq!(seqs, (1..30).collect::<Vec<_>>(), "every frame once, in order");
    assert!(s.samples.iter().all(|f| f.sample.finite && f.sample.rmse_m < 0.012));
    let lines = std::fs::read_to_string(&csv).unwrap().lines().count();
    assert_eq!(lines, 30, "header + one line a tracked frame");

    // Geometric segmentation of the recording against the simulator's own torso labels.
    let mut rec = FrameFileReader::open(&sim_dir.join("frames.bin")).unwrap();
    let n = (rec.width * rec.height) as usize;
    let (mut depth, mut truth) = (vec![0u16; n], vec![0i8; n]);
    rec.read(0, &mut depth, &mut truth).unwrap();
    let seg = cfg.segmenter.geometric;
    let intr = BagReplay::open(&bag, ReplaySpeed::Fast).unwrap().intrinsics();
    let mut g = strokerd::camera::geometric_mask::GeometricMask::new(seg, &cfg.extract, &intr);
    let mut labels = vec![0i8; n];
    let rep = g.step(&depth, rec.depth_scale, &mut labels);
    let both = labels.iter().zip(&truth).filter(|(a, b)| **a == 13 && **b == 13).count();
    let either = labels.iter().zip(&truth).filter(|(a, b)| **a == 13 || **b == 13).count();
    let iou = both as f64 / either as f64;
    eprintln!("geometric mask: {rep:?}, IoU with the simulator's torso_back labels {iou:.3}");
    assert!(iou > 0.8, "IoU {iou:.3}");
}
