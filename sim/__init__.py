"""wheelsim.sim: scene composition, rendering, sensor models, ground truth, mecanum drive.

Public names are re-exported lazily (PEP 562) so that importing one module stays light.
"""

from importlib import import_module

_EXPORTS = {
    "Scene": "sim.scene", "build_scene": "sim.scene", "place_chair": "sim.scene", "viewpoint_pose": "sim.scene",
    "Renderer": "sim.render",
    "DepthNoise": "sim.sensors", "DepthNoiseParams": "sim.sensors", "params_for_condition": "sim.sensors",
    "capture": "sim.sensors",
    "FrameTruth": "sim.truth", "frame_truth": "sim.truth", "visible_ramp": "sim.truth",
    "RampTruth": "sim.props", "StairTruth": "sim.props", "ObstacleTruth": "sim.props",
    "MecanumDrive": "sim.mecanum",
    "load": "sim.env", "names": "sim.env",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'sim' has no attribute {name!r}")
