//! Benchmark of the model pipeline, stage by stage, on the bench back (or the built-in
//! synthetic back when no data is given), at 5 mm and 10 mm voxels.
//!
//! `cargo bench -p strokerd --bench model_pipeline -- [--data DIR] [--json FILE] [--reps N]`
//! prints median and worst per stage and writes them as JSON; `scripts/bench_model.sh` runs
//! Open3D's timings (shared/bench/peer/bench_open3d.py) in the same invocation and prints the
//! ratios. Each stage gets one untimed warm-up run, then `reps` timed runs on the same instance.

use rt_core::bpa::BpaConfig;
use rt_core::cloud::PointCloud;
use rt_core::model::{ModelBuilder, ModelConfig};
use rt_core::voxel::VoxelConfig;
use std::time::{Duration, Instant};

struct Stats {
    stage: &'static str,
    voxel_mm: u32,
    times: Vec<Duration>,
    detail: String,
}

impl Stats {
    fn median_ms(&self) -> f64 {
        let mut t: Vec<f64> = self.times.iter().map(|d| d.as_secs_f64() * 1e3).collect();
        t.sort_by(f64::total_cmp);
        let n = t.len();
        if n % 2 == 1 { t[n / 2] } else { 0.5 * (t[n / 2 - 1] + t[n / 2]) }
    }
    fn max_ms(&self) -> f64 {
        self.times.iter().map(|d| d.as_secs_f64() * 1e3).fold(0.0, f64::max)
    }
}

fn arg(name: &str) -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1).cloned())
}

fn main() {
    let reps: usize = arg("--reps").and_then(|s| s.parse().ok()).unwrap_or(20);
    let (raw, source) = match arg("--data") {
        Some(dir) => {
            let p = std::path::Path::new(&dir).join("P.ply");
            (strokerd::input::read_ply_points(&p).unwrap_or_else(|e| panic!("{e}")), p.display().to_string())
        }
        None => {
            let f = strokerd::synth::SynthBack::new(&Default::default()).render();
            let cfg = rt_core::extract::ExtractConfig { depth_scale: f.depth_scale, ..Default::default() };
            let mut ex = rt_core::extract::Extractor::new(&f.intrinsics, &cfg).unwrap();
            let mut c = PointCloud::with_capacity(f.depth.len());
            ex.step(&rt_core::extract::DepthFrame { depth: &f.depth, labels: Some(&f.labels) }, &mut c)
                .unwrap();
            (c.points().to_vec(), "built-in synthetic back".into())
        }
    };
    println!("model pipeline benchmark: {} ({} points), {reps} reps per stage, 1 thread", source, raw.len());
    let mut all = Vec::new();
    for mm in [5u32, 10] {
        let v = mm as f64 * 1e-3;
        let cfg = ModelConfig {
            max_input_points: raw.len(),
            voxel: VoxelConfig { voxel_size: v },
            bpa: BpaConfig::for_voxel(v),
            ..Default::default()
        };
        let (mut b, mut m) = ModelBuilder::new(&cfg).unwrap();
        let mut st = [
            Stats { stage: "voxel_down_sample", voxel_mm: mm, times: vec![], detail: String::new() },
            Stats { stage: "estimate_normals", voxel_mm: mm, times: vec![], detail: String::new() },
            Stats { stage: "ball_pivoting", voxel_mm: mm, times: vec![], detail: String::new() },
            Stats { stage: "stroke_path", voxel_mm: mm, times: vec![], detail: String::new() },
            Stats { stage: "model_total", voxel_mm: mm, times: vec![], detail: String::new() },
        ];
        for rep in 0..=reps {
            let t0 = Instant::now();
            let vr = b.voxelize(&raw, &mut m).unwrap();
            let t1 = Instant::now();
            let nr = b.estimate_normals(&mut m).unwrap();
            let t2 = Instant::now();
            let br = b.mesh(&mut m).unwrap();
            let t3 = Instant::now();
            let sr = b.stroke(&mut m).unwrap();
            let t4 = Instant::now();
            if rep == 0 {
                st[0].detail = format!("points_in={} points_out={}", vr.points_in, vr.points_out);
                st[1].detail = format!("ok={} flagged={}", nr.ok, nr.points - nr.ok);
                st[2].detail = format!("triangles={} vertices={}", br.triangles, br.vertices_used);
                st[3].detail = format!("length_m={:.4} samples={}", sr.path.length, sr.path.samples);
                continue; // warm-up
            }
            for (s, d) in st.iter_mut().zip([t1 - t0, t2 - t1, t3 - t2, t4 - t3, t4 - t0]) {
                s.times.push(d);
            }
        }
        all.extend(st);
    }
    println!("{:<20} {:>6} {:>10} {:>10}  detail", "stage", "voxel", "median ms", "worst ms");
    for s in &all {
        println!(
            "{:<20} {:>4}mm {:>10.3} {:>10.3}  {}",
            s.stage,
            s.voxel_mm,
            s.median_ms(),
            s.max_ms(),
            s.detail
        );
    }
    if let Some(path) = arg("--json") {
        let rows: Vec<String> = all
            .iter()
            .map(|s| {
                format!(
                    "{{\"stage\": \"{}\", \"voxel_mm\": {}, \"median_ms\": {:.6}, \"max_ms\": {:.6}, \"n\": {}}}",
                    s.stage,
                    s.voxel_mm,
                    s.median_ms(),
                    s.max_ms(),
                    s.times.len()
                )
            })
            .collect();
        std::fs::write(&path, format!("[\n{}\n]\n", rows.join(",\n")))
            .unwrap_or_else(|e| panic!("{path}: {e}"));
        println!("wrote {path}");
    }
}
