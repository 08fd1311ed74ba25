"""Green line-laser sensor: emitter model and geometry-true compositing of the stripe into an RGB render.

Emitter frame (the convention of the ``laser_emitter`` / ``stair_laser_emitter`` sites in
models/wheelchair): **+z is the propagation direction of the fan's central ray, the fan spreads in
the emitter's x-z plane (x = fan direction) and +y is the sheet normal.** The sheet's centre plane
passes through the emitter origin with normal y.

Image formation (:func:`composite_laser`), per camera pixel, from the camera's z-depth render:

1. The pixel's surface point ``P`` (world) comes from the depth render and the intrinsics.
2. ``P`` is *in the sheet* when its fan angle ``atan2(x_e, z_e)`` is inside +-fan/2 (``z_e > 0``)
   and its signed distance ``s`` to the centre plane is small. The sheet has a Gaussian profile
   across its thickness with 1/e^2 half-width ``w(r) = sqrt(w0^2 + (r * divergence/2)^2)`` at
   range ``r`` from the emitter (sigma = w/2).
3. The lens blurs and the pixel integrates the profile: with ``g^2 = ds/du^2 + ds/dv^2`` the
   change of ``s`` across one pixel (from neighbouring depth samples, one-sided at depth edges),
   the optical PSF (Gaussian, ``psf_sigma_px``) and the pixel's box footprint widen the Gaussian
   to ``sigma_eff^2 = sigma^2 + g^2 (1/12 + psf_sigma_px^2)``, its peak scaled by
   ``sigma/sigma_eff`` (the integral is kept), and that is sampled at the pixel centre. Blur and
   integration therefore act before sampling, as in a camera, so a sheet thinner than a pixel
   does not "pixel-lock". (The blur acts across the stripe only; light spread across depth edges
   by the lens is not modelled.)
4. ``P`` is lit only if the emitter sees it: a ray from the emitter to ``P`` must not hit anything
   closer (``occlusion``: MuJoCo ray casts, :class:`RaycastOcclusion`, or a depth map rendered from
   the emitter, :class:`DepthMapOcclusion`).
5. Irradiance ``E = P_laser / (fan * r) * N(s; sigma_eff) * cos(incidence)`` (power spread evenly
   along the fan, as a Powell-lens line laser), converted to lux at 532 nm (683 lm/W x V(532) =
   0.862 -> 589 lm/W), times the surface's green albedo, gives the laser's radiance in the same
   "lux-equivalent" unit as the ambient light of the lighting preset.
6. Speckle: the laser term is multiplied by a unit-mean Gamma field of contrast ``speckle``.
7. Camera: the ambient image (the MuJoCo render, sRGB-decoded, times the preset's reference
   illuminance) plus the laser term times the camera's RGB response at 532 nm, times the exposure
   (auto-exposure on the ambient image, clamped to the camera's range), shot and read noise
   growing with the analog gain, clipping at full scale, sRGB encoding, 8-bit quantisation.

With ``LaserCamera.optics`` set (:meth:`LaserCamera.webcam`), steps 6-7 are replaced by the named
stages of :mod:`sim.laser_camera` (light and band-pass filter, specular lobe, floor texture,
white-surface glow, correlated speckle, motion blur and rolling shutter, defocus, lens distortion,
antialiasing, Bayer mosaic + demosaic, noise, JPEG); ``optics=None`` keeps the chain above.

Every random draw comes from the ``rng`` argument. Ground truth (:func:`laser_truth`): the exact
hit points of a dense fan of rays in the centre plane (MuJoCo ray casts against the scene
geometry), with the camera's visibility of each.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Sequence

import numpy as np

from core.errors import WheelsimError
from core.frame import CameraIntrinsics, depth_to_points
from sim.laser_camera import LaserCamera, Motion, form_image
from sim.laser_kernels import finite_points, sheet_band
from sim.laser_optics import exposure_for
from sim.laser_geometry import (DepthMapOcclusion, EmitterOcclusion, LaserEmitter, LaserTruth, NoOcclusion,  # noqa: F401
                                RaycastOcclusion, check_T, laser_truth, sheet_plane)

__all__ = [
    "LaserEmitter", "LaserCamera", "LaserImage", "LaserTruth", "EmitterOcclusion", "RaycastOcclusion",
    "DepthMapOcclusion", "NoOcclusion", "composite_laser", "laser_truth", "LUMENS_PER_WATT_532",
    "AMBIENT_REFERENCE_LUX", "sheet_plane", "NOMINAL_LUX",
]

#: Ambient of the nominal lab light: what the ``light`` stage being off stands for.
NOMINAL_LUX = 600.0

#: 683 lm/W x photopic V(532 nm) = 0.862.
LUMENS_PER_WATT_532 = 683.0 * 0.862

#: Illuminance (lux) that a white render value 1.0 stands for, per lighting preset of sim/props.py.
#: The MuJoCo render is a relative image; these give it a physical scale against the laser. They
#: are engineering estimates: ~500 lx is a lit office, ~5-10 lx a dim room at night (the dark
#: preset's render is already ~10x darker, so its reference is 60 lx), 20 klx overcast daylight.
AMBIENT_REFERENCE_LUX = {
    "bright_indoor": 600.0,
    "dark_indoor": 60.0,
    "outdoor_evening": 1500.0,
    "outdoor_day": 20000.0,
}


@dataclass(frozen=True)
class LaserImage:
    """A camera image with the laser stripe composited in, plus what is known exactly.

    Attributes:
        rgb: (H, W, 3) uint8 final image.
        laser: (H, W) float32 laser radiance per pixel before the camera (lux-equivalent, green).
        lit: (H, W) bool pixels within 2 sigma_eff of the sheet's centre (the 1/e^2 half-width of
            the footprint-widened profile) and visible from an emitter.
        exposure: the exposure used (linear full-scale per lux-equivalent).
        surface: (H, W, 3) float32 world surface point of each pixel (NaN where depth missing).
    """

    rgb: np.ndarray
    laser: np.ndarray
    lit: np.ndarray
    exposure: float
    surface: np.ndarray = field(repr=False)


def _surface_normals(P: np.ndarray, kernel: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-pixel one-sided differences (smaller jump) along u and v, and unit normals.

    Written out by hand (one difference and one squared norm per axis, the cross product by
    components) because it runs on every pixel of every laser frame: ~3x faster than
    ``np.diff`` twice + ``np.linalg.norm`` + ``np.cross``, same choice of side. ``kernel``: the
    numba pass of :func:`sim.laser_kernels.surface_normals` (the same bytes, ~5x faster; False: numpy)."""
    def onesided(axis: int) -> np.ndarray:
        d = np.diff(P, axis=axis)
        q = np.einsum("...i,...i->...", d, d)
        shape = list(P.shape)
        shape[axis] = 1
        pad = np.full(shape, np.nan)
        padq = np.full(shape[:2], np.nan)
        f = np.concatenate([d, pad], axis=axis)  # forward difference
        b = np.concatenate([pad, d], axis=axis)  # backward difference
        nf = np.concatenate([q, padq], axis=axis)
        nb = np.concatenate([padq, q], axis=axis)
        use_b = ~(nf <= nb) & np.isfinite(nb)
        np.copyto(f, b, where=use_b[..., None])
        return f

    if kernel and P.dtype == np.float64 and P.ndim == 3 and P.shape[2] == 3:  # the same bytes in one pass (laser_kernels.py)
        from sim.laser_kernels import surface_normals

        du, dv, n, ok = surface_normals(np.ascontiguousarray(P))
        if ok:
            return du, dv, n
    du = onesided(1)
    dv = onesided(0)
    n = np.empty_like(du)
    n[..., 0] = du[..., 1] * dv[..., 2] - du[..., 2] * dv[..., 1]
    n[..., 1] = du[..., 2] * dv[..., 0] - du[..., 0] * dv[..., 2]
    n[..., 2] = du[..., 0] * dv[..., 1] - du[..., 1] * dv[..., 0]
    nn = np.sqrt(np.einsum("...i,...i->...", n, n))[..., None]
    n /= np.where(nn > 0, nn, np.nan)
    return du, dv, n


