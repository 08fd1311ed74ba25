"""The frozen rules of a Table I match (SI units), recorded with every run (manifest ``scoring_rules``)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
import math

from core.errors import WheelsimError
from core.traversability import PROFILES


@dataclass(frozen=True)
class ScoringRules:
    """Tolerances of a match. docs/scoring.md gives the reasoning for each value.

    Attributes:
        corner_tol_m, corner_tol_per_m: a corner in view must lie within ``corner_tol_m +
            corner_tol_per_m * range`` (metres; range = the true corner's distance from the camera)
            of the detected corner of the same name. Also the tolerance of an edge in view.
        slope_tol_rad: running-slope error allowed (judged whenever the ramp is observed).
        width_tol_m: width error allowed (judged when both side edges are in view).
        heading_tol_rad: horizontal angle between the detected direction of travel (the arrow)
            and the true one.
        min_coverage: share of the observed ramp area the detection must cover (ground plane).
        min_precision: share of the detection's area that must lie on the true ramp (ground plane).
        min_visible_fraction: a ramp is judgeable when at least this share of its area was
            returned by the sensor (noisy depth agrees with the ramp surface).
        edge_visible_min: an edge (near, far, left, right) is in view when this share of it was
            returned by the sensor; a corner is in view when the point ``corner_inset_m`` inside
            it (along the diagonal) was.
        corner_inset_m: see ``edge_visible_min`` (also the inset of edge samples).
        start_lateral_tol_m: for a navigable ramp, the start pose must lie within this distance
            of the true ramp's centre line (ground plane).
        start_before_max_m: ... and, when the near edge is in view, between 0 and this distance
            before the true near edge (against the run), with ``start_after_tol_m`` of slack onto it.
        start_after_tol_m: see ``start_before_max_m``.
        cell_m: side of the ground-plane cells the observed area is sampled on.
        observe_tol_m, observe_tol_rel: a ramp sample is returned by the sensor when the noisy
            depth at its pixel is within ``observe_tol_m + observe_tol_rel * z`` of its depth.
        profile: traversability profile the truth's verdict is read under; ``None`` = the
            detection's own profile (the run's detector preset).
        version: bumped whenever a rule changes meaning.
    """

    corner_tol_m: float = 0.15
    corner_tol_per_m: float = 0.03
    slope_tol_rad: float = math.radians(2.0)
    width_tol_m: float = 0.20
    heading_tol_rad: float = math.radians(10.0)
    min_coverage: float = 0.70
    min_precision: float = 0.70
    min_visible_fraction: float = 0.25
    edge_visible_min: float = 0.5
    corner_inset_m: float = 0.05
    start_lateral_tol_m: float = 0.20
    start_before_max_m: float = 1.5
    start_after_tol_m: float = 0.10
    cell_m: float = 0.05
    observe_tol_m: float = 0.03
    observe_tol_rel: float = 0.02
    profile: str | None = None
    version: int = 2

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("profile", "version"):
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise WheelsimError(f"ScoringRules.{f.name}: expected a finite non-negative number, got {v!r}")
        for name in ("min_coverage", "min_precision", "min_visible_fraction", "edge_visible_min"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise WheelsimError(f"ScoringRules.{name}: expected a fraction in [0, 1], got {getattr(self, name)!r}")
        if self.cell_m <= 0:
            raise WheelsimError("ScoringRules.cell_m: expected a positive cell size (metres)")
        if self.profile is not None and self.profile not in PROFILES:
            raise WheelsimError(f"ScoringRules.profile: expected None or one of {sorted(PROFILES)}, got {self.profile!r}")

    def corner_tol(self, range_m):
        """Tolerance (metres) at a true point ``range_m`` metres from the camera."""
        return self.corner_tol_m + self.corner_tol_per_m * range_m

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "ScoringRules":
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise WheelsimError(f"ScoringRules: unknown fields {sorted(unknown)}")
        return cls(**d)
