#!/usr/bin/env python3
"""Open3D reference fixture for the tracker's ICP (developer-run; output committed).

Usage:  open3d_icp_fixture.py --data <bench data dir> --out tests/fixtures/open3d

Writes icp.json: Open3D 0.20 point-to-point ICP on the bench back
(shared/bench/peer/make_back_clouds.py), for tests/icp_vs_open3d.rs.

Clouds: P_down = voxel_down_sample(P.ply, 0.005), Q_down = voxel_down_sample(Q_k.ply,
0.005) (Open3D; rt_core::voxel reproduces these centroids, so the Rust test
downsamples the same PLYs itself and the fixture holds no points).

Convention: every transform stored is 4 x 4, row-major, in OUR direction, T maps P
into Q (q = T p), like ground_truth.json's T_gt (copied as is).  Results are rounded
to 12 significant digits (Open3D's parallel sums differ in the last bits between
runs); a chain's next init is the rounded T, for Open3D too.

Which Open3D call is the reference, and why.  rt_core::icp associates each q of Q
with its nearest p of P within tau (querying a fixed index over P at T^-1 q) and
minimises sum |q - T p|^2.  Since |q - T p| = |T^-1 q - p|, that is exactly

    T_o3d = registration_icp(source=Q_down, target=P_down, tau, init=T_init^-1,
                             TransformationEstimationPointToPoint(),
                             ICPConvergenceCriteria(relative_fitness=1e-6,
                                                    relative_rmse=1e-6,
                                                    max_iteration=30))
    T     = T_o3d^-1

(Open3D pairs each SOURCE point with its nearest TARGET point), and Open3D's
fitness, N_K / N_source, is then the paper's Eq. (2) N_K / N_Q; its inlier_rmse
is ours.  tau = 0.025 m, 30 iterations: bench_open3d.py's tracker settings and
our IcpConfig defaults.

For information only, "p_to_q" holds the other direction, Open3D's
registration_icp(source=P_down, target=Q_down, init=T_init) (the paper's wording
"from each p find the nearest q", and what bench_open3d.py times); its fitness is
N_K / N_P.  The Rust test prints its distance to ours but asserts nothing on it.

Cases:
  identity  init = I, frames 1, 10, 20, 30 of slow, fast, fast_t10, and the two
            occluded frames;
  chain     slow and fast, frames 1..30, init = Open3D's own (Q -> P reference)
            result of the previous frame (frame 1 from I); every frame's init is
            stored, so the Rust side starts every frame from the same init.

Per case: T, fitness, inlier_rmse, inliers, N_Q (Q_down size), iterations (ICP
updates, counted from Open3D's debug log), T_gt and the rotation (deg) and
translation (mm) errors of T vs T_gt; the same for p_to_q.
"""
import argparse
import json
import math
import os
import sys
import tempfile

import numpy as np
import open3d as o3d

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from open3d_fixtures import read_ply, sha256_file, version  # noqa: E402  (shared helpers)

VOXEL = 0.005
TAU = 0.025
MAX_ITER = 30
REL = 1e-6
IDENTITY_FRAMES = [1, 10, 20, 30]
IDENTITY_SEQS = ["slow", "fast", "fast_t10"]
CHAIN_SEQS = ["slow", "fast"]
reg = o3d.pipelines.registration


def down(path):
    pts = read_ply(path).astype(np.float64)
    return o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts)).voxel_down_sample(VOXEL)


def rigid_inverse(T):
    R, t = T[:3, :3], T[:3, 3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ t
    return out


def errors(T, G):
    R = T[:3, :3] @ G[:3, :3].T
    c = max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0))
    return math.degrees(math.acos(c)), float(np.linalg.norm(T[:3, 3] - G[:3, 3]) * 1e3)


CRIT = reg.ICPConvergenceCriteria(relative_fitness=REL, relative_rmse=REL,
                                  max_iteration=MAX_ITER)
EST = reg.TransformationEstimationPointToPoint()


def icp(src, tgt, init):
    """registration_icp and its update count (from the debug log, same call)."""
    sys.stdout.flush()
    saved = os.dup(1)
    with tempfile.TemporaryFile() as tf:
        os.dup2(tf.fileno(), 1)
        o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Debug)
        try:
            res = reg.registration_icp(src, tgt, TAU, init, EST, CRIT)
        finally:
            o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)
        tf.seek(0)
        its = tf.read().decode(errors="replace").count("ICP Iteration #")
    return res, its


def r12(x):
    """12 significant digits: Open3D's parallel reductions vary in the last bits from run to
    run, and the fixture should not."""
    return float("%.12g" % x)


def mat(T):
    return [[r12(x) for x in row] for row in np.asarray(T)]


def rounded(T):
    return np.array(mat(T), dtype=np.float64)


