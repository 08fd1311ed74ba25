"""Incline detector of Nejati & Argall, "Automated Incline Detection for Assistive Powered
Wheelchairs" (Algorithm 1), with an ADA-aware traversability verdict.

Pipeline (``docs/ramp_detector.md`` gives the details, the paper's formulas and the corrections):

1. pre-processing (Sec. III-A): block downsampling of the organized grid (the voxel grid of an
   organized cloud), distance cut ``tau``, outlier removal;
2. normals, then clustering (Algorithm 1 line 2): ``segmentation="smoothness"`` is the paper's
   region growing (neighbour-to-neighbour normal angle below the smoothness threshold);
   ``segmentation="tilt"`` (the default) groups grid neighbours whose normal is tilted from the
   up vector by an incline-like angle, which keeps a flush ramp of 2-10 deg apart from its floor;
3. ``extract_inclines`` (line 4): RANSAC plane per cluster (distance threshold, normal offset,
   minimum inliers), tilt against the ground normal;
4. the ramp's rectangle (lines 6-10): landings, flush edges ``h_n``/``h_f`` with centres ``c_n``/``c_f``,
   side edges, width and length;
5. slope (lines 11-13): ``v_s = c_f - c_n``; **line 12 as printed is garbled**, so ``v_r`` is the
   horizontal projection of ``v_s`` (its geometric meaning), and ``theta_s`` the angle between
   them; the verdict uses the selected profile (``paper``: theta_max 7.13 deg, w_min 0.915 m;
   ``ada2010``: 1:12 running slope, 1:48 cross slope, 36 in clear width);
6. costmap cloud (lines 16-18): the pre-processed cloud minus the points of traversable ramps,
   except their inflated side-edge stripes.

Modules, bottom to top (each imports only the ones above it in this list):
``params`` (:class:`RampParams`, :func:`verdict`), ``records`` (:class:`RampDetection`,
:class:`RampDetectionResult`), ``preprocess`` (stage 1), ``normals`` and ``segment`` (stage 2),
``incline`` (stage 3), ``rectangle`` (stages 4-5), ``detect`` (:func:`detect_ramps`, stage 6 and
the orchestration). This package re-exports the public names.

All outputs are in the frame of the input points (the camera optical frame for a
:class:`core.frame.Frame`: x right, y down, z forward), metres and radians.

The detector is a pure function: no file I/O, printing, rendering or global state. Its RANSAC
draws from ``numpy.random.default_rng(params.ransac_seed)`` created inside each call, so the
same input gives the same output (Open3D's global-seed RANSAC is not used).
"""

from perception.ramp.detect import detect_ramps
from perception.ramp.params import PROFILES, SEGMENTATIONS, RampParams, verdict
from perception.ramp.records import RampDetection, RampDetectionResult

__all__ = ["PROFILES", "SEGMENTATIONS", "RampDetection", "RampDetectionResult", "RampParams", "detect_ramps", "verdict"]
