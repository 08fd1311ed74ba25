"""The laser sensor model: geometry of the lit pixels, photometry, occlusion, seeding, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.errors import WheelsimError
from core.frame import CameraIntrinsics, depth_to_points
from sim.laser import (DepthMapOcclusion, LaserCamera, LaserEmitter, NoOcclusion, composite_laser, sheet_plane)

INTR = CameraIntrinsics(160, 120, 150.0, 150.0, 79.5, 59.5)


def camera_pose() -> np.ndarray:
    """Optical frame = world frame shifted: camera at the origin looking along world +z."""
    return np.eye(4)


def emitter_below(drop=0.1, tilt_deg=5.0, **kw) -> tuple[LaserEmitter, np.ndarray]:
    """A fan 'drop' m below the camera (world +y is down here), central ray along +z tilted up."""
    t = math.radians(tilt_deg)
    z = np.array([0.0, -math.sin(t), math.cos(t)])  # towards +z, rising (y up is -y)
    x = np.array([1.0, 0.0, 0.0])  # fan spreads sideways
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, (0.0, drop, 0.0)
    return LaserEmitter(T, **kw), T


def wall_depth(z: float) -> np.ndarray:
    return np.full((INTR.height, INTR.width), z, np.float32)


def grey(v=60) -> np.ndarray:
    return np.full((INTR.height, INTR.width, 3), v, np.uint8)


def test_lit_pixels_lie_in_the_sheet():
    em, T = emitter_below()
    img = composite_laser(grey(), wall_depth(1.0), INTR, camera_pose(), [(em, T)], NoOcclusion(),
                          LaserCamera().noiseless(), np.random.default_rng(0))
    O, n = sheet_plane(T)
    P = depth_to_points(wall_depth(1.0), INTR).reshape(-1, 3)[img.lit.reshape(-1)]
    s = (P - O) @ n
    assert img.lit.sum() >= INTR.width and img.lit.any(axis=0).all()  # a line across the whole image
    # lit = within 2 sigma_eff: the sheet's sigma widened by the pixel footprint and the lens PSF
    # (ds/dv = 6.6 mm per pixel on this wall).
    g = 0.0066
    sig_eff = math.sqrt((0.5 * em.half_width(1.0)) ** 2 + g ** 2 * (1 / 12 + LaserCamera().psf_sigma_px ** 2))
    assert np.abs(s).max() <= 2 * sig_eff + 1e-4
    # The stripe row: where the plane meets the wall z = 1, y = drop - tan(tilt) * 1 (and y of the
    # emitter); its image row is cy + fy * y.
    y = 0.1 - math.tan(math.radians(5.0)) * (1.0 - 0.0)
    v_true = INTR.cy + INTR.fy * y
    col = img.laser[:, 40].astype(float)  # the radiance before the camera (no 8-bit effects)
    v_cog = (col * np.arange(INTR.height)).sum() / col.sum()
    assert abs(v_cog - v_true) < 0.02


def test_intensity_falls_with_range_and_incidence():
    em, T = emitter_below(power_w=0.002)
    cam = LaserCamera(auto_exposure=False, exposure=1e-3).noiseless()
    near = composite_laser(grey(), wall_depth(0.6), INTR, camera_pose(), [(em, T)], NoOcclusion(), cam,
                           np.random.default_rng(0))
    far = composite_laser(grey(), wall_depth(1.5), INTR, camera_pose(), [(em, T)], NoOcclusion(), cam,
                          np.random.default_rng(0))
    # Peak radiance ~ P / (fan r) / (sqrt(2 pi) sigma_eff): 1/r and the wider sheet both lower it.
    assert near.laser.max() > 1.5 * far.laser.max()
    # Grazing incidence: a floor (plane y = 0.3) under a fan tilted 8 deg down is lit far more
    # weakly than a facing wall.
    em, T = emitter_below(power_w=0.002, tilt_deg=-8.0)
    v = np.arange(INTR.height, dtype=float)[:, None]
    with np.errstate(divide="ignore"):
        zf = np.where(v > INTR.cy + 1, 0.3 * INTR.fy / (v - INTR.cy), np.nan) * np.ones((1, INTR.width))
    floor = composite_laser(grey(), zf.astype(np.float32), INTR, camera_pose(), [(em, T)], NoOcclusion(), cam,
                            np.random.default_rng(0))
    assert 0 < floor.laser.max() < near.laser.max()


def test_saturation_and_exposure():
    em, T = emitter_below(power_w=0.05)
    dark = composite_laser(grey(5), wall_depth(0.5), INTR, camera_pose(), [(em, T)], NoOcclusion(),
                           LaserCamera().noiseless(), np.random.default_rng(0), ambient_lux=5.0)
    assert dark.rgb[..., 1].max() == 255  # the stripe clips
    assert dark.exposure == pytest.approx(LaserCamera().exposure_range[1])  # auto-exposure at its limit
    bright = composite_laser(grey(200), wall_depth(0.5), INTR, camera_pose(), [(em, T)], NoOcclusion(),
                             LaserCamera().noiseless(), np.random.default_rng(0), ambient_lux=20000.0)
    assert bright.exposure < dark.exposure


def test_noise_is_seeded():
    em, T = emitter_below()
    args = (grey(), wall_depth(1.0), INTR, camera_pose(), [(em, T)], NoOcclusion(), LaserCamera())
    a = composite_laser(*args, np.random.default_rng(7)).rgb
    b = composite_laser(*args, np.random.default_rng(7)).rgb
    c = composite_laser(*args, np.random.default_rng(8)).rgb
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    quiet = (grey(), wall_depth(1.0), INTR, camera_pose(), [(em, T)], NoOcclusion(), LaserCamera().noiseless())
    assert np.array_equal(composite_laser(*quiet, np.random.default_rng(1)).rgb,
                          composite_laser(*quiet, np.random.default_rng(2)).rgb)


def test_depth_map_occlusion_shadows_the_wall_behind_a_blocker():
    em, T = emitter_below(tilt_deg=0.0)
    # The emitter's own view (same frame conventions as the camera): a depth map with a blocker
    # 0.5 m away in its left half.
    emap = wall_depth(1.0).astype(np.float64)
    emap[:, : INTR.width // 2] = 0.5
    # Optical frame of the emitter-view camera: x = fan direction, y = -normal... use the
    # emitter's position with the camera's axes (looking along +z).
    Tv = np.eye(4)
    Tv[:3, 3] = T[:3, 3]
    occ = DepthMapOcclusion(emap, INTR, Tv)
    img = composite_laser(grey(), wall_depth(1.0), INTR, camera_pose(), [(em, T)], occ, LaserCamera().noiseless(),
                          np.random.default_rng(0))
    cols = img.lit.any(axis=0)
    # Camera pixels whose wall point is behind the blocker (x < 0 as seen from the emitter) are dark.
    assert not cols[: INTR.width // 2 - 2].any() and cols[INTR.width // 2 + 2:].all()


def test_fan_angle_limits_the_line():
    em, T = emitter_below(fan_angle_rad=math.radians(20.0))
    img = composite_laser(grey(), wall_depth(1.0), INTR, camera_pose(), [(em, T)], NoOcclusion(),
                          LaserCamera().noiseless(), np.random.default_rng(0))
    cols = np.flatnonzero(img.lit.any(axis=0))
    half = math.tan(math.radians(10.0)) * 1.0 * INTR.fx  # +-10 deg at 1 m
    assert abs((cols.max() - cols.min()) - 2 * half) < 4


def test_validation_errors():
    em, T = emitter_below()
    with pytest.raises(WheelsimError):
        composite_laser(grey()[:10], wall_depth(1.0), INTR, camera_pose(), [(em, T)], NoOcclusion(), LaserCamera(),
                        np.random.default_rng(0))
    with pytest.raises(WheelsimError):
        composite_laser(grey(), wall_depth(1.0)[:10], INTR, camera_pose(), [(em, T)], NoOcclusion(), LaserCamera(),
                        np.random.default_rng(0))
    with pytest.raises(WheelsimError):
        LaserEmitter(np.eye(4), fan_angle_rad=4.0)
    with pytest.raises(WheelsimError):
        LaserEmitter(np.eye(3))
    bad = np.eye(4)
    bad[0, 0] = 2.0
    with pytest.raises(WheelsimError):
        LaserEmitter(bad)
    with pytest.raises(WheelsimError):
        LaserCamera(exposure_range=(1.0, 0.5))
    assert LaserEmitter.from_dict(em.to_dict()).power_w == em.power_w


def test_srgb_codec_round_trips():
    cam = LaserCamera()
    v = np.arange(256, dtype=np.uint8)
    assert np.array_equal(cam.encode(cam.decode(v)), v)
