"""sim.laser_kernels: the numba surface normals and the sRGB table give numpy's bytes."""

from __future__ import annotations

import numpy as np
import pytest

from sim.laser import _surface_normals
from sim.laser_kernels import _srgb_numpy, finite_points, srgb_encode, srgb_tables, surface_normals


def _points(rng, H=37, W=53):
    v, u = np.mgrid[0:H, 0:W].astype(np.float64)
    z = 1.0 + 0.3 * np.sin(u / 7.0) + 0.01 * rng.standard_normal((H, W))
    z[rng.random((H, W)) < 0.05] = np.nan  # holes
    z[5:9, 10:20] += 0.4  # a step: the side with the smaller jump is taken
    z[:, 30] = z[:, 31]  # a tie between forward and backward difference
    P = np.stack([(u - W / 2) * z / 500.0, (v - H / 2) * z / 500.0, z], axis=2)
    P[3, 3] = 0.0
    P[3, 4] = 0.0  # a zero-length difference: no normal
    return P


@pytest.mark.parametrize("seed", range(4))
def test_surface_normals_equal_numpy(seed):
    P = _points(np.random.default_rng(seed))
    *got, ok = surface_normals(P)
    assert ok
    want = _surface_normals(P, kernel=False)
    for g, w in zip(got, want):
        assert g.dtype == w.dtype and g.shape == w.shape
        assert g.tobytes() == w.tobytes()
    assert _surface_normals(P)[2].tobytes() == want[2].tobytes()  # the default takes the kernel
    P[2, 2, 1] = -np.inf  # an infinity: the kernel declines, numpy's steps run
    assert not surface_normals(P)[3]
    with np.errstate(invalid="ignore"):
        assert _surface_normals(P)[2].tobytes() == _surface_normals(P, kernel=False)[2].tobytes()


def test_surface_normals_equal_numpy_on_a_rendered_laser_frame():
    from core.frame import depth_to_points
    from sim.laser_scene import build_laser_scene, load_rig
    from sim.render import Renderer

    rig = load_rig("mecanum_robot")
    sc = build_laser_scene(rig)
    intr = rig.intrinsics
    with Renderer(sc.model, intr.width, intr.height) as r:
        depth = r.depth(sc.data, sc.camera)
    P = depth_to_points(depth.astype(np.float32), intr).astype(np.float64)
    P = P @ sc.T_world_cam[:3, :3].T + sc.T_world_cam[:3, 3]
    assert np.isnan(P).any() and np.isfinite(P).any()
    for g, w in zip(surface_normals(np.ascontiguousarray(P))[:3], _surface_normals(P, kernel=False)):
        assert g.tobytes() == w.tobytes()


def test_srgb_encode_equals_the_formula():
    rng = np.random.default_rng(0)
    thr, _ = srgb_tables()
    x = np.concatenate([rng.uniform(-0.1, 1.1, 200_000), rng.uniform(0, 0.004, 50_000), thr,
                        np.nextafter(thr, -np.inf), np.nextafter(thr, np.inf), [0.0, -0.0, 1.0, 0.0031308, np.inf,
                                                                                -np.inf, 1e-300]])
    want = _srgb_numpy(np.clip(x, 0.0, 1.0))
    assert srgb_encode(x).tobytes() == want.tobytes()
    img = rng.uniform(-0.05, 1.05, (48, 64, 3))
    assert srgb_encode(img).tobytes() == _srgb_numpy(np.clip(img, 0.0, 1.0)).tobytes()
    assert srgb_encode(img[:, ::2]).tobytes() == _srgb_numpy(np.clip(img[:, ::2], 0.0, 1.0)).tobytes()
    assert srgb_encode(np.array([0.5, np.nan])) is None  # NaN: numpy's steps decide
    assert srgb_encode(img.astype(np.float16)) is None