def composite_laser(rgb: np.ndarray, depth: np.ndarray, intr: CameraIntrinsics, T_world_cam: np.ndarray,
                    emitters: Sequence[tuple[LaserEmitter, np.ndarray]], occlusion: EmitterOcclusion,
                    camera: LaserCamera, rng: np.random.Generator, ambient_lux: float = 600.0,
                    albedo: np.ndarray | None = None, motion: Motion | None = None,
                    render_intrinsics: CameraIntrinsics | None = None, band_kernel: bool = True) -> LaserImage:
    """Composite the stripes of one or more line lasers into an RGB render (see the module docstring).

    Args:
        rgb: (H, W, 3) uint8 render of the scene under its ambient light (no laser).
        depth: (H, W) float z-depth (m) of the same camera; NaN where nothing was hit.
        intr: the camera's intrinsics.
        T_world_cam: 4x4 optical-frame pose of the camera in the world.
        emitters: (emitter, T_world_emitter) pairs.
        occlusion: emitter-visibility test against the scene.
        camera: exposure, optics and noise.
        rng: every random draw (speckle, noise) comes from it.
        ambient_lux: illuminance that a white render value 1.0 stands for
            (:data:`AMBIENT_REFERENCE_LUX` per lighting preset).
        albedo: (H, W) or (H, W, 3) reflectance (0..1) of the surface at each pixel; the green
            channel is used for 532 nm. None: 0.5 everywhere.
        motion: what moves during the exposure (motion blur, rolling shutter; the new chain only).
        render_intrinsics: pinhole intrinsics of ``rgb``/``depth``/``albedo`` when they are not
            ``intr``'s: a guard band for the distortion and/or a supersampled grid for the
            ``antialias`` stage (:func:`sim.laser_camera.guard_band_intrinsics`). The light
            transport runs on that grid; the image comes out at ``intr``.
        band_kernel: each sheet's band and widened profile in one numba pass
            (:func:`sim.laser_kernels.sheet_band`, the same bytes); False: numpy's steps.

    Returns:
        The composited image and the exact lit mask (in the distorted image when the camera's
        ``distortion`` stage is on).

    Raises:
        WheelsimError: when shapes disagree with the intrinsics.
    """
    rgb = np.asarray(rgb)
    optics = camera.optics
    out_intr = intr
    if render_intrinsics is not None:
        if optics is None:
            raise WheelsimError("composite_laser: render_intrinsics needs a camera with optics (LaserCamera.webcam())")
        intr = render_intrinsics
    shape = (intr.height, intr.width)
    if rgb.shape != shape + (3,) or rgb.dtype != np.uint8:
        raise WheelsimError(f"composite_laser: rgb must be {shape + (3,)} uint8, got {rgb.shape} {rgb.dtype}")
    depth = np.asarray(depth, dtype=np.float64)
    if depth.shape != shape:
        raise WheelsimError(f"composite_laser: depth must be {shape}, got {depth.shape}")
    T_world_cam = check_T(T_world_cam, "composite_laser: T_world_cam")
    if albedo is None:
        rho = np.full(shape, 0.5)
    else:
        a = np.asarray(albedo, dtype=np.float64)
        if a.shape == shape + (3,):
            rho = a[..., 1]
        elif a.shape == shape:
            rho = a
        else:
            raise WheelsimError(f"composite_laser: albedo must be {shape} or {shape + (3,)}, got {a.shape}")
        rho = np.clip(np.nan_to_num(rho, nan=0.0), 0.0, 1.0)

    P_cam = depth_to_points(depth.astype(np.float32), intr).astype(np.float64)
    P = P_cam @ T_world_cam[:3, :3].T + T_world_cam[:3, 3]
    du, dv, nrm = _surface_normals(P)
    laser = np.zeros(shape, dtype=np.float64)
    lit = np.zeros(shape, dtype=bool)
    sheet_n = np.zeros(shape + (3,), dtype=np.float64)  # normal of the strongest sheet per pixel
    specular = optics is not None and optics.on("specular")
    finite = finite_points(P)  # np.isfinite(P).all(axis=-1), the same bools (laser_kernels.py)
    for em, T_we in emitters:
        T_we = check_T(T_we, f"composite_laser: pose of {em.name}")
        O, n_sheet = sheet_plane(T_we)
        R_we = T_we[:3, :3]
        rel = P - O
        # Only pixels near the sheet need the emitter-frame coordinates: the signed distance ``s`` and
        # the widened profile are computed on the full frame, the fan angle on the band (for speed).
        s = rel @ n_sheet
        dsdu = du @ n_sheet
        dsdv = dv @ n_sheet
        if band_kernel and P.dtype == np.float64:  # the same bytes in one pass (laser_kernels.sheet_band)
            r, sig_eff, band = sheet_band(P, O, s, dsdu, dsdv, finite, em.waist_m, em.divergence_rad,
                                          camera.psf_sigma_px)
        else:
            r = np.sqrt(np.einsum("...i,...i->...", rel, rel))
            sig = 0.5 * em.half_width(r)
            foot = np.nan_to_num(dsdu ** 2 + dsdv ** 2, nan=0.0)
            sig_eff = np.sqrt(sig ** 2 + foot * (1.0 / 12.0 + camera.psf_sigma_px ** 2))
            band = finite & (np.abs(s) < 4.0 * sig_eff)
        vi, ui = np.nonzero(band)
        loc = rel[vi, ui] @ R_we  # emitter-frame coordinates (x fan, y normal, z forward)
        keep = (loc[:, 2] > 0) & (np.abs(np.arctan2(loc[:, 0], loc[:, 2])) <= 0.5 * em.fan_angle_rad)
        vi, ui = vi[keep], ui[keep]
        if vi.size == 0:
            continue
        pts = P[vi, ui]
        vis = occlusion.visible(O, pts)
        vi, ui = vi[vis], ui[vis]
        if vi.size == 0:
            continue
        rr = r[vi, ui]
        se = sig_eff[vi, ui]
        ss_ = s[vi, ui]
        prof = np.exp(-0.5 * (ss_ / se) ** 2) / (math.sqrt(2 * math.pi) * se)
        dirn = (P[vi, ui] - O) / rr[:, None]
        cosi = np.abs(np.nan_to_num(np.einsum("ij,ij->i", nrm[vi, ui], dirn), nan=1.0))
        E_w = em.power_w / (em.fan_angle_rad * rr) * prof * cosi  # W/m^2 on the surface
        refl = rho[vi, ui]
        if specular:  # normalised Blinn-Phong lobe beside the Lambertian albedo (ratio of radiances)
            view = T_world_cam[:3, 3] - P[vi, ui]
            view /= np.linalg.norm(view, axis=1, keepdims=True)
            hv = view - dirn
            hv /= np.maximum(np.linalg.norm(hv, axis=1, keepdims=True), 1e-12)
            nh = np.abs(np.nan_to_num(np.einsum("ij,ij->i", nrm[vi, ui], hv), nan=0.0))
            a = optics.specular_shininess
            refl = refl + optics.specular_ks * (a + 2.0) / 2.0 * nh ** a
        term = E_w * LUMENS_PER_WATT_532 * refl
        stronger = term > laser[vi, ui]
        sheet_n[vi[stronger], ui[stronger]] = n_sheet
        laser[vi, ui] += term
        lit[vi, ui] |= np.abs(ss_) <= 2.0 * se

    if optics is not None:
        light = optics.on("light")
        ambient = camera.decode(rgb) * (ambient_lux if light else NOMINAL_LUX)
        if light and camera.band_pass is not None:
            ambient = ambient * camera.band_pass.ambient_factor(camera.response_532)
            laser = laser * camera.band_pass.transmission
        img, las, lit, expo, surf = form_image(ambient, laser, lit, P, nrm, depth, rho, sheet_n, intr, out_intr,
                                               T_world_cam, optics, camera, rng, motion)
        return LaserImage(rgb=img, laser=las, lit=lit, exposure=expo, surface=surf)

    # Camera (the original chain).
    ambient = camera.decode(rgb) * ambient_lux
    expo = exposure_for(ambient, camera)
    las = laser
    if camera.noise and camera.speckle > 0:
        k = 1.0 / camera.speckle ** 2
        mask = las > 0
        sp = rng.gamma(k, 1.0 / k, size=int(mask.sum()))
        las = las.copy()
        las[mask] *= sp
    resp = np.asarray(camera.response_532, dtype=np.float64)
    sig_lin = expo * (ambient + las[..., None] * resp)
    if camera.noise:
        gain = max(1.0, expo / camera.base_exposure)
        var = np.maximum(sig_lin, 0.0) * gain / camera.full_well + (camera.read_noise * gain) ** 2
        sig_lin = sig_lin + rng.standard_normal(sig_lin.shape) * np.sqrt(var)
    img = camera.encode(sig_lin)
    return LaserImage(rgb=img, laser=laser.astype(np.float32), lit=lit, exposure=expo,
                      surface=P.astype(np.float32))
