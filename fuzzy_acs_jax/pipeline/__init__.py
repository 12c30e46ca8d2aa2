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
from .navigation import navigate, planning_radius_px
from .planner import clear_memory_cache, graph_cache_dir
from .planning import PLAN_DEFAULTS, REFINE_MODES, Planner, plan, plan_closed_loop, plan_problem
from .results import FollowResult, NavigateResult, PlanResult
from .scenes import SceneRun, drive_scene_loop

__all__ = [
    "PLAN_DEFAULTS", "ClosedLoop", "FollowResult", "LoopParams", "LoopStats", "MATLAB_PURSUIT", "NavigateResult",
    "PlanResult", "Planner", "REFINE_MODES", "SceneRun", "drive_scene_loop", "check_segments", "clear_memory_cache", "graph_cache_dir", "default_horizon", "follow", "loop_config",
    "make_closed_loop_solver", "navigate", "plan", "planning_radius_px", "plan_closed_loop", "plan_problem", "robot_cost", "run"
]
