"""Closed-loop mecanum drive on the simulated robots: twist tracking, ramps, curb, eq. 20, determinism.

Every number here comes out of the contact physics of the modelled rollers (passive hinges);
the IK only sets the hub speed servos.  Run with ``-s`` to see the measured values, which are
the ones quoted in models/*/README.md:

    MUJOCO_GL=egl .venv/bin/python -m pytest tests/unit/test_mecanum.py -s
    MUJOCO_GL=egl .venv/bin/python -m pytest tests/unit/test_mecanum.py -s -m slow   # speed
"""

from __future__ import annotations

import math
import os
from pathlib import Path
import time

import mujoco
import numpy as np
import pytest

from core.kinematics import BodyTwist, forward_kinematics, integrate
from core.robot import WHEELCHAIR
from core.errors import WheelsimError
from sim.mecanum import MecanumDrive, drive, measure_twist

MODELS = Path(__file__).resolve().parents[2] / "models"
CHAIR = MODELS / "wheelchair" / "scene.xml"
ROBOT = MODELS / "mecanum_robot" / "scene.xml"
TERRAIN = dict(contype=1, conaffinity=1, group=0)  # the terrain convention of models/wheelchair/README.md


def _home(m: mujoco.MjModel) -> mujoco.MjData:
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    return d


def _no_warnings(d: mujoco.MjData) -> None:
    assert all(w.number == 0 for w in d.warning), [(mujoco.mjtWarning(i).name, w.number)
                                                   for i, w in enumerate(d.warning) if w.number]


def _ramp_spec(scene: Path, rise: float, run: float, x0: float, width: float, platform: float = 3.0,
               thickness: float = 0.1) -> mujoco.MjSpec:
    """Scene plus a straight ramp rising along world +x from (x0, 0, 0) to a platform ``rise`` m high.

    The ramp is a box tilted by atan(rise / run) whose top face starts on the floor at x = x0;
    the platform is a box whose top is at z = rise from x = x0 + run on.
    """
    spec = mujoco.MjSpec.from_file(str(scene))
    a = math.atan2(rise, run)
    length = math.hypot(rise, run)
    x_axis = np.array([math.cos(a), 0.0, math.sin(a)])
    z_axis = np.array([-math.sin(a), 0.0, math.cos(a)])
    centre = np.array([x0, 0.0, 0.0]) + 0.5 * length * x_axis - 0.5 * thickness * z_axis
    spec.worldbody.add_geom(name="ramp", type=mujoco.mjtGeom.mjGEOM_BOX, size=[length / 2, width / 2, thickness / 2],
                            pos=centre, quat=[math.cos(-a / 2), 0.0, math.sin(-a / 2), 0.0], **TERRAIN)
    spec.worldbody.add_geom(name="platform", type=mujoco.mjtGeom.mjGEOM_BOX, size=[platform / 2, width / 2, rise / 2],
                            pos=[x0 + run + platform / 2, 0.0, rise / 2], **TERRAIN)
    return spec


def _climb(scene: Path, rise: float, run: float, speed: float, impratio: float | None = None) -> dict:
    """Drive straight at a ramp; return the final height and the slip while all wheels are on the slope."""
    robot_lx = 0.30 if scene == CHAIR else 0.10
    x0 = 1.0 if scene == CHAIR else 0.4
    spec = _ramp_spec(scene, rise, run, x0, width=1.5 if scene == CHAIR else 0.6)
    if impratio is not None:
        spec.option.impratio = impratio
    m = spec.compile()
    d = _home(m)
    rb = MecanumDrive(m)
    x1 = x0 + run
    tr = drive(m, d, rb, [(BodyTwist(speed, 0.0, 0.0), (x1 + 4 * robot_lx) / speed)])
    _no_warnings(d)
    x = tr.pose[:, 0]
    # All four wheels on the slope, clear of both transitions.
    on = (x > x0 + 1.7 * robot_lx) & (x < x1 - 1.7 * robot_lx)
    assert on.sum() > 200
    v_slope = float(tr.twist[on, 0].mean())  # along base x, i.e. along the slope
    rim = float(tr.wheel_speed[on].mean()) * rb.geometry.wheel_radius
    return dict(z=float(tr.z[-1]), x=float(x[-1]), slip=1.0 - v_slope / rim, tracking=1.0 - v_slope / speed,
                lateral=float(np.abs(tr.pose[:, 1]).max()))


