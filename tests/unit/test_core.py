"""core/: robot dimensions read from the models, the one traversability rule, the seeding rules."""

import math

import numpy as np
import pytest

from core.errors import WheelsimError
from core.robot import SMALL_ROBOT_DIMS, WHEELCHAIR_DIMS
from core.seeding import frame_seed, noise_bank_seed, rng, scene_seed
from core.traversability import PROFILES, traversability


def test_robot_dims_match_the_model_readmes():
    # models/wheelchair/README.md: wheel radius 0.127, wheelbase 0.60, track 0.56, footrest tip x 0.55,
    # rear -0.427, half width 0.333 (the footprint table).
    g = WHEELCHAIR_DIMS.geometry
    assert (g.wheel_radius, g.half_wheelbase, g.half_track) == (0.127, 0.30, 0.28)
    assert WHEELCHAIR_DIMS.front_x_m == pytest.approx(0.55)
    # models/mecanum_robot/README.md (paper Table 1): 80 mm wheels, wheelbase 200 mm, track 180 mm.
    s = SMALL_ROBOT_DIMS.geometry
    assert (s.wheel_radius, s.half_wheelbase, s.half_track) == (0.040, 0.100, 0.090)


@pytest.mark.parametrize("slope_deg,width,cross_deg,paper,ada", [
    (7.13, 1.2, 0.0, False, False),                   # paper: strict at theta_max
    (7.12, 1.2, 0.0, True, False),
    (math.degrees(math.atan(1 / 12)), 0.9144, 0.0, False, True),  # ADA: inclusive at 1:12 and 36 in; paper: narrow
    (4.0, 0.915, 0.0, False, True),                   # paper: strict at w_min
    (4.0, 1.2, math.degrees(math.atan(1 / 48)) + 0.01, True, False),
    (-4.0, 1.2, -0.5, True, True),                    # descending: the sign is ignored
])
def test_one_rule_for_both_profiles(slope_deg, width, cross_deg, paper, ada):
    got = {p: traversability(math.radians(slope_deg), width, math.radians(cross_deg), p)[0] for p in PROFILES}
    assert got == {"paper": paper, "ada2010": ada}


def test_unknown_profile_is_a_clear_error():
    with pytest.raises(WheelsimError, match="profile.*ada2010"):
        traversability(0.1, 1.0, 0.0, "ada")


def test_seeding_rules():
    a = rng(3, "row_01", 4).random(5)
    assert np.array_equal(a, rng(3, "row_01", 4).random(5))
    assert not np.array_equal(a, rng(3, "row_01", 5).random(5))
    assert list(noise_bank_seed(1, "s").generate_state(2)) != list(frame_seed(1, "s", 0).generate_state(2))
    assert scene_seed(7).generate_state(1)[0] == np.random.SeedSequence([7, 0xC0FFEE]).generate_state(1)[0]
    with pytest.raises(WheelsimError, match="non-negative"):
        rng(-1)
    with pytest.raises(WheelsimError, match="bool"):
        rng(True)
