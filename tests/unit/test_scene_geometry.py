"""The static-scene records (core/scene_geometry.py) and their translation from MuJoCo (sim/scene_geometry.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.errors import WheelsimError
from core.scene_geometry import WORLD, BodyPoses, BodyRecord, GeomRecord, SceneGeometry

TETRA = np.array([[0, 0, 0], [1, 0, 0], [0, 2, 0], [0, 0, 3]], np.float32)
FACES = [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]]


def box(name="b", **kw) -> GeomRecord:
    return GeomRecord(**{"name": name, "type": "box", "size": [1, 2, 3], "T_world_geom": np.eye(4),
                         "rgba": [1, 0, 0, 1], **kw})


@pytest.mark.parametrize("change, field", [
    ({"type": "torus"}, "type"), ({"size": [1, 2]}, "size"), ({"size": [1, np.nan, 3]}, "size"),
    ({"T_world_geom": np.eye(3)}, "T_world_geom"), ({"rgba": [1, 0, 0, 2]}, "rgba"), ({"name": ""}, "name"),
    ({"body": ""}, "body"), ({"type": "mesh"}, "mesh_vertices"), ({"mesh_vertices": TETRA, "mesh_faces": FACES}, "mesh"),
    ({"type": "hfield", "hfield_size": [1, 1, 1, 0]}, "hfield"),
])
def test_a_bad_geom_record_names_the_field(change, field):
    with pytest.raises(WheelsimError, match=field):
        box(**change)


def test_mesh_faces_must_index_the_vertices():
    with pytest.raises(WheelsimError, match="mesh_faces"):
        box(type="mesh", mesh_vertices=TETRA, mesh_faces=[[0, 1, 4]])
    with pytest.raises(WheelsimError, match="hfield_heights"):
        box(type="hfield", hfield_size=[1, 1, 1, 0.1], hfield_heights=np.zeros((1, 4)))


def test_scene_geometry_checks_names_bodies_and_footprint():
    with pytest.raises(WheelsimError, match="unique"):
        SceneGeometry(geoms=(box("a"), box("a")), camera="cam")
    with pytest.raises(WheelsimError, match="robot"):
        SceneGeometry(geoms=(box("a", body="robot"),), camera="cam")
    with pytest.raises(WheelsimError, match="robot_body"):
        SceneGeometry(geoms=(box("a"),), camera="cam", robot_body="chair")
    with pytest.raises(WheelsimError, match="robot_footprint_xy"):
        SceneGeometry(geoms=(box("a"),), camera="cam", robot_footprint_xy=np.zeros((3, 2)))
    with pytest.raises(WheelsimError, match="GeomRecord"):
        SceneGeometry(geoms=({"name": "a"},), camera="cam")
    with pytest.raises(WheelsimError, match=r"BodyPoses.T_world_body: expected \(2, 4, 4\)"):
        BodyPoses(("a", "b"), np.zeros((1, 4, 4)))
    with pytest.raises(WheelsimError, match="world"):
        BodyRecord(WORLD, np.eye(4))


def test_records_round_trip_and_are_read_only():
    g = SceneGeometry(
        geoms=(box("a"), box("m", type="mesh", mesh_vertices=TETRA, mesh_faces=FACES, body="robot"),
               box("h", type="hfield", hfield_size=[1, 0.5, 0.1, 0.01], hfield_heights=np.eye(3))),
        camera="cam", bodies=(BodyRecord("robot", np.eye(4)),), robot_body="robot",
        robot_footprint_xy=[[1, 1], [1, -1], [-1, -1], [-1, 1]])
    back = SceneGeometry.from_dict(g.to_dict())
    assert back.to_dict() == g.to_dict()
    assert back.geoms[1].mesh_faces.dtype == np.int32 and back.geoms[2].hfield_heights.dtype == np.float32
    with pytest.raises(ValueError):
        g.geoms[0].size[0] = 5.0
    with pytest.raises(ValueError):
        g.geoms[1].mesh_vertices[0, 0] = 5.0
    assert g.body("robot").moving and g.geoms[0].body == WORLD


def test_local_aabb_per_type():
    def aabb(**kw):
        c, h = box(**kw).local_aabb()
        return c.tolist(), h.tolist()

    assert aabb() == ([0, 0, 0], [1, 2, 3])
    assert aabb(type="sphere", size=[0.5, 0, 0]) == ([0, 0, 0], [0.5, 0.5, 0.5])
    assert aabb(type="capsule", size=[0.1, 0.4, 0]) == ([0, 0, 0], pytest.approx([0.1, 0.1, 0.5]))
    assert aabb(type="cylinder", size=[0.1, 0.4, 0]) == ([0, 0, 0], [0.1, 0.1, 0.4])
    assert aabb(type="mesh", mesh_vertices=TETRA, mesh_faces=FACES) == ([0.5, 1, 1.5], [0.5, 1, 1.5])
    assert aabb(type="hfield", hfield_size=[2, 1, 0.3, 0.1], hfield_heights=np.zeros((2, 2))) == \
        (pytest.approx([0, 0, 0.1]), pytest.approx([2, 1, 0.2]))


# ------------------------------------------------------------------------------------------------
# translation from a built MuJoCo scene


@pytest.fixture(scope="module")
def built():
    from scenarios.model import catalogue_path, load_catalogue
    from sim.scene import build_scene
    from sim.scene_geometry import scene_geometry

    s = next(s for s in load_catalogue(catalogue_path("table1")) if s.id.startswith("t1_r10_"))  # rough outdoor ramp
    scene = build_scene(s)
    return scene, scene_geometry(scene)


def test_every_geom_is_recorded_with_its_pose_and_body(built):
    scene, g = built
    m, d = scene.model, scene.data
    assert len(g.geoms) == m.ngeom and g.camera == "chair/rgbd_cam" and g.robot_body == "chair/base"
    assert [b.name for b in g.bodies] == ["chair/base"] and not g.body("chair/base").moving
    for i, rec in enumerate(g.geoms):
        assert np.allclose(rec.T_world_geom[:3, 3], d.geom_xpos[i]) and np.allclose(rec.size, m.geom_size[i])
        in_chair = m.body(int(m.geom_bodyid[i])).name.startswith("chair/")
        assert rec.body == ("chair/base" if in_chair else WORLD), rec.name
        if rec.type != "plane":  # the record's box is MuJoCo's own (what the footprint is made of)
            c, h = rec.local_aabb()
            assert np.allclose(np.r_[c, h], m.geom_aabb[i], atol=1e-6), rec.name
    assert {r.type for r in g.geoms} >= {"plane", "box", "mesh", "hfield", "capsule", "cylinder"}
    assert sum(r.group == 2 for r in g.geoms if r.body == "chair/base") > 0
    named = [i for i in range(m.ngeom) if m.geom(i).name]
    assert named and all(g.geoms[i].name == m.geom(i).name for i in named)
    assert all(g.geoms[i].name == f"geom{i}" for i in range(m.ngeom) if not m.geom(i).name)


def test_the_footprint_is_the_chairs_collision_box(built):
    from core.robot import WHEELCHAIR_DIMS

    _, g = built
    fp = g.robot_footprint_xy
    (x0, y0), (x1, y1) = fp.min(axis=0), fp.max(axis=0)
    # It contains the collision boxes core.robot reads (front, rear, half width) and models/wheelchair/
    # README.md's collision footprint (x -0.427..0.55, y +-0.333: boxes and wheels), and is at most a
    # few cm larger (the wheel cylinders' own boxes).
    assert x1 == pytest.approx(WHEELCHAIR_DIMS.front_x_m, abs=1e-6)
    assert -0.427 - 0.05 < x0 <= min(-0.427, WHEELCHAIR_DIMS.rear_x_m)
    assert max(0.333, WHEELCHAIR_DIMS.half_width_m) <= y1 < 0.333 + 0.05 and y0 == -y1


def test_height_field_vertices_lie_on_the_simulated_surface(built):
    """The record's grid convention (row = y, column = x, z = h * elevation) against MuJoCo's own ray cast."""
    import mujoco

    from core.frame import transform_points
    from benchmarks.viz.convert import hfield_mesh

    scene, g = built
    k = next(i for i, r in enumerate(g.geoms) if r.type == "hfield")
    rec = g.geoms[k]
    V, _ = hfield_mesh(rec.hfield_size, rec.hfield_heights)
    nrow, ncol = rec.hfield_heights.shape
    W = transform_points(rec.T_world_geom, V).reshape(nrow, ncol, 3)
    down = -rec.T_world_geom[:3, 2]  # along the geom's -z
    rng = np.random.default_rng(0)
    for i, j in zip(rng.integers(1, nrow - 1, 20), rng.integers(1, ncol - 1, 20)):
        p = W[i, j]
        dist = mujoco.mj_rayHfield(scene.model, scene.data, k, p - 0.5 * down, down)
        assert dist == pytest.approx(0.5, abs=1e-6), (i, j)
    assert np.ptp(rec.hfield_heights) > 0  # a rough surface, so a wrong axis order would show


def test_body_poses_follow_a_moving_prop():
    from scenarios.model import Scenario, catalogue_path, load_catalogue
    from sim.scene import build_scene, set_time
    from sim.scene_geometry import body_poses, scene_geometry

    base = next(s for s in load_catalogue(catalogue_path("negatives")) if s.structure.kind == "flat")
    data = base.model_dump(mode="json")
    data["id"] = "moving_robot"
    data["obstacles"] = [{"kind": "two_wheel_robot", "x_m": 3.0, "y_m": 0.5, "velocity_mps": [0.0, -0.4]}]
    scene = build_scene(Scenario.model_validate(data))
    g = scene_geometry(scene)
    moving = [b for b in g.bodies if b.moving]
    assert len(moving) == 1 and any(r.body == moving[0].name for r in g.geoms)
    p0 = body_poses(scene, g)
    set_time(scene, 1.0)
    p1 = body_poses(scene, g)
    assert p0.names == p1.names == (moving[0].name,)
    assert np.allclose(p1.T_world_body[0][:3, 3] - p0.T_world_body[0][:3, 3], [0, -0.4, 0], atol=1e-9)
    assert np.allclose(p0.T_world_body[0], moving[0].T_world_body)
    assert math.isclose(float(np.linalg.det(p1.T_world_body[0][:3, :3])), 1.0, abs_tol=1e-9)
