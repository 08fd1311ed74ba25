"""Pool-scene labels against projected geometry; data splits; the box-gated laser pipeline on a
rendered frame with a stripe-like distractor (boxes from the labels, not the CNN)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.errors import WheelsimError


@pytest.fixture(scope="module")
def pool():
    from sim.cnn_scenes import PoolScene

    with PoolScene(640, 480) as p:
        yield p


def test_box_label_is_the_projection_of_the_box(pool):
    from sim.cnn_scenes import FrameConfig, Placement

    l, w, h, x, y = 0.4, 0.5, 0.45, 2.2, 0.2
    cfg = FrameConfig("wheelchair", (Placement("box", x, y, 0.0, (l, w, h), (0.6, 0.45, 0.3)),), emitters=(), noise=False)
    fr = pool.render(cfg, np.random.default_rng(0))
    assert len(fr.objects) == 1 and fr.objects[0].cls == "box"
    rig = pool.scene.rig
    corners = np.array([[x + sx * l / 2, y + sy * w / 2, z] for sx in (-1, 1) for sy in (-1, 1) for z in (0.0, h)])
    T_cb = np.linalg.inv(rig.T_base_cam)
    uv = rig.intrinsics.project(corners @ T_cb[:3, :3].T + T_cb[:3, 3])
    want = (uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max())
    np.testing.assert_allclose(fr.objects[0].box, want, atol=2.0)


def test_slot_overflow_is_a_user_error(pool):
    from sim.cnn_scenes import FrameConfig, Placement

    cfg = FrameConfig("wheelchair", tuple(Placement("wall", 3.0, 0.0) for _ in range(2)))
    with pytest.raises(WheelsimError, match="wall"):
        pool.render(cfg, np.random.default_rng(0))


def test_splits_are_seeded_and_test_variants_are_held_out():
    import colorsys

    from benchmarks.cnn.data import sample_frame

    assert sample_frame(0, "train", 5) == sample_frame(0, "train", 5)
    assert sample_frame(0, "train", 5) != sample_frame(0, "val", 5)
    for split, odd, tex_ok in (("train", 0, {"flat", "checker", "dots"}), ("test", 1, {"flat", "gradient"})):
        for i in range(30):
            for p in sample_frame(0, split, i).placements:
                if p.kind == "mat":
                    continue
                assert p.texture in tex_ok
                h, s, v = colorsys.rgb_to_hsv(*p.colour)
                if s > 0.05:
                    assert int(h * 12 + 1e-9) % 2 == odd


def test_gate_drops_a_stripe_like_distractor_outside_the_box(pool):
    from benchmarks.cnn.cases import cal_params, model_calibs
    from perception.cnn.gated import GateParams, gated_measure
    from perception.cnn.records import Detection, DetectionResult
    from perception.laser import GREEN_532, extract_stripe, measure_obstacles, triangulate
    from sim.cnn_scenes import FrameConfig, Placement

    x_front = 1.25
    cfg = FrameConfig("wheelchair", (Placement("box", x_front + 0.15, 0.25, 0.0, (0.3, 0.4, 0.4), (0.6, 0.45, 0.3)),
                                     # green tape on the floor: its camera rays cross the laser plane at
                                     # x ~ 1.15 m, z ~ 0.11 m, a phantom obstacle if triangulated.
                                     Placement("mat", 1.4, -0.4, 0.0, (0.02, 0.5, 1.0), (0.15, 0.95, 0.2))),
                      lighting="bright_indoor", emitters=("laser",))
    fr = pool.render(cfg, np.random.default_rng(1))
    box = [o for o in fr.objects if o.cls == "box"][0].box
    cal = model_calibs(640, 480)["wheelchair"]
    det = DetectionResult((Detection("box", 0, 0.9, tuple(float(v) for v in box)),), (640, 480))
    g = gated_measure(fr.rgb, det, cal, GateParams(obstacle=cal_params("wheelchair")))
    o = g.obstacles[0]
    assert o.measured and abs(o.distance_m - x_front) < 0.01
    # "Height" is the highest lit point (the paper's T_r): where the sheet meets the front face.
    from sim.cnn_scenes import low_res_rig

    rig = low_res_rig("wheelchair", 640, 480)
    x_e = rig.laser.T_base_emitter[0, 3]
    z_sheet = rig.laser_height * (1.0 - (x_front - x_e) / rig.floor_distance())
    assert abs(o.height_m - z_sheet) < 0.01
    # Without the gate the green tape is triangulated too: an obstacle that does not exist.
    um = measure_obstacles(triangulate(extract_stripe(fr.rgb, GREEN_532), cal.intrinsics, cal.plane), cal.T_base_cam,
                           cal_params("wheelchair"))
    assert any(abs(ob.distance_m - x_front) > 0.05 for ob in um.obstacles)
    # No detections: nothing measured; a wrong image: a user error.
    assert gated_measure(fr.rgb, DetectionResult((), (640, 480)), cal).obstacles == ()
    with pytest.raises(WheelsimError):
        gated_measure(fr.rgb[:100], det, cal)
    assert math.isfinite(o.depth_m)
