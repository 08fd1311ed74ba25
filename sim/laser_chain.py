"""The laser camera's image chain after the light transport (:func:`form_image`): texture, glow,
speckle, motion, defocus, distortion, antialias, exposure, Bayer, noise, JPEG, in that order (the
stages and their sources: :mod:`sim.laser_camera`, whose ``CameraModel`` and ``LaserCamera`` it
takes; re-exported there).
"""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np

from core.errors import WheelsimError
from core.frame import CameraIntrinsics
from sim.laser_kernels import finite_points
from sim.laser_optics import (DEMOSAIC_RGGB, apply_defocus, apply_distortion, apply_glow, apply_motion, coc_sigma_px,
                              exposure_for, floor_texture, grid_key, image_velocity, jpeg_roundtrip, mosaic_rggb,
                              scaled_intrinsics, speckle_field)

__all__ = ["form_image"]


def _on_pixels(fn, pts: np.ndarray, *args) -> np.ndarray:
    """``fn`` (a per-pixel map of an (H, W, 3) array) on a list of points (N, 3), laid out as rows of
    1024 (OpenCV's remap takes images under 32767 px a side)."""
    n = len(pts)
    k = -(-n // 1024)
    grid = np.zeros((k * 1024, 3), dtype=pts.dtype)
    grid[:n] = pts
    return fn(grid.reshape(k, 1024, 3), *args).reshape(-1)[:n]


def _laser_velocity(V_rel: np.ndarray, nrm: np.ndarray, sheet_n: np.ndarray) -> np.ndarray:
    """World velocity of the stripe (the sheet-surface intersection) for a surface moving with
    ``V_rel`` relative to a rig that carries both camera and laser: the intersection line
    ``l = n_s x n_p`` moves inside the sheet along ``m = n_p x l`` by ``(n_s . V) / (n_s . m)``."""
    l = np.cross(nrm, sheet_n)
    m = np.cross(sheet_n, l)
    mn = np.linalg.norm(m, axis=-1, keepdims=True)
    m = m / np.where(mn > 1e-9, mn, np.inf)
    den = np.einsum("...i,...i", nrm, m)
    num = np.einsum("...i,...i", nrm, V_rel)
    k = np.where(np.abs(den) > 0.05, num / np.where(np.abs(den) > 0.05, den, 1.0), 0.0)
    return np.nan_to_num(k[..., None] * m, nan=0.0)


def form_image(ambient: np.ndarray, laser: np.ndarray, lit: np.ndarray, P: np.ndarray, nrm: np.ndarray,
               depth: np.ndarray, rho: np.ndarray, sheet_n: np.ndarray, grid: CameraIntrinsics, intr: CameraIntrinsics,
               T_world_cam: np.ndarray, model: CameraModel, sensor, rng: np.random.Generator,
               motion: Motion | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray]:
    """The image chain after the light transport (see the module docstring for the stages).

    Args:
        ambient: (h, w, 3) linear ambient radiance (lux-equivalent; already through the filter).
        laser: (h, w) laser radiance (lux-equivalent, green); lit: (h, w) bool stripe mask.
        P: (h, w, 3) world surface points (NaN = none); nrm: (h, w, 3) unit normals (NaN = none).
        depth: (h, w) camera z-depth (m); rho: (h, w) green albedo.
        sheet_n: (h, w, 3) world normal of the sheet lighting each pixel (0 where unlit).
        grid: pinhole intrinsics of the arrays (the render's: a guard band, a supersampled grid);
        intr: the camera's (output) intrinsics.
        T_world_cam: camera pose; model: the chain; sensor: the :class:`sim.laser.LaserCamera`
            (exposure, response, noise, encode); rng: the frame's generator.
        motion: what moves during the exposure (None: a static scene).

    Returns:
        (rgb uint8 (H, W, 3), laser (H, W) float32, lit (H, W) bool, exposure, surface (H, W, 3) float32)
        at the output size, in the distorted image when ``distortion`` is on.
    """
    on = model.on
    noisy = bool(sensor.noise)
    ratio = grid.fx / intr.fx  # render pixels per output pixel
    sup = max(1, int(round(ratio))) if on("antialias") else 1
    amb = ambient.astype(np.float32)
    las = laser.astype(np.float32)
    finite = finite_points(P)  # np.isfinite(P).all(axis=-1), the same bools (laser_kernels.py)
    if on("texture"):
        floor = finite & (np.abs(np.nan_to_num(P[..., 2], nan=1.0)) < 3e-3) & (np.abs(np.nan_to_num(nrm[..., 2])) > 0.98)
        if floor.any():
            tex = np.ones(floor.shape, dtype=np.float32)
            tex[floor] = _on_pixels(floor_texture, P[floor], model)  # the floor's pixels only (per-pixel lookups)
            amb *= tex[..., None]
            las *= tex
    if on("glow"):
        white = (rho >= model.glow_albedo) & finite
        if white.any() and bool((las[white] > 0).any()):
            z = float(np.nanmedian(depth[white]))
            las = apply_glow(las, white, model.glow_length_m * grid.fx / max(z, 1e-3), model.glow_fraction)
    if on("speckle") and noisy and (las > 0).any():
        m = model if ratio == 1 else replace(model, pixel_pitch_m=model.pixel_pitch_m / ratio)
        las *= speckle_field(las.shape, m, rng)
    if motion is not None and (on("motion_blur") or on("rolling_shutter")):
        C = T_world_cam[:3, 3]
        Pz = np.nan_to_num(P, nan=0.0)
        V = np.zeros_like(Pz) if motion.surface_velocity is None else np.asarray(motion.surface_velocity, dtype=np.float64)
        if V.shape != Pz.shape:
            raise WheelsimError(f"Motion.surface_velocity: expected {Pz.shape}, got {V.shape}")
        V_rel = V - np.asarray(motion.v_cam, dtype=np.float64) - np.cross(np.asarray(motion.omega_cam, dtype=np.float64), Pz - C)
        vel_amb = image_velocity(Pz, V_rel, grid, T_world_cam)
        vel_las = image_velocity(Pz, _laser_velocity(V_rel, np.nan_to_num(nrm), sheet_n), grid, T_world_cam)
        amb, las = apply_motion([amb, las], [vel_amb, vel_las], motion, on("motion_blur"), on("rolling_shutter"))
    if on("defocus"):
        sig = coc_sigma_px(depth, intr.fx, model).astype(np.float32) * ratio
        amb = apply_defocus(amb, sig, model.psf_floor_px * ratio)
        las = apply_defocus(las, sig, 0.0)
    P32 = P.astype(np.float32)
    out = scaled_intrinsics(intr, sup) if sup > 1 else intr
    dist = model.dist_coeffs if on("distortion") else (0.0,) * 5
    if on("distortion") or grid_key(out) != grid_key(grid):
        amb, las, lit, P32 = apply_distortion([amb, las, lit, P32], out, dist, grid, (False, False, True, True))
    if sup > 1:
        H, W = intr.height, intr.width
        amb = cv2.resize(amb, (W, H), interpolation=cv2.INTER_AREA)
        las = cv2.resize(las, (W, H), interpolation=cv2.INTER_AREA)
        lit = cv2.resize(lit.astype(np.float32), (W, H), interpolation=cv2.INTER_AREA) > 0
        P32 = P32[sup // 2::sup, sup // 2::sup]
    # exposure and sensor
    expo = exposure_for(amb, sensor)
    resp = np.asarray(sensor.response_532, dtype=np.float32)
    sig_lin = expo * (amb + las[..., None] * resp)
    bayer = on("bayer")
    if bayer:
        sig_lin = mosaic_rggb(sig_lin)
    if on("noise") and noisy:
        gain = max(1.0, expo / sensor.base_exposure)
        var = np.maximum(sig_lin, 0.0) * (gain / sensor.full_well) + (sensor.read_noise * gain) ** 2
        sig_lin = sig_lin + rng.standard_normal(sig_lin.shape, dtype=np.float32) * np.sqrt(var)
    if bayer:
        raw16 = np.round(np.clip(sig_lin, 0.0, 1.0) * 65535.0).astype(np.uint16)
        sig_lin = cv2.cvtColor(raw16, DEMOSAIC_RGGB).astype(np.float32) / 65535.0
    img = sensor.encode(sig_lin)
    if on("jpeg"):
        img = jpeg_roundtrip(img, model.jpeg_quality)
    return img, las.astype(np.float32), lit, expo, P32
