"""core/kinematics.py: eq. 16 (mecanum IK) and eq. 20 (state transition), hand-computed targets.

The physics side of the same conventions (the simulated wheelchair really moves the way these
matrices say) is in tests/unit/test_mecanum.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.robot import SMALL_ROBOT, WHEELCHAIR
from core.kinematics import (WHEEL_ORDER, BodyTwist, MecanumGeometry, Pose2D,
                                forward_kinematics, ik_matrix, ik_matrix_world, integrate, inverse_kinematics,
                                state_transition)
from core.errors import WheelsimError

# Contact-roller axis (ground plane, base frame) of each wheel for 45 deg rollers in X
# configuration seen from above: the upper rollers form an X, so the lower (contact) rollers,
# mirrored front-to-back, point along (1, -1) on FL and RR and along (1, 1) on FR and RL.
X_CONFIG_AXES = {"fl": (1.0, -1.0), "fr": (1.0, 1.0), "rl": (1.0, 1.0), "rr": (1.0, -1.0)}
# The other arrangement (O seen from above), to show the test tells them apart.
O_CONFIG_AXES = {"fl": (1.0, 1.0), "fr": (1.0, -1.0), "rl": (1.0, -1.0), "rr": (1.0, 1.0)}


def _wheel_positions(g: MecanumGeometry) -> dict[str, np.ndarray]:
    lx, ly = g.half_wheelbase, g.half_track
    return {"fl": np.array([lx, ly]), "fr": np.array([lx, -ly]), "rl": np.array([-lx, ly]), "rr": np.array([-lx, -ly])}


def _rows_from_roller_geometry(g: MecanumGeometry, axes: dict) -> np.ndarray:
    """IK rows from first principles: the contact roller transmits only the velocity along its axis.

    The ground-contact point of a wheel at p moves with v + wz z x p; the rim under the hub moves
    backwards at r * omega relative to the hub; no slip along the roller axis a gives
    r omega (x . a) = (v + wz z x p) . a, linear in (vx, vy, wz).
    """
    rows = []
    for w in WHEEL_ORDER:
        a = np.array(axes[w]) / math.sqrt(2.0)
        p = _wheel_positions(g)[w]
        # Contact-point velocity per unit vx, vy, wz: (1,0), (0,1), z x p = (-py, px).
        cols = [np.array([1.0, 0.0]), np.array([0.0, 1.0]), np.array([-p[1], p[0]])]
        rows.append([c @ a / (a[0] * g.wheel_radius) for c in cols])
    return np.array(rows)


def eq16_as_printed(theta: float, g: MecanumGeometry) -> np.ndarray:
    """Seed paper 001, eq. 16, transcribed from shared/seeds/001 exactly as printed."""
    s, c, k = math.sin(theta), math.cos(theta), g.half_wheelbase + g.half_track
    return np.array([[s + c, -s + c, -k],
                     [s - c, -s - c, k],
                     [s - c, s + c, -k],
                     [-s - c, s - c, k]]) / g.wheel_radius


@pytest.mark.parametrize("g", [WHEELCHAIR, SMALL_ROBOT], ids=["wheelchair", "small_robot"])
def test_ik_rows_are_x_configuration_with_l_plus_r(g):
    """Eq. 16's rows for X-configuration rollers, L + R = half wheelbase + half track."""
    derived = _rows_from_roller_geometry(g, X_CONFIG_AXES)
    np.testing.assert_allclose(ik_matrix(g), derived, rtol=0, atol=1e-12)
    # Rotation column: -(L+R), +(L+R), -(L+R), +(L+R), over r.
    k = g.half_wheelbase + g.half_track
    np.testing.assert_allclose(ik_matrix(g)[:, 2], np.array([-k, k, -k, k]) / g.wheel_radius, atol=1e-12)
    # The O arrangement would give |L - R| instead: this test distinguishes the two.
    o_rows = _rows_from_roller_geometry(g, O_CONFIG_AXES)
    np.testing.assert_allclose(np.abs(o_rows[:, 2]), abs(g.half_wheelbase - g.half_track) / g.wheel_radius, atol=1e-12)
    assert not np.allclose(o_rows, ik_matrix(g))


