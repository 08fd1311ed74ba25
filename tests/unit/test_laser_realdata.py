"""The laser pipeline on real photographs (../shared/realdata; skipped when the folder is absent).

The images carry no licence: they are read from ../shared/realdata only, never copied here.
What each recording should show is in its PROVENANCE.md; the bounds below come from there (not
from a previous run of this code), and the measured values are printed (``pytest -s``).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
import xml.etree.ElementTree as ET

import cv2
import numpy as np
import pytest

from perception.laser import Plane, TargetView, calibrate_laser_plane, target_from_chessboard, \
    target_from_circle_grid, triangulate
from perception.laser import GREEN_532, RED_650, extract_stripe
from core.frame import CameraIntrinsics

REALDATA = Path(__file__).resolve().parents[2].parent / "shared" / "realdata"
pytestmark = pytest.mark.realdata

#: 1280 x 720 photographs: the line spans > 1000 columns; green-tinged object edges give < 30.
TABLE_PARAMS = replace(GREEN_532, min_segment_px=40)


def _folder(name: str) -> Path:
    d = REALDATA / name
    if not d.is_dir():
        pytest.skip(f"{d} is absent")
    return d


def _rgb(path: Path) -> np.ndarray:
    img = cv2.imread(str(path))
    assert img is not None, path
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


@pytest.fixture(scope="module")
def table():
    """Camera, distortion, board pose and the source's laser plane (PROVENANCE, laser_green_table)."""
    d = _folder("laser_green_table")
    P = {p.get("id"): p.attrib for p in ET.parse(d / "calibration.xml").getroot()}
    intr = CameraIntrinsics(1280, 720, float(P["f"]["fx"]), float(P["f"]["fy"]), float(P["c"]["cx"]), float(P["c"]["cy"]))
    dist = np.array([float(P["dist"][f"dist{i}"]) for i in range(1, 6)])
    rvec = np.array([float(P["rvec"][f"rvec{i}"]) for i in range(1, 4)])
    tvec = np.array([float(P["tvec"][f"tvec{i}"]) for i in range(1, 4)])
    R, _ = cv2.Rodrigues(rvec)
    # Laser plane stated in the board (table) frame, mm: through (232.639, 160.847, 0), normal (0.044, 0.999, 0).
    n_b, p_b = np.array([0.044, 0.999, 0.0]), np.array([232.639, 160.847, 0.0])
    plane = Plane.from_point_normal(R @ p_b + tvec, R @ n_b)
    return d, intr, dist, R, tvec, plane


def _heights(table, name):
    d, intr, dist, R, tvec, plane = table
    prof = extract_stripe(_rgb(d / f"{name}.jpg"), TABLE_PARAMS, expected_size=(1280, 720))
    pts = triangulate(prof, intr, plane, dist)
    Xb = (pts.points - tvec) @ R  # board frame: z = height above the table (mm)
    return prof, pts, Xb


def test_table_stripe_found_only_where_the_laser_is(table):
    d = table[0]
    for i in range(6):  # the checkerboard without laser
        assert not extract_stripe(_rgb(d / f"slika{i}.jpg"), TABLE_PARAMS).ok, f"slika{i}"
    for name in [f"slika{i}" for i in range(6, 20)] + ["slikaA"]:
        p = extract_stripe(_rgb(d / f"{name}.jpg"), TABLE_PARAMS)
        assert p.ok and len(p) > 600, name


def test_table_plane_is_flat(table):
    prof, pts, Xb = _heights(table, "slika7")
    m = pts.u >= 60  # PROVENANCE: a glare spot at u < 60 reads 6-8 mm
    z = Xb[m, 2]
    print(f"\nslika7 table: heights over {np.ptp(Xb[m, 0]):.0f} mm of line: mean {z.mean():.2f} mm, SD {z.std():.2f} mm, "
          f"1st-99th percentile {np.percentile(z, 1):.2f} to {np.percentile(z, 99):.2f} mm (PROVENANCE: 0.1-1.2 mm)")
    assert np.ptp(Xb[m, 0]) > 200
    assert -0.5 < np.percentile(z, 1) and np.percentile(z, 99) < 2.0 and z.std() < 0.6


@pytest.mark.parametrize("name,lo,hi,what", [
    ("slika9", 46.0, 51.0, "white block"),
    ("slika8", 11.0, 12.8, "phone"),
    ("slikaA", 15.0, 16.0, "remote (low exposure)"),
])
def test_object_heights_match_provenance(table, name, lo, hi, what):
    _, _, Xb = _heights(table, name)
    z = Xb[:, 2]
    top = z[z > 0.5 * lo]
    h = float(np.median(top))
    print(f"\n{name} {what}: top {h:.2f} mm (median of {top.size} points above {0.5 * lo:.1f} mm; PROVENANCE {lo}-{hi} mm)")
    assert lo - 0.5 <= h <= hi + 0.5


def test_remote_scan_sequence(table):
    tops = []
    for i in range(10, 20):
        _, _, Xb = _heights(table, f"slika{i}")
        z = Xb[:, 2]
        tops.append(float(np.median(z[z > 8.0])))
    print(f"\nslika10-19 remote top: {np.round(tops, 2)} mm (PROVENANCE: ~15 mm above a sheet ~2-3.5 mm above the table)")
    assert all(13.0 <= t <= 19.5 for t in tops)


