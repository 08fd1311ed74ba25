"""Training augmentation: a horizontal flip and a photometric camera chain, per image, from a seed.

The photometric part imitates what a real camera (and :mod:`sim.laser`'s richer image chain)
does to the rendered frame, so the detector does not depend on one renderer's look:

* colour jitter: exposure gain, per-channel white-balance gain, black-level bias, saturation,
  gamma;
* defocus: a Gaussian blur (sigma 0.3-1.2 px at the 160 x 120 input);
* Bayer artefacts: the image is mosaicked to an RGGB pattern and demosaicked again by
  OpenCV's bilinear demosaicing (colour fringes on edges and on the laser stripe);
* sensor noise: Gaussian, signal-dependent (shot-like) plus a constant floor;
* JPEG / MJPEG compression at quality 25-95 (block artefacts, chroma subsampling).

Every draw comes from the numpy Generator passed in (``core.seeding``), so an epoch's
augmentation is fixed by the training seed and the epoch number. Works on uint8 (H, W, 3) RGB.
"""

from __future__ import annotations

import cv2
import numpy as np

#: Probability of each photometric stage per image.
P_JITTER, P_BLUR, P_BAYER, P_NOISE, P_JPEG = 0.8, 0.35, 0.2, 0.6, 0.35


def _bayer_roundtrip(img: np.ndarray) -> np.ndarray:
    """Mosaic an RGB uint8 image to RGGB and demosaic it with OpenCV (bilinear)."""
    h, w = img.shape[:2]
    raw = np.empty((h, w), np.uint8)
    raw[0::2, 0::2] = img[0::2, 0::2, 0]  # R
    raw[0::2, 1::2] = img[0::2, 1::2, 1]  # G
    raw[1::2, 0::2] = img[1::2, 0::2, 1]  # G
    raw[1::2, 1::2] = img[1::2, 1::2, 2]  # B
    # OpenCV names Bayer patterns by the second row's first two pixels: RGGB is "BG".
    return cv2.cvtColor(raw, cv2.COLOR_BayerBG2RGB)


def photometric(img: np.ndarray, g: np.random.Generator) -> np.ndarray:
    """The camera-chain augmentation of one uint8 RGB image (module docstring).

    Done on uint8 with OpenCV (addWeighted, a per-channel look-up table, GaussianBlur) rather
    than in float numpy: 4x faster (the augmentation ran at a third of the network's training
    cost per image in float)."""
    out = img
    if g.uniform() < P_JITTER:
        gain = g.uniform(0.6, 1.4)
        wb = g.uniform(0.85, 1.15, size=3)
        bias = g.uniform(-15.0, 15.0)
        sat = g.uniform(0.6, 1.4)
        gamma = g.uniform(0.75, 1.33)
        grey = cv2.cvtColor(cv2.cvtColor(out, cv2.COLOR_RGB2GRAY), cv2.COLOR_GRAY2RGB)
        out = cv2.addWeighted(out, sat, grey, 1.0 - sat, 0.0)
        v = np.arange(256, dtype=np.float64)[:, None] * gain * wb[None, :] + bias
        lut = np.clip(255.0 * np.clip(v / 255.0, 0.0, 1.0) ** gamma + 0.5, 0, 255).astype(np.uint8)
        out = cv2.LUT(out, lut.reshape(256, 1, 3))
    if g.uniform() < P_BLUR:
        out = cv2.GaussianBlur(out, (0, 0), float(g.uniform(0.3, 1.2)))
    if g.uniform() < P_BAYER:
        out = _bayer_roundtrip(out)
    if g.uniform() < P_NOISE:
        shot = g.uniform(0.0, 0.6)  # std = sqrt(shot^2 * value + floor^2) DN
        floor = g.uniform(0.5, 4.0)
        x = out.astype(np.float32)
        std = np.sqrt(np.float32(shot * shot) * x + np.float32(floor * floor))
        x += std * g.standard_normal(size=x.shape, dtype=np.float32)
        out = np.clip(x + 0.5, 0, 255).astype(np.uint8)
    if g.uniform() < P_JPEG:
        q = int(g.integers(25, 96))
        ok, buf = cv2.imencode(".jpg", cv2.cvtColor(out, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, q])
        if ok:
            out = cv2.cvtColor(cv2.imdecode(buf, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    return np.ascontiguousarray(out)


def augment_batch(images: np.ndarray, boxes: list[np.ndarray], g: np.random.Generator,
                  photometric_on: bool = True) -> tuple[np.ndarray, list[np.ndarray]]:
    """Flip (half the images) and photometric augmentation of a uint8 (B, H, W, 3) batch.

    Returns the new batch (uint8, same shape) and the boxes (x0, y0, x1, y1) flipped with it.
    """
    B, H, W = images.shape[:3]
    flip = g.uniform(size=B) < 0.5
    out = np.empty_like(images)
    out_boxes = []
    for i in range(B):
        im = images[i][:, ::-1] if flip[i] else images[i]
        b = boxes[i].copy()
        if flip[i]:
            b[:, [0, 2]] = W - b[:, [2, 0]]
        out[i] = photometric(np.ascontiguousarray(im), g) if photometric_on else im
        out_boxes.append(b)
    return out, out_boxes


def zoom_crop(images: np.ndarray, boxes: list[np.ndarray], ignore: list[np.ndarray], g: np.random.Generator,
              p: float, max_zoom: float = 1.5) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """Scale augmentation: with probability ``p`` per image, a random window of 1 / s of the
    frame (s uniform in [1, max_zoom]) is cut and enlarged back to the frame size (bilinear).

    Boxes are mapped and clipped to the frame; a box that keeps less than half its area is
    flagged ignored (neither object nor background in the targets). The network then sees
    objects up to ``max_zoom`` x larger and more often cut by the border than in the renders.
    No draw at all when ``p`` is 0 (training without it is unchanged). Returns new arrays."""
    if p <= 0.0:
        return images, boxes, ignore
    B, H, W = images.shape[:3]
    out = images.copy()
    nb, ni = [], []
    for i in range(B):
        b, ig = boxes[i], np.asarray(ignore[i], bool)
        if g.uniform() >= p:
            nb.append(b)
            ni.append(ig)
            continue
        s = float(g.uniform(1.0, max_zoom))
        ox, oy = float(g.uniform(0.0, W - W / s)), float(g.uniform(0.0, H - H / s))
        M = np.array([[s, 0.0, -ox * s], [0.0, s, -oy * s]])
        out[i] = cv2.warpAffine(images[i], M, (W, H), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
        m = (b - np.array([ox, oy, ox, oy], np.float32)) * np.float32(s)
        c = np.clip(m, 0.0, np.array([W, H, W, H], np.float32))
        a0 = np.maximum(m[:, 2] - m[:, 0], 0) * np.maximum(m[:, 3] - m[:, 1], 0)
        a1 = np.maximum(c[:, 2] - c[:, 0], 0) * np.maximum(c[:, 3] - c[:, 1], 0)
        nb.append(c.astype(np.float32))
        ni.append(ig | (a1 < 0.5 * np.maximum(a0, 1e-6)))
    return out, nb, ni
