"""wheelsim.planner: mecanum kinematics (A* and the costmap are future work, see docs/ARCHITECTURE.md)."""

from core.robot import SMALL_ROBOT, WHEELCHAIR  # noqa: F401
from core.kinematics import (  # noqa: F401
    BodyTwist, MecanumGeometry, Pose2D, forward_kinematics, ik_matrix, integrate,
    inverse_kinematics, state_transition,
)
