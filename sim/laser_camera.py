"""The laser camera (:class:`LaserCamera`) and its image chain: optics, sensor and codec stages.

:func:`sim.laser.composite_laser` computes, per pixel, the ambient image (lux-equivalent RGB) and
the laser's radiance; this module turns them into the 8-bit image a real webcam would deliver.
Every stage has a name and is switched on by listing it in ``CameraModel.stages`` (like the depth
corruptors of :mod:`sim.sensors`); ``"image_effects"`` expands to every photometric stage. The
stages, in the order they act:

=================  ===========================================================================
``light``          ambient at the lighting preset's illuminance and through the optional 532 nm
                   band-pass filter (:class:`BandPassFilter`); off: the nominal lab light
                   (600 lx, no filter). Applied in :func:`sim.laser.composite_laser`.
``specular``       a Blinn-Phong lobe of the laser light on glossy surfaces (composite_laser).
``texture``        world-anchored albedo texture of the ground plane (z ~ 0, normal up).
``glow``           sub-surface scattering of the laser on white (high-albedo) surfaces.
``speckle``        spatially correlated, fully developed speckle reduced by pixel integration.
``motion_blur``    integration over the exposure while the scene moves (needs a :class:`Motion`).
``rolling_shutter`` row ``v`` exposed ``v x line_time`` later than row 0 (needs a Motion).
``defocus``        thin-lens circle of confusion by depth (Gaussian of the CoC's sigma).
``distortion``     Brown-Conrady lens distortion of the pinhole render (cv2.remap).
``antialias``      area filter of a supersampled render (composite_laser, when the render is an
                   integer multiple of the intrinsics' size).
``bayer``          RGGB mosaic before the noise, OpenCV demosaic (cv2.cvtColor Bayer) after it.
``noise``          shot noise (Poisson as Gaussian) and read noise, growing with the analog gain.
``jpeg``           (M)JPEG round trip through cv2.imencode at ``jpeg_quality``, 4:2:0 chroma.
=================  ===========================================================================

Every random draw comes from the frame's generator passed in; the floor texture comes from its
own fixed seed (``texture_seed``), so it is the same surface in every frame. Sources of the
default values are given beside each field of :class:`CameraModel`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import functools
import math

import numpy as np

from core.errors import WheelsimError
from core.frame import CameraIntrinsics

from sim.laser_optics import (DEMOSAIC_RGGB, apply_defocus, apply_distortion, apply_glow, apply_motion,  # noqa: F401
                              coc_sigma_px, demosaic_rggb, distort_points, distortion_maps, floor_texture, grid_key,
                              guard_band_intrinsics, image_velocity, jpeg_roundtrip, mosaic_rggb, scaled_intrinsics,
                              speckle_field)

__all__ = ["LaserCamera", "CameraModel", "BandPassFilter", "Motion", "STAGES", "IMAGE_EFFECTS", "WEBCAM_STAGES",
           "resolve_stages", "FLH532_10", "surface_velocity_from_segmentation", "form_image",
           # the stage functions (sim.laser_optics), re-exported
           "distortion_maps", "guard_band_intrinsics", "scaled_intrinsics", "distort_points", "apply_motion",
           "apply_defocus", "apply_distortion", "speckle_field", "floor_texture", "apply_glow", "mosaic_rggb",
           "demosaic_rggb", "jpeg_roundtrip", "coc_sigma_px", "image_velocity"]

#: Photometric stages: the ablation's ``image_effects`` switch turns all of them off.
IMAGE_EFFECTS = ("specular", "texture", "glow", "speckle", "motion_blur", "rolling_shutter", "defocus", "antialias",
                 "bayer", "noise", "jpeg")
#: Every stage name (``legacy_speckle`` is the former i.i.d. Gamma speckle of sim.laser).
STAGES = ("light", "distortion") + IMAGE_EFFECTS + ("legacy_speckle",)
#: The full webcam chain (:meth:`sim.laser.LaserCamera.webcam`).
WEBCAM_STAGES = ("light",) + IMAGE_EFFECTS[:-4] + ("distortion", "antialias", "bayer", "noise", "jpeg")


def resolve_stages(stages: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """Expand ``"image_effects"`` and check every name.

    Raises:
        WheelsimError: for an unknown stage name.
    """
    out: list[str] = []
    for s in stages:
        names = IMAGE_EFFECTS if s == "image_effects" else (s,)
        for n in names:
            if n not in STAGES:
                raise WheelsimError(f"camera stages: unknown stage {n!r}; expected some of {', '.join(STAGES)} "
                                    f"or 'image_effects'")
            if n not in out:
                out.append(n)
    return tuple(out)


@dataclass(frozen=True)
class BandPassFilter:
    """An interference band-pass filter in front of the lens.

    Attributes:
        name: catalogue name.
        centre_nm: centre wavelength; fwhm_nm: full width at half maximum.
        transmission: peak transmission (at the laser's wavelength).
        blocking_od: optical density out of band.
        channel_bandwidth_nm: effective bandwidth of each colour filter of the sensor, over which
            the ambient (broadband) light reaches that channel without the filter [est: the RGB
            filters of CMOS sensors have ~100 nm FWHM].
    """

    name: str
    centre_nm: float
    fwhm_nm: float
    transmission: float
    blocking_od: float = 5.0
    channel_bandwidth_nm: float = 100.0

    def ambient_factor(self, response_532: tuple[float, float, float]) -> np.ndarray:
        """(3,) fraction of broadband ambient light each RGB channel still gets through the filter.

        With a spectrally flat ambient across the pass band (daylight, ASTM G173 AM1.5: within
        ~10% over 520-545 nm), a channel receives ``T x fwhm / channel_bandwidth`` of its light,
        weighted by that channel's response at the pass band relative to its peak (green = 1,
        red/blue = their crosstalk at 532 nm), plus the out-of-band leak ``10^-OD``.
        """
        r = np.asarray(response_532, dtype=np.float64)
        r = r / max(float(r.max()), 1e-12)
        return self.transmission * self.fwhm_nm / self.channel_bandwidth_nm * r + 10.0 ** (-self.blocking_od)


#: Thorlabs FLH532-10 hard-coated band-pass: CWL 532 nm, FWHM 10 nm, T > 90 % at the CWL,
#: OD_abs > 5 out of band (thorlabs.com, "Hard-Coated UV/VIS Bandpass Filters", objectgroup 1860).
FLH532_10 = BandPassFilter("Thorlabs FLH532-10", 532.0, 10.0, 0.90, 5.0)


@dataclass(frozen=True)
class Motion:
    """What moves during one frame's exposure (all in the world frame, SI units).

    Attributes:
        exposure_s: exposure (integration) time of each row (s).
        line_time_s: rolling-shutter delay between consecutive rows (s); 0 = global shutter.
        v_cam: (3,) linear velocity of the camera (and of the lasers on the same rig) (m/s).
        omega_cam: (3,) angular velocity of the rig (rad/s).
        surface_velocity: (H, W, 3) world velocity of the surface seen at each pixel (m/s;
            :func:`surface_velocity_from_segmentation`), or None for a static scene.
    """

    exposure_s: float = 0.01
    line_time_s: float = 0.0
    v_cam: tuple[float, float, float] = (0.0, 0.0, 0.0)
    omega_cam: tuple[float, float, float] = (0.0, 0.0, 0.0)
    surface_velocity: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if not (self.exposure_s >= 0 and self.line_time_s >= 0):
            raise WheelsimError("Motion: exposure_s and line_time_s must be >= 0")
        for nm in ("v_cam", "omega_cam"):
            if np.asarray(getattr(self, nm), dtype=np.float64).shape != (3,):
                raise WheelsimError(f"Motion.{nm}: expected 3 numbers")


def surface_velocity_from_segmentation(seg: np.ndarray, velocities: dict[int, tuple[float, float, float]]) -> np.ndarray:
    """(H, W, 3) world velocity per pixel: ``velocities[geom id]`` where the segmentation shows that geom, else 0."""
    seg = np.asarray(seg)
    out = np.zeros(seg.shape + (3,), dtype=np.float64)
    for gid, v in velocities.items():
        out[seg == int(gid)] = np.asarray(v, dtype=np.float64)
    return out


@dataclass(frozen=True)
class CameraModel:
    """Parameters of the image chain (defaults: a 640x480 USB webcam with an f/2.0 lens).

    Attributes:
        stages: the stages to apply (names above; ``"image_effects"`` = all photometric ones).
        dist_coeffs: Brown-Conrady (k1, k2, p1, p2, k3) of the simulated lens, in OpenCV's
            convention. Default: the 640x480 camera of ../shared/realdata/laser_green_checkerboard
            as its source calibrated it (hjamal3/Light-Stripe-Calibration, calibrate.py: k1 =
            -0.3504, k2 = 0.1584, p1 = 0.00074, p2 = -0.00023, k3 = 0); a refit here on the 4 of its 6
            photos in which OpenCV finds the board gives k1 = -0.48 to -0.55 (k3/tangential free or
            fixed), so the source's value is the conservative one.
        pixel_pitch_m: sensor pixel pitch [est: 1/4-inch VGA sensors, e.g. OmniVision OV7725, 6.0 um;
            5.6 um on 1/4-inch 640x480 parts]; sets the focal length in metres (f = fx x pitch).
        f_number: aperture f/N [est: fixed-focus webcam lenses are f/2.0-f/2.8].
        focus_distance_m: distance the lens is focused at [est: 1 m, mid-range of the stripe].
        psf_floor_px: the in-focus lens blur (sigma, px) of the ambient image; the laser term
            carries its own (``LaserCamera.psf_sigma_px``).
        speckle_polarisation: 1 = polarised speckle; 2 = a depolarising surface (contrast / sqrt 2).
        texture_contrast: SD/mean of the floor's albedo texture [est: concrete, linoleum 0.1-0.2];
            texture_cell_m: its grain (m); texture_seed: the surface's own seed.
        glow_fraction: share of the laser light on white surfaces that leaves after sub-surface
            scattering [est: white plastics, paper, painted wood 0.2-0.4]; glow_length_m: its
            diffusion length (m) [est: 1-3 mm for white POM/PVC]; glow_albedo: albedo above which
            a surface counts as white.
        specular_ks, specular_shininess: Blinn-Phong lobe of the laser light (ks = 0.04, the
            Fresnel reflectance of a dielectric at normal incidence; shininess 20 [est]).
        jpeg_quality: (M)JPEG quality. Measured: all photos in ../shared/realdata/laser_* carry the
            IJG quality-95 luminance table with 4:2:0 chroma subsampling (their DQT/SOF markers).
        supersample: render grid / output grid of the ``antialias`` stage (1 = no supersampling:
            the stage then does nothing; 2 = 4x the light-transport cost).
    """

    stages: tuple[str, ...] = WEBCAM_STAGES
    dist_coeffs: tuple[float, float, float, float, float] = (-0.350373, 0.158447, 0.000735, -0.000231, 0.0)
    pixel_pitch_m: float = 5.6e-6
    f_number: float = 2.0
    focus_distance_m: float = 1.0
    psf_floor_px: float = 0.5
    speckle_polarisation: float = 1.0
    texture_contrast: float = 0.15
    texture_cell_m: float = 0.004
    texture_seed: int = 12
    glow_fraction: float = 0.3
    glow_length_m: float = 0.002
    glow_albedo: float = 0.7
    specular_ks: float = 0.04
    specular_shininess: float = 20.0
    jpeg_quality: int = 95
    supersample: int = 1

    def __post_init__(self) -> None:
        object.__setattr__(self, "stages", resolve_stages(tuple(self.stages)))
        if "legacy_speckle" in self.stages:
            raise WheelsimError("CameraModel.stages: 'legacy_speckle' belongs to the original chain (LaserCamera() "
                                "without optics); this chain's speckle stage is 'speckle'")
        if len(self.dist_coeffs) != 5:
            raise WheelsimError("CameraModel.dist_coeffs: expected (k1, k2, p1, p2, k3)")
        if not (self.pixel_pitch_m > 0 and self.f_number > 0 and self.focus_distance_m > 0):
            raise WheelsimError("CameraModel: pixel_pitch_m, f_number and focus_distance_m must be > 0")
        if not (1 <= int(self.jpeg_quality) <= 100):
            raise WheelsimError(f"CameraModel.jpeg_quality: expected 1..100, got {self.jpeg_quality}")

    def on(self, stage: str) -> bool:
        return stage in self.stages

    def speckle_contrast(self, wavelength_m: float = 532e-9) -> float:
        """Speckle contrast after integration over one pixel (Goodman, *Speckle Phenomena in Optics*,
        2007, sec. 4.6 / 5.3: subjective speckle of correlation area ``A_c = (4/pi) (lambda N)^2``
        for a circular pupil at small magnification; a pixel of area ``A`` integrates
        ``M ~ 1 + A / A_c`` speckles, contrast ``1 / sqrt(M)``; divided by sqrt(2) for a depolarising
        surface)."""
        A_c = 4.0 / math.pi * (wavelength_m * self.f_number) ** 2
        M = 1.0 + self.pixel_pitch_m ** 2 / A_c
        return 1.0 / math.sqrt(M * self.speckle_polarisation)

    def speckle_grain_px(self, wavelength_m: float = 532e-9) -> float:
        """Mean speckle diameter on the sensor in pixels (2.44 lambda N, Goodman 2007, eq. 5.3-11)."""
        return 2.44 * wavelength_m * self.f_number / self.pixel_pitch_m


@dataclass(frozen=True)
class LaserCamera:
    """Exposure, optics and noise of the camera that sees the stripe.

    Attributes:
        response_532: (3,) relative RGB response to 532 nm light (Bayer crosstalk: red and blue
            filters pass a few per cent of green).
        auto_exposure: when true, the exposure brings the ambient image's mean linear value to
            ``target_mean``; otherwise ``exposure`` is used.
        target_mean: auto-exposure target (linear, 0..1).
        exposure: linear full-scale units per lux-equivalent radiance (fixed exposure).
        exposure_range: (min, max) exposure the camera can reach (shutter x gain limits).
        psf_sigma_px: optical blur (Gaussian sigma, pixels) of the laser term (see step 3).
        base_exposure: exposure reached at unity analog gain; above it the camera amplifies,
            and shot and read noise grow with the gain ``exposure / base_exposure``.
        full_well: photo-electrons at full scale (shot noise); read_noise: linear full-scale
            units at unity gain (5e-4 ~ 4 e- of an 8000 e- well).
        speckle: speckle contrast (SD/mean of the laser intensity) per pixel.
        gamma: ``"srgb"`` (IEC 61966-2-1 transfer curve, linear toe) or a number (pure power law).
        noise: False = noiseless (no speckle, shot or read noise; 8-bit quantisation remains).
        optics: the image chain of :mod:`sim.laser_camera` (stages, lens, codec); None = the
            original chain (i.i.d. speckle, noise, sRGB), kept so that earlier results reproduce.
        band_pass: optical filter in front of the lens (``light`` stage), e.g.
            :data:`sim.laser_camera.FLH532_10`; None = none.
    """

    response_532: tuple[float, float, float] = (0.08, 1.0, 0.12)
    auto_exposure: bool = True
    target_mean: float = 0.18
    exposure: float = 1.0e-3
    exposure_range: tuple[float, float] = (2.0e-5, 6.0e-3)
    psf_sigma_px: float = 0.7
    base_exposure: float = 1.0e-3
    full_well: float = 8000.0
    read_noise: float = 5.0e-4
    speckle: float = 0.25
    gamma: str | float = "srgb"
    noise: bool = True
    optics: CameraModel | None = None
    band_pass: BandPassFilter | None = None

    def __post_init__(self) -> None:
        if len(self.response_532) != 3 or min(self.response_532) < 0:
            raise WheelsimError("LaserCamera.response_532: expected three non-negative numbers")
        lo, hi = self.exposure_range
        if not (0 < lo <= hi):
            raise WheelsimError("LaserCamera.exposure_range: expected 0 < min <= max")
        if self.psf_sigma_px < 0 or self.full_well <= 0 or self.read_noise < 0 or self.speckle < 0:
            raise WheelsimError("LaserCamera: psf_sigma_px, read_noise, speckle >= 0 and full_well > 0 expected")

    def noiseless(self) -> "LaserCamera":
        """The same camera without its random stages (speckle, shot and read noise)."""
        return replace(self, noise=False)

    @classmethod
    def webcam(cls, stages: tuple[str, ...] | None = None, band_pass: BandPassFilter | None = None,
               **optics) -> "LaserCamera":
        """The 640x480 webcam of :class:`sim.laser_camera.CameraModel` (every stage on unless
        ``stages`` names fewer; ``optics`` overrides CameraModel fields)."""
        if stages is not None:
            optics["stages"] = tuple(stages)
        return cls(optics=CameraModel(**optics), band_pass=band_pass)

    def without(self, *stages: str) -> "LaserCamera":
        """The same camera with the named stages (or ``"image_effects"``) switched off."""
        drop = set(resolve_stages(stages))
        if self.optics is None:
            raise WheelsimError("LaserCamera.without: the original chain (optics=None) has no named stages; "
                                "use LaserCamera.webcam()")
        return replace(self, optics=replace(self.optics, stages=tuple(s for s in self.optics.stages if s not in drop)))

    @property
    def stages(self) -> tuple[str, ...]:
        """The stages this camera applies (the original chain: light, legacy_speckle, noise)."""
        if self.optics is None:
            return ("light", "legacy_speckle", "noise")
        return self.optics.stages

    def render_intrinsics(self, intr: CameraIntrinsics) -> CameraIntrinsics:
        """Pinhole intrinsics to render at for this camera of output intrinsics ``intr``: a guard
        band covering the distorted field (``distortion`` on) on a ``supersample`` times finer
        grid (``antialias`` on); ``intr`` itself for the original chain."""
        if self.optics is None:
            return intr
        s = self.optics.supersample if self.optics.on("antialias") else 1
        if self.optics.on("distortion"):
            return guard_band_intrinsics(intr, self.optics.dist_coeffs, s)
        return scaled_intrinsics(intr, s) if s > 1 else intr

    @property
    def dist_coeffs(self) -> np.ndarray:
        """(5,) true Brown-Conrady (k1, k2, p1, p2, k3) of the simulated lens (zeros when the
        ``distortion`` stage is off)."""
        if self.optics is None or "distortion" not in self.optics.stages:
            return np.zeros(5)
        return np.asarray(self.optics.dist_coeffs, dtype=np.float64)

    def decode(self, rgb: np.ndarray) -> np.ndarray:
        """8-bit display values -> linear 0..1 (float64). uint8 input goes through a 256-entry
        table of the same formula (bit-identical, ~10x faster than evaluating it per pixel)."""
        a = np.asarray(rgb)
        if a.dtype == np.uint8:
            return _decode_table(self.gamma)[a]
        return _decode(np.asarray(a, dtype=np.float64) / 255.0, self.gamma)

    def encode(self, lin: np.ndarray) -> np.ndarray:
        """Linear 0..1 -> 8-bit display values (uint8), clipped."""
        if self.gamma == "srgb":  # the same bytes from the formula's 8-bit thresholds (sim/laser_kernels.py)
            from sim.laser_kernels import srgb_encode

            out = srgb_encode(lin)
            if out is not None:
                return out
        x = np.clip(lin, 0.0, 1.0)
        if self.gamma == "srgb":
            y = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)
        else:
            y = x ** (1.0 / float(self.gamma))
        return np.round(y * 255.0).astype(np.uint8)


def _decode(x: np.ndarray, gamma) -> np.ndarray:
    if gamma == "srgb":
        return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)
    return x ** float(gamma)


@functools.lru_cache(maxsize=8)
def _decode_table(gamma) -> np.ndarray:
    t = _decode(np.arange(256, dtype=np.float64) / 255.0, gamma)
    t.setflags(write=False)
    return t


# the chain itself (after the light transport): sim/laser_chain.py
from sim.laser_chain import form_image  # noqa: E402,F401 (re-exported; the chain takes this module's classes)
