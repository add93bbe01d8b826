#!/usr/bin/env python3
"""Reference deprojection fixture from librealsense's own SDK (pyrealsense2).

Usage:  rs_deproject_fixture.py BAG OUT_DIR

Plays BAG (a RealSense ROS1 .bag recording) back through pyrealsense2, takes
its depth frame(s), intrinsics and depth scale, and writes into OUT_DIR (the
directory is replaced as a whole, atomically):

  meta.json             everything needed to reproduce the cases (see below)
  depth.u16             raw Z16 depth of the primary frame (the first depth
                        frame in the file), uint16 little-endian, row-major,
                        height x width
  depth_f<N>.u16        the same for every depth frame in the file, N = the
                        SDK frame number (depth.u16 == depth_f<first>.u16)
  <case>.f32            one file per case: records of 6 little-endian float32
                        u, v, depth_m, x, y, z

Conventions (identical for every case):
  * pixel [u, v] = [column, row] passed to rs2_deproject_pixel_to_point as
    exact integer-valued floats (pixel centre convention of librealsense:
    [0, 0] is the centre of the top-left pixel); no +0.5 offset.
  * depth_m = float32(raw) * float32(depth_scale), computed in float32, as the
    SDK does (`depth_scale * raw` in C float); x, y, z are the SDK's float
    output, stored exactly.
  * records are in row-major pixel order (v, then u).

Cases:
  real_f<N>      every pixel with raw != 0 of frame N, the bag's own intrinsics
                 (D435: Brown-Conrady with all-zero coefficients).
  <model>_1m     the same width/height/fx/fy/ppx/ppy with distortion <model>
                 and non-zero coefficients, on a deterministic subset of the
                 primary frame: every 7th valid pixel in row-major order
                 (valid index 0, 7, 14, ...) plus the four image corners
                 (appended at the end, always, even when their raw depth is 0),
                 at depth_m = 1.0.
  <model>_real   the same pixels at their real depth_m (0.0 for a corner whose
                 raw depth is 0; the SDK then returns (0, 0, 0)).
  Models: every rs.distortion member the installed pyrealsense2 exposes among
  none, brown_conrady, inverse_brown_conrady, modified_brown_conrady,
  kannala_brandt4, ftheta.  (modified_brown_conrady is a forward model: the
  SDK's deprojection applies no undistortion for it; the fixture records what
  the SDK returns.)

Prints a one-line summary.
"""
import argparse
import hashlib
import json
import os
import shutil
import sys
import tempfile
import time

import numpy as np
import pyrealsense2 as rs

SUBSET_STRIDE = 7
MODEL_COEFFS = {
    "none": [0.0, 0.0, 0.0, 0.0, 0.0],
    "brown_conrady": [0.1, -0.25, 0.001, -0.0015, 0.08],
    "inverse_brown_conrady": [0.1, -0.25, 0.001, -0.0015, 0.08],
    "modified_brown_conrady": [0.1, -0.25, 0.001, -0.0015, 0.08],
    "kannala_brandt4": [0.3, -0.1, 0.02, -0.003, 0.0],
    "ftheta": [0.9, 0.0, 0.0, 0.0, 0.0],
}


