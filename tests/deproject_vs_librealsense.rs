//! Deprojection against librealsense itself: `scripts/rs_deproject_fixture.py` (run by the test
//! setup) deprojects the real D435 frame of `shared/data/d435_single_depth_color_640x480.bag`
//! with pyrealsense2's `rs2_deproject_pixel_to_point`, for every valid pixel with the recorded
//! intrinsics and for a subset of pixels under every distortion model the SDK can deproject.
//! Every point must agree to within 1e-6 m.

use rt_core::camera::{Distortion, Intrinsics, deproject_pixel_to_point};
use rt_core::cloud::PointCloud;
use rt_core::extract::{DepthFrame, ExtractConfig, Extractor};
use scenario_tests::{read_f32, read_json, read_u16, testdata_dir};
use serde_json::Value;

fn intrinsics(v: &Value) -> Intrinsics {
    let f = |k: &str| v[k].as_f64().unwrap_or_else(|| panic!("intrinsics.{k}")) as f32;
    let model = Distortion::parse(v["model"].as_str().expect("model")).expect("known model");
    let c: Vec<f32> =
        v["coeffs"].as_array().expect("coeffs").iter().map(|x| x.as_f64().unwrap() as f32).collect();
    Intrinsics {
        width: v["width"].as_u64().unwrap() as u32,
        height: v["height"].as_u64().unwrap() as u32,
        ppx: f("ppx"),
        ppy: f("ppy"),
        fx: f("fx"),
        fy: f("fy"),
        model,
        coeffs: [c[0], c[1], c[2], c[3], c[4]],
    }
}

#[test]
fn every_point_matches_rs2_deproject_pixel_to_point() {
    let dir = testdata_dir().join("rs_deproject");
    let meta = read_json(&dir.join("meta.json"));
    let cases = meta["cases"].as_array().expect("cases");
    let mut models_seen = std::collections::BTreeSet::new();
    let mut total = 0usize;
    for case in cases {
        let intr = intrinsics(&case["intrinsics"]);
        if intr.model == Distortion::ModifiedBrownConrady {
            // The SDK asserts against deprojecting a forward-distorted image (in release builds
            // it silently applies no undistortion); we refuse such intrinsics at configuration
            // time, and still check the arithmetic matches the SDK's release behaviour.
            assert!(intr.validate().is_err());
        } else {
            intr.validate().unwrap();
        }
        models_seen.insert(format!("{:?}", intr.model));
        let rec = read_f32(&dir.join(case["file"].as_str().unwrap()));
        assert_eq!(rec.len() % 6, 0);
        assert_eq!(rec.len() / 6, case["count"].as_u64().unwrap() as usize, "{}", case["name"]);
        let mut worst = 0.0f64;
        for r in rec.chunks_exact(6) {
            let p = deproject_pixel_to_point(&intr, [r[0], r[1]], r[2]);
            for k in 0..3 {
                worst = worst.max((p[k] as f64 - r[3 + k] as f64).abs());
            }
        }
        println!("{}: {} points, worst deviation {worst:e} m", case["name"], rec.len() / 6);
        assert!(worst <= 1e-6, "{}: worst deviation {worst:e} m", case["name"]);
        total += rec.len() / 6;
    }
    for m in ["BrownConrady", "InverseBrownConrady", "None"] {
        assert!(models_seen.contains(m), "fixture lacks the {m} model: {models_seen:?}");
    }
    assert!(total > 280_000, "only {total} points compared");
}

#[test]
fn extractor_reproduces_the_sdk_cloud_of_the_real_frame() {
    let dir = testdata_dir().join("rs_deproject");
    let meta = read_json(&dir.join("meta.json"));
    let intr = intrinsics(&meta["intrinsics"]);
    let scale = meta["depth_scale"].as_f64().unwrap() as f32;
    let depth = read_u16(&dir.join(meta["depth_file"].as_str().unwrap()));
    let primary = meta["primary_frame_number"].as_u64().unwrap();
    let case = meta["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["kind"] == "all_valid_pixels" && c["frame_number"].as_u64() == Some(primary))
        .expect("an all-pixel case for the primary frame");
    let rec = read_f32(&dir.join(case["file"].as_str().unwrap()));
    // Keep every depth: the whole image, no labels, the full range.
    let cfg = ExtractConfig { depth_scale: scale, min_depth_m: 0.0, max_depth_m: 20.0, ..Default::default() };
    let mut ex = Extractor::new(&intr, &cfg).unwrap();
    let mut cloud = PointCloud::with_capacity(depth.len());
    let rep = ex.step(&DepthFrame { depth: &depth, labels: None }, &mut cloud).unwrap();
    assert_eq!(rep.kept, rec.len() / 6);
    assert_eq!(rep.no_depth + rep.kept, depth.len());
    let mut worst = 0.0f64;
    for (p, r) in cloud.points().iter().zip(rec.chunks_exact(6)) {
        for k in 0..3 {
            worst = worst.max((p[k] - r[3 + k] as f64).abs());
        }
    }
    assert!(worst <= 1e-6, "worst deviation {worst:e} m");
}
