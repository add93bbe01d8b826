//! Benchmark of the tracker's ICP on the bench back (5 mm voxels, τ = 0.025 m, iteration cap
//! 30): per-frame time with a warm start from the previous frame, per sequence, with the
//! rotation error against ground truth; then adversarial frames that drive the worst case of
//! the documented bound (maximum points, maximum iterations, no correspondences, all points far,
//! a flat plane, NaNs); then the visibility-aware fitness of P on a depth image of P (on track
//! and in its worst case).
//!
//! `cargo bench -p strokerd --bench icp_tracker -- --data DIR [--json FILE] [--reps N]`;
//! `scripts/bench_icp.sh` runs Open3D's `registration_icp` (bench_open3d.py) in the same
//! invocation and prints the ratios. Each frame gets one untimed warm-up run, then `reps` runs.

use nalgebra::{Isometry3, Matrix4, Translation3, UnitQuaternion, Vector3};
use rt_core::clock::Clock;
use rt_core::icp::{IcpConfig, IcpReport};
use rt_core::model::{ModelBuilder, ModelConfig};
use rt_core::tracker::{Tracker, TrackerConfig};
use rt_core::{Point, Real};
use std::path::Path;
use std::time::Instant;

fn arg(name: &str) -> Option<String> {
    let a: Vec<String> = std::env::args().collect();
    a.iter().position(|x| x == name).and_then(|i| a.get(i + 1).cloned())
}

struct Row {
    case: String,
    times_ms: Vec<f64>,
    rot_err_deg: Vec<f64>,
    detail: String,
}

fn median(v: &[f64]) -> f64 {
    let mut t = v.to_vec();
    t.sort_by(f64::total_cmp);
    if t.is_empty() { Real::NAN } else { t[t.len() / 2] }
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(Real::NAN, Real::max)
}

/// The bench generator's waist motion: R = Ry(yaw) · Rx(pitch) about the pivot (degrees).
fn waist_motion(pitch_deg: Real, yaw_deg: Real, pivot: &Vector3<Real>) -> Isometry3<Real> {
    let r = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), yaw_deg.to_radians())
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), pitch_deg.to_radians());
    Isometry3::from_parts(Translation3::from(pivot - r * pivot), r)
}

