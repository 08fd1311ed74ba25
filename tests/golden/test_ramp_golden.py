"""Golden outcomes of the incline detector, known from geometry (not from earlier runs).

* the paper preset reproduces the merge failure on a flush 1:12 ramp; the default does not;
* verdicts of hand-picked ramps under both profiles;
* no ramp on flat floor, stairs or walls (analytic, with and without noise);
* rendered MuJoCo frames (``sim.scene`` + ``sim.render``): the detection matches the scene's
  exact ground truth (``sim.truth``), and no ramp on the negatives.
"""

import math
import os

import numpy as np
import pytest

from perception import ramp_synth as rs
from perception.ramp import RampParams, detect_ramps
from perception.ramp.normals import estimate_normals
from perception.ramp.preprocess import prepare
from perception.ramp.segment import cluster

DEFAULT, PAPER = RampParams.default(), RampParams.paper()
SLOPE_1_12 = math.degrees(math.atan(1 / 12))


def _cluster_share(sf, params):
    """Fraction of the ramp's grid cells that share a cluster with most of the floor's."""
    prep = estimate_normals(prepare(sf.frame, params, None), params)
    clusters = cluster(prep, params)
    h, w = prep.shape
    b = params.block_for(sf.frame.intrinsics.width)
    lab = sf.labels[b // 2::b, b // 2::b][:h, :w].reshape(-1)
    ramp_cells = np.count_nonzero((lab == rs.LABEL_RAMP) & prep.nvalid)
    best = 0.0
    for c in clusters:
        n_floor = np.count_nonzero(lab[c] == rs.LABEL_FLOOR)
        n_ramp = np.count_nonzero(lab[c] == rs.LABEL_RAMP)
        if n_floor > 0.5 * np.count_nonzero(lab == rs.LABEL_FLOOR):
            best = max(best, n_ramp / ramp_cells)
    return best


def test_paper_preset_merges_a_flush_1_12_ramp_with_the_floor():
    sf = rs.ramp_scene(slope_deg=SLOPE_1_12, width=1.2, run=2.5, distance=1.0)
    # region growing at smoothness 5 deg puts most of the ramp in the floor's cluster ...
    assert _cluster_share(sf, PAPER) > 0.8
    # ... whose RANSAC plane is the floor: no incline is found
    res = detect_ramps(sf.frame, PAPER)
    assert not res.detections and res.reason == "no_incline_cluster"
    # the default's tilt clustering keeps the ramp apart and measures it
    assert _cluster_share(sf, DEFAULT) == 0.0
    d = detect_ramps(sf.frame, DEFAULT).detections
    assert len(d) == 1 and abs(math.degrees(d[0].slope_rad) - SLOPE_1_12) < 0.1
    # the paper's pipeline works once the ramp is a separate cluster (a finer smoothness)
    fine = detect_ramps(sf.frame, PAPER.with_(smoothness_rad=math.radians(1.0))).detections
    assert len(fine) >= 1 and any(abs(math.degrees(x.slope_rad) - SLOPE_1_12) < 0.2 for x in fine)


def test_default_separates_flush_ramps_of_2_to_10_degrees_with_noise():
    rng = np.random.default_rng(4)
    for slope in (2.0, 3.0, SLOPE_1_12, 7.0, 10.0):
        sf = rs.ramp_scene(slope_deg=slope, width=1.2, run=max(1.2, min(2.5, 0.25 / math.tan(math.radians(slope)))),
                           distance=0.8, noise=True, rng=rng)
        d = detect_ramps(sf.frame, DEFAULT).detections
        assert len(d) == 1, slope
        assert abs(math.degrees(d[0].slope_rad) - slope) < 0.5


@pytest.mark.parametrize("slope,width,cross,paper_reasons,ada_reasons", [
    (SLOPE_1_12 - 0.5, 1.2, 0.0, (), ()),
    (6.0, 1.2, 0.0, (), ("too_steep",)),
    (8.5, 1.2, 0.0, ("too_steep",), ("too_steep",)),
    (3.0, 0.8, 0.0, ("too_narrow",), ("too_narrow",)),
    (4.0, 1.2, 2.0, (), ("cross_slope",)),
])
def test_verdicts(slope, width, cross, paper_reasons, ada_reasons):
    sf = rs.ramp_scene(slope_deg=slope, width=width, run=1.8, distance=0.8, cross_slope_deg=cross)
    for params, want in ((PAPER.with_(segmentation="tilt", require_landing=True, planes_per_cluster=3), paper_reasons),
                         (DEFAULT.with_(profile="paper"), paper_reasons), (DEFAULT, ada_reasons)):
        d = detect_ramps(sf.frame, params).detections
        assert len(d) == 1
        assert d[0].reasons == want and d[0].traversable == (not want)


NEGATIVES = {
    "floor": lambda **k: rs.flat_scene(**k),
    "floor_yawed": lambda **k: rs.flat_scene(yaw_deg=37.0, **k),
    "stairs": lambda **k: rs.stairs_scene(**k),
    "stairs_far": lambda **k: rs.stairs_scene(distance=2.0, riser=0.17, tread=0.28, **k),
    "stairs_oblique": lambda **k: rs.stairs_scene(offset_deg=35.0, **k),
    "wall": lambda **k: rs.wall_scene(**k),
    "wall_near": lambda **k: rs.wall_scene(distance=0.6, **k),
    "wall_leaning_30": lambda **k: rs.wall_scene(lean_deg=30.0, **k),
    "wall_oblique": lambda **k: rs.wall_scene(yaw_deg=40.0, **k),
    "box_on_floor": lambda **k: rs.flat_scene(extra=[rs.box((1.2, -0.3, 0.0), (1.6, 0.3, 0.25))], **k),
}


@pytest.mark.parametrize("name", sorted(NEGATIVES))
def test_negatives_have_no_ramp(name):
    rng = np.random.default_rng(hash(name) % 2**32)
    for noise in (False, True):
        sf = NEGATIVES[name](noise=noise, rng=rng)
        res = detect_ramps(sf.frame, DEFAULT)
        assert not res.detections, (name, noise, [(math.degrees(d.slope_rad), d.width_m) for d in res.detections])
        assert res.reason is not None


def _negative_frames(n: int, seed: int):
    rng = np.random.default_rng(seed)
    names = sorted(NEGATIVES)
    for i in range(n):
        name = names[i % len(names)]
        kw = {}
        if name.startswith("floor"):
            sf = rs.flat_scene(yaw_deg=float(rng.uniform(0, 360)), pitch_deg=float(rng.uniform(20, 40)),
                               roll_deg=float(rng.uniform(-3, 3)), noise=True, rng=rng)
        elif name.startswith("stairs"):
            sf = rs.stairs_scene(steps=int(rng.integers(2, 6)), riser=float(rng.uniform(0.1, 0.19)),
                                 tread=float(rng.uniform(0.25, 0.35)), width=float(rng.uniform(0.8, 2.0)),
                                 distance=float(rng.uniform(0.3, 2.5)), offset_deg=float(rng.uniform(-45, 45)),
                                 noise=True, rng=rng)
        elif name.startswith("wall"):
            sf = rs.wall_scene(distance=float(rng.uniform(0.5, 3.0)), lean_deg=float(rng.uniform(0, 40)),
                               yaw_deg=float(rng.uniform(-60, 60)), noise=True, rng=rng)
        else:
            sf = NEGATIVES[name](noise=True, rng=rng, **kw)
        yield name, sf


@pytest.mark.slow
def test_false_positive_rate_over_240_noisy_negative_frames():
    counts = {"default": 0, "paper": 0}
    n = 240
    per = {}
    for name, sf in _negative_frames(n, seed=99):
        for label, params in (("default", DEFAULT), ("paper", PAPER)):
            fp = bool(detect_ramps(sf.frame, params).detections)
            counts[label] += fp
            per.setdefault((label, name.split("_")[0]), []).append(fp)
    print(f"\nfalse positives over {n} noisy negative frames (floor, stairs, walls, box): "
          f"default {counts['default']} ({100 * counts['default'] / n:.1f}%), paper {counts['paper']} "
          f"({100 * counts['paper'] / n:.1f}%)")
    print("   by kind:", {f"{k[0]}/{k[1]}": f"{sum(v)}/{len(v)}" for k, v in sorted(per.items())})
    assert counts["default"] == 0


# --------------------------------------------------------------------------------------------
# rendered frames (the lead's MuJoCo scenes)

mujoco = pytest.importorskip("mujoco")


def _render(scenario_dict, noise: bool, seed: int = 0):
    os.environ.setdefault("MUJOCO_GL", "egl")
    from scenarios.model import scenario_from_dict
    from sim.render import Renderer
    from sim.scene import build_scene, place_chair, viewpoint_pose
    from sim.sensors import DepthNoise, capture, params_for_condition
    from sim.truth import frame_truth

    sc = scenario_from_dict(scenario_dict, source="test_ramp_golden")
    scene = build_scene(sc)
    place_chair(scene, *viewpoint_pose(scene))
    intr = scene.intrinsics
    nz = DepthNoise(intr, params_for_condition(sc.condition), np.random.SeedSequence([seed, 2])) if noise else None
    with Renderer(scene.model, intr.width, intr.height) as r:
        frame = capture(scene, r, np.random.default_rng(seed), nz, with_rgb=False)
    return frame, frame_truth(scene, frame.T_world_cam)


def _ramp_dict(slope, width=1.2, run=2.0, offset=0.0, distance=0.8, direction="ascending", cross=0.0):
    return {"id": "golden_ramp", "structure": {"kind": "ramp", "ramps": [{
        "slope_deg": slope, "run_m": run, "width_m": width, "top_landing_m": 1.5, "direction": direction,
        "cross_slope_deg": cross}]}, "viewpoint": {"offset_angle_deg": offset, "distance_m": distance}}


@pytest.mark.parametrize("slope,width,run,offset,distance,direction", [
    (SLOPE_1_12, 1.2, 1.5, 0.0, 1.2, "ascending"), (3.0, 1.5, 1.5, 20.0, 1.2, "ascending"),
    (8.0, 0.9, 1.5, -25.0, 1.0, "ascending"), (5.0, 1.2, 1.5, 10.0, 1.0, "descending"),
    (2.5, 1.0, 2.0, 0.0, 1.0, "ascending"), (10.0, 1.3, 1.2, 30.0, 1.2, "ascending"),
])
def test_rendered_exact_frames_match_the_scene_truth(slope, width, run, offset, distance, direction):
    try:
        frame, truth = _render(_ramp_dict(slope, width, run, offset, distance, direction), noise=False)
    except Exception as exc:  # pragma: no cover - no EGL on this machine
        pytest.skip(f"rendering unavailable: {exc}")
    tr = truth.ramps_cam[0]
    res = detect_ramps(frame, DEFAULT)
    assert len(res.detections) == 1, res.reason
    d = res.detections[0]
    assert abs(math.degrees(d.slope_rad - tr.slope)) < 0.3
    assert d.ascending == tr.ascending
    assert abs(d.width_m - tr.width) < 0.03
    intr = frame.intrinsics
    uv = intr.project(tr.corners)
    visible = np.all((uv > 10) & (uv < [intr.width - 10, intr.height - 10]), axis=1) & (np.linalg.norm(tr.corners, axis=1) < 4.0)
    err = np.linalg.norm(d.corners_cam - tr.corners, axis=1)
    assert visible.sum() >= 2  # the viewpoints are chosen so that most of the ramp is in view
    assert np.all(err[visible] < 0.05), (err, visible)
    for prof in ("paper", "ada2010"):
        assert (detect_ramps(frame, DEFAULT.with_(profile=prof)).detections[0].traversable == tr.traversable[prof])


def test_rendered_noisy_frame_slope_within_1_deg():
    try:
        frame, truth = _render(_ramp_dict(SLOPE_1_12, 1.2, 2.0, 15.0, 0.8), noise=True, seed=3)
    except Exception as exc:  # pragma: no cover
        pytest.skip(f"rendering unavailable: {exc}")
    d = detect_ramps(frame, DEFAULT).detections
    assert len(d) == 1 and abs(math.degrees(d[0].slope_rad - truth.ramps_cam[0].slope)) < 1.0


@pytest.mark.parametrize("structure", [
    {"kind": "flat"},
    {"kind": "stairs", "stairs": {"steps": 4, "riser_m": 0.15, "tread_m": 0.3, "width_m": 1.2}},
])
def test_rendered_negatives(structure):
    try:
        frame, _ = _render({"id": "golden_negative", "structure": structure, "expect_ramp": False,
                            "viewpoint": {"distance_m": 0.8}}, noise=True, seed=1)
    except Exception as exc:  # pragma: no cover
        pytest.skip(f"rendering unavailable: {exc}")
    assert not detect_ramps(frame, DEFAULT).detections
