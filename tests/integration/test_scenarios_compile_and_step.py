"""Every catalogued scenario compiles, places the chair on its terrain and steps 1 s cleanly."""

import mujoco
import numpy as np
import pytest

from scenarios.model import catalogue_path, load_catalogue
from sim.scene import build_scene, place_chair, terrain_height, viewpoint_pose

ALL = [s for name in ("table1", "negatives") for s in load_catalogue(catalogue_path(name))]


@pytest.mark.parametrize("scenario", ALL, ids=[s.id for s in ALL])
def test_compiles_and_steps_one_second_without_warnings(scenario):
    scene = build_scene(scenario)
    x, y, yaw = viewpoint_pose(scene)
    place_chair(scene, x, y, yaw)
    z0 = scene.data.qpos[scene.chair_qpos_adr + 2]
    assert abs(z0 - terrain_height(scene, x, y)) < 0.05  # standing on the terrain below it
    for _ in range(int(round(1.0 / scene.model.opt.timestep))):
        mujoco.mj_step(scene.model, scene.data)
    warnings = {mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(scene.data.warning) if w.number}
    assert not warnings, warnings
    assert np.all(np.isfinite(scene.data.qpos))
    # kinematic placement is consistent with the physics: the chair settles by < 3 cm in 1 s
    assert abs(scene.data.qpos[scene.chair_qpos_adr + 2] - z0) < 0.03