def run_case(P, Q, init, G):
    """Reference (source=Q, target=P, inverted) and p_to_q (source=P, target=Q)."""
    res, its = icp(Q, P, rigid_inverse(init))
    T = rigid_inverse(np.asarray(res.transformation))
    re, te = errors(T, G)
    res2, its2 = icp(P, Q, init)
    T2 = np.asarray(res2.transformation)
    re2, te2 = errors(T2, G)
    ref = dict(q_points=len(Q.points), init=mat(init), T=mat(T), fitness=r12(res.fitness),
               inlier_rmse_m=r12(res.inlier_rmse),
               inliers=int(len(np.asarray(res.correspondence_set))), iterations=its,
               T_gt=G.tolist(), rot_err_deg=r12(re), trans_err_mm=r12(te),
               p_to_q=dict(T=mat(T2), fitness_n_p=r12(res2.fitness),
                           inlier_rmse_m=r12(res2.inlier_rmse),
                           inliers=int(len(np.asarray(res2.correspondence_set))),
                           iterations=its2, rot_err_deg=r12(re2), trans_err_mm=r12(te2)))
    return T, ref


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="bench data dir (P.ply, ground_truth.json)")
    ap.add_argument("--out", required=True, help="fixture dir (tests/fixtures/open3d)")
    args = ap.parse_args()
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    meta = json.load(open(os.path.join(args.data, "ground_truth.json")))
    frames = {}
    for fr in meta["frames"]:
        frames[(fr["sequence"], fr["index"])] = fr
    P_path = os.path.join(args.data, "P.ply")
    P = down(P_path)
    cache = {}

    def q_of(fr):
        if fr["file"] not in cache:
            cache[fr["file"]] = down(os.path.join(args.data, fr["file"]))
        return cache[fr["file"]]

    cases = []

    def add(kind, fr, init):
        G = np.array(fr["T_gt"], dtype=np.float64)
        T, ref = run_case(P, q_of(fr), init, G)
        name = "%s/%s/%s" % (kind, fr["sequence"], fr["index"])
        cases.append(dict(name=name, kind=kind, sequence=fr["sequence"], frame=fr["index"],
                          file=fr["file"], **ref))
        return T

    for s in IDENTITY_SEQS:
        for k in IDENTITY_FRAMES:
            add("identity", frames[(s, k)], np.eye(4))
    for (s, _), fr in sorted(frames.items()):      # occluded, occluded_hole: one frame each
        if s.startswith("occluded"):
            add("identity", fr, np.eye(4))
    for s in CHAIN_SEQS:
        init = np.eye(4)
        for k in range(1, 31):
            # The stored (rounded) T is the next init, on both sides.
            init = rounded(add("chain", frames[(s, k)], init))

    out = dict(
        generator="scripts/open3d_icp_fixture.py",
        open3d_version=o3d.__version__, open3d_cpu_version=version("open3d-cpu"),
        numpy_version=np.__version__, python_version="%d.%d.%d" % sys.version_info[:3],
        input=dict(P=dict(file="P.ply", sha256=sha256_file(P_path),
                          points_down=len(P.points)),
                   ground_truth_sha256=sha256_file(os.path.join(args.data,
                                                                "ground_truth.json"))),
        voxel_m=VOXEL,
        convention=("4x4 row-major, T maps P into Q (q = T p), as T_gt. Reference: "
                    "T = inverse(registration_icp(source=Q_down, target=P_down, tau, "
                    "init=inverse(init), PointToPoint, criteria).transformation); fitness "
                    "= N_K / N_Q (Open3D's N_K / N_source). p_to_q: registration_icp("
                    "source=P_down, target=Q_down, tau, init) as is, fitness_n_p = "
                    "N_K / N_P; for information."),
        params=dict(max_correspondence_m=TAU, max_iteration=MAX_ITER,
                    relative_fitness=REL, relative_rmse=REL,
                    estimation="TransformationEstimationPointToPoint(with_scaling=False)"),
        chains=("kind 'chain': per sequence frames 1..30, init of frame k = T of frame "
                "k - 1 (the reference), frame 1 from identity"),
        cases=cases)
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "icp.json")
    with open(path, "w") as f:
        # One case per line block, matrices on one line each: small and diffable.
        f.write(json.dumps({k: v for k, v in out.items() if k != "cases"}, indent=1)[:-2])
        f.write(',\n "cases": [\n')
        f.write(",\n".join("  " + json.dumps(c, separators=(",", ":")) for c in cases))
        f.write("\n ]\n}\n")
    json.load(open(path))
    ch = [c for c in cases if c["kind"] == "chain"]
    print("open3d icp fixture (%s) -> %s: %d cases; chain rot err mean %.3f deg "
          "(p_to_q %.3f deg)" % (o3d.__version__, path, len(cases),
                                 np.mean([c["rot_err_deg"] for c in ch]),
                                 np.mean([c["p_to_q"]["rot_err_deg"] for c in ch])))


if __name__ == "__main__":
    main()
