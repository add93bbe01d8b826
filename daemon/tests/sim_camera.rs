//! The simulated camera as the daemon will use it: deterministic frames, no allocation per
//! frame after warm-up, and `strokerd sim` writing a recording that reads back.

use rt_core::Point;
use std::process::Command;
use strokerd::camera::geometric_mask::GeometricMask;
use strokerd::camera::segmenting::Segmenting;
use strokerd::camera::sim::occluder::Primitive;
use strokerd::camera::sim::scene::{SimCamera, SimConfig};
use strokerd::camera::sim::{Axes, SpeedLevel, WaistMotion};
use strokerd::camera::{CameraBackend, FrameSlot};
use strokerd::recording::FrameFileReader;

#[global_allocator]
static GLOBAL: alloc_counter::Counting = alloc_counter::Counting;

fn moving() -> SimConfig {
    let mut c = SimConfig::default();
    c.body.motion = WaistMotion::table1(Axes::Both, SpeedLevel::Higher);
    c
}

#[test]
fn same_seed_and_config_give_bit_identical_frames() {
    let (mut a, mut b) = (SimCamera::new(&moving()), SimCamera::new(&moving()));
    let i = a.intrinsics();
    let (mut sa, mut sb) = (FrameSlot::new(i.width, i.height), FrameSlot::new(i.width, i.height));
    for _ in 0..4 {
        let (fa, fb) = (a.next_frame(&mut sa).unwrap(), b.next_frame(&mut sb).unwrap());
        assert_eq!(fa, fb);
        assert!(sa.depth == sb.depth && sa.labels == sb.labels, "frame {} differs", fa.seq);
    }
    let mut other = moving();
    other.noise_seed = 99;
    let mut c = SimCamera::new(&other);
    let mut sc = FrameSlot::new(i.width, i.height);
    for _ in 0..4 {
        c.next_frame(&mut sc).unwrap();
    }
    assert_ne!(sa.depth, sc.depth, "another noise seed must change the noise");
    assert!(sa.labels.iter().filter(|&&l| l == 13).count() > 20_000, "the back is in view");
}

#[test]
fn frames_allocate_nothing_after_warm_up() {
    let mut cam = SimCamera::new(&moving());
    let i = cam.intrinsics();
    let mut slot = FrameSlot::new(i.width, i.height);
    cam.next_frame(&mut slot).unwrap();
    let (_, n) = alloc_counter::count_in(|| {
        for _ in 0..30 {
            cam.next_frame(&mut slot).unwrap();
        }
    });
    assert_eq!(n, 0, "allocations in 30 simulated frames");
}

/// The geometric fallback segmenter on the simulated camera (its labels ignored), with the wall
/// in range and an arm across the back every other frame: choosing afresh, keeping the pieces
/// of the split back and, on a frame of the wall alone, saying why nothing is the back — all
/// without an allocation after construction.
#[test]
fn the_geometric_segmenter_allocates_nothing_per_frame() {
    let cfg =
        strokerd::config::Config::from_toml("[mask]\nsegmenter = \"geometric\"\n", "geometric.toml").unwrap();
    let arm = Primitive::Capsule {
        a: Point::new(-0.7, 0.0, 0.8),
        b: Point::new(0.7, 0.0, 0.8),
        radius: 0.04,
        label: -1,
    };
    let sim = |arm: Option<Primitive>| {
        let mut c = SimConfig { wall_m: 1.6, ..moving() };
        if let Some(a) = arm {
            c.occluders.push(a).unwrap();
        }
        Segmenting::new(SimCamera::new(&c), &cfg.segmenter, &cfg.extract)
    };
    let (mut clear, mut split) = (sim(None), sim(Some(arm)));
    let i = clear.intrinsics();
    let (mut a, mut b) = (FrameSlot::new(i.width, i.height), FrameSlot::new(i.width, i.height));
    let mut wall = FrameSlot::new(i.width, i.height);
    wall.depth.iter_mut().for_each(|d| *d = 1600);
    let mut mask = GeometricMask::new(cfg.segmenter.geometric, &cfg.extract, &i);
    let mut labels = vec![0i8; a.len()];
    let (_, n) = alloc_counter::count_in(|| {
        for k in 0..5 {
            clear.next_frame(&mut a).unwrap();
            split.next_frame(&mut b).unwrap();
            assert!(clear.no_back().is_none() && split.no_back().is_none(), "frame {k}");
            let whole = mask.step(&a.depth, 0.001, &mut labels);
            assert!(!whole.continued && whole.pieces == 1, "frame {k}: {whole:?}");
            let pieces = mask.step(&b.depth, 0.001, &mut labels);
            assert!(pieces.continued && pieces.pieces >= 2, "frame {k}: {pieces:?}");
            assert!(mask.step(&wall.depth, 0.001, &mut labels).no_back.is_some());
        }
    });
    assert_eq!(n, 0, "allocations in 5 x 2 frames, each segmented twice, and 5 walls");
}

