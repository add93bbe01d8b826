//! PLY out: clouds, meshes over P and stroke paths, binary little-endian float32.
//!
//! Every writer checks its data first (lengths, indices, finiteness), writes a temporary file in
//! the target's directory and renames it over the target, so a failed or interrupted write never
//! leaves a half-written file under the final name. Meshes and paths keep P's full vertex list so
//! their indices stay P's indices (the numbering the mesh, the graph and the path share).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use rt_core::{Point, Vector};

use super::error::InputError;

/// Writes a cloud, with normals when given, for inspection in MeshLab/CloudCompare/Open3D.
pub fn write_ply_cloud(
    path: impl AsRef<Path>,
    points: &[Point],
    normals: Option<&[Vector]>,
) -> Result<(), InputError> {
    let path = path.as_ref();
    check_vertices(path, points, normals)?;
    write_atomically(path, |w| {
        write_header(w, points.len(), normals.is_some(), &[])?;
        write_vertices(w, points, normals)
    })
}

/// Writes a triangle mesh whose triangles index `points` (all of P is kept, used or not).
pub fn write_ply_mesh(
    path: impl AsRef<Path>,
    points: &[Point],
    normals: Option<&[Vector]>,
    triangles: &[[u32; 3]],
) -> Result<(), InputError> {
    let path = path.as_ref();
    check_vertices(path, points, normals)?;
    check_indices(path, points.len(), triangles.iter().flatten(), "triangle")?;
    let face = format!("element face {}\nproperty list uchar int vertex_indices\n", triangles.len());
    write_atomically(path, |w| {
        write_header(w, points.len(), normals.is_some(), &[&face])?;
        write_vertices(w, points, normals)?;
        for t in triangles {
            w.write_all(&[3u8])?;
            for &i in t {
                w.write_all(&(i as i32).to_le_bytes())?;
            }
        }
        Ok(())
    })
}

/// Writes a sampled path as its samples plus an `edge` element linking consecutive samples,
/// which the common viewers draw as a polyline.
pub fn write_ply_path(
    path: impl AsRef<Path>,
    points: &[Point],
    normals: Option<&[Vector]>,
) -> Result<(), InputError> {
    let path = path.as_ref();
    check_vertices(path, points, normals)?;
    let edges = points.len().saturating_sub(1);
    if points.len() > i32::MAX as usize {
        return Err(bad(path, format!("{} samples exceed the int index range", points.len())));
    }
    let edge = format!("element edge {edges}\nproperty int vertex1\nproperty int vertex2\n");
    write_atomically(path, |w| {
        write_header(w, points.len(), normals.is_some(), &[&edge])?;
        write_vertices(w, points, normals)?;
        for i in 0..edges as i32 {
            w.write_all(&i.to_le_bytes())?;
            w.write_all(&(i + 1).to_le_bytes())?;
        }
        Ok(())
    })
}

fn bad(path: &Path, what: String) -> InputError {
    InputError::BadWriteData { path: path.into(), what }
}

fn check_vertices(path: &Path, points: &[Point], normals: Option<&[Vector]>) -> Result<(), InputError> {
    if let Some(n) = normals
        && n.len() != points.len()
    {
        return Err(bad(path, format!("{} normals for {} points", n.len(), points.len())));
    }
    if let Some(i) = points.iter().position(|p| !rt_core::cloud::is_finite(p)) {
        return Err(bad(path, format!("point {i} is not finite")));
    }
    if let Some(i) =
        normals.and_then(|n| n.iter().position(|v| !(v.x.is_finite() && v.y.is_finite() && v.z.is_finite())))
    {
        return Err(bad(path, format!("normal {i} is not finite")));
    }
    Ok(())
}

fn check_indices<'a>(
    path: &Path,
    vertices: usize,
    indices: impl Iterator<Item = &'a u32>,
    what: &str,
) -> Result<(), InputError> {
    if vertices > i32::MAX as usize {
        return Err(bad(path, format!("{vertices} vertices exceed the int index range")));
    }
    for (k, &i) in indices.enumerate() {
        if i as usize >= vertices {
            return Err(bad(path, format!("{what} {} uses vertex {i} but there are {vertices}", k / 3)));
        }
    }
    Ok(())
}

fn write_header(w: &mut impl Write, vertices: usize, normals: bool, extra: &[&str]) -> std::io::Result<()> {
    write!(
        w,
        "ply\nformat binary_little_endian 1.0\ncomment written by strokerd\nelement vertex {vertices}\n"
    )?;
    w.write_all(b"property float x\nproperty float y\nproperty float z\n")?;
    if normals {
        w.write_all(b"property float nx\nproperty float ny\nproperty float nz\n")?;
    }
    for e in extra {
        w.write_all(e.as_bytes())?;
    }
    w.write_all(b"end_header\n")
}

fn write_vertices(w: &mut impl Write, points: &[Point], normals: Option<&[Vector]>) -> std::io::Result<()> {
    for (i, p) in points.iter().enumerate() {
        for v in [p.x, p.y, p.z] {
            w.write_all(&(v as f32).to_le_bytes())?;
        }
        if let Some(n) = normals {
            for v in [n[i].x, n[i].y, n[i].z] {
                w.write_all(&(v as f32).to_le_bytes())?;
            }
        }
    }
    Ok(())
}

