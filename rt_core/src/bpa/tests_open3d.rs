//! Comparison with Open3D's Ball-Pivoting on clouds Open3D itself produced.

use super::*;
use crate::mesh::Triangle;

/// Compares with Open3D on a cloud dumped by Open3D itself (points + normals as little-endian
/// f64 `x y z nx ny nz` rows): `BPA_O3D_CLOUD=/path/cloud_5mm.bin BPA_VOXEL=0.005 cargo test
/// --release -p rt_core bpa::tests_open3d::open3d -- --ignored --nocapture`.
#[test]
#[ignore = "needs a cloud file dumped by Open3D"]
fn open3d_cloud_comparison() {
    let path = std::env::var("BPA_O3D_CLOUD").expect("BPA_O3D_CLOUD");
    let voxel: Real = std::env::var("BPA_VOXEL").expect("BPA_VOXEL").parse().unwrap();
    let bytes = std::fs::read(path).unwrap();
    let vals: Vec<Real> = bytes.chunks_exact(8).map(|c| Real::from_le_bytes(c.try_into().unwrap())).collect();
    let pts: Vec<Point> = vals.chunks_exact(6).map(|r| Point::new(r[0], r[1], r[2])).collect();
    let nrm: Vec<Vector> = vals.chunks_exact(6).map(|r| Vector::new(r[3], r[4], r[5])).collect();
    let valid = vec![true; pts.len()];
    let mut bp = BallPivoting::new(&BpaConfig::for_voxel(voxel), pts.len()).unwrap();
    let mut out = TriMesh::with_capacity(3 * pts.len());
    let mut ms = Vec::new();
    let mut rep = None;
    let reps: usize = std::env::var("BPA_REPS").ok().and_then(|r| r.parse().ok()).unwrap_or(30);
    for _ in 0..reps {
        let t0 = std::time::Instant::now();
        rep = Some(bp.step(&pts, &nrm, &valid, &mut out).unwrap());
        ms.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    ms.sort_by(f64::total_cmp);
    let (area, n) = (out.area(&pts), out.len());
    println!(
        "points {} triangles {n} area {area:.6} min {:.2} ms median {:.2} ms",
        pts.len(),
        ms[0],
        ms[ms.len() / 2]
    );
    println!("{rep:?}");
    if let Ok(o) = std::env::var("BPA_OUT") {
        let raw: Vec<u8> = out.triangles().iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
        std::fs::write(o, raw).unwrap();
    }
}

/// The acceptance figure, on the fixture made by Open3D 0.20 itself (`tests/fixtures/open3d`:
/// voxel-downsampled synthetic back, KNN-30 normals oriented to −z, its Ball-Pivoting mesh with
/// radii v, 2v, 4v): the same triangles as Open3D's, every one (docs/testing.md's "the same
/// triangles"), so the same count and area. The fixture is committed: without it the test fails.
#[test]
fn matches_open3d_on_the_bench_back() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/open3d");
    for (mm, voxel) in [(5, 0.005), (10, 0.01)] {
        let read = |name: String| std::fs::read(dir.join(name)).ok();
        let (Some(p), Some(n), Some(t)) = (
            read(format!("voxel_{mm}mm.f64")),
            read(format!("normals_knn30_{mm}mm.f32")),
            read(format!("bpa_{mm}mm.u32")),
        ) else {
            panic!("fixture {} incomplete (it is committed: scripts/open3d_fixtures.sh)", dir.display());
        };
        let f64s: Vec<Real> = p.chunks_exact(8).map(|c| Real::from_le_bytes(c.try_into().unwrap())).collect();
        let f32s: Vec<f32> = n.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect();
        let theirs: Vec<Triangle> = t
            .chunks_exact(12)
            .map(|c| [0, 4, 8].map(|k| u32::from_le_bytes(c[k..k + 4].try_into().unwrap())))
            .collect();
        let pts: Vec<Point> = f64s.chunks_exact(3).map(|r| Point::new(r[0], r[1], r[2])).collect();
        let nrm: Vec<Vector> =
            f32s.chunks_exact(3).map(|r| Vector::new(r[0] as Real, r[1] as Real, r[2] as Real)).collect();
        assert_eq!(pts.len(), nrm.len());
        let mut bp = BallPivoting::new(&BpaConfig::for_voxel(voxel), pts.len()).unwrap();
        let mut out = TriMesh::with_capacity(3 * pts.len());
        let rep = bp.step(&pts, &nrm, &vec![true; pts.len()], &mut out).unwrap();
        assert!(!rep.truncated, "{rep:?}");
        let mut ours_mesh = TriMesh::with_capacity(theirs.len());
        theirs.iter().for_each(|&t| ours_mesh.push(t).unwrap());
        let (a_ours, a_theirs) = (out.area(&pts), ours_mesh.area(&pts));
        let dt = (out.len() as Real - theirs.len() as Real).abs() / theirs.len() as Real;
        let da = (a_ours - a_theirs).abs() / a_theirs;
        let canon = |t: &Triangle| {
            let k = (0..3).min_by_key(|&k| t[k]).unwrap();
            [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
        };
        let mut a: Vec<Triangle> = out.triangles().iter().map(canon).collect();
        a.sort_unstable();
        let same = a == theirs;
        eprintln!(
            "{mm} mm: ours {} triangles {a_ours:.6} m², Open3D {} triangles {a_theirs:.6} m², identical: {same}",
            out.len(),
            theirs.len()
        );
        assert!(same, "{mm} mm: not Open3D's triangles (count off by {dt:.4}, area by {da:.2e})");
        // (The areas then agree to summation order: 1e-15 m² here.)
        assert!(
            out.len() == theirs.len() && da < 1e-12,
            "{mm} mm: {} vs {}, area {da:e}",
            out.len(),
            theirs.len()
        );
    }
}