# ----------------------------------------------------------------------------------------------
# Twist tracking

TWISTS = {
    "forward": BodyTwist(0.5, 0.0, 0.0),
    "lateral": BodyTwist(0.0, 0.3, 0.0),
    "diagonal": BodyTwist(0.3, 0.3, 0.0),
    "rotation": BodyTwist(0.0, 0.0, 0.5),
    "backward": BodyTwist(-0.5, 0.0, 0.0),
    "combined": BodyTwist(0.4, 0.1, 0.3),
}


@pytest.fixture(scope="module")
def chair_model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(CHAIR))


@pytest.fixture(scope="module")
def robot_model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(ROBOT))


@pytest.mark.parametrize("motion", TWISTS)
@pytest.mark.parametrize("which", ["wheelchair", "mecanum_robot"])
def test_achieved_twist_matches_command(which, motion, chair_model, robot_model):
    m = chair_model if which == "wheelchair" else robot_model
    d = _home(m)
    rb = MecanumDrive(m)
    cmd = TWISTS[motion]
    r = measure_twist(m, d, rb, cmd, settle_s=1.0, window_s=2.0)
    _no_warnings(d)
    a = r.achieved
    print(f"\n{which} {motion}: commanded {cmd.as_array()} achieved [{a.vx:+.4f} {a.vy:+.4f} {a.wz:+.4f}] "
          f"error {100 * r.tracking_error:.2f} % slip {100 * r.slip:.2f} %")
    assert r.tracking_error < 0.05
    # Per component too: each commanded component within 5 %, uncommanded ones near zero.
    c, ach = cmd.as_array(), a.as_array()
    scale = np.array([1.0, 1.0, rb.geometry.rotation_arm])
    for i in range(3):
        if c[i] != 0.0:
            assert abs(ach[i] / c[i] - 1.0) < 0.05
        else:
            assert abs(ach[i]) * scale[i] < 0.01 * np.linalg.norm(c * scale)
    # The chair stays on the ground.
    assert abs(rb.base_z(d)) < 5e-3


