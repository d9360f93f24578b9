#!/usr/bin/env python3
"""Compares two renders of one scene, each with its variance EXR (specula render --variance):
per pixel and channel z = (a - b) / sqrt(var_a + var_b + (1e-6 * max(a, b))^2), the last term
the floor of float rounding where a render has no variance (a white furnace).

Usage: compare-images.py A.exr A-var.exr B.exr B-var.exr [LABEL]
Prints one line: whether the images are the same bits, both means, the share of |z| > 4
(about 6e-5 for two renders of the same estimator) and the mean z. Needs numpy and OpenEXR
(pip install numpy OpenEXR)."""
import sys

import numpy as np
import OpenEXR


def load(path):
    channels = OpenEXR.File(path).channels()
    if "RGB" in channels:
        return np.asarray(channels["RGB"].pixels, dtype=np.float64)
    return np.stack([np.asarray(channels[c].pixels, dtype=np.float64) for c in "RGB"], -1)


def main():
    a, va, b, vb = (load(p) for p in sys.argv[1:5])
    label = sys.argv[5] if len(sys.argv) > 5 else ""
    floor = 1e-6 * np.maximum(np.abs(a), np.abs(b))
    den = np.sqrt(va + vb + floor**2)
    ok = den > 0
    z = np.zeros_like(a)
    z[ok] = (a[ok] - b[ok]) / den[ok]
    rel = (a.mean() - b.mean()) / max(abs(b.mean()), 1e-12)
    print(
        f"{label}: same bits {np.array_equal(a, b)}, means {a.mean():.5f} {b.mean():.5f} "
        f"({rel:+.3%}), |z| > 4: {np.mean(np.abs(z) > 4):.5f}, mean z {z[ok].mean():+.3f}"
    )


if __name__ == "__main__":
    main()
