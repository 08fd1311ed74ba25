"""Running the detector: image checks, resizing, the network (onnxruntime or torch), decoding, NMS.

``Detector.detect(image) -> DetectionResult`` is the pure entry point: an RGB image in, typed
boxes out (in the input image's pixel coordinates). The network runs at its input size
(160 x 120) after an area-averaging resize (cv2.INTER_AREA), the same one the evaluation uses.

Degenerate images (a single value everywhere) give no detection with reason
``"uniform_image"``; a wrong type or shape raises :class:`core.errors.WheelsimError`.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from core.errors import WheelsimError
from perception.cnn.records import CLASSES, Detection, DetectionResult, DetectorParams

#: Shipped weights (ONNX + torch state dict + manifest).
MODEL_DIR = Path(__file__).resolve().parents[2] / "models" / "cnn"
STRIDE = 8


def check_image(image: object, what: str = "image") -> np.ndarray:
    """The image as an (H, W, 3) uint8 array, or WheelsimError naming what is wrong."""
    if not isinstance(image, np.ndarray):
        raise WheelsimError(f"{what}: expected a numpy (H, W, 3) uint8 RGB array, got {type(image).__name__}")
    if image.ndim != 3 or image.shape[2] != 3:
        raise WheelsimError(f"{what}: expected shape (H, W, 3), got {image.shape}")
    if image.shape[0] < 8 or image.shape[1] < 8:
        raise WheelsimError(f"{what}: image {image.shape[1]}x{image.shape[0]} is empty or smaller than 8x8 pixels")
    if image.dtype != np.uint8:
        raise WheelsimError(f"{what}: expected dtype uint8, got {image.dtype}")
    return image


def preprocess(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """(1, 3, h, w) float32 0..1 network input from an RGB uint8 image (area resize)."""
    w, h = size
    x = image if image.shape[:2] == (h, w) else cv2.resize(image, (w, h), interpolation=cv2.INTER_AREA)
    return np.ascontiguousarray(x.transpose(2, 0, 1)[None], dtype=np.float32) * np.float32(1.0 / 255.0)


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-x))


def decode(raw: np.ndarray, params: DetectorParams, image_size: tuple[int, int],
           classes: tuple[str, ...] = CLASSES) -> DetectionResult:
    """Boxes from one raw output (5 + C, Hc, Wc): scores, ltrb decoding, class-aware NMS.

    Args:
        raw: the network output of one image.
        params: thresholds.
        image_size: (width, height) of the original image (boxes are scaled to it).
        classes: class names in output order.
    """
    raw = np.asarray(raw, dtype=np.float32)
    C = raw.shape[0] - 5
    hc, wc = raw.shape[1:]
    obj = _sigmoid(raw[0])
    logits = raw[5:]
    logits = logits - logits.max(axis=0, keepdims=True)
    p = np.exp(logits)
    p /= p.sum(axis=0, keepdims=True)
    cls = p.argmax(axis=0)
    score = obj * p.max(axis=0)
    keep = score >= params.score_threshold
    n_raw = int(keep.sum())
    if n_raw == 0:
        return DetectionResult((), image_size, "", 0)
    iy, ix = np.nonzero(keep)
    d = np.exp(np.clip(raw[1:5, iy, ix], -8.0, 4.0)) * STRIDE  # l t r b (input pixels)
    cx, cy = (ix + 0.5) * STRIDE, (iy + 0.5) * STRIDE
    sx = image_size[0] / params.input_size[0]
    sy = image_size[1] / params.input_size[1]
    x0 = np.clip((cx - d[0]) * sx, 0, image_size[0])
    y0 = np.clip((cy - d[1]) * sy, 0, image_size[1])
    x1 = np.clip((cx + d[2]) * sx, 0, image_size[0])
    y1 = np.clip((cy + d[3]) * sy, 0, image_size[1])
    sc = score[iy, ix]
    cl = cls[iy, ix]
    boxes_xywh = np.stack([x0, y0, x1 - x0, y1 - y0], axis=1)
    idx = cv2.dnn.NMSBoxesBatched(boxes_xywh.tolist(), sc.astype(float).tolist(), cl.astype(int).tolist(),
                                  float(params.score_threshold), float(params.nms_iou))
    idx = np.asarray(idx, dtype=np.int64).reshape(-1)
    idx = idx[np.argsort(-sc[idx], kind="stable")][: params.max_detections]
    dets = tuple(Detection(classes[int(cl[i])], int(cl[i]), float(sc[i]),
                           (float(x0[i]), float(y0[i]), float(x1[i]), float(y1[i]))) for i in idx)
    del C, hc, wc
    return DetectionResult(dets, image_size, "", n_raw)


class Detector:
    """The CNN obstacle detector with its weights loaded.

    Args:
        model_dir: folder with ``detector.onnx`` / ``detector.pt`` and ``manifest.json``.
        backend: "onnx" (onnxruntime, the fast one) or "torch".
        params: post-processing thresholds.
        threads: intra-op threads of the backend (1 = the one-core budget).
    """

    def __init__(self, model_dir: str | Path = MODEL_DIR, backend: str = "onnx", params: DetectorParams | None = None,
                 threads: int = 1):
        model_dir = Path(model_dir)
        man = model_dir / "manifest.json"
        if not man.is_file():
            raise WheelsimError(f"Detector: no manifest.json in {model_dir} (train with `wheelsim train-cnn`)")
        self.manifest = json.loads(man.read_text())
        self.classes = tuple(self.manifest["classes"])
        self.params = params or DetectorParams(input_size=tuple(self.manifest["input_size"]))
        self.backend = backend
        if backend == "onnx":
            import onnxruntime as ort

            so = ort.SessionOptions()
            so.intra_op_num_threads = int(threads)
            so.inter_op_num_threads = 1
            so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
            path = model_dir / "detector.onnx"
            if not path.is_file():
                raise WheelsimError(f"Detector: {path} missing")
            self._sess = ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])
            self._input = self._sess.get_inputs()[0].name
        elif backend == "torch":
            import torch

            from perception.cnn.model import load_state

            torch.set_num_threads(int(threads))
            self._net = load_state(str(model_dir / "detector.pt"), len(self.classes), int(self.manifest.get("width", 16)))
        else:
            raise WheelsimError(f"Detector.backend: expected 'onnx' or 'torch', got {backend!r}")

    def raw(self, x: np.ndarray) -> np.ndarray:
        """Network output (B, 5 + C, Hc, Wc) for a preprocessed batch (B, 3, h, w)."""
        if self.backend == "onnx":
            return self._sess.run(None, {self._input: x})[0]
        import torch

        with torch.no_grad():
            return self._net(torch.from_numpy(x)).numpy()

    def detect(self, image: np.ndarray) -> DetectionResult:
        """Detect obstacles in an (H, W, 3) uint8 RGB image (boxes in its pixel coordinates)."""
        image = check_image(image)
        size = (int(image.shape[1]), int(image.shape[0]))
        sub = image[:: max(1, image.shape[0] // 32), :: max(1, image.shape[1] // 32)]
        if int(sub.max()) == int(sub.min()) and int(image.max()) == int(image.min()):
            return DetectionResult((), size, "uniform_image", 0)
        raw = self.raw(preprocess(image, self.params.input_size))
        return decode(raw[0], self.params, size, self.classes)

