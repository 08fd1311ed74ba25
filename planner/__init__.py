"""wheelsim.planner: mecanum kinematics (A* and the costmap are future work, see docs/ARCHITECTURE.md)."""

from planner.kinematics import (  # noqa: F401
    SMALL_ROBOT, WHEELCHAIR, BodyTwist, MecanumGeometry, Pose2D, forward_kinematics, ik_matrix, integrate,
    inverse_kinematics, state_transition,
)