fn gt_transform(frame: &serde_json::Value) -> Isometry3<Real> {
    let rows: Vec<f64> = frame["T_gt"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
        .collect();
    nalgebra::try_convert(Matrix4::from_row_slice(&rows)).expect("rigid T_gt")
}

/// CLOCK_MONOTONIC through std.
struct Mono(Instant);

impl Clock for Mono {
    fn now_ns(&self) -> u64 {
        self.0.elapsed().as_nanos() as u64
    }
}

/// Tracks the raw cloud `q` (voxel, cap, ICP) from `init`: one warm-up, then `reps` timed runs
/// of which the ICP stage's time is recorded; returns the ICP result.
fn time_frame(
    tr: &mut Tracker,
    q: &[Point],
    init: &Isometry3<Real>,
    reps: usize,
    times: &mut Vec<f64>,
) -> IcpReport {
    let clock = Mono(Instant::now());
    tr.reset(*init);
    let r = tr.step_cloud(q, &clock).expect("track");
    for _ in 0..reps {
        tr.reset(*init);
        let rep = tr.step_cloud(q, &clock).expect("track");
        times.push(rep.time_icp_ns as f64 * 1e-6);
    }
    r.icp
}

/// The visibility-aware fitness of P on a depth image rendered from P itself (the bench's
/// 848x480 camera, each point splatted 3x3 with a z-buffer): on track (T = I) and 5 cm off along
/// z, where every point tests its whole (2w+1)² window — the stage's worst case.
fn visibility_rows(p: &[Point], reps: usize) -> Vec<Row> {
    use rt_core::camera::{Distortion, Intrinsics};
    use rt_core::extract::{DepthFrame, ExtractConfig, Extractor};
    use rt_core::visibility::{VisibilityConfig, visibility_fitness};
    let intr = Intrinsics {
        width: 848,
        height: 480,
        ppx: 423.5,
        ppy: 239.5,
        fx: 425.0,
        fy: 425.0,
        model: Distortion::BrownConrady,
        coeffs: [0.0; 5],
    };
    let (w, h) = (intr.width as i64, intr.height as i64);
    let mut depth = vec![0u16; (w * h) as usize];
    for x in p {
        let (u, v) = ((x.x / x.z * 425.0 + 423.5).round() as i64, (x.y / x.z * 425.0 + 239.5).round() as i64);
        let z = (x.z * 1000.0).round() as u16;
        for (du, dv) in (-1..=1).flat_map(|a| (-1..=1).map(move |b| (a, b))) {
            let (uu, vv) = (u + du, v + dv);
            if (0..w).contains(&uu) && (0..h).contains(&vv) {
                let d = &mut depth[(vv * w + uu) as usize];
                if *d == 0 || z < *d {
                    *d = z;
                }
            }
        }
    }
    let ex = Extractor::new(&intr, &ExtractConfig { max_depth_m: 3.0, ..Default::default() }).unwrap();
    let frame = DepthFrame { depth: &depth, labels: None };
    let cfg = VisibilityConfig::default();
    let mut rows = Vec::new();
    for (name, dz) in [("visibility_on_track", 0.0), ("visibility_worst_5cm_off", 0.05)] {
        let t = Isometry3::from_parts(Translation3::new(0.0, 0.0, dz), UnitQuaternion::identity());
        let mut row = Row { case: name.into(), times_ms: vec![], rot_err_deg: vec![], detail: String::new() };
        let mut r = visibility_fitness(&cfg, &ex, &frame, p, &t).unwrap(); // warm-up
        for _ in 0..reps {
            let c = Instant::now();
            r = visibility_fitness(&cfg, &ex, &frame, p, &t).unwrap();
            row.times_ms.push(c.elapsed().as_secs_f64() * 1e3);
        }
        row.detail = format!(
            "|P| {}, w {}: visible {} matched {} fitness {:.3}",
            r.model_points, cfg.window_px, r.visible, r.matched, r.fitness
        );
        rows.push(row);
    }
    rows
}

fn main() {
    let data = arg("--data").expect("--data DIR (the bench data of shared/bench/peer/make_back_clouds.py)");
    let reps: usize = arg("--reps").and_then(|s| s.parse().ok()).unwrap_or(5);
    let dir = Path::new(&data);
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("ground_truth.json")).unwrap()).unwrap();
    let raw = strokerd::input::read_ply_points(dir.join("P.ply")).unwrap();
    let (mut b, mut m) =
        ModelBuilder::new(&ModelConfig { max_input_points: raw.len(), ..Default::default() }).unwrap();
    b.voxelize(&raw, &mut m).unwrap();
    b.estimate_normals(&mut m).unwrap();
    let p = m.points.points().to_vec();
    // The benchmark setting of the issue: 5 mm, τ 0.025 m, iteration cap 30; the point cap is
    // the tracker's default.
    let mut tcfg = TrackerConfig::default();
    if let Some(n) = arg("--max-points").and_then(|s| s.parse().ok()) {
        tcfg.max_points = n;
    }
    if let Some(n) = arg("--max-iterations").and_then(|s| s.parse().ok()) {
        tcfg.icp.max_iterations = n;
    }
    let cfg = IcpConfig { max_iterations: 30, ..tcfg.icp };
    let t0 = Instant::now();
    let mut icp = Tracker::new(&TrackerConfig { icp: cfg, ..tcfg }, None, &p, &m.normals).unwrap();
    let build_ms = t0.elapsed().as_secs_f64() * 1e3;
    println!(
        "ICP benchmark: P {} points (5 mm), τ {} m, cap {} iterations, {} points; index built in {build_ms:.0} ms: {:?}",
        p.len(),
        cfg.index.max_distance_m,
        cfg.max_iterations,
        tcfg.max_points,
        icp.icp().index().report()
    );
    let mut rows = Vec::new();
    let frames = meta["frames"].as_array().unwrap();
    let motion = &meta["motion"];
    let fps = motion["fps"].as_f64().unwrap();
    let pivot = {
        let v: Vec<f64> = motion["pivot"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        Vector3::new(v[0], v[1], v[2])
    };
    let rates: Vec<f64> =
        motion["fast_deg_s"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let mut fast_estimates: Vec<Isometry3<Real>> = Vec::new();
    for seq in ["slow", "fast", "fast_t10", "occluded", "occluded_hole"] {
        let mut row = Row { case: seq.into(), times_ms: vec![], rot_err_deg: vec![], detail: String::new() };
        let seq_frames: Vec<&serde_json::Value> = frames.iter().filter(|f| f["sequence"] == seq).collect();
        // Starts as bench_open3d.py's tracker mode: slow/fast from identity (the back is at P);
        // fast_t10 on track at t0 − 1/fps; the occluded frames from the estimate of the frame
        // before them in the fast sequence.
        let mut init = match seq {
            "fast_t10" => {
                let tp = seq_frames[0]["t_s"].as_f64().unwrap() - 1.0 / fps;
                waist_motion(rates[0] * tp, rates[1] * tp, &pivot)
            }
            "occluded" | "occluded_hole" => {
                let k = seq_frames[0]["index"].as_u64().unwrap() as usize;
                fast_estimates.get(k.wrapping_sub(2)).copied().unwrap_or(Isometry3::identity())
            }
            _ => Isometry3::identity(),
        };
        let mut iters = Vec::new();
        for f in seq_frames {
            let pts = strokerd::input::read_ply_points(dir.join(f["file"].as_str().unwrap())).unwrap();
            let r = time_frame(&mut icp, &pts, &init, reps, &mut row.times_ms);
            let err = (gt_transform(f).inverse() * r.transform).rotation.angle().to_degrees();
            row.rot_err_deg.push(err);
            iters.push(r.iterations);
            if seq == "fast" {
                fast_estimates.push(r.transform);
            }
            if !seq.starts_with("occluded") {
                init = r.transform;
            }
        }
        row.detail =
            format!("iterations median {}", median(&iters.iter().map(|&i| i as f64).collect::<Vec<_>>()));
        rows.push(row);
    }
    // Adversarial frames at the DEFAULT caps, convergence disabled so every frame runs the cap.
    let d = tcfg.icp;
    let worst_cfg = IcpConfig {
        relative_fitness: 0.0,
        relative_rmse: 0.0,
        delta_rotation_rad: 0.0,
        delta_translation_m: 0.0,
        ..d
    };
    let mut worst = Tracker::new(&TrackerConfig { icp: worst_cfg, ..tcfg }, None, &p, &m.normals).unwrap();
    // Enough raw points that the voxel stage leaves more than the cap (it is then thinned to it).
    let n = 4 * tcfg.max_points.max(p.len());
    let mut s = 0x2545_F491_4F6C_DD1Du64;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as Real / (1u64 << 53) as Real
    };
    let jitter = |k: usize, r: &mut dyn FnMut() -> Real| {
        let a = p[k % p.len()];
        Point::new(a.x + 0.002 * (r() - 0.5), a.y + 0.002 * (r() - 0.5), a.z + 0.002 * (r() - 0.5))
    };
    let on_surface: Vec<Point> = (0..n).map(|k| jitter(k * 7919, &mut rnd)).collect();
    let plane: Vec<Point> = (0..n).map(|_| Point::new(0.4 * rnd() - 0.2, 0.5 * rnd() - 0.25, 1.0)).collect();
    let far: Vec<Point> = on_surface.iter().map(|x| Point::new(x.x, x.y, x.z + 0.5)).collect();
    let near_miss: Vec<Point> = on_surface.iter().map(|x| Point::new(x.x, x.y, x.z - 0.024)).collect();
    let nans = vec![Point::new(Real::NAN, 0.0, 1.0); n];
    let tilt = Isometry3::from_parts(
        Translation3::new(0.004, -0.003, 0.002),
        UnitQuaternion::from_scaled_axis(Vector3::new(0.01, -0.01, 0.005)),
    );
    for (name, cloud) in [
        ("adversarial_max_points_max_iterations", &on_surface),
        ("adversarial_flat_plane", &plane),
        ("adversarial_threshold_edge", &near_miss),
        ("adversarial_all_far", &far),
        ("adversarial_nan", &nans),
    ] {
        let mut row = Row { case: name.into(), times_ms: vec![], rot_err_deg: vec![], detail: String::new() };
        let r = time_frame(&mut worst, cloud, &tilt, reps.max(10), &mut row.times_ms);
        row.detail = format!("iterations {} inliers {} fitness {:.3}", r.iterations, r.inliers, r.fitness);
        rows.push(row);
    }
    rows.extend(visibility_rows(&p, reps.max(10)));
    println!(
        "{:<40} {:>10} {:>10} {:>14} {:>14}  detail",
        "case", "median ms", "worst ms", "rot err mean°", "rot err max°"
    );
    for r in &rows {
        let mean = if r.rot_err_deg.is_empty() {
            Real::NAN
        } else {
            r.rot_err_deg.iter().sum::<f64>() / r.rot_err_deg.len() as f64
        };
        println!(
            "{:<40} {:>10.3} {:>10.3} {:>14.4} {:>14.4}  {}",
            r.case,
            median(&r.times_ms),
            max(&r.times_ms),
            mean,
            max(&r.rot_err_deg),
            r.detail
        );
    }
    let bound = (d.max_iterations + 1) * tcfg.max_points * (1 + d.index.max_candidates);
    println!(
        "default caps: max_iterations {}, max_points {}, index_max_candidates {}; bound (it+1)·points·(1+cand) = {bound}",
        d.max_iterations, tcfg.max_points, d.index.max_candidates
    );
    if let Some(path) = arg("--json") {
        let items: Vec<String> = rows
            .iter()
            .map(|r| {
                let mean = if r.rot_err_deg.is_empty() { Real::NAN } else { r.rot_err_deg.iter().sum::<f64>() / r.rot_err_deg.len() as f64 };
                let num = |x: f64| if x.is_finite() { format!("{x:.6}") } else { "null".into() };
                format!(
                    "{{\"case\": \"{}\", \"median_ms\": {}, \"max_ms\": {}, \"n\": {}, \"rot_err_mean_deg\": {}, \"rot_err_max_deg\": {}}}",
                    r.case, num(median(&r.times_ms)), num(max(&r.times_ms)), r.times_ms.len(), num(mean), num(max(&r.rot_err_deg))
                )
            })
            .collect();
        std::fs::write(&path, format!("[\n{}\n]\n", items.join(",\n"))).unwrap();
        println!("wrote {path}");
    }
}
