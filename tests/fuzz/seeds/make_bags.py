#!/usr/bin/env python3
"""Writes the fuzzer's whole-file .bag seeds: tiny recordings made by librealsense's own recorder.

Usage:  make_bags.py OUT_DIR   (run with the rsbag venv's python, /work/main/.venv-rsbag)

A synthetic 8x6 depth ramp (3 frames, with and without colour) is laid out as a strokerd
recording (frames.bin + ground_truth.json, layout in daemon/src/recording/frames.rs) and handed
to scripts/write_rs_bag.py, so the files have exactly librealsense 2.57's record structure
(chunks, connections, index, metadata topics) at a size a mutation fuzzer can rewrite per input.
"""

import json
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

W, H, FRAMES, SCALE = 8, 6, 3, 0.001


def write_sim(d):
    d.mkdir(parents=True, exist_ok=True)
    raw = bytearray(b"STRKREC1" + struct.pack("<IIfQ", W, H, SCALE, FRAMES))
    for k in range(FRAMES):
        raw += struct.pack("<QQ", k + 1, 1_000_000_000 + k * 33_333_333)
        raw += b"".join(struct.pack("<H", 500 + 10 * (x + y) + k) for y in range(H) for x in range(W))
        raw += bytes((x // 4) if y > 1 else 0xFF for y in range(H) for x in range(W))
    (d / "frames.bin").write_bytes(bytes(raw))
    cam = {"width": W, "height": H, "fx": 6.0, "fy": 6.0, "ppx": 3.5, "ppy": 2.5}
    (d / "ground_truth.json").write_text(json.dumps({"camera": cam, "fps": 30}))


def main(argv):
    if len(argv) != 2:
        sys.exit("usage: make_bags.py OUT_DIR")
    out = Path(argv[1])
    out.mkdir(parents=True, exist_ok=True)
    script = Path(__file__).resolve().parents[3] / "scripts" / "write_rs_bag.py"
    with tempfile.TemporaryDirectory() as tmp:
        sim = Path(tmp) / "sim"
        write_sim(sim)
        for name, extra in [("rs_depth_colour_8x6.bag", []), ("rs_depth_only_8x6.bag", ["--no-colour"])]:
            subprocess.run([sys.executable, str(script), str(sim), str(out / name)] + extra, check=True)


if __name__ == "__main__":
    main(sys.argv)
