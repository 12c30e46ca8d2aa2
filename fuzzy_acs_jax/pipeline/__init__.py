"""Host-side entry points that chain the cores: plan, follow, navigate, the closed-loop colony."""

from .closed_loop import (
    MATLAB_PURSUIT,
    ClosedLoop,
    LoopParams,
    LoopStats,
    default_horizon,
    loop_config,
    make_closed_loop_solver,
    robot_cost,
    run,
)
from .following import check_segments, follow
from .navigation import navigate
from .planning import PLAN_DEFAULTS, REFINE_MODES, plan, plan_closed_loop, plan_problem
from .results import FollowResult, NavigateResult, PlanResult

__all__ = [
    "PLAN_DEFAULTS", "ClosedLoop", "FollowResult", "LoopParams", "LoopStats", "MATLAB_PURSUIT", "NavigateResult",
    "PlanResult", "REFINE_MODES", "check_segments", "default_horizon", "follow", "loop_config",
    "make_closed_loop_solver", "navigate", "plan", "plan_closed_loop", "plan_problem", "robot_cost", "run"
]
