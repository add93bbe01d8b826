//! Proof of the two-phase rule for the whole model pipeline: after `new()` and one warm-up run,
//! running every stage again (extraction, voxel, normals, Ball-Pivoting, graph, Dijkstra, path,
//! contact poses) performs zero heap allocations, counted on this thread by tests/alloc_counter.

use rt_core::camera::{Distortion, Intrinsics};
use rt_core::cloud::PointCloud;
use rt_core::extract::{DepthFrame, ExtractConfig, Extractor};
use rt_core::model::{ModelBuilder, ModelConfig};
#[global_allocator]
static GLOBAL: alloc_counter::Counting = alloc_counter::Counting;

/// A depth image of a curved patch (a cylinder facing the camera) at about 1 m.
fn frame(intr: &Intrinsics) -> Vec<u16> {
    let (w, h) = (intr.width as usize, intr.height as usize);
    let mut d = vec![0u16; w * h];
    for v in 60..h - 60 {
        for u in 120..w - 120 {
            let x = (u as f32 - intr.ppx) / intr.fx;
            let bulge = 0.25 * x * x; // deeper toward the sides
            d[v * w + u] = ((1.0 + bulge) * 1000.0) as u16;
        }
    }
    d
}

#[test]
fn second_run_of_every_stage_allocates_nothing() {
    let intr = Intrinsics {
        width: 320,
        height: 240,
        ppx: 159.5,
        ppy: 119.5,
        fx: 200.0,
        fy: 200.0,
        model: Distortion::BrownConrady,
        coeffs: [0.0; 5],
    };
    let depth = frame(&intr);
    let cfg = ModelConfig { max_input_points: depth.len(), max_model_points: 20_000, ..Default::default() };
    let mut ex = Extractor::new(&intr, &ExtractConfig::default()).unwrap();
    let mut raw = PointCloud::with_capacity(depth.len());
    let (mut b, mut m) = ModelBuilder::new(&cfg).unwrap();
    let mut run = |count: bool| {
        let before = alloc_counter::this_thread();
        ex.step(&DepthFrame { depth: &depth, labels: None }, &mut raw).unwrap();
        b.voxelize(raw.points(), &mut m).unwrap();
        b.estimate_normals(&mut m).unwrap();
        let mesh = b.mesh(&mut m).unwrap();
        let stroke = b.stroke(&mut m).unwrap();
        let n = alloc_counter::this_thread() - before;
        if count {
            println!(
                "{} points, {} triangles, path {:.3} m: {n} allocations",
                m.points.len(),
                mesh.triangles,
                stroke.path.length
            );
        }
        (n, mesh.triangles)
    };
    let (_, t0) = run(false);
    let (n, t1) = run(true);
    assert!(t0 > 1000, "the scene must produce a real mesh, got {t0} triangles");
    assert_eq!(t0, t1, "the second run must reproduce the first");
    assert_eq!(n, 0, "heap allocations during the second run");
}
