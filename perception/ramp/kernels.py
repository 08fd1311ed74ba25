"""One-pass numba kernels of the incline detector's per-point steps (issue 15's speed target).

Written by hand for speed: the detector is bound by numpy's per-call overhead (a few
microseconds a call on arrays of 4,800 grid cells, or a few hundred pixels), and these steps were
chains of 5-20 element-wise numpy calls each allocating a temporary. Each kernel repeats the
replaced operations element by element in the same precision and order (float32 where the
numpy code computed in float32, float64 where it did), without fast-math (no contraction into
fused multiply-adds), so the results are the same bytes (tests/unit/test_ramp_kernels.py compares
each kernel with the numpy steps it replaces). Matrix and dot products (BLAS, whose summation
order is its own) stay in numpy; plain sums and means of contiguous float64 vectors use
``np_sum``, numpy's pairwise summation repeated step for step. Compiled on first use and cached
on disk (``perception/ramp/__pycache__``): ~19 s CPU once in a fresh checkout (measured at
load 11), then ~0.3 s per process to load them.

Modules: ``kernels_grid`` (block means, cells, normals, per-call masks), ``kernels_plane``
(RANSAC, components, ``np_sum``, the hinge fit), ``kernels_rect`` (the rectangle stage).
"""

from perception.ramp.kernels_grid import context_masks, grid_cells, inverse_depth_normals, present_mean_holes  # noqa: F401
from perception.ramp.kernels_plane import (  # noqa: F401
    gather_f64, hinge_fit, largest_component, np_sum, ransac_hypotheses)
from perception.ramp.kernels_rect import (  # noqa: F401
    assign_mask, count_beyond, landing_outer, plan_bands, ramp_cells, ramp_points, side_bins, side_refine, spacing,
    theil_sen_skew)
