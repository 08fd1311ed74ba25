"""The typed vocabulary of an experiment: a :class:`Scenario` and its parts.

Scenarios are written in YAML with degrees (the edge); every angle is converted to radians by
the ``*_rad`` properties, which is what the rest of wheelsim reads. Validation errors are turned
into :class:`core.errors.WheelsimError` naming the file, the field and what was expected.

Viewpoint definition (what Table I's columns mean)
--------------------------------------------------
``offset_angle_deg``: the horizontal angle between the chair's heading and the ramp's direction of
travel (the run direction seen from the near edge). 0 = the chair faces straight along the run
(up an ascending ramp, down a descending one); 90 = the chair looks across the ramp. The chair
always looks at the near-edge centre; positive angles put the chair to the right of the run
axis (seen along the run), looking left-ish.

``distance_m``: the horizontal distance from the front of the chair's footprint (the footrest tip,
on the chair's centre line) to the centre of the ramp's near edge. 0.0 = the footrest touches the
near edge line.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from core.errors import WheelsimError

Conditions = Literal["indoor", "outdoor_evening", "outdoor_noon", "snow_noon"]
Lighting = Literal["bright_indoor", "dark_indoor", "outdoor_day", "outdoor_evening"]
Colour = Annotated[tuple[float, float, float], Field(description="RGB in 0..1")]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class RampSpec(_Model):
    """A straight rectangular ramp (world geometry).

    The ramp rises ``rise_m`` over a horizontal run ``run_m``; give either ``slope_deg`` or
    ``rise_m`` (with ``run_m``). ``direction`` is as seen from the chair: ``ascending`` means the
    chair stands at the bottom; ``descending`` means the chair stands on the top landing.
    """

    kind: Literal["ramp", "van_ramp", "curb_ramp"] = "ramp"
    run_m: float = Field(3.0, gt=0.2, le=20.0, description="horizontal length of the sloped part")
    width_m: float = Field(1.2, gt=0.1, le=10.0)
    slope_deg: float | None = Field(None, gt=0.0, lt=45.0)
    rise_m: float | None = Field(None, gt=0.0, le=3.0)
    cross_slope_deg: float = Field(0.0, ge=-10.0, le=10.0, description="roll of the ramp about its run axis")
    direction: Literal["ascending", "descending"] = "ascending"
    top_landing_m: float = Field(1.5, ge=0.0, le=10.0, description="length of the level landing at the top")
    bottom_landing_m: float = Field(0.0, ge=0.0, le=10.0, description="raised bottom landing (0 = floor)")
    sides: Literal["open", "walls", "curbs"] = "open"
    side_height_m: float = Field(0.9, gt=0.0, le=3.0, description="height of walls (or curbs, capped at 0.1 m)")
    colour: Colour = (0.62, 0.62, 0.60)
    roughness_m: float = Field(0.0, ge=0.0, le=0.05, description="RMS height of surface bumps (0 = smooth)")
    flare_slope: float = Field(0.1, gt=0.0, le=0.5, description="curb ramp only: flare slope (ADA 406.3: 1:10)")
    yaw_deg: float = Field(0.0, ge=-360, le=360, description="world heading of the run direction (bottom->top)")

    @model_validator(mode="after")
    def _slope_given(self):
        if (self.slope_deg is None) == (self.rise_m is None):
            raise ValueError("give exactly one of slope_deg or rise_m")
        return self

    @property
    def slope_rad(self) -> float:
        if self.slope_deg is not None:
            return math.radians(self.slope_deg)
        return math.atan2(self.rise_m, self.run_m)

    @property
    def rise(self) -> float:
        return self.rise_m if self.rise_m is not None else self.run_m * math.tan(math.radians(self.slope_deg))

    @property
    def yaw_rad(self) -> float:
        return math.radians(self.yaw_deg)

    @property
    def cross_slope_rad(self) -> float:
        return math.radians(self.cross_slope_deg)


class StairsSpec(_Model):
    """A straight flight of stairs going up away from the chair (or down when ``descending``)."""

    steps: int = Field(3, ge=1, le=20)
    riser_m: float = Field(0.16, gt=0.02, le=0.4)
    tread_m: float = Field(0.28, gt=0.1, le=1.0)
    width_m: float = Field(1.2, gt=0.2, le=10.0)
    direction: Literal["ascending", "descending"] = "ascending"
    colour: Colour = (0.55, 0.5, 0.45)
    yaw_deg: float = 0.0


class ObstacleSpec(_Model):
    """An obstacle placed on the floor. ``x_m``/``y_m`` are world coordinates of its centre."""

    kind: Literal["box", "shoe", "human", "u_block", "t_block", "two_wheel_robot", "wall", "sloped_wall"]
    x_m: float
    y_m: float
    yaw_deg: float = 0.0
    size_m: tuple[float, float, float] = Field((0.4, 0.3, 0.3), description="length, width, height")
    colour: Colour = (0.6, 0.45, 0.3)
    lean_deg: float = Field(0.0, ge=-80, le=80, description="sloped_wall only: tilt from vertical")
    velocity_mps: tuple[float, float] = Field((0.0, 0.0), description="two_wheel_robot only: world (vx, vy)")


class StructureSpec(_Model):
    """What stands in the scene. A ``flat`` structure has no ramp (a negative)."""

    kind: Literal["ramp", "van", "curb_ramp", "stairs", "flat"] = "ramp"
    ramps: tuple[RampSpec, ...] = ()
    stairs: StairsSpec | None = None
    van_floor_height_m: float = Field(0.55, gt=0.1, le=1.5)
    van_ramp_side: Literal["rear", "side"] = Field("rear", description="van: ramp deployed at the rear or the side door")

    @model_validator(mode="after")
    def _consistent(self):
        if self.kind in ("ramp", "van", "curb_ramp") and not self.ramps:
            raise ValueError(f"structure kind {self.kind!r} needs at least one entry in 'ramps'")
        if self.kind == "stairs" and self.stairs is None:
            raise ValueError("structure kind 'stairs' needs a 'stairs' entry")
        return self


class ViewpointSpec(_Model):
    """Where the chair stands relative to the first ramp (see the module docstring)."""

    offset_angle_deg: float = Field(0.0, ge=-90.0, le=90.0)
    distance_m: float = Field(1.0, ge=0.0, le=10.0)
    jitter_xy_m: float = Field(0.03, ge=0.0, le=0.5, description="per-frame SD of the chair position (driving)")
    jitter_yaw_deg: float = Field(1.5, ge=0.0, le=20.0, description="per-frame SD of the chair heading")

    @property
    def offset_angle_rad(self) -> float:
        return math.radians(self.offset_angle_deg)


class SensorSpec(_Model):
    """RGB-D camera mount on the chair (base frame: x forward, y left, z up, origin at ground)."""

    preset: Literal["xtion_pro"] = "xtion_pro"
    width: int = Field(640, ge=16, le=4096)
    height: int = Field(480, ge=16, le=4096)
    fovy_deg: float = Field(45.0, gt=5.0, lt=170.0)
    mount_x_m: float = Field(0.52, ge=-1.0, le=1.0, description="front mast (models/wheelchair)")
    mount_y_m: float = Field(0.0, ge=-1.0, le=1.0)
    mount_z_m: float = Field(1.00, gt=0.1, le=2.5)
    pitch_deg: float = Field(25.0, ge=-10.0, le=90.0, description="downward pitch of the optical axis")
    noise: bool = True

    @property
    def pitch_rad(self) -> float:
        return math.radians(self.pitch_deg)

    @property
    def fovy_rad(self) -> float:
        return math.radians(self.fovy_deg)


class Scenario(_Model):
    """One experiment: structure, viewpoint, environment, sensor, frame count, seed."""

    id: str = Field(pattern=r"^[A-Za-z0-9_.\-]+$")
    description: str = ""
    structure: StructureSpec
    obstacles: tuple[ObstacleSpec, ...] = ()
    viewpoint: ViewpointSpec = ViewpointSpec()
    sensor: SensorSpec = SensorSpec()
    condition: Conditions = "indoor"
    lighting: Lighting = "bright_indoor"
    floor_colour: Colour = (0.45, 0.45, 0.47)
    frames: int = Field(15, ge=1, le=10000)
    seed: int = Field(0, ge=0)
    table_row: int | None = Field(None, description="row of the first paper's Table I (1-21), if any")
    expect_ramp: bool = Field(True, description="False for negatives: any ramp reported is a false positive")
    paper: tuple[int, float, int, float] | None = Field(
        None, description="published Table I values for this row: TP#, TP%, FP#, FP%")

    @model_validator(mode="after")
    def _negatives(self):
        if self.structure.kind in ("flat", "stairs") and self.expect_ramp:
            object.__setattr__(self, "expect_ramp", False)
        return self


class Catalogue(_Model):
    scenarios: tuple[Scenario, ...]
    geometries: dict = Field(default_factory=dict, description="YAML anchors reused by the scenarios")

    @model_validator(mode="after")
    def _unique(self):
        seen: set[str] = set()
        for s in self.scenarios:
            if s.id in seen:
                raise ValueError(f"duplicate scenario id {s.id!r}")
            seen.add(s.id)
        return self


def _format_validation(exc: ValidationError, source: str) -> str:
    parts = []
    for err in exc.errors():
        loc = ".".join(str(x) for x in err["loc"]) or "(top level)"
        parts.append(f"{source}: field '{loc}': {err['msg']} (got {err.get('input')!r})")
    return "; ".join(parts)


def scenario_from_dict(data: dict, source: str = "<dict>") -> Scenario:
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise WheelsimError(_format_validation(exc, source)) from None


CATALOGUE_DIR = Path(__file__).resolve().parent / "catalogue"


def read_yaml(path: Path):
    """The parsed YAML of a catalogue file; WheelsimError naming the file when it cannot be read."""
    try:
        text = path.read_text()
    except OSError as exc:
        raise WheelsimError(f"{path}: cannot read scenario catalogue ({exc.strerror})") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise WheelsimError(f"{path}: not valid YAML: {exc}") from None


def catalogue_path(name: str) -> Path:
    """Path of a built-in catalogue (``table1``, ``negatives``) or of a YAML file given by path."""
    p = Path(name)
    if p.suffix in (".yaml", ".yml"):
        return p
    return CATALOGUE_DIR / f"{name}.yaml"


def load_catalogue(path: str | Path) -> tuple[Scenario, ...]:
    """Load a YAML catalogue ``{scenarios: [...]}``; errors name the file and the field."""
    path = Path(path)
    data = read_yaml(path)
    if not isinstance(data, dict) or "scenarios" not in data:
        raise WheelsimError(f"{path}: expected a mapping with a top-level 'scenarios' list")
    try:
        return Catalogue.model_validate(data).scenarios
    except ValidationError as exc:
        raise WheelsimError(_format_validation(exc, str(path))) from None
