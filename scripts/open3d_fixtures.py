#!/usr/bin/env python3
"""Open3D reference fixtures for the model pipeline (developer-run; outputs committed).

Usage:  open3d_fixtures.py --data <bench data dir> --out tests/fixtures/open3d

Runs Open3D on P.ply of the bench data (shared/bench/peer/make_back_clouds.py)
for voxel sizes 5 mm and 10 mm and writes, per voxel size V in {5, 10}:

  voxel_Vmm.f64            voxel_down_sample(v) centroids, float64 LE, N x 3
  normals_knn30_Vmm.f32    estimate_normals(KNN 30) on that cloud, then
                           orient_normals_to_align_with_direction([0, 0, -1]);
                           float32 LE, N x 3
  normals_hybrid_Vmm.f32   the same with KDTreeSearchParamHybrid(0.02, 30)
  bpa_Vmm.u32              create_from_point_cloud_ball_pivoting(cloud with the
                           KNN-30 normals, radii [v, 2v, 4v]); triangles as
                           uint32 LE, M x 3, indices into the SORTED order

Row order of every per-point file: sorted lexicographically by the voxel index
(ix, iy, iz) of the centroid, ix = floor((x - (min_x - v/2)) / v) with min_x
the min bound of the ORIGINAL P cloud (Open3D's voxel grid rule; its own
output order is hash-map order).  BPA triangles keep Open3D's winding but are
rotated so that the smallest (remapped) index comes first, then sorted
lexicographically.

summary.json holds the counts, BPA triangle count / surface area / referenced
vertices / non-manifold edges, the Open3D version, the voxel sizes and the
sha256 of the P.ply used.
"""
import argparse
import hashlib
import importlib.metadata as md
import json
import os
import sys

import numpy as np
import open3d as o3d

VOXELS_M = [0.005, 0.01]
ORIENT = [0.0, 0.0, -1.0]
KNN = 30
HYBRID_RADIUS, HYBRID_NN = 0.02, 30


def read_ply(path):
    """Binary little-endian (or ASCII) PLY with float32 x y z only."""
    with open(path, "rb") as f:
        nv, fmt, props = 0, None, []
        while True:
            line = f.readline().decode("ascii").strip()
            if line.startswith("format"):
                fmt = line.split()[1]
            elif line.startswith("element vertex"):
                nv = int(line.split()[2])
            elif line.startswith("property"):
                props.append(line.split()[1:])
            elif line == "end_header":
                break
        if props != [["float", "x"], ["float", "y"], ["float", "z"]]:
            raise SystemExit("%s: unexpected PLY properties %s" % (path, props))
        if fmt == "ascii":
            return np.loadtxt(f, dtype=np.float32, max_rows=nv).reshape(-1, 3)
        if fmt != "binary_little_endian":
            raise SystemExit("%s: unsupported PLY format %s" % (path, fmt))
        return np.frombuffer(f.read(nv * 12), dtype="<f4").reshape(nv, 3)


