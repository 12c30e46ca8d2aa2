"""``fuzzy-acs``: the command line.

    fuzzy-acs plan                         # built-in map, thesis start and goal, default preset
    fuzzy-acs plan --preset thesis --optimal --plot plan.png --json plan.json
    fuzzy-acs plan ../shared/maps/movingai/arena.map --start 1 10 --goal 38 6 --spacing 1 --radius 10
    fuzzy-acs follow --plot follow.png --gif follow.gif --json follow.json
    fuzzy-acs follow --waypoints plan.json --lookahead 0.15
    fuzzy-acs navigate --refine shortcut --json nav.json --plot nav.png --gif nav.gif
    fuzzy-acs navigate --preset safe --closed-loop --lookahead 0.5
    fuzzy-acs navigate ../shared/maps/movingai/arena.map --start 1 10 --goal 38 6 --spacing 1 --radius 10 --resolution 0.05

Every value (the output file names and formats included) is checked before anything compiles or
is written; a bad one exits with status 2 and one line on stderr naming it. An unreachable goal
is a result: status 0, ``success: false`` and the reason.
"""
from __future__ import annotations

import contextlib
import json
import os
import signal
import sys
import threading
import time
import types
import warnings

import fuzzy_acs_jax as pkg

from .. import maps as maps_lib
from ..graph import ProblemError
from ..maps import with_resolution
from ..pipeline import PlanResult, follow, navigate, plan
from ..pursuit import DiffDrive
from ..pursuit.tuning import tune_for_path
from ..util import compile_cache
from .checks import (
    _check_any_angle,
    _check_follow_numbers,
    _check_outputs,
    _check_planning,
    _controller,
    _error,
    _load_waypoints,
    _parse_overrides,
    _warn_if_it_collides,
)
from .parser import CONTACTS, _UsageError, build_parser
from .progress import _Progress
from .study import _cmd_study

__all__ = ["main"]


#: plan()'s keywords (pipeline.PLAN_DEFAULTS) -> the parsed flag that sets each; contact, refine and
#: progress are set apart, optimal by each command
PLAN_FLAGS = {"resolution_m": "resolution", "spacing": "spacing", "radius": "radius", "robot_radius": "robot_radius",
              "nodes": "nodes", "cost": "cost", "preset": "preset", "seed": "seed", "n_ants": "ants",
              "n_iters": "iters", "max_steps": "max_steps", "memory_gb": "memory_gb"}


def _planning_kwargs(args, progress: _Progress) -> dict:
    """The keywords of ``pipeline.plan`` (and ``navigate``) from the shared planning options."""
    kwargs = {name: getattr(args, flag) for name, flag in PLAN_FLAGS.items()}
    kwargs.update(contact=args.contact or CONTACTS[0], refine=args.refine or False, progress=progress.stage)
    if getattr(args, "no_graph_cache", False):
        kwargs["graph_cache"] = False
    return {**kwargs, **_parse_overrides(args.param)}


def _plan_from_args(args, m, optimal: bool, progress: _Progress):
    """``pipeline.plan`` with the planning options the subcommands share (m: the loaded MAP or None)."""

    kwargs = _planning_kwargs(args, progress)
    progress.stage("planning (building the lattice, compiling and running the colony)")
    return plan(m, args.start, args.goal, optimal=optimal, **kwargs)


def _load_map_arg(args, path, resolution_m=None):
    """The map file ``path`` read with --threshold, at --resolution (else ``resolution_m``); None for no path."""

    if path is None:
        return None
    return with_resolution(maps_lib.load_map(path, threshold=args.threshold),
                           args.resolution if args.resolution is not None else resolution_m)


def _cmd_plan(args) -> int:

    try:
        _check_planning(args)
        _check_outputs(args)
        with _Progress("plan", not args.quiet) as progress:
            m = _load_map_arg(args, args.map)
            res = _plan_from_args(args, m, args.optimal, progress)
    except (_UsageError, maps_lib.MapError, ProblemError, ValueError) as err:
        return _error("plan", err)
    return _emit(res, args, "plan")


