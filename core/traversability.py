"""The one traversability rule: is an incline navigable by the wheelchair under a named profile?

Truth (sim), detector (perception) and scoring all call :func:`traversability`, so they cannot
disagree at a limit.

Profiles (angles in radians, widths in metres):

* ``paper``: Nejati & Argall, Algorithm 1 line 13: ``theta_s < theta_max and w > w_min`` (strict),
  theta_max = 7.13 deg (1:8), w_min = 0.915 m (36 in); the paper states no cross-slope limit.
* ``ada2010``: 2010 ADA Standards 405.2 (running slope <= 1:12), 405.3 (cross slope <= 1:48),
  405.5 (clear width >= 36 in = 0.9144 m); inclusive limits as the standard writes them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.errors import WheelsimError


@dataclass(frozen=True)
class TraversabilityProfile:
    """Limits of one profile.

    Attributes:
        name: profile name.
        max_slope_rad: steepest running slope accepted.
        min_width_m: narrowest clear width accepted.
        max_cross_slope_rad: steepest cross slope accepted (inf: no limit).
        strict: True: slope < max and width > min (the paper); False: slope <= max and width >= min.
    """

    name: str
    max_slope_rad: float
    min_width_m: float
    max_cross_slope_rad: float = math.inf
    strict: bool = False

    def with_limits(self, max_slope_rad: float | None = None, min_width_m: float | None = None) -> "TraversabilityProfile":
        """The same profile with other running-slope / width limits (a detector's tuned preset)."""
        return TraversabilityProfile(self.name, self.max_slope_rad if max_slope_rad is None else float(max_slope_rad),
                                     self.min_width_m if min_width_m is None else float(min_width_m),
                                     self.max_cross_slope_rad, self.strict)


PROFILES: dict[str, TraversabilityProfile] = {
    "paper": TraversabilityProfile("paper", math.radians(7.13), 0.915, math.inf, strict=True),
    "ada2010": TraversabilityProfile("ada2010", math.atan(1 / 12), 36 * 0.0254, math.atan(1 / 48), strict=False),
}


def profile(name_or_profile: str | TraversabilityProfile) -> TraversabilityProfile:
    """The named profile (or the profile itself); WheelsimError naming the choices otherwise."""
    if isinstance(name_or_profile, TraversabilityProfile):
        return name_or_profile
    try:
        return PROFILES[name_or_profile]
    except (KeyError, TypeError):
        raise WheelsimError(f"traversability profile: expected one of {sorted(PROFILES)}, got {name_or_profile!r}") from None


def traversability(slope: float, width: float, cross_slope: float,
                   prof: str | TraversabilityProfile) -> tuple[bool, tuple[str, ...]]:
    """Verdict and reasons (``too_steep``, ``too_narrow``, ``cross_slope``) under a profile.

    Args:
        slope: running slope, radians (sign ignored: ascending and descending are judged alike).
        width: clear width, metres.
        cross_slope: cross slope, radians (sign ignored).
        prof: profile name or object.
    """
    p = profile(prof)
    s, c = abs(float(slope)), abs(float(cross_slope))
    w = float(width)
    reasons = []
    if not (s < p.max_slope_rad if p.strict else s <= p.max_slope_rad):
        reasons.append("too_steep")
    if not (w > p.min_width_m if p.strict else w >= p.min_width_m):
        reasons.append("too_narrow")
    if not c <= p.max_cross_slope_rad:
        reasons.append("cross_slope")
    return (not reasons), tuple(reasons)