def sha256_file(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def version(pkg):
    try:
        return md.version(pkg)
    except md.PackageNotFoundError:
        return None


def edge_stats(tris):
    """Undirected edge -> number of adjacent triangles."""
    e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    e.sort(axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return dict(edges=int(len(counts)), boundary_edges=int((counts == 1).sum()),
                interior_edges=int((counts == 2).sum()),
                non_manifold_edges=int((counts > 2).sum()))


def canonical_triangles(tris):
    """Rotate each triangle (keeping its winding) so its smallest index is first,
    then sort the triangles lexicographically."""
    tris = np.asarray(tris, dtype=np.int64)
    k = np.argmin(tris, axis=1)
    rows = np.arange(len(tris))[:, None]
    rot = tris[rows, (k[:, None] + np.arange(3)[None, :]) % 3]
    order = np.lexsort((rot[:, 2], rot[:, 1], rot[:, 0]))
    return rot[order]


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="bench data dir (with P.ply)")
    ap.add_argument("--out", required=True, help="fixture dir (tests/fixtures/open3d)")
    args = ap.parse_args()
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    ply = os.path.join(args.data, "P.ply")
    P = read_ply(ply).astype(np.float64)
    os.makedirs(args.out, exist_ok=True)
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(P))
    min_bound = np.asarray(pcd.get_min_bound())
    max_bound = np.asarray(pcd.get_max_bound())
    summary = dict(
        generator="scripts/open3d_fixtures.py",
        open3d_version=o3d.__version__, open3d_cpu_version=version("open3d-cpu"),
        numpy_version=np.__version__,
        python_version="%d.%d.%d" % sys.version_info[:3],
        input=dict(file="P.ply", sha256=sha256_file(ply), points=int(len(P)),
                   min_bound=min_bound.tolist(), max_bound=max_bound.tolist()),
        voxel_sizes_m=VOXELS_M,
        orient_direction=ORIENT,
        order=("per-point rows sorted lexicographically by voxel index (ix, iy, iz), "
               "i = floor((p - (min_bound(P) - v/2)) / v), min_bound of the original P"),
        triangle_order=("BPA triangles remapped to the sorted point order, each rotated "
                        "(winding kept) to start at its smallest index, then sorted "
                        "lexicographically"),
        formats={"voxel_*.f64": "float64 LE, N x 3",
                 "normals_*.f32": "float32 LE, N x 3",
                 "bpa_*.u32": "uint32 LE, M x 3"},
        cases=[])

    for v in VOXELS_M:
        mm = int(round(v * 1e3))
        down = pcd.voxel_down_sample(v)
        pts = np.asarray(down.points).copy()
        vox = np.floor((pts - (min_bound - v / 2)) / v).astype(np.int64)
        order = np.lexsort((vox[:, 2], vox[:, 1], vox[:, 0]))
        sv = vox[order]
        if len(sv) > 1 and not np.any(np.diff(sv, axis=0), axis=1).all():
            raise SystemExit("voxel %g: two centroids share a voxel index" % v)
        rank = np.empty(len(order), dtype=np.int64)
        rank[order] = np.arange(len(order))

        def normals(param):
            c = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
            c.estimate_normals(param)
            c.orient_normals_to_align_with_direction(ORIENT)
            return c, np.asarray(c.normals).copy()

        knn_pcd, n_knn = normals(o3d.geometry.KDTreeSearchParamKNN(KNN))
        _, n_hyb = normals(o3d.geometry.KDTreeSearchParamHybrid(HYBRID_RADIUS, HYBRID_NN))

        radii = [v, 2 * v, 4 * v]
        mesh = o3d.geometry.TriangleMesh.create_from_point_cloud_ball_pivoting(
            knn_pcd, o3d.utility.DoubleVector(radii))
        mv = np.asarray(mesh.vertices)
        if mv.shape != pts.shape or not np.array_equal(mv, pts):
            raise SystemExit("voxel %g: BPA mesh vertices are not the input points" % v)
        tris = np.asarray(mesh.triangles)
        es = edge_stats(tris) if len(tris) else dict(edges=0, boundary_edges=0,
                                                     interior_edges=0, non_manifold_edges=0)
        o3d_nm = len(np.asarray(mesh.get_non_manifold_edges(allow_boundary_edges=True)))
        tri_sorted = canonical_triangles(rank[tris]) if len(tris) else np.zeros((0, 3))

        # Diagnostic: BPA on the same points and normals fed in the sorted order.
        s_pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts[order]))
        s_pcd.normals = o3d.utility.Vector3dVector(n_knn[order])
        s_mesh = o3d.geometry.TriangleMesh.create_from_point_cloud_ball_pivoting(
            s_pcd, o3d.utility.DoubleVector(radii))
        s_tris = canonical_triangles(np.asarray(s_mesh.triangles))

        files = dict(voxel="voxel_%dmm.f64" % mm,
                     normals_knn30="normals_knn30_%dmm.f32" % mm,
                     normals_hybrid="normals_hybrid_%dmm.f32" % mm,
                     bpa="bpa_%dmm.u32" % mm)
        pts[order].astype("<f8").tofile(os.path.join(args.out, files["voxel"]))
        n_knn[order].astype("<f4").tofile(os.path.join(args.out, files["normals_knn30"]))
        n_hyb[order].astype("<f4").tofile(os.path.join(args.out, files["normals_hybrid"]))
        tri_sorted.astype("<u4").tofile(os.path.join(args.out, files["bpa"]))

        summary["cases"].append(dict(
            voxel_m=v, voxel_mm=mm, files=files,
            voxel_down_sample=dict(points_in=int(len(P)), points_out=int(len(pts)),
                                   voxel_min_bound=(min_bound - v / 2).tolist(),
                                   voxel_index_min=sv.min(axis=0).tolist(),
                                   voxel_index_max=sv.max(axis=0).tolist()),
            estimate_normals=dict(
                knn30=dict(param="KDTreeSearchParamKNN(30)",
                           frac_z_negative=float(np.mean(n_knn[:, 2] < 0)),
                           min_abs_dot_orient=float(np.abs(n_knn[:, 2]).min())),
                hybrid=dict(param="KDTreeSearchParamHybrid(radius=0.02, max_nn=30)",
                            frac_z_negative=float(np.mean(n_hyb[:, 2] < 0)),
                            min_abs_dot_orient=float(np.abs(n_hyb[:, 2]).min()))),
            ball_pivoting=dict(
                radii_m=radii, normals="knn30 (oriented)",
                triangles=int(len(tris)),
                surface_area_m2=float(mesh.get_surface_area()),
                referenced_vertices=int(len(np.unique(tris))) if len(tris) else 0,
                non_manifold_edges=int(o3d_nm),
                edge_stats=es,
                sorted_input_diagnostic=dict(
                    note="the same points and normals fed to BPA in the sorted "
                         "order (does Open3D's BPA depend on the input order?)",
                    triangles=int(len(s_tris)),
                    surface_area_m2=float(s_mesh.get_surface_area()),
                    identical_triangle_set=bool(
                        s_tris.shape == tri_sorted.shape
                        and np.array_equal(s_tris, tri_sorted)),
                    non_manifold_edges=int(len(np.asarray(
                        s_mesh.get_non_manifold_edges(allow_boundary_edges=True))))))))

    with open(os.path.join(args.out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)
        f.write("\n")
    print("open3d fixtures (%s) -> %s: %s" % (o3d.__version__, args.out, "; ".join(
        "%d mm: %d pts, %d tris, area %.5f m2" % (
            c["voxel_mm"], c["voxel_down_sample"]["points_out"],
            c["ball_pivoting"]["triangles"], c["ball_pivoting"]["surface_area_m2"])
        for c in summary["cases"])))


if __name__ == "__main__":
    main()
