"""Checks on the command line's values and outputs, before any work starts."""
from __future__ import annotations

import dataclasses
import os
import sys
import tempfile

from ..colony import Params
from ..graph import EXACT_SCALE, segments_feasible
from ..pipeline.following import _path_and_map, _resolve_contact
from ..pursuit import DiffDrive, PursuitParams
from .parser import CONTACTS, CONTROLLERS, PLOT_FORMATS, _UsageError


# ----------------------------------------------------------------------------------------------
# Checks that run before anything is loaded, compiled or written
# ----------------------------------------------------------------------------------------------
def _check_output(flag: str, path: str) -> str:
    """The absolute target; a _UsageError unless its folder exists or can be created."""
    if not path:
        raise _UsageError(f"{flag}: the file name is empty")
    target = os.path.abspath(path)
    if os.path.isdir(target):
        raise _UsageError(f"{flag} {path!r}: is a folder; give a file name")
    probe = os.path.dirname(target)
    while not os.path.exists(probe):
        probe = os.path.dirname(probe)
    if not os.path.isdir(probe):
        raise _UsageError(f"{flag} {path!r}: cannot write there: {probe!r} is a file, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise _UsageError(f"{flag} {path!r}: cannot write there: no permission to write in {probe!r}")
    try:  # root passes os.access everywhere (e.g. /proc): try an unnamed file, gone when closed
        tempfile.TemporaryFile(dir=probe).close()
    except OSError as err:
        raise _UsageError(f"{flag} {path!r}: cannot write in {probe!r}: {err.strerror}") from None
    return target


def _check_outputs(args) -> None:
    """Output formats and folders, before any planning (nothing is written when one is bad)."""
    seen = {}
    plot, gif = getattr(args, "plot", None), getattr(args, "gif", None)
    if plot is not None:
        ext = os.path.splitext(plot)[1].lower().lstrip(".")
        if ext not in PLOT_FORMATS:
            got = f"'.{ext}'" if ext else "no extension"
            raise _UsageError(f"--plot {plot!r}: cannot write a figure as {got}; use one of "
                              + " ".join("." + f for f in PLOT_FORMATS))
    if gif is not None and os.path.splitext(gif)[1].lower() != ".gif":
        raise _UsageError(f"--gif {gif!r}: the animation is written as GIF only; name the file *.gif")
    for flag in ("--json", "--plot", "--gif"):
        path = getattr(args, flag.lstrip("-"), None)
        if path is None or (flag == "--json" and path == "-"):  # --json -: the JSON on stdout
            continue
        target = _check_output(flag, path)
        if target in seen:
            raise _UsageError(f"{flag} and {seen[target]} name the same file {path!r}")
        seen[target] = flag


#: the longest rollout a command runs, in steps (a lax.scan of this many steps per robot)
MAX_HORIZON = 1_000_000


#: the controller flags and the PursuitParams field each replaces
_CONTROLLER_FLAGS = (("lookahead", "lookahead_m"), ("speed", "v_m_s"), ("max_omega", "max_omega"),
                     ("goal_radius", "goal_radius_m"))


def _controller(args) -> PursuitParams:
    """The --controller's settings with the flags given in place of their numbers (after
    :func:`_check_follow_numbers`)."""
    return dataclasses.replace(CONTROLLERS[args.controller],
                               **{field: getattr(args, flag) for flag, field in _CONTROLLER_FLAGS})


def _check_follow_numbers(args) -> None:
    """The controller's and the rollout's numbers, against the default drive (DiffDrive()); the
    controller flags not given (None) are first filled with the --controller's values."""
    for flag, field in _CONTROLLER_FLAGS:
        if getattr(args, flag) is None:
            setattr(args, flag, float(getattr(CONTROLLERS[args.controller], field)))
    if args.controller == "tuned" and (args.mode, args.integrator) != ("matlab", "exact"):
        raise _UsageError(f"--controller tuned tunes for --mode matlab and --integrator exact, got --mode {args.mode} "
                          f"--integrator {args.integrator}: leave them out, or use --controller regulated")
    if args.controller == "tuned" and getattr(args, "closed_loop", False):
        raise _UsageError("--controller tuned with --closed-loop: the colony would drive the untuned controller; "
                          "choose one")
    for name, v in (("--lookahead", args.lookahead), ("--speed", args.speed), ("--max-omega", args.max_omega),
                    ("--goal-radius", args.goal_radius), ("--dt", args.dt)):
        if not (v > 0 and v != float("inf")):
            raise _UsageError(f"{name} must be a finite number > 0, got {v}")
    if args.dt > 1.0:
        raise _UsageError(f"--dt must be in (0, 1] s, got {args.dt:g}")
    if args.speed * args.dt > args.lookahead:
        raise _UsageError(f"--speed {args.speed:g} m/s x --dt {args.dt:g} s moves the robot {args.speed * args.dt:g} m "
                          f"per step, past its --lookahead of {args.lookahead:g} m; use a smaller --dt or --speed")
    drive = DiffDrive()
    v_max = float(drive.max_wheel_speed) * float(drive.wheel_radius_m)
    w_max = 2.0 * v_max / float(drive.track_width_m)
    if args.speed > v_max:
        raise _UsageError(f"--speed {args.speed:g} m/s is beyond the drive's {v_max:g} m/s (wheel speed limit "
                          f"{float(drive.max_wheel_speed):g} rad/s x wheel radius {float(drive.wheel_radius_m):g} m)")
    if args.max_omega > w_max:
        raise _UsageError(f"--max-omega {args.max_omega:g} rad/s is beyond the drive's {w_max:.3g} rad/s (turning "
                          "on the spot with both wheels at their limit)")
    if args.horizon is not None and args.horizon > MAX_HORIZON:
        raise _UsageError(f"--horizon must be <= {MAX_HORIZON} steps, got {args.horizon}")


def _check_planning(args) -> None:
    if args.map is not None and (args.start is None or args.goal is None):
        raise _UsageError("--start X Y and --goal X Y are required with a MAP")


# ----------------------------------------------------------------------------------------------
# Commands
# ----------------------------------------------------------------------------------------------
#: plan() settings that have their own flag, so --param must not set them (the flag is named instead)
_NOT_PARAMS = {"n_ants": "--ants", "n_iters": "--iters", "max_steps": "--max-steps", "seed": "--seed",
               "spacing": "--spacing", "radius": "--radius", "robot_radius": "--robot-radius", "preset": "--preset",
               "map": "the MAP argument", "optimal": "--optimal", "nodes": "--nodes", "cost": "--cost",
               "resolution_m": "--resolution", "memory_gb": "--memory-gb", "contact": "--contact", "refine": "--refine"}


def _parse_overrides(items):
    names = [f.name for f in dataclasses.fields(Params)]
    out = {}
    for item in items:
        if "=" not in item:
            raise _UsageError(f"--param expects NAME=VALUE, got {item!r}")
        name, value = item.split("=", 1)
        name = name.strip()
        if name in _NOT_PARAMS:
            raise _UsageError(f"--param {name}: not a colony parameter; set it with {_NOT_PARAMS[name]}")
        if name not in names:
            raise _UsageError(f"--param {name}: not a colony parameter (one of: {', '.join(names)})")
        try:
            out[name] = float(value)
        except ValueError:
            raise _UsageError(f"--param {name}: value must be a number, got {value!r}") from None
    return out


def _error(command: str, err: Exception) -> int:
    """The one line on stderr for bad input; status 2."""
    text = str(err).replace("pass allow_collisions=True", "pass --allow-collisions")
    print(f"fuzzy-acs {command}: error: {text}", file=sys.stderr)
    return 2


def _load_waypoints(path):
    import json

    try:
        with open(path) as fh:
            data = json.load(fh)
    except (OSError, ValueError) as err:
        raise _UsageError(f"--waypoints {path!r}: not a readable JSON file ({err})") from None
    if not isinstance(data, dict):
        raise _UsageError(f"--waypoints {path!r}: expected the JSON object of 'fuzzy-acs plan --json'")
    wp = data.get("waypoints")
    if data.get("success") is False or wp == []:
        reason = data.get("reason") or "none given"
        raise _UsageError(f"the plan in {path} has no path (reason: {reason})")
    if not isinstance(wp, list) or not all(isinstance(r, list) and len(r) == 2 for r in wp):
        raise _UsageError(f"--waypoints {path!r}: expected a 'waypoints' list of [x, y] pairs")
    problem = data.get("problem") or {}
    contact = problem.get("contact", CONTACTS[0]) if isinstance(problem, dict) else CONTACTS[0]
    if contact not in CONTACTS:
        raise _UsageError(f"--waypoints {path!r}: its problem.contact must be one of "
                          f"{', '.join(repr(c) for c in CONTACTS)}, got {contact!r}")
    map_path = problem.get("map") if isinstance(problem, dict) else None
    res = data.get("resolution_m")
    if res is not None and (isinstance(res, bool) or not isinstance(res, (int, float)) or not 0 < res < float("inf")):
        raise _UsageError(f"--waypoints {path!r}: its resolution_m must be a number > 0 (metres per pixel), got {res!r}")
    return wp, map_path, contact, res, data.get("preset")


#: docs/results/navigation.md: the default preset's paths followed by the MATLAB controller at a
#: 0.5 m lookahead reached the goal without a collision in 15 % of 75 runs (safe: 75 %)
COLLIDING_LOOKAHEAD_M = 0.5


def _warn_if_it_collides(command: str, preset, lookahead_m: float) -> None:
    """One warning line when the table says this path and lookahead collide."""
    if (preset or "default") == "default" and lookahead_m >= COLLIDING_LOOKAHEAD_M:
        print(f"fuzzy-acs {command}: warning: the default preset's paths run along the inflated obstacles; "
              f"at a lookahead of {lookahead_m:g} m (>= {COLLIDING_LOOKAHEAD_M:g}) pure pursuit cuts their corners: "
              "docs/results/navigation.md measured 15 % of such runs reaching the goal without a collision "
              "(--preset safe: 75 %)",
              file=sys.stderr)


def _check_any_angle(path, m, contact) -> bool:
    """An any-angle (refined) path checked with the exact collision rule; True when it was.

    ``follow`` itself checks such points with the same exact rule (``pipeline.check_segments``
    snaps them to the 1/64 px grid), so this check only comes first, on the same inflated map and
    with the same contact convention, to name ``--allow-collisions`` in the error; ``follow`` is
    then told not to check again. Lattice paths and points off that grid return False: ``follow``
    checks them. (``navigate`` leaves the whole check to ``follow``.)
    """
    import numpy as np


    contact = _resolve_contact(path, contact)
    wp, _, inflated, radius_px, _ = _path_and_map(path, m, DiffDrive())
    wp = wp[~np.isnan(wp).any(axis=1)] if wp.ndim == 2 else wp
    if wp.ndim != 2 or len(wp) < 2 or not np.isfinite(wp).all():
        return False  # follow names what is wrong
    scaled = wp * EXACT_SCALE
    if (wp == np.rint(wp)).all() or (scaled != np.rint(scaled)).any():
        return False
    ok = segments_feasible(inflated, wp[:-1], wp[1:], contact)
    if not ok.all():
        i = int(np.nonzero(~ok)[0][0])
        rule = "" if contact == "forbidden" else " (contact allowed: it crosses a blocked square or squeezes between two)"
        raise _UsageError(f"waypoint segment {i} from {wp[i].tolist()} to {wp[i + 1].tolist()} px crosses an obstacle "
                          f"of the map inflated by the robot radius ({radius_px:g} px){rule} or leaves the map; pass "
                          "--allow-collisions to follow it anyway")
    return True
