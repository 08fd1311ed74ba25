"""wheelsim.core: the shared vocabulary every package imports, importing none of them.

The error type, Frame / CameraIntrinsics / transforms, seeding rules, the one traversability rule,
mecanum kinematics and robot dimensions (read from models/), file readers and writers.
"""

from core.errors import WheelsimError  # noqa: F401
from core.frame import CameraIntrinsics, Frame, depth_to_points, invert_transform, transform_points  # noqa: F401
from core.traversability import PROFILES, TraversabilityProfile, traversability  # noqa: F401