/// Runs `body` into a temporary sibling of `path`, syncs it and renames it to `path`; on any
/// failure the temporary file is removed and the target is left as it was.
fn write_atomically(
    path: &Path,
    body: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> Result<(), InputError> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().ok_or_else(|| bad(path, "the path has no file name".into()))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".tmp.{}.{}", std::process::id(), COUNTER.fetch_add(1, Ordering::Relaxed)));
    let tmp: PathBuf = path.with_file_name(tmp_name);
    let io = |op, source| InputError::Io { path: path.into(), op, source };
    let file = File::create(&tmp).map_err(|e| io("create a temporary file beside", e))?;
    let mut w = BufWriter::with_capacity(1 << 16, file);
    let result = body(&mut w)
        .and_then(|_| w.flush())
        .map_err(|e| io("write", e))
        .and_then(|_| w.get_ref().sync_all().map_err(|e| io("sync", e)))
        .and_then(|_| std::fs::rename(&tmp, path).map_err(|e| io("rename the temporary file to", e)));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::ply_read::read_ply_cloud;

    fn tmp_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("strokerd-plyw-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn sample() -> (Vec<Point>, Vec<Vector>) {
        let pts: Vec<Point> =
            (0..50).map(|i| Point::new(i as f64 * 0.01, -0.2 + i as f64 * 1e-3, 1.0)).collect();
        let ns: Vec<Vector> =
            (0..50).map(|i| Vector::new(0.0, (i as f64 * 0.1).sin(), -1.0).normalize()).collect();
        (pts, ns)
    }

    fn close(a: &[Point], b: &[Point]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(p, q)| (p - q).norm() < 1e-6)
    }

    #[test]
    fn cloud_round_trip_with_and_without_normals() {
        let d = tmp_dir("cloud");
        let (pts, ns) = sample();
        let f = d.join("c.ply");
        write_ply_cloud(&f, &pts, Some(&ns)).unwrap();
        let c = read_ply_cloud(&f).unwrap();
        assert!(close(&c.points, &pts));
        let rn = c.normals.unwrap();
        assert!(rn.iter().zip(&ns).all(|(a, b)| (a - b).norm() < 1e-6));
        write_ply_cloud(&f, &pts, None).unwrap();
        assert_eq!(read_ply_cloud(&f).unwrap().normals, None);
        let left: Vec<_> = std::fs::read_dir(&d).unwrap().collect();
        assert_eq!(left.len(), 1, "temporary files left behind");
        std::fs::remove_dir_all(d).unwrap();
    }

    #[test]
    fn mesh_keeps_all_vertices_and_writes_faces() {
        let d = tmp_dir("mesh");
        let (pts, _) = sample();
        let tris = [[0u32, 1, 2], [2, 1, 49]];
        let f = d.join("m.ply");
        write_ply_mesh(&f, &pts, None, &tris).unwrap();
        assert!(close(&read_ply_cloud(&f).unwrap().points, &pts));
        let bytes = std::fs::read(&f).unwrap();
        let tail = &bytes[bytes.len() - 2 * 13..];
        assert_eq!(tail[0], 3);
        assert_eq!(i32::from_le_bytes(tail[22..26].try_into().unwrap()), 49);
        let e = write_ply_mesh(d.join("bad.ply"), &pts, None, &[[0, 1, 50]]).unwrap_err();
        assert!(e.to_string().contains("triangle 0 uses vertex 50"), "{e}");
        assert!(!d.join("bad.ply").exists());
        std::fs::remove_dir_all(d).unwrap();
    }

    #[test]
    fn path_has_consecutive_edges() {
        let d = tmp_dir("path");
        let (pts, ns) = sample();
        let f = d.join("p.ply");
        write_ply_path(&f, &pts, Some(&ns)).unwrap();
        assert!(close(&read_ply_cloud(&f).unwrap().points, &pts));
        let bytes = std::fs::read(&f).unwrap();
        let text = String::from_utf8_lossy(&bytes[..300]);
        assert!(text.contains("element edge 49\nproperty int vertex1\nproperty int vertex2\n"));
        let last = &bytes[bytes.len() - 8..];
        assert_eq!(last, [48i32.to_le_bytes(), 49i32.to_le_bytes()].concat());
        std::fs::remove_dir_all(d).unwrap();
    }

    #[test]
    fn rejects_inconsistent_data_and_keeps_the_old_file() {
        let d = tmp_dir("bad");
        let (mut pts, ns) = sample();
        let f = d.join("keep.ply");
        write_ply_cloud(&f, &pts, None).unwrap();
        let before = std::fs::read(&f).unwrap();
        assert!(matches!(write_ply_cloud(&f, &pts[..3], Some(&ns)), Err(InputError::BadWriteData { .. })));
        pts[7].y = f64::NAN;
        let e = write_ply_cloud(&f, &pts, None).unwrap_err();
        assert!(e.to_string().contains("point 7 is not finite"), "{e}");
        assert_eq!(std::fs::read(&f).unwrap(), before);
        let e = write_ply_cloud(d.join("no/such/dir/x.ply"), &pts[..3], None).unwrap_err();
        assert_eq!(e.code(), 300);
        std::fs::remove_dir_all(d).unwrap();
    }
}
