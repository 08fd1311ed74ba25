"""wheelsim: perception."""
from perception.ramp import RampDetection, RampDetectionResult, RampParams, detect_ramps  # noqa: E402,F401
