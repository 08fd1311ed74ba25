"""wheelsim.planner: nav2-convention costmap, A* over (x, y, theta) (eqs. 17-19), path follower with the
360 mm stop rule, and the mecanum kinematics (eqs. 16, 20) re-exported from core. See docs/closed_loop.md."""

from core.robot import SMALL_ROBOT, WHEELCHAIR  # noqa: F401
from core.kinematics import (  # noqa: F401
    BodyTwist, MecanumGeometry, Pose2D, forward_kinematics, ik_matrix, integrate,
    inverse_kinematics, state_transition,
)
from planner.costmap import (  # noqa: F401
    FREE, INSCRIBED, LETHAL, UNKNOWN, Costmap, CostmapParams, inflation_cost, load_map_server,
)
from planner.astar import AStarParams, AStarPlanner, Footprint, Plan  # noqa: F401
from planner.follower import Command, FollowerParams, PathFollower  # noqa: F401