def _emit(res, args, command) -> int:
    """Writes what was asked for (JSON, figure, animation) and prints the one human line."""
    _add_startup(res)
    to_stdout = args.json == "-"  # then stdout holds the JSON alone; the summary goes to stderr
    try:
        with _Progress(command, not args.quiet) as progress:
            if to_stdout:
                print(json.dumps(res.to_json(), indent=2, allow_nan=False))
            elif args.json:
                progress.stage(f"writing {args.json}")
                res.save_json(args.json)
            if args.plot:
                progress.stage(f"drawing {args.plot}")
                res.plot(args.plot)
            if getattr(args, "gif", None):
                progress.stage(f"rendering {args.gif}")
                res.gif(args.gif)
    except OSError as err:
        print(f"fuzzy-acs {command}: error: cannot write {err.filename!r}: {err.strerror}", file=sys.stderr)
        return 2
    if not args.quiet:
        print(res.summary(), file=sys.stderr if to_stdout else sys.stdout)
    return 0


#: the planning flags 'follow' ignores with --waypoints (the plan file fixes them)
_PLANNING_DESTS = ("start", "goal", "robot_radius", "preset", "ants", "iters", "spacing", "radius", "seed", "nodes",
                   "cost", "param", "refine", "max_steps")


def _planning_flags_given(args) -> list[str]:
    """The planning flags given on this 'follow' command line (against the parser's defaults)."""
    defaults = build_parser().parse_args(["follow"])
    return [f"--{d.replace('_', '-')}" for d in _PLANNING_DESTS
            if hasattr(args, d) and getattr(args, d) != getattr(defaults, d, None)]


def _cmd_follow(args) -> int:

    try:
        _check_follow_numbers(args)
        if not args.waypoints:
            _check_planning(args)
        elif given := " ".join(_planning_flags_given(args)):
            raise _UsageError(f"--waypoints {args.waypoints} fixes the path; {given} would plan another: "
                              "leave them out, or plan with them (without --waypoints)")
        _check_outputs(args)
        wp = map_path = res_m = None
        contact = None  # a plan made here is checked with its own convention
        if args.waypoints:
            wp, map_path, contact, res_m, wp_preset = _load_waypoints(args.waypoints)
            _warn_if_it_collides("follow", wp_preset, args.lookahead)
            if args.contact is not None and args.contact != contact:
                raise _UsageError(f"--contact {args.contact} but the plan in {args.waypoints} was made with contact "
                                  f"{contact}: leave --contact out to check it with the plan's convention")
        params = _controller(args)
        with _Progress("follow", not args.quiet) as progress:
            if wp is not None:
                if args.map is None and map_path and not os.path.exists(map_path):
                    raise _UsageError(f"the map of the plan in {args.waypoints}, {map_path!r}, does not exist; "
                                      "give it as MAP")
                m = _load_map_arg(args, args.map or map_path, res_m)
                if m is None:  # the built-in map

                    m = with_resolution(maps_lib.builtin_map(), args.resolution or res_m)
                path = wp
            else:
                _warn_if_it_collides("follow", args.preset, args.lookahead)
                m = _load_map_arg(args, args.map)
                path = _plan_from_args(args, m, False, progress)
                if not path.success:
                    if not args.quiet:
                        print(f"nothing to follow: {path.reason}")
                    return 0
                m = path.problem.map  # at --resolution
            allow = args.allow_collisions or _check_any_angle(path, m, contact)
            if args.controller == "tuned":
                progress.stage("tuning the controller for the path (compiling and running Adam)")
                params = tune_for_path(path.waypoints if isinstance(path, PlanResult) else path, m, init=params,
                                       dt=args.dt)
            progress.stage("following the path (compiling and running the rollout)")
            res = follow(path, m, params=params, dt=args.dt, horizon=args.horizon, mode=args.mode,
                         integrator=args.integrator, regulated=args.controller != "pure", allow_collisions=allow,
                         contact=contact)
    except (_UsageError, maps_lib.MapError, ProblemError, ValueError) as err:
        return _error("follow", err)
    return _emit(res, args, "follow")


