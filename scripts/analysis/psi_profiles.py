#!/usr/bin/env python3
"""psi against the distance F to a flat wall for both SPH boundary models (results/sph/standoff.md,
"Why v2 landed late"): v2's integral of a 2r kernel over the solid grown by 2r, and SPlisHSPlasH's
boundary sample V(F) W(max(F + r/2, 2r)) (sph/sample_volume_map.h). Pure Python, midpoint sums.

Usage: scripts/analysis/psi_profiles.py"""
import math

R = 0.025


def w(d, h):
    q = abs(d) / h
    k = 8 / (math.pi * h ** 3)
    if q <= 0.5:
        return k * (6 * q ** 3 - 6 * q ** 2 + 1)
    return k * 2 * (1 - q) ** 3 if q <= 1 else 0.0


def sample_psi(F, h=4 * R, n=2000):
    gamma = lambda z: 1.0 if z <= 0 else (w(z, h) / w(0, h) if z < h else 0.0)
    V = 0.8 * sum(math.pi * (h * h - t * t) * gamma(F + t) for t in (-h + (i + 0.5) * 2 * h / n for i in range(n))) * 2 * h / n
    return V * w(max(F + 0.5 * R, 2 * R), h)


def integral_psi(F, grow=2 * R, h=2 * R, n=400):
    area = lambda z: sum(w(math.hypot(z, (i + 0.5) * h / n), h) * 2 * math.pi * (i + 0.5) * h / n for i in range(n)) * h / n
    lo = max(F - grow, -h)
    if lo >= h:
        return 0.0
    return sum(area(lo + (i + 0.5) * (h - lo) / n) for i in range(n)) * (h - lo) / n


if __name__ == "__main__":
    fs = [1.0, 1.5, 1.75, 2.0, 2.25, 2.5, 2.75, 3.0, 3.25]
    print("| F / r | " + " | ".join(f"{f:g}" for f in fs) + " |")
    print("|---|" + "---|" * len(fs))
    print("| v2 integral | " + " | ".join(f"{integral_psi(f * R):.3f}" for f in fs) + " |")
    print("| v3 sample | " + " | ".join(f"{sample_psi(f * R):.3f}" for f in fs) + " |")