@pytest.fixture(scope="module")
def circlegrid():
    d = _folder("laser_red_circlegrid")
    fs = cv2.FileStorage(str(d / "Parameters.xml"), cv2.FILE_STORAGE_READ)
    K = fs.getNode("cameraMatrix").mat()
    dist = fs.getNode("distCoeffs").mat().ravel()
    abcd = [fs.getNode(f"Formular_{k}").real() for k in "ABCD"]
    fs.release()
    intr = CameraIntrinsics(1920, 1080, K[0, 0], K[1, 1], K[0, 2], K[1, 2])
    source = Plane.from_abcd(*abcd)  # A x + B y + C z = D (PROVENANCE: verified sign convention)
    # The red stripe clips the R channel over ~16 rows on the white target; its core is where G
    # and B rise too, so the centre is taken on G of (light - calib), hue not tested.
    params = replace(RED_650, channel=1, hue=(0, 179), min_saturation=0, min_segment_px=30)
    views = []
    for i in range(12):
        light, calib = _rgb(d / f"light{i}.jpg"), _rgb(d / f"calib{i}.jpg")
        gray = cv2.cvtColor(calib, cv2.COLOR_RGB2GRAY)
        target, region, rms, why = target_from_circle_grid(gray, intr, dist, (7, 7), 38.0)
        assert target is not None, (i, why)
        board = cv2.dilate(region.astype(np.uint8), np.ones((81, 81), np.uint8)).astype(bool)  # the white border
        prof = extract_stripe(cv2.subtract(light, calib), params, expected_size=(1920, 1080))
        views.append(TargetView(prof, target, board, f"light{i}"))
    return intr, dist, source, views


def _on_target(view: TargetView, intr):
    p = view.profile
    ui = np.clip(np.round(p.u).astype(int), 0, intr.width - 1)
    vi = np.clip(np.round(p.v).astype(int), 0, intr.height - 1)
    return p.select(view.region[vi, ui])


def test_red_calibration_agrees_with_the_source_and_predicts_held_out_targets(circlegrid):
    intr, dist, source, views = circlegrid
    assert all(v.profile.ok for v in views)
    cal = calibrate_laser_plane(views, intr, dist, inlier_threshold=2.0, rng=np.random.default_rng(0))
    ang = np.degrees(cal.plane.angle_to(source))
    print(f"\nred laser plane from 12 target poses: {ang:.3f} deg and {cal.plane.offset - source.offset:+.2f} mm from the "
          f"source's plane; fit RMS {cal.rms:.3f} mm over {cal.n_points} points")
    assert cal.ok and cal.n_views == 12 and ang < 1.0 and abs(cal.plane.offset - source.offset) < 3.0
    # The source's own plane with our stripe centres (PROVENANCE: a naive extractor lands 12-20 mm
    # in front of the targets).
    bias = []
    for v in views:
        e = v.target.signed_distance(triangulate(_on_target(v, intr), intr, source, dist).points)
        bias.append(float(np.median(e)))
    print(f"source plane + our stripe: median offset from the targets {np.round(bias, 1)} mm")
    assert max(abs(b) for b in bias) < 12.0
    # Leave one out: calibrate on 11 poses, triangulate the 12th and compare with its target.
    loo = []
    for k in range(12):
        c = calibrate_laser_plane([v for j, v in enumerate(views) if j != k], intr, dist, inlier_threshold=2.0,
                                  rng=np.random.default_rng(k))
        e = views[k].target.signed_distance(triangulate(_on_target(views[k], intr), intr, c.plane, dist).points)
        loo.append((float(np.median(e)), float(np.percentile(np.abs(e), 90))))
    loo = np.array(loo)
    print(f"leave-one-out: median offset of the held-out stripe from its target {np.round(loo[:, 0], 2)} mm; "
          f"90th percentile |offset| {np.round(loo[:, 1], 2)} mm")
    assert np.abs(loo[:, 0]).max() < 1.0 and loo[:, 1].max() < 4.0


def test_green_checkerboard_plane_is_self_consistent():
    d = _folder("laser_green_checkerboard")
    intr = CameraIntrinsics(640, 480, 514.41205, 685.92876, 329.83671, 237.71471)  # PROVENANCE (anisotropic)
    dist = np.array([-0.350373, 0.158447, 0.000735, -0.000231, 0.0])
    params = replace(GREEN_532, axis="rows", min_segment_px=20)  # a near-vertical stripe
    views = []
    for i in range(6):
        img = _rgb(d / f"{i}_right.jpg")
        target, region, rms, why = target_from_chessboard(cv2.cvtColor(img, cv2.COLOR_RGB2GRAY), intr, dist, (6, 8),
                                                          (40.0, 40.0))
        assert target is not None, (i, why)
        prof = extract_stripe(img, params)
        assert prof.ok
        views.append(TargetView(prof, target, region, f"{i}_right"))
    cal = calibrate_laser_plane(views, intr, dist, inlier_threshold=2.0, rng=np.random.default_rng(0))
    print(f"\ngreen checkerboard: laser plane from 6 poses, coplanarity RMS {cal.rms:.3f} mm over {cal.n_points} points; "
          f"per pose {np.round(cal.per_view_rms, 3)} mm; plane {np.round(cal.plane.normal, 4)}, {cal.plane.offset:.1f} mm "
          f"from the camera")
    assert cal.ok and cal.n_views == 6 and cal.rms < 1.0