#[test]
fn strokerd_sim_writes_a_recording_that_reads_back() {
    let out = std::env::temp_dir().join(format!("strokerd-sim-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_strokerd"))
        .args(["sim", "--seconds", "0.2", "--motion", "yaw", "--speed", "lower", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut r = FrameFileReader::open(&out.join("frames.bin")).unwrap();
    assert_eq!((r.width, r.height, r.frames), (848, 480, 6));
    let (mut d, mut l) = (vec![0u16; 848 * 480], vec![0i8; 848 * 480]);
    assert_eq!(r.read(5, &mut d, &mut l).unwrap().0, 5);
    let gt: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("ground_truth.json")).unwrap()).unwrap();
    assert_eq!(gt["frames"].as_array().unwrap().len(), 6);
    assert!(gt["frames"][5]["yaw_deg"].as_f64().unwrap() > 0.0);
    for f in ["depth_first.png", "labels_middle.png", "depth_last.png"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let bad = Command::new(env!("CARGO_BIN_EXE_strokerd"))
        .args(["sim", "--fps", "25", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("sim.fps"));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn deprojected_back_lies_on_the_analytic_surface_within_the_noise_rms() {
    use strokerd::camera::sim::{SpringModel, contact};
    let cfg = moving();
    let mut cam = SimCamera::new(&cfg);
    let intr = cam.intrinsics();
    let mut slot = FrameSlot::new(intr.width, intr.height);
    for _ in 0..10 {
        cam.next_frame(&mut slot).unwrap(); // a moved, twisted back
    }
    let t = cam.time_of(9);
    let pose = cam.body().surface_at(t);
    let noise = cfg.render.noise;
    let (mut sum2, mut n) = (0.0f64, 0usize);
    for (i, (&d, &l)) in slot.depth.iter().zip(&slot.labels).enumerate().step_by(7) {
        if d == 0 || l != 13 {
            continue;
        }
        let (u, v) = ((i % intr.width as usize) as f32, (i / intr.width as usize) as f32);
        let z = d as f32 * cam.depth_scale();
        let p = rt_core::camera::deproject_pixel_to_point(&intr, [u, v], z);
        let x = rt_core::Point::new(p[0] as f64, p[1] as f64, p[2] as f64);
        let c = contact(&pose, &x, 0.0, 0.0, &SpringModel::default());
        if c.at_edge {
            continue;
        }
        // Depth noise acts along the ray; its component along the surface normal is what the
        // distance to the surface sees: σ_n = σ_z · |cos(incidence)| (plus 1 mm quantisation).
        let ray = x.coords.normalize();
        let normal = pose.normal(c.uv[0], c.uv[1]);
        let sigma_z = noise.rms_m(z, intr.fx) as f64;
        let sigma = ((sigma_z * sigma_z) + 1e-6 / 12.0).sqrt() * ray.dot(&normal).abs();
        sum2 += (c.penetration_m / sigma).powi(2);
        n += 1;
    }
    let ratio = (sum2 / n as f64).sqrt();
    println!("{n} back pixels: RMS distance to the analytic surface = {ratio:.3} × the noise model's");
    assert!(n > 2000);
    assert!((0.85..=1.15).contains(&ratio), "distance RMS is {ratio:.3} × the model's");
}