def _cmd_navigate(args) -> int:

    try:
        _check_follow_numbers(args)
        _check_planning(args)
        _check_outputs(args)
        params = _controller(args)
        scene = _scene_kwargs(args)
        _warn_if_it_collides("navigate", args.preset, args.lookahead)
        with _Progress("navigate", not args.quiet) as progress:
            m = _load_map_arg(args, args.map)
            progress.stage("planning (building the lattice, compiling and running the colony)")
            res = navigate(m, args.start, args.goal, robot=DiffDrive(), pursuit=params, dt=args.dt,
                           horizon=args.horizon, mode=args.mode, integrator=args.integrator,
                           regulated=args.controller != "pure", tune=args.controller == "tuned",
                           allow_collisions=args.allow_collisions, optimal=args.optimal,
                           closed_loop=args.closed_loop, **scene, **_planning_kwargs(args, progress))
    except (_UsageError, maps_lib.MapError, ProblemError, ValueError) as err:
        return _error("navigate", err)
    return _emit(res, args, "navigate")


def _scene_kwargs(args) -> dict:
    """navigate's scene keywords from --scene and its options (which need it), checked."""
    given = {"--replanner": args.replanner, "--replan": args.replan, "--period": args.period,
             "--warm-start/--cold-start": args.warm_start}
    if args.scene is None:
        if named := " ".join(k for k, v in given.items() if v is not None):
            raise _UsageError(f"{named} set the replanning loop through a scene: give --scene SCENE.toml")
        return {}
    if args.closed_loop or args.controller == "tuned":
        raise _UsageError(f"--scene drives the replanning loop with the given controller; not with "
                          f"{'--closed-loop' if args.closed_loop else '--controller tuned'}")
    if not os.path.isfile(args.scene):
        raise _UsageError(f"--scene {args.scene!r}: no such file")
    return {"scene": args.scene, "replanner": args.replanner or "colony", "replan": args.replan or "blocked",
            "period": args.period or 20, "warm_start": True if args.warm_start is None else args.warm_start}


#: What the command's start-up took (``_start_jax``): ``import_s`` and ``compile_cache_dir``; the
#: JSON's "timing" gains them, and ``command_s`` (from the CLI's start to the result).
_STARTUP: dict = {}
_FIRST_CALL = True


def _start_jax(args) -> None:
    """Turns the persistent compilation cache on (unless --no-compile-cache or
    $FUZZY_ACS_COMPILE_CACHE=off) before anything compiles, and imports JAX and the planner,
    timed (``_STARTUP``)."""

    _STARTUP.clear()
    compiles = args.command in ("plan", "follow", "navigate") or (
        args.command == "study" and getattr(args, "study_command", None) == "run")
    if not compiles:
        return

    t = time.perf_counter()
    if getattr(args, "no_compile_cache", False) or compile_cache.disabled_by_env():
        compile_cache.disable_compile_cache()
        folder = None
    else:
        folder = compile_cache.enable_compile_cache()
    # the package (JAX with it) is imported before this module runs: its own clock says how long
    # (once per process: a second main() in the same process imports nothing)
    global _FIRST_CALL
    imported = getattr(pkg, "_IMPORT_END", t) - getattr(pkg, "_IMPORT_START", t) if _FIRST_CALL else 0.0
    start = min(getattr(pkg, "_IMPORT_START", t), t) if _FIRST_CALL else t
    _FIRST_CALL = False
    _STARTUP.update(import_s=imported, cache_setup_s=time.perf_counter() - t, compile_cache_dir=folder)
    _STARTUP["_start"] = start


