#!/usr/bin/env python3
"""Share of particle-frames of a dataset split that move fast toward a container wall within alpha.

The figures behind impact_lambda (results/models/README.md, "Experiments", seventh session):
    python3 scripts/analysis/impact_share.py data/primshapes/train 100
Velocity is the backward difference (p_t - p_{t-1}) / dt, as the trainer sees it (without noise);
"near" is within alpha = R = 0.09 m of the wall; the container is the 1 x 1 x 2 m box of the
primitive datasets. Needs Debian's python3-h5py and python3-numpy (not installed by scripts/setup:
an analysis aid, not part of the tool).
"""
import glob
import sys

import h5py
import numpy as np

ALPHA, DT = 0.09, 0.005
LO, HI = np.array([0.0, 0.0, 0.0]), np.array([1.0, 1.0, 2.0])


def main(split_dir, first=None):
    files = sorted(glob.glob(split_dir + '/*.h5'))[:first]
    total, counts = 0, {}
    for f in files:
        p = h5py.File(f, 'r')['positions'][:].astype(np.float64)
        x, v = p[5:-1], (p[5:-1] - p[4:-2]) / DT  # the trainer's frames t = 5 .. T-2
        near = np.concatenate([x - LO <= ALPHA, HI - x <= ALPHA], axis=-1)  # six walls
        toward = np.concatenate([-v, v], axis=-1)  # speed toward each wall
        total += x.shape[0] * x.shape[1]
        for v0 in (1.0, 2.0, 3.0, 4.0):
            hit = near & (toward > v0)
            side = hit[..., [0, 1, 3, 4]].any(-1)
            for name, n in ((f'any wall > {v0} m/s', hit.any(-1).sum()),
                            (f'floor > {v0} m/s', hit[..., 2].sum()),
                            (f'side wall > {v0} m/s', side.sum()),
                            (f'side wall > {v0} m/s, near the floor', (side & near[..., 2]).sum())):
                counts[name] = counts.get(name, 0) + int(n)
        counts['near any wall'] = counts.get('near any wall', 0) + int(near.any(-1).sum())
    print(f'{len(files)} scenes, {total} particle-frames')
    for name, n in counts.items():
        print(f'{name:40s} {n:9d} {100 * n / total:8.4f} %')


if __name__ == '__main__':
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else None)