def test_rotation_needs_l_plus_r(chair_model):
    """Eq. 16's L + R (half wheelbase + half track) is what the simulated X-configuration rollers obey.

    Commanding the wheel speeds of a turn with the O-configuration arm |L - R| instead gives a
    completely different yaw rate, so the passing test above is evidence for L + R.
    """
    m = chair_model
    rb = MecanumDrive(m)
    g = rb.geometry
    d = _home(m)
    cmd = BodyTwist(0.0, 0.0, 0.5)
    good = measure_twist(m, d, rb, cmd)
    # Wheel speeds for the same yaw rate with the rotation arm |L - R| = 0.02 m.
    arm = abs(g.half_wheelbase - g.half_track)
    w = np.array([-arm, arm, -arm, arm]) * cmd.wz / g.wheel_radius
    d = _home(m)
    d.ctrl[rb.actuator_ids] = w
    for _ in range(int(3.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    bad_wz = rb.body_twist(d).wz
    print(f"\nrotation 0.5 rad/s: with L+R achieved {good.achieved.wz:.4f} rad/s; with |L-R| {bad_wz:.4f} rad/s")
    assert abs(good.achieved.wz / cmd.wz - 1.0) < 0.05
    assert abs(bad_wz / cmd.wz) < 0.2


def test_wheel_command_keeps_direction_at_the_speed_limit(chair_model):
    rb = MecanumDrive(chair_model)
    assert rb.wheel_speed_limit == 20.0
    fast = BodyTwist(3.0, 1.0, 0.0)
    w = rb.wheel_command(fast)
    assert np.max(np.abs(w)) == pytest.approx(20.0)
    achieved = forward_kinematics(rb.geometry, w)
    np.testing.assert_allclose(achieved / np.linalg.norm(achieved), fast.as_array() / np.linalg.norm(fast.as_array()),
                               atol=1e-12)
    assert np.linalg.norm(achieved) < np.linalg.norm(fast.as_array())


def test_missing_names_raise_a_clear_error(chair_model):
    with pytest.raises(WheelsimError, match="chair/base"):
        MecanumDrive(chair_model, prefix="chair/")
    spec = mujoco.MjSpec.from_file(str(CHAIR))
    spec.delete(spec.numeric("wheel_radius"))
    m = spec.compile()
    with pytest.raises(WheelsimError, match="geometry="):
        MecanumDrive(m)
    assert MecanumDrive(m, geometry=WHEELCHAIR).geometry == WHEELCHAIR


# ----------------------------------------------------------------------------------------------
# Ramps and curb

CHAIR_RAMPS = {"1:12": (0.15, 1.8), "1:8": (0.25, 2.0), "1:4 van": (0.40, 1.6)}


@pytest.mark.parametrize("ramp", CHAIR_RAMPS)
def test_wheelchair_climbs_ramps_with_under_one_percent_slip(ramp):
    rise, run = CHAIR_RAMPS[ramp]
    r = _climb(CHAIR, rise, run, speed=0.5)
    print(f"\nwheelchair ramp {ramp} (rise {rise} m): final z {r['z']:.4f} m, slip {100 * r['slip']:.2f} %, "
          f"speed shortfall {100 * r['tracking']:.2f} %, max |y| {r['lateral']:.4f} m")
    assert r["z"] == pytest.approx(rise, abs=0.01)  # on the platform
    assert r["slip"] < 0.01
    assert r["tracking"] < 0.02
    assert r["lateral"] < 0.02


def test_impratio_one_creeps_on_the_van_ramp():
    """With MuJoCo's default impratio 1 the same chair 'slips' several times more (soft-friction creep)."""
    rise, run = CHAIR_RAMPS["1:4 van"]
    r10 = _climb(CHAIR, rise, run, speed=0.5)
    r1 = _climb(CHAIR, rise, run, speed=0.5, impratio=1.0)
    print(f"\n1:4 ramp slip: impratio 10 {100 * r10['slip']:.2f} %, impratio 1 {100 * r1['slip']:.2f} %")
    assert r1["slip"] > 2.0 * r10["slip"]


def test_small_robot_climbs_its_rated_15_degree_incline():
    run = 1.0
    rise = run * math.tan(math.radians(15.0))  # Table 1: max incline 15 deg
    r = _climb(ROBOT, rise, run, speed=0.3)
    print(f"\nsmall robot 15 deg ramp: final z {r['z']:.4f} m (rise {rise:.4f}), slip {100 * r['slip']:.2f} %")
    assert r["z"] == pytest.approx(rise, abs=0.005)
    assert r["slip"] < 0.01


def _drive_at_step(height: float, seconds: float = 6.0) -> tuple[float, float, mujoco.MjData]:
    spec = mujoco.MjSpec.from_file(str(CHAIR))
    x0 = 1.0  # step face
    spec.worldbody.add_geom(name="curb", type=mujoco.mjtGeom.mjGEOM_BOX, size=[1.0, 1.5, height / 2],
                            pos=[x0 + 1.0, 0.0, height / 2], **TERRAIN)
    m = spec.compile()
    d = _home(m)
    tr = drive(m, d, MecanumDrive(m), [(BodyTwist(0.5, 0.0, 0.0), seconds)])
    return float(tr.pose[:, 0].max()), float(tr.z.max()), d


def test_fifteen_centimetre_curb_stops_the_wheelchair():
    x_max, z_max, d = _drive_at_step(0.15)
    _no_warnings(d)
    print(f"\n15 cm curb: base x stops at {x_max:.4f} m (curb face at 1.0 m), max base z {z_max:.4f} m")
    # The footrest (tip x = 0.55 m, 8 cm clearance) meets the curb face first.
    assert x_max < 1.0 - 0.55 + 0.01
    assert z_max < 0.01
    # Control: a 6 cm step, below the footrest clearance, is climbed by the same drive.
    x_max, z_max, d = _drive_at_step(0.06)
    _no_warnings(d)
    print(f"6 cm step: base x reaches {x_max:.4f} m, base z {z_max:.4f} m")
    assert x_max > 2.0 and z_max == pytest.approx(0.06, abs=0.01)


# ----------------------------------------------------------------------------------------------
# Eq. 20 against the simulation; determinism

SEQUENCE = [(BodyTwist(0.4, 0.0, 0.0), 1.0), (BodyTwist(0.4, 0.0, 0.4), 2.0), (BodyTwist(0.0, 0.3, -0.3), 2.0),
            (BodyTwist(0.25, -0.25, 0.0), 1.0), (BodyTwist(0.0, 0.0, 0.0), 1.0)]


def test_eq20_integrates_consistently_with_the_simulation(chair_model):
    m = chair_model
    d = _home(m)
    rb = MecanumDrive(m)
    p0 = rb.pose2d(d)
    tr = drive(m, d, rb, SEQUENCE)
    _no_warnings(d)
    dt = m.opt.timestep
    # Eq. 20 with the twist the physics produced reproduces the simulated path.
    measured = integrate(p0, tr.twist, dt)[1:]
    err = np.hypot(*(measured[:, :2] - tr.pose[:, :2]).T)
    # Eq. 20 with the commanded twist predicts it to within the tracking error (about 1 % per
    # component, which the heading error then levers over the rest of the path).
    predicted = integrate(p0, tr.command, dt)[1:]
    path = float(np.sum(np.hypot(*np.diff(tr.pose[:, :2], axis=0).T)))
    turned = float(np.sum(np.abs(np.diff(tr.pose[:, 2]))))
    perr = float(np.hypot(*(predicted[-1, :2] - tr.pose[-1, :2])))
    therr = abs(predicted[-1, 2] - tr.pose[-1, 2])
    print(f"\neq. 20 vs simulation over {path:.2f} m / {math.degrees(turned):.0f} deg: with measured twist "
          f"max {1000 * err.max():.2f} mm; with commanded twist final {1000 * perr:.1f} mm, "
          f"heading {math.degrees(therr):.2f} deg")
    assert err.max() < 2e-3
    assert np.max(np.abs(measured[:, 2] - tr.pose[:, 2])) < 1e-3
    assert perr < 0.03 * path
    assert therr < 0.03 * turned


def test_same_commands_give_bit_identical_qpos(chair_model):
    runs = []
    for m in (chair_model, chair_model, mujoco.MjModel.from_xml_path(str(CHAIR))):
        d = _home(m)
        drive(m, d, MecanumDrive(m), SEQUENCE[:3])
        runs.append(d.qpos.copy())
    assert np.array_equal(runs[0], runs[1]) and np.array_equal(runs[0], runs[2])
    assert np.linalg.norm(runs[0][:2]) > 0.5  # it did move


# ----------------------------------------------------------------------------------------------
# Speed (printed figures; the floor asserted is far below what is measured)

@pytest.mark.slow
@pytest.mark.parametrize("scene", [CHAIR, ROBOT], ids=["wheelchair", "mecanum_robot"])
def test_simulation_speed(scene):
    m = mujoco.MjModel.from_xml_path(str(scene))
    d = _home(m)
    rb = MecanumDrive(m)
    rb.command(d, BodyTwist(0.3, 0.2, 0.3))
    # Best of three 2 s runs: the machine may be shared, and the best run is the least disturbed.
    n = int(round(2.0 / m.opt.timestep))
    walls = []
    for _ in range(3):
        t = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(m, d)
        walls.append(time.perf_counter() - t)
    stepping = 2.0 / min(walls)
    _no_warnings(d)
    line = f"\n{scene.parent.name}: stepping {stepping:.1f} sim s per wall s (load {os.getloadavg()[0]:.1f})"
    cams = [c for c in ("rgbd", "laser_cam") if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, c) >= 0]
    try:
        r = mujoco.Renderer(m, 480, 640)
    except Exception as e:  # no offscreen GL
        print(line + f" (no render: {e})")
    else:
        try:
            r.enable_depth_rendering()
            every = int(round(1.0 / 30.0 / m.opt.timestep))
            n = int(round(2.0 / m.opt.timestep))
            walls = []
            for _ in range(3):
                t = time.perf_counter()
                for i in range(n):
                    mujoco.mj_step(m, d)
                    if i % every == 0:
                        r.update_scene(d, camera=cams[0])
                        r.render()
                walls.append(time.perf_counter() - t)
            rendering = 2.0 / min(walls)
        finally:
            r.close()
        print(line + f"; with a 640x480 depth render of {cams[0]!r} at 30 Hz {rendering:.2f} sim s per wall s "
              f"(MUJOCO_GL={os.environ.get('MUJOCO_GL')})")
    assert stepping > 1.0
