"""The depth sensor model against its own formulas (Nguyen 2012) and determinism."""

import math

import numpy as np
import pytest

from scenarios.model import scenario_from_dict
from sim.render import Renderer
from sim.scene import build_scene, place_chair
from sim.sensors import CONDITIONS, DepthNoise, DepthNoiseParams, axial_sigma, capture, params_for_condition


def _wall_depth(z_wall):
    """Clean depth of a fronto-parallel wall ``z_wall`` m ahead of a level camera."""
    s = scenario_from_dict({
        "id": "wall", "structure": {"kind": "flat"}, "sensor": {"pitch_deg": 0, "mount_x_m": 0.5},
        "obstacles": [{"kind": "wall", "x_m": 0.5 + z_wall + 0.05, "y_m": 0.0, "size_m": [0.1, 8.0, 4.0]}],
    })
    scene = build_scene(s)
    place_chair(scene, 0.0, 0.0, 0.0)
    with Renderer(scene.model, 640, 480) as r:
        depth = r.depth(scene.data, "chair/rgbd_cam")
    return scene, depth


@pytest.mark.parametrize("z", [1.0, 2.0, 3.0])
def test_axial_noise_matches_model_within_10_percent(z):
    scene, clean = _wall_depth(z)
    patch = (slice(140, 340), slice(220, 420))
    assert np.allclose(clean[patch], z, atol=1e-4)
    noise = DepthNoise(scene.intrinsics, DepthNoiseParams(), seed=7)
    rng = np.random.default_rng(3)
    err = np.concatenate([(noise(clean, rng)[patch] - z).ravel() for _ in range(4)])
    err = err[np.isfinite(err)]
    assert len(err) > 100_000
    model = axial_sigma(np.float64(z), 0.0, DepthNoiseParams())
    measured = err.std()
    assert abs(measured / model - 1) < 0.10, (measured, model)
    assert abs(err.mean()) < 0.25 * model  # unbiased


def test_range_limits_and_conditions_drop_more():
    scene, clean = _wall_depth(2.0)
    intr = scene.intrinsics
    valid = {}
    for cond in CONDITIONS:
        n = DepthNoise(intr, params_for_condition(cond), seed=1)
        valid[cond] = np.isfinite(n(clean, np.random.default_rng(0))).mean()
    assert valid["indoor"] > 0.95
    assert valid["indoor"] > valid["outdoor_evening"] > valid["outdoor_noon"] > valid["snow_noon"]
    near = DepthNoise(intr, DepthNoiseParams(min_range_m=2.5), seed=1)
    assert not np.isfinite(near(clean, np.random.default_rng(0))).any()


def test_projector_shadow_left_of_foreground():
    intr_scene, clean = _wall_depth(3.0)
    d = clean.copy()
    d[200:280, 300:380] = 1.0  # a box 1 m away in front of a wall at 3 m
    n = DepthNoise(intr_scene.intrinsics, DepthNoiseParams(), seed=1)
    shadow = n.projector_shadow(np.fmax(d, 0))
    # shadow width f b (1/z1 - 1/z2) = 579.4*0.075*(1 - 1/3) = 29 px, on the left of the box
    row = shadow[240]
    assert row[275:298].all() and not row[240:265].any() and not row[385:].any()


def test_same_seed_same_bytes_other_seed_differs():
    s = scenario_from_dict({"id": "det", "structure": {"kind": "ramp", "ramps": [{"slope_deg": 5, "run_m": 2}]}})
    scene = build_scene(s)
    place_chair(scene, -1.5, 0.0, 0.0)

    def frame(noise_seed, frame_seed):
        noise = DepthNoise(scene.intrinsics, params_for_condition("outdoor_noon"), seed=noise_seed)
        with Renderer(scene.model, 640, 480) as r:
            return capture(scene, r, np.random.default_rng(frame_seed), noise)

    a, b, c = frame(1, 2), frame(1, 2), frame(1, 3)
    assert a.depth.tobytes() == b.depth.tobytes() and a.rgb.tobytes() == b.rgb.tobytes()
    assert a.depth.tobytes() != c.depth.tobytes()
    assert frame(9, 2).depth.tobytes() != a.depth.tobytes()


def test_incidence_term_grows_noise():
    p = DepthNoiseParams()
    assert axial_sigma(2.0, math.radians(60), p) > axial_sigma(2.0, 0.0, p)
    assert axial_sigma(2.0, 0.0, p) == pytest.approx(0.0012 + 0.0019 * 1.6**2)
