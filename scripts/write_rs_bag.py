#!/usr/bin/env python3
"""Writes a simulator recording as a RealSense ROS 1 .bag, with librealsense's own recorder.

Usage:  write_rs_bag.py SIM_DIR OUT.bag [--serial S] [--no-colour]

SIM_DIR is what `strokerd sim --out SIM_DIR` wrote: frames.bin (depth + part labels, layout in
daemon/src/recording/frames.rs) and ground_truth.json (the camera's intrinsics and depth scale).
The frames go through pyrealsense2's software device into `rs.recorder`, so the file is laid out
exactly as a D435 recording made by librealsense (pyrealsense2 2.57.x: the last release that
writes ROS 1 bags; 2.58+ writes ROS 2 .db3 only).

Streams written:
  depth   z16 WxH, the recording's raw depth units, with depth_units = its depth scale;
  colour  rgb8 WxH, a test pattern computed from the same frame (R = part id + 1, 0 for
          background; G, B = the depth's high and low byte), so a reader's colour can be checked
          pixel for pixel too. Extrinsics depth -> colour are the identity (aligned).
          --no-colour leaves it out (colour is the larger part of the file).
Timestamps: the recording's t_capture_ns as the frame timestamp (ms, hardware clock domain),
frame numbers = its seq.

Prints one line: `wrote OUT.bag: N frames WxH`. Exits 1 with a message on any error.
"""

import gc
import json
import struct
import sys
from pathlib import Path

import numpy as np
import pyrealsense2 as rs

MAGIC = b"STRKREC1"
HEADER = 8 + 4 + 4 + 4 + 8


def die(msg):
    print(f"write_rs_bag.py: {msg}", file=sys.stderr)
    sys.exit(1)


def read_recording(sim_dir):
    raw = (sim_dir / "frames.bin").read_bytes()
    if len(raw) < HEADER or raw[:8] != MAGIC:
        die(f"{sim_dir / 'frames.bin'}: not a strokerd recording")
    w, h, scale, n = struct.unpack_from("<IIfQ", raw, 8)
    per = 16 + 3 * w * h
    if len(raw) != HEADER + n * per:
        die(f"{sim_dir / 'frames.bin'}: {len(raw)} bytes, expected {HEADER + n * per} for {n} frames")
    frames = []
    for k in range(n):
        off = HEADER + k * per
        seq, t_ns = struct.unpack_from("<QQ", raw, off)
        depth = np.frombuffer(raw, dtype="<u2", count=w * h, offset=off + 16).reshape(h, w)
        labels = np.frombuffer(raw, dtype="i1", count=w * h, offset=off + 16 + 2 * w * h).reshape(h, w)
        frames.append((seq, t_ns, depth.copy(), labels.copy()))
    return w, h, scale, frames


def colour_pattern(depth, labels):
    rgb = np.empty(depth.shape + (3,), dtype=np.uint8)
    rgb[..., 0] = (labels.astype(np.int16) + 1).clip(0, 255).astype(np.uint8)
    rgb[..., 1] = (depth >> 8).astype(np.uint8)
    rgb[..., 2] = (depth & 0xFF).astype(np.uint8)
    return rgb


def main(argv):
    args = list(argv[1:])
    colour = "--no-colour" not in args
    args = [a for a in args if a != "--no-colour"]
    if len(args) not in (2, 4) or (len(args) == 4 and args[2] != "--serial"):
        die("usage: write_rs_bag.py SIM_DIR OUT.bag [--serial S] [--no-colour]")
    sim_dir, out = Path(args[0]), Path(args[1])
    serial = args[3] if len(args) == 4 else "000000000001"
    w, h, scale, frames = read_recording(sim_dir)
    cam = json.loads((sim_dir / "ground_truth.json").read_text())["camera"]
    if (cam["width"], cam["height"]) != (w, h):
        die(f"ground_truth.json says {cam['width']}x{cam['height']}, frames.bin {w}x{h}")
    fps = int(round(json.loads((sim_dir / "ground_truth.json").read_text())["fps"]))

    intr = rs.intrinsics()
    intr.width, intr.height = w, h
    intr.fx, intr.fy, intr.ppx, intr.ppy = cam["fx"], cam["fy"], cam["ppx"], cam["ppy"]
    intr.model = rs.distortion.brown_conrady
    intr.coeffs = [0.0] * 5

    sdev = rs.software_device()
    depth_sensor = sdev.add_sensor("Stereo Module")
    colour_sensor = sdev.add_sensor("RGB Camera") if colour else None
    vs = rs.video_stream()
    vs.type, vs.index, vs.uid = rs.stream.depth, 0, 0
    vs.width, vs.height, vs.fps, vs.bpp, vs.fmt = w, h, fps, 2, rs.format.z16
    vs.intrinsics = intr
    depth_profile = depth_sensor.add_video_stream(vs)
    depth_sensor.add_read_only_option(rs.option.depth_units, float(scale))
    colour_profile = None
    if colour:
        cs = rs.video_stream()
        cs.type, cs.index, cs.uid = rs.stream.color, 0, 1
        cs.width, cs.height, cs.fps, cs.bpp, cs.fmt = w, h, fps, 3, rs.format.rgb8
        cs.intrinsics = intr
        colour_profile = colour_sensor.add_video_stream(cs)
        extr = rs.extrinsics()
        extr.rotation = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        extr.translation = [0.0, 0.0, 0.0]
        depth_profile.register_extrinsics_to(colour_profile, extr)
    sdev.register_info(rs.camera_info.name, "Intel RealSense D435 (strokerd simulator)")
    sdev.register_info(rs.camera_info.serial_number, serial)

    out.parent.mkdir(parents=True, exist_ok=True)
    rec = rs.recorder(str(out), sdev)
    # The recorder's own sensors must be opened and started, not the software ones, or nothing
    # is recorded.
    sensors = rec.query_sensors()
    for s in sensors:
        s.open(s.get_stream_profiles()[0])
        s.start(lambda f: None)

    for seq, t_ns, depth, labels in frames:
        streams = [(depth_sensor, depth_profile, depth, 2)]
        if colour:
            streams.append((colour_sensor, colour_profile, colour_pattern(depth, labels), 3))
        for sensor, profile, pixels, bpp in streams:
            f = rs.software_video_frame()
            f.pixels = np.ascontiguousarray(pixels)
            f.bpp = bpp
            f.stride = bpp * w
            f.timestamp = t_ns / 1e6
            f.domain = rs.timestamp_domain.hardware_clock
            f.frame_number = int(seq)
            f.profile = profile.as_video_stream_profile()
            sensor.on_video_frame(f)

    for s in sensors:
        s.stop()
        s.close()
    # The index is written when the last reference to the recorder goes.
    del sensors, s, rec
    gc.collect()
    print(f"wrote {out}: {len(frames)} frames {w}x{h}")


if __name__ == "__main__":
    main(sys.argv)
