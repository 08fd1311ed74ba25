"""Paired tests and their power, for the regression gate (benchmarks/gate.py)."""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import binomtest, wilcoxon


def losses_to_fire(level: float) -> int:
    """Fewest discordant frames, all one way, whose exact one-sided McNemar p-value (2^-d) is below ``level``."""
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level}")
    return int(math.floor(math.log2(1.0 / level))) + 1


def detectable_drop(n: int, k: int, level: float) -> float:
    """Smallest drop of the success rate (fraction) a unit of ``n`` frames with ``k`` baseline
    successes can detect at ``level``: ``d / n`` with ``d`` = :func:`losses_to_fire`, infinite when
    the baseline has fewer than ``d`` successes to lose (or no frames)."""
    d = losses_to_fire(level)
    if n <= 0 or k < d:
        return math.inf
    return d / n


def mcnemar(base: np.ndarray, cand: np.ndarray, worse_when_lost: bool = True) -> tuple[int, int, float]:
    """(worse, better, one-sided exact p) for paired 0/1 arrays; 'worse' = moved the bad way."""
    b, c = np.asarray(base, bool), np.asarray(cand, bool)
    lost, gained = int((b & ~c).sum()), int((~b & c).sum())
    worse, better = (lost, gained) if worse_when_lost else (gained, lost)
    n = worse + better
    p = float(binomtest(worse, n, 0.5, alternative="greater").pvalue) if n else 1.0
    return worse, better, p


def error_rise(base: np.ndarray, cand: np.ndarray) -> tuple[int, float, float, float]:
    """(pairs, baseline median, candidate median, one-sided paired Wilcoxon p that cand > base) over
    the pairs finite in both."""
    b, c = np.asarray(base, float), np.asarray(cand, float)
    ok = np.isfinite(b) & np.isfinite(c)
    b, c = b[ok], c[ok]
    if len(b) == 0:
        return 0, math.nan, math.nan, 1.0
    d = c - b
    p = 1.0 if not np.any(d != 0) else float(wilcoxon(c, b, alternative="greater", zero_method="wilcox").pvalue)
    return int(len(b)), float(np.median(b)), float(np.median(c)), p
