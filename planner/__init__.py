"""wheelsim: planner."""