def test_ik_hand_computed_wheelchair():
    r, k = 0.127, 0.30 + 0.28
    np.testing.assert_allclose(inverse_kinematics(WHEELCHAIR, BodyTwist(0.5, 0.0, 0.0)), [0.5 / r] * 4)
    np.testing.assert_allclose(inverse_kinematics(WHEELCHAIR, BodyTwist(0.0, 0.3, 0.0)),
                               np.array([-0.3, 0.3, 0.3, -0.3]) / r)
    np.testing.assert_allclose(inverse_kinematics(WHEELCHAIR, BodyTwist(0.0, 0.0, 1.0)),
                               np.array([-k, k, -k, k]) / r)
    np.testing.assert_allclose(inverse_kinematics(WHEELCHAIR, [0.2, 0.1, 0.5]),
                               np.array([0.2 - 0.1 - 0.5 * k, 0.2 + 0.1 + 0.5 * k,
                                         0.2 + 0.1 - 0.5 * k, 0.2 - 0.1 + 0.5 * k]) / r)


def test_ik_sign_checks():
    """Forward: all wheels forward.  Strafe left: FL, RR back, FR, RL forward.  Turn left (CCW): left side back."""
    fwd = inverse_kinematics(SMALL_ROBOT, BodyTwist(vx=1.0))
    assert np.all(fwd > 0)
    left = dict(zip(WHEEL_ORDER, inverse_kinematics(SMALL_ROBOT, BodyTwist(vy=1.0))))
    assert left["fl"] < 0 and left["rr"] < 0 and left["fr"] > 0 and left["rl"] > 0
    ccw = dict(zip(WHEEL_ORDER, inverse_kinematics(SMALL_ROBOT, BodyTwist(wz=1.0))))
    assert ccw["fl"] < 0 and ccw["rl"] < 0 and ccw["fr"] > 0 and ccw["rr"] > 0
    back = inverse_kinematics(SMALL_ROBOT, BodyTwist(vx=-1.0))
    assert np.all(back < 0)


def test_eq16_as_printed_agrees_only_in_its_rotation_column():
    """Records what the seed text's eq. 16 gets right and wrong (see core/kinematics.py).

    Right: the 1/r factor, the wheel numbering FL, FR, RL, RR implied by the rotation column
    (-, +, -, +) and its L + R.  Wrong: at theta = 0 rows 2 and 4 are equal, so the printed
    matrix has rank 2 and cannot be an inverse kinematics of a 3-DOF base.
    """
    P = eq16_as_printed(0.0, WHEELCHAIR)
    np.testing.assert_allclose(P[:, 2], ik_matrix(WHEELCHAIR)[:, 2])
    np.testing.assert_allclose(P[1], P[3])
    assert np.linalg.matrix_rank(P) == 2
    assert np.linalg.matrix_rank(ik_matrix(WHEELCHAIR)) == 3
    # The twist the printed matrix maps to zero wheel speed: a strafe with a turn.
    k = WHEELCHAIR.rotation_arm
    np.testing.assert_allclose(P @ np.array([0.0, k, 1.0]), 0.0, atol=1e-12)
    assert np.linalg.norm(ik_matrix(WHEELCHAIR) @ np.array([0.0, k, 1.0])) > 1.0


@pytest.mark.parametrize("theta", [0.0, 0.3, math.pi / 2, -2.0, math.pi])
def test_world_frame_ik(theta):
    Jw = ik_matrix_world(WHEELCHAIR, theta)
    c, s = math.cos(theta), math.sin(theta)
    k, r = WHEELCHAIR.rotation_arm, WHEELCHAIR.wheel_radius
    expected = np.array([[c + s, s - c, -k], [c - s, s + c, k], [c - s, s + c, -k], [c + s, s - c, k]]) / r
    np.testing.assert_allclose(Jw, expected, atol=1e-12)
    # Moving along the heading in the world = driving straight ahead in the base frame.
    straight = ik_matrix(WHEELCHAIR) @ np.array([1.0, 0.0, 0.0])
    np.testing.assert_allclose(Jw @ np.array([c, s, 0.0]), straight, atol=1e-12)