def test_srgb_encode_equals_the_formula_in_float32():
    rng = np.random.default_rng(2)
    thr, _ = srgb_tables(np.float32)
    assert thr.dtype == np.float32
    x = np.concatenate([rng.uniform(-0.1, 1.1, 200_000).astype(np.float32), rng.uniform(0, 0.004, 50_000).astype(np.float32),
                        thr, np.nextafter(thr, np.float32(-1)), np.nextafter(thr, np.float32(2)),
                        np.array([0.0, -0.0, 1.0, 0.0031308, np.inf, -np.inf, 1e-30], np.float32)])
    assert x.dtype == np.float32
    assert srgb_encode(x).tobytes() == _srgb_numpy(np.clip(x, 0.0, 1.0)).tobytes()
    img = rng.uniform(-0.05, 1.05, (48, 64, 3)).astype(np.float32)
    assert srgb_encode(img).tobytes() == _srgb_numpy(np.clip(img, 0.0, 1.0)).tobytes()


def test_finite_points_equal_numpy():
    rng = np.random.default_rng(3)
    P = rng.standard_normal((20, 30, 3))
    P[rng.random(P.shape) < 0.1] = np.nan
    P[rng.random(P.shape) < 0.05] = np.inf
    assert np.array_equal(finite_points(P), np.isfinite(P).all(axis=-1))


def test_laser_camera_encode_uses_the_table_and_keeps_its_bytes():
    from sim.laser import LaserCamera

    cam = LaserCamera()
    rng = np.random.default_rng(1)
    img = rng.uniform(-0.05, 1.05, (30, 40, 3))
    assert cam.encode(img).tobytes() == _srgb_numpy(np.clip(img, 0.0, 1.0)).tobytes()
    img[2, 3, 1] = np.nan
    x = np.clip(img, 0.0, 1.0)
    with np.errstate(invalid="ignore"):
        assert cam.encode(img).tobytes() == _srgb_numpy(x).tobytes()



@pytest.mark.parametrize("webcam", [False, True])
def test_composite_laser_band_kernel_keeps_the_image(webcam):
    from sim.laser import LaserCamera, composite_laser
    from sim.laser_scene import build_laser_scene, load_rig
    from sim.render import Renderer

    rig = load_rig("mecanum_robot")
    cam = LaserCamera.webcam() if webcam else LaserCamera()
    rin = cam.render_intrinsics(rig.intrinsics) if webcam else rig.intrinsics
    from dataclasses import replace

    sc = build_laser_scene(replace(rig, intrinsics=rin))
    with Renderer(sc.model, rin.width, rin.height) as r:
        rgb, depth = r.rgb(sc.data, sc.camera), r.depth(sc.data, sc.camera)
    pairs = [(rig.emitter("laser"), sc.T_world_emitter("laser"))]
    out = [composite_laser(rgb, depth, rig.intrinsics, sc.T_world_cam, pairs, sc.caster(), cam, np.random.default_rng(4),
                           render_intrinsics=rin if webcam else None, band_kernel=k) for k in (True, False)]
    assert out[0].lit.any()
    for f in ("rgb", "laser", "lit", "surface"):
        assert getattr(out[0], f).tobytes() == getattr(out[1], f).tobytes(), f
    assert out[0].exposure == out[1].exposure


def test_sheet_band_equals_numpy_on_random_data():
    from sim.laser_kernels import sheet_band

    rng = np.random.default_rng(5)
    P = rng.standard_normal((30, 40, 3)) * 2.0
    P[rng.random((30, 40)) < 0.1] = np.nan
    O = np.array([0.1, -0.2, 0.3])
    rel = P - O
    s, dsdu, dsdv = rng.standard_normal((3, 30, 40)) * 0.02
    dsdu[rng.random((30, 40)) < 0.1] = np.nan
    dsdv[0, 0] = np.inf
    finite = finite_points(P)
    r, se, band = sheet_band(P, O, s, dsdu, dsdv, finite, 0.001, 0.002, 0.7)
    want_r = np.sqrt(np.einsum("...i,...i->...", rel, rel))
    sig = 0.5 * np.sqrt(0.001 ** 2 + (want_r * 0.5 * 0.002) ** 2)
    with np.errstate(over="ignore", invalid="ignore"):
        foot = np.nan_to_num(dsdu ** 2 + dsdv ** 2, nan=0.0)
        want_se = np.sqrt(sig ** 2 + foot * (1.0 / 12.0 + 0.7 ** 2))
    m = finite
    assert r[m].tobytes() == want_r[m].tobytes() and se[m].tobytes() == want_se[m].tobytes()
    assert np.array_equal(band, finite & (np.abs(s) < 4.0 * want_se))
    assert band.any()
