#!/usr/bin/env python3
"""Which particles come nearest to a vertical axis, and when (a funnel's axis is its SDF's medial line).

Reads the particle frames a design run writes (`vtk/<initial|final>/frame_*.vtp`, binary Float64
points) and prints the N closest approaches rho = |(x, y) - (cx, cy)| over all frames and particles.
Usage: scripts/analysis/nearest_to_axis.py RUN_DIR/vtk/initial CX CY [N]
(results/design/landscapes.md, thirty-first session)"""
import base64
import glob
import math
import os
import re
import struct
import sys

if len(sys.argv) < 4:
    sys.exit(__doc__)
folder, cx, cy = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
count = int(sys.argv[4]) if len(sys.argv) > 4 else 6
points = re.compile(r'<Points>\s*<DataArray[^>]*format="binary">([^<]+)</DataArray>')
nearest = []  # (rho, frame file, particle, z): the closest particle of each frame
for path in sorted(glob.glob(os.path.join(folder, "frame_*.vtp"))):
    raw = base64.b64decode(points.search(open(path).read()).group(1).strip())
    n = struct.unpack("<Q", raw[:8])[0] // 8  # UInt64 byte count, then the doubles
    v = struct.unpack(f"<{n}d", raw[8:8 + 8 * n])
    nearest.append(min((math.hypot(v[i] - cx, v[i + 1] - cy), os.path.basename(path), i // 3, v[i + 2]) for i in range(0, n, 3)))
for rho, frame, particle, z in sorted(nearest)[:count]:
    print(f"rho = {rho:.3e} m  {frame}  particle {particle}  z = {z:.4f} m")
