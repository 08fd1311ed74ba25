"""The crease at a ramp end that runs onto a level surface inside the ramp's own points.

Split out of :mod:`perception.ramp.rectangle` (which calls :func:`hinge_level`): a level landing
lies within the plane's range-dependent distance threshold for ``thr / tan(tilt)`` past the crease,
so its points join the ramp's plane; a plane-then-level hinge fit finds where the ramp ends."""
from __future__ import annotations

from perception.ramp import kernels

#: A hinge must explain the end's heights better than the plane by this chi-square (in units of
#: (thr / 2)^2, thr the range-dependent distance threshold, about two SDs of a cell's depth noise).
HINGE_MIN_CHI2 = 9.0
HINGE_STEPS = 12


def hinge_level(sR, hR, thrR, tan_t: float, dpl: float, n_g: float, n_up: float, s_end: float, high: bool):
    """Level of a flush landing that the ramp's own points run onto at one end, or None.

    Model: the heights follow the plane up to a crease ``s_c`` and stay at the plane's height
    there beyond it (``h = h_plane(min(s, s_c))`` at the high end, ``max`` at the low end), fitted
    by weighted least squares (weights ``1 / thr^2``) over the end zone, ``3 thr / tan(tilt)``
    long (at most 1 m), on a grid of ``HINGE_STEPS`` crease positions. Accepted when it beats the
    plane alone by ``HINGE_MIN_CHI2`` with at least 6 points beyond the crease."""
    # one numba pass (kernels.hinge_fit: these steps, with numpy's summation order); the numpy
    # version is the reference in tests/unit/test_ramp_kernels.py
    found, level = kernels.hinge_fit(sR, hR, thrR, float(tan_t), float(dpl), float(n_g), float(n_up), float(s_end),
                                     bool(high), HINGE_STEPS, HINGE_MIN_CHI2)
    return level if found else None