def test_forward_kinematics_inverts_ik():
    rng = np.random.default_rng(np.random.SeedSequence([16, 20]))
    tw = rng.normal(size=(50, 3))
    for g in (WHEELCHAIR, SMALL_ROBOT):
        np.testing.assert_allclose(forward_kinematics(g, inverse_kinematics(g, tw)), tw, atol=1e-12)
        J = ik_matrix(g)
        w = rng.normal(size=4)
        np.testing.assert_allclose(forward_kinematics(g, w), np.linalg.lstsq(J, w, rcond=None)[0], atol=1e-12)


def test_state_transition_hand_computed():
    # Heading +90 deg: body forward is world +y, body left is world -x.
    p = state_transition(Pose2D(1.0, 2.0, math.pi / 2), BodyTwist(0.5, 0.2, 0.1), 0.1)
    np.testing.assert_allclose(p, [1.0 - 0.02, 2.0 + 0.05, math.pi / 2 + 0.01], atol=1e-12)
    p = state_transition([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], 0.5)
    np.testing.assert_allclose(p, [0.5, 0.0, 0.0])
    # Vectorised over poses.
    P = state_transition(np.zeros((3, 3)) + [[0, 0, 0], [0, 0, math.pi], [0, 0, -math.pi / 2]], [1.0, 0.0, 0.0], 1.0)
    np.testing.assert_allclose(P[:, :2], [[1, 0], [-1, 0], [0, -1]], atol=1e-12)


def test_integrate_converges_to_the_exact_arc():
    """Eq. 20 (forward Euler) along a constant twist tends to the exact circular arc, error O(dt)."""
    v, vy, w, T = 0.4, 0.1, 0.5, 4.0
    # Exact: the body velocity rotates with theta; integrate analytically.
    th = w * T
    ex = (v * math.sin(th) + vy * (math.cos(th) - 1.0)) / w
    ey = (v * (1.0 - math.cos(th)) + vy * math.sin(th)) / w
    errs = []
    for n in (400, 4000):
        poses = integrate(Pose2D(), np.tile([v, vy, w], (n, 1)), T / n)
        assert poses.shape == (n + 1, 3)
        np.testing.assert_allclose(poses[-1, 2], th, atol=1e-12)
        errs.append(math.hypot(poses[-1, 0] - ex, poses[-1, 1] - ey))
    assert errs[1] < 5e-4  # 1.7 m of path at dt = 1 ms
    assert 8.0 < errs[0] / errs[1] < 12.0  # first order: ten times the steps, a tenth of the error


@pytest.mark.parametrize("bad", [[1.0, 2.0], np.zeros((2, 4)), [np.nan, 0.0, 0.0], 3.0])
def test_bad_twists_raise(bad):
    with pytest.raises(WheelsimError):
        inverse_kinematics(WHEELCHAIR, bad)


def test_bad_inputs_raise():
    with pytest.raises(WheelsimError, match="wheel_radius"):
        MecanumGeometry(0.0, 0.3, 0.28)
    with pytest.raises(WheelsimError, match="half_track"):
        MecanumGeometry(0.1, 0.3, float("nan"))
    with pytest.raises(WheelsimError, match="dt"):
        state_transition(Pose2D(), BodyTwist(), 0.0)
    with pytest.raises(WheelsimError):
        forward_kinematics(WHEELCHAIR, [1.0, 2.0, 3.0])
    with pytest.raises(WheelsimError):
        BodyTwist(vx=float("inf"))
    with pytest.raises(WheelsimError):
        integrate(Pose2D(), [1.0, 0.0, 0.0], 0.1)


def test_records_round_trip():
    assert MecanumGeometry.from_dict(WHEELCHAIR.to_dict()) == WHEELCHAIR
    t = BodyTwist(0.1, -0.2, 0.3)
    assert BodyTwist.from_dict(t.to_dict()) == t
    assert BodyTwist.from_array(t.as_array()) == t
    assert Pose2D.from_array(Pose2D(1.0, 2.0, 3.0).as_array()) == Pose2D(1.0, 2.0, 3.0)