def _add_startup(res) -> None:
    """The command's start-up times into ``res.timing`` (a PlanResult's, or navigate's and its plan's)."""
    if not _STARTUP:
        return
    extra = {k: v for k, v in _STARTUP.items() if not k.startswith("_")}
    extra["command_s"] = time.perf_counter() - _STARTUP["_start"]
    for timing in (getattr(res, "timing", None), getattr(getattr(res, "plan", None), "timing", None)):
        if isinstance(timing, dict):
            timing.update(extra)


def main(argv=None) -> int:
    """Runs the command line; returns the exit status (argparse's own exits included)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # --help, --version, a value argparse rejected
        return stop.code if isinstance(stop.code, int) else (0 if stop.code is None else 2)
    if args.command is None:
        parser.print_help()
        return 0
    prog = f"fuzzy-acs {args.command}" + (f" {args.study_command}" if getattr(args, "study_command", None) else "")
    with _one_line_faults(prog, resumable=getattr(args, "study_command", None) == "run") as status:
        _start_jax(args)
        command = {"plan": _cmd_plan, "study": _cmd_study, "navigate": _cmd_navigate}.get(args.command, _cmd_follow)
        status.code = command(args)
    return status.code


class _Terminated(BaseException):
    """SIGTERM, raised where the process is (as Ctrl-C raises KeyboardInterrupt): every
    ``finally`` and temp-file clean-up runs before the command ends."""


def _raise_terminated(signum, frame):
    raise _Terminated()


@contextlib.contextmanager
def _one_line_faults(prog: str, resumable: bool):
    """The expected ways a command stops early, each as one line on stderr and an exit status:
    Ctrl-C 130, SIGTERM 143, an OS error (a full disk, a read-only folder, a file-size limit) or
    out of memory (XLA's RESOURCE_EXHAUSTED, NumPy's MemoryError) 1. Files in flight are temp files, removed on the way out; final names are
    complete. Anything else keeps its traceback."""
    status = types.SimpleNamespace(code=1)
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _raise_terminated) if in_main else None
    again = "; rerun the same command to resume" if resumable else ""
    old_show = warnings.showwarning
    warnings.showwarning = lambda msg, cat, *a, **k: print(f"{prog}: warning: {msg}", file=sys.stderr)
    try:
        yield status
    except KeyboardInterrupt:
        print(f"{prog}: interrupted{again}", file=sys.stderr)
        status.code = 130
    except _Terminated:
        print(f"{prog}: terminated{again}", file=sys.stderr)
        status.code = 143
    except OSError as err:
        where = f"{err.filename}: " if err.filename else ""
        print(f"{prog}: error: {where}{err.strerror or err}{again}", file=sys.stderr)
        status.code = 1
    except Exception as err:  # XLA's out of memory is a runtime error of jaxlib's own type; NumPy's a MemoryError
        if not isinstance(err, MemoryError) and "RESOURCE_EXHAUSTED" not in str(err):
            raise
        print(f"{prog}: error: out of memory ({(str(err).splitlines() or [type(err).__name__])[0][:160]}); plan for "
              "less with a smaller --memory-gb, fewer --ants or a coarser --spacing", file=sys.stderr)
        status.code = 1
    finally:
        warnings.showwarning = old_show
        if in_main:
            signal.signal(signal.SIGTERM, previous)


def run() -> None:
    """The ``fuzzy-acs`` console script: :func:`main`, then the process ends at once with its status.

    A finished command has written and closed all it writes (results go to a temp file, then a
    rename; JAX's persistent cache stores an executable when it is compiled), so what the
    interpreter would do at exit is only tearing down: ~0.2 s here, most of it freeing the XLA
    client, of a command that takes ~1.5 s. stdout and stderr are flushed first. An
    exception is not caught here: it ends the process the usual way, with its traceback.
    """
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(int(code))


if __name__ == "__main__":
    run()
