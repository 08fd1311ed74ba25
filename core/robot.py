"""Robot dimensions, read from the MJCF models (models/<name>/<name>.xml), so code never repeats them.

Read with ElementTree (no MuJoCo needed): the wheel radius from ``<numeric name="wheel_radius">``,
half wheelbase and half track from the ``fl_wheel`` body position, the front of the footprint
(the wheelchair's footrest tip) from the base's collision boxes. Base frame: x forward, y left,
z up (REP-103), metres.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
import xml.etree.ElementTree as ET

from core.errors import WheelsimError
from core.kinematics import MecanumGeometry

MODELS_DIR = Path(__file__).resolve().parents[1] / "models"


@dataclass(frozen=True)
class RobotDims:
    """Dimensions of one mecanum robot model.

    Attributes:
        name: model folder name.
        geometry: wheel radius, half wheelbase, half track (eq. 16).
        front_x_m: base-x of the front of the collision footprint (wheelchair: footrest tip).
        rear_x_m: base-x of the rear of the collision footprint.
        half_width_m: largest |base-y| of the collision footprint.
    """

    name: str
    geometry: MecanumGeometry
    front_x_m: float
    rear_x_m: float
    half_width_m: float


def _floats(text: str | None, n: int, where: str) -> list[float]:
    try:
        vals = [float(x) for x in (text or "").split()]
    except ValueError:
        vals = []
    if len(vals) != n:
        raise WheelsimError(f"{where}: expected {n} numbers, got {text!r}")
    return vals


@lru_cache(maxsize=None)
def robot_dims(name: str) -> RobotDims:
    """Dimensions of ``models/<name>/<name>.xml``."""
    path = MODELS_DIR / name / f"{name}.xml"
    if not path.is_file():
        raise WheelsimError(f"{path}: robot model missing (expected models/{name}/{name}.xml)")
    root = ET.parse(path).getroot()
    num = root.find(".//numeric[@name='wheel_radius']")
    if num is None:
        raise WheelsimError(f"{path}: expected <numeric name='wheel_radius'>")
    (r,) = _floats(num.get("data"), 1, f"{path}: numeric wheel_radius")
    wheel = root.find(".//body[@name='fl_wheel']")
    if wheel is None:
        raise WheelsimError(f"{path}: expected a body named fl_wheel")
    x, y, _ = _floats(wheel.get("pos"), 3, f"{path}: fl_wheel pos")
    base = root.find(".//body[@name='base']")
    fronts, rears, sides = [], [], []
    for g in base.findall("geom") if base is not None else []:
        if g.get("class") != "collision" or g.get("type") != "box":
            continue
        px, py, _ = _floats(g.get("pos", "0 0 0"), 3, f"{path}: geom {g.get('name')} pos")
        sx, sy, _ = _floats(g.get("size"), 3, f"{path}: geom {g.get('name')} size")
        fronts.append(px + sx)
        rears.append(px - sx)
        sides.append(abs(py) + sy)
    if not fronts:
        raise WheelsimError(f"{path}: expected collision boxes on the base body")
    return RobotDims(name, MecanumGeometry(r, abs(x), abs(y)), max(fronts), min(rears), max(sides))


#: models/wheelchair: rolling radius 0.127 m, wheelbase 0.60 m, track 0.56 m; footrest tip 0.55 m.
WHEELCHAIR_DIMS = robot_dims("wheelchair")
#: models/mecanum_robot (paper Table 1): 80 mm wheels, wheelbase 200 mm, track 180 mm.
SMALL_ROBOT_DIMS = robot_dims("mecanum_robot")
WHEELCHAIR = WHEELCHAIR_DIMS.geometry
SMALL_ROBOT = SMALL_ROBOT_DIMS.geometry