def sha256_file(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def f32(x):
    """The float32 value of x, as a Python float (exact)."""
    return float(np.float32(x))


def intr_dict(i):
    return dict(width=int(i.width), height=int(i.height), fx=float(i.fx),
                fy=float(i.fy), ppx=float(i.ppx), ppy=float(i.ppy),
                model=i.model.name, model_value=int(i.model.value),
                coeffs=[float(c) for c in i.coeffs])


def read_depth_frames(path, first_timeout_ms=10000, timeout_ms=1000):
    """All depth frames of the file via the playback device + sensor API.

    The pipeline's syncer drops the first frame of a recording; the sensor
    API with a frame_queue delivers every frame in file order."""
    ctx = rs.context()
    dev = ctx.load_device(path)
    pb = dev.as_playback()
    pb.set_real_time(False)
    sensor = dev.first_depth_sensor()
    scale = sensor.get_depth_scale()
    profiles = [p for p in sensor.get_stream_profiles()
                if p.stream_type() == rs.stream.depth]
    if not profiles:
        raise SystemExit("%s: no depth stream" % path)
    prof = profiles[0]
    q = rs.frame_queue(64, keep_frames=True)
    sensor.open(prof)
    sensor.start(q)
    frames = []
    deadline = time.monotonic() + 120.0
    try:
        while time.monotonic() < deadline:
            try:
                f = q.wait_for_frame(timeout_ms if frames else first_timeout_ms)
            except RuntimeError:     # "Frame did not arrive in time"
                if frames and pb.current_status() != rs.playback_status.playing:
                    break            # end of file
                if not frames:
                    break
                continue
            d = f.as_depth_frame()
            if not d:
                continue
            intr = d.profile.as_video_stream_profile().get_intrinsics()
            frames.append(dict(
                frame_number=int(d.get_frame_number()),
                timestamp_ms=float(d.get_timestamp()),
                timestamp_domain=d.get_frame_timestamp_domain().name,
                depth=np.asanyarray(d.get_data()).astype("<u2", copy=True),
                intr=intr, units=float(d.get_units())))
    finally:
        sensor.stop()
        sensor.close()
    return dev.get_info(rs.camera_info.name), scale, frames


def pipeline_frame_number(path):
    """Frame number of the depth frame(s) a rs.pipeline delivers (for information:
    its syncer drops the first frame of a recording)."""
    p = rs.pipeline()
    cfg = rs.config()
    cfg.enable_device_from_file(path, repeat_playback=False)
    cfg.enable_stream(rs.stream.depth)
    prof = p.start(cfg)
    prof.get_device().as_playback().set_real_time(False)
    got = []
    try:
        while True:
            ok, fs = p.try_wait_for_frames(10000 if not got else 1000)
            if not ok:
                break
            d = fs.get_depth_frame()
            if d:
                got.append(int(d.get_frame_number()))
    finally:
        p.stop()
    return got


def deproject(intr, uv, depth_m):
    """rs2_deproject_pixel_to_point for each (u, v, depth) -> N x 6 float32."""
    out = np.empty((len(uv), 6), dtype="<f4")
    fn = rs.rs2_deproject_pixel_to_point
    for k, ((u, v), d) in enumerate(zip(uv.tolist(), depth_m.tolist())):
        x, y, z = fn(intr, [u, v], d)
        out[k] = (u, v, d, x, y, z)
    return out


def make_intr(base, model, coeffs):
    i = rs.intrinsics()
    i.width, i.height = base.width, base.height
    i.fx, i.fy, i.ppx, i.ppy = base.fx, base.fy, base.ppx, base.ppy
    i.model = model
    i.coeffs = [f32(c) for c in coeffs]
    return i


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bag")
    ap.add_argument("out")
    args = ap.parse_args()
    t0 = time.perf_counter()
    if not os.path.isfile(args.bag):
        raise SystemExit("bag not found: %s" % args.bag)

    dev_name, scale, frames = read_depth_frames(args.bag)
    if not frames:
        raise SystemExit("%s: no depth frame delivered by playback" % args.bag)
    pipe_frames = pipeline_frame_number(args.bag)
    scale32 = np.float32(scale)

    out_parent = os.path.dirname(os.path.abspath(args.out)) or "."
    os.makedirs(out_parent, exist_ok=True)
    tmp = tempfile.mkdtemp(prefix=".rs_deproject.", dir=out_parent)
    try:
        cases = []

        def write_case(name, kind, intr, frame_number, rec, note=None):
            rec.tofile(os.path.join(tmp, name + ".f32"))
            c = dict(name=name, file=name + ".f32", kind=kind,
                     frame_number=frame_number, intrinsics=intr_dict(intr),
                     count=int(len(rec)))
            if note:
                c["note"] = note
            cases.append(c)

        H, W = frames[0]["depth"].shape
        vv, uu = np.mgrid[0:H, 0:W]
        frame_meta = []
        for fr in frames:
            depth = fr["depth"]
            fname = "depth_f%d.u16" % fr["frame_number"]
            depth.tofile(os.path.join(tmp, fname))
            m = depth > 0
            uv = np.stack([uu[m], vv[m]], 1).astype(np.float32)
            dm = depth[m].astype(np.float32) * scale32        # float32, as the SDK
            rec = deproject(fr["intr"], uv, dm)
            write_case("real_f%d" % fr["frame_number"], "all_valid_pixels",
                       fr["intr"], fr["frame_number"], rec)
            frame_meta.append(dict(
                frame_number=fr["frame_number"], timestamp_ms=fr["timestamp_ms"],
                timestamp_domain=fr["timestamp_domain"], file=fname,
                sha256=hashlib.sha256(depth.tobytes()).hexdigest(),
                valid=int(m.sum()), raw_min=int(depth[m].min()),
                raw_max=int(depth.max()), depth_units=fr["units"],
                intrinsics=intr_dict(fr["intr"]),
                delivered_by_pipeline=fr["frame_number"] in pipe_frames))
        primary = frames[0]
        shutil.copyfile(os.path.join(tmp, frame_meta[0]["file"]),
                        os.path.join(tmp, "depth.u16"))

        # Deterministic subset of the primary frame for the distortion models.
        depth = primary["depth"]
        m = depth.ravel() > 0
        idx = np.flatnonzero(m)[::SUBSET_STRIDE]
        corners = np.array([0, W - 1, (H - 1) * W, H * W - 1])
        idx = np.concatenate([idx, corners])
        uv = np.stack([idx % W, idx // W], 1).astype(np.float32)
        d_real = depth.ravel()[idx].astype(np.float32) * scale32
        d_one = np.ones(len(idx), np.float32)
        models = []
        base = primary["intr"]
        for name, coeffs in MODEL_COEFFS.items():
            model = getattr(rs.distortion, name, None)
            if model is None:
                continue
            intr = make_intr(base, model, coeffs)
            models.append(dict(name=name, value=int(model.value),
                               coeffs=[float(c) for c in intr.coeffs]))
            for suffix, dm in (("1m", d_one), ("real", d_real)):
                write_case("%s_%s" % (name, suffix), "subset_depth_" + suffix,
                           intr, primary["frame_number"], deproject(intr, uv, dm))

        meta = dict(
            generator="scripts/rs_deproject_fixture.py",
            pyrealsense2_version=getattr(rs, "__version__", None),
            numpy_version=np.__version__,
            bag=os.path.abspath(args.bag), bag_sha256=sha256_file(args.bag),
            device_name=dev_name,
            width=int(W), height=int(H),
            depth_scale=float(scale32),
            depth_scale_note="float32 value of first_depth_sensor().get_depth_scale(); "
                             "depth_m = float32(raw) * depth_scale in float32",
            depth_file="depth.u16", depth_format="uint16 little-endian, row-major, "
                                                 "height x width",
            primary_frame_number=primary["frame_number"],
            intrinsics=intr_dict(primary["intr"]),
            frames=frame_meta,
            pipeline_delivered_frame_numbers=pipe_frames,
            pixel_convention="[u, v] = [column, row] as exact integer floats; "
                             "[0,0] = centre of the top-left pixel",
            record_format="little-endian float32 x6: u, v, depth_m, x, y, z; "
                          "row-major pixel order",
            subset=dict(stride=SUBSET_STRIDE,
                        rule="every %dth valid (raw != 0) pixel of the primary frame in "
                             "row-major order (valid index 0, %d, ...), then the 4 "
                             "corners (0,0), (W-1,0), (0,H-1), (W-1,H-1)"
                             % (SUBSET_STRIDE, SUBSET_STRIDE),
                        count=int(len(idx))),
            models=models, cases=cases)
        with open(os.path.join(tmp, "meta.json"), "w") as f:
            json.dump(meta, f, indent=1)
            f.write("\n")
        if os.path.exists(args.out):
            shutil.rmtree(args.out)
        os.rename(tmp, args.out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    i = primary["intr"]
    print("rs_deproject: pyrealsense2 %s, %dx%d fx=%.3f fy=%.3f ppx=%.3f ppy=%.3f %s, "
          "scale %.9g, frames %s (pipeline delivers %s), %d valid px in frame %d, "
          "%d models x %d subset px -> %s (%.1f s)"
          % (meta["pyrealsense2_version"], W, H, i.fx, i.fy, i.ppx, i.ppy,
             i.model.name, scale32, [f["frame_number"] for f in frame_meta],
             pipe_frames, frame_meta[0]["valid"], primary["frame_number"],
             len(models), len(idx), args.out, time.perf_counter() - t0))


if __name__ == "__main__":
    sys.exit(main())
