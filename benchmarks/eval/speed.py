"""A fixed reference workload, timed in the same run as the detector, so the speed gate compares
ratios (detector time / reference time) rather than seconds that depend on the machine and its load."""

from __future__ import annotations

import time

import numpy as np


def reference_seconds(repeats: int = 7) -> float:
    """Fastest of ``repeats`` runs of a fixed numpy workload shaped like the detector's work
    (a 80 x 60 grid of points: box filter, cross products, norms, a sort, small matrix products).

    Returns:
        seconds (the minimum over the repeats: the least disturbed by other processes).
    """
    rng = np.random.default_rng(12345)
    pts = rng.standard_normal((480, 640, 3)).astype(np.float32)
    best = float("inf")
    for _ in range(max(1, int(repeats))):
        t0 = time.perf_counter()
        g = pts.reshape(60, 8, 80, 8, 3).mean(axis=(1, 3))
        k = (g[:-2, 1:-1] + g[2:, 1:-1] + g[1:-1, :-2] + g[1:-1, 2:]) / 4.0
        n = np.cross(k[2:, 1:-1] - k[:-2, 1:-1], k[1:-1, 2:] - k[1:-1, :-2])
        n /= np.linalg.norm(n, axis=-1, keepdims=True) + 1e-12
        flat = pts.reshape(-1, 3)
        r = np.linalg.norm(flat, axis=1)
        np.sort(r)
        c = flat[::16].T @ flat[::16]
        np.linalg.eigh(c)
        best = min(best, time.perf_counter() - t0)
    return best
