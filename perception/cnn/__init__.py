"""CNN obstacle recognition (the second paper's YOLO-style detector) and its box-gated laser pipeline.

* :mod:`perception.cnn.records`: Detection / DetectionResult / GatedObstacle / GatedResult, DetectorParams.
* :mod:`perception.cnn.model`: the torch network (imported only for training and the torch backend).
* :mod:`perception.cnn.infer`: Detector (onnxruntime or torch), decoding, NMS.
* :mod:`perception.cnn.gated`: boxes -> gated stripe binarisation -> triangulation -> measurements.

See docs/cnn.md.
"""

from perception.cnn.gated import GateParams, LaserCalib, gated_measure
from perception.cnn.infer import MODEL_DIR, Detector, check_image
from perception.cnn.records import (CLASSES, Detection, DetectionResult, DetectorParams, GatedObstacle, GatedResult,
                                    box_records, gated_records)

__all__ = ["CLASSES", "Detection", "DetectionResult", "DetectorParams", "Detector", "GatedObstacle", "GatedResult",
           "GateParams", "LaserCalib", "MODEL_DIR", "box_records", "check_image", "gated_records", "gated_measure"]
