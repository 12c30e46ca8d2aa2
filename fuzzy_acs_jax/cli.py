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

import argparse
import os
import sys
import tempfile
import threading
import time

__all__ = ["main", "build_parser", "MAX_STEPS_LIMIT", "PLOT_FORMATS", "CONTACTS", "REFINE_CHOICES"]

#: The largest ``--max-steps`` the command line accepts. A walk without revisits never needs more
#: moves than the lattice has nodes (minus one), and the colony's cost and memory grow with the
#: cap, so a larger value can only waste time (10 000 000 ran for minutes at 3 GB).
MAX_STEPS_LIMIT = 100_000

#: The collision rule's contact conventions (``geometry.CONTACTS``; spelled out here so that
#: ``--help`` does not import JAX), the default first.
CONTACTS = ("forbidden", "allowed")

#: ``--refine`` values (``planner.check_refine``): the exact shortcut, or the shortcut then the smooth pass.
REFINE_CHOICES = ("shortcut", "continuous")

#: Figure formats ``--plot`` accepts (matplotlib writers that need no LaTeX and no extra plugin).
PLOT_FORMATS = ("png", "pdf", "svg", "svgz", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp")

_EXIT_CODES = """\
exit status:
  0  done; also when the goal cannot be reached: the result then says success: false and why
     (a JSON file, if asked for, is written with "success": false and the "reason")
  2  bad input: one line on stderr names the value and the allowed range (the arguments, output
     names and formats included, are checked before anything is computed or written)
  1  an unexpected internal error (please report it, with the command line)
"""

_TOP_HELP = """\
Fuzzy-Ant Colony System path planning for nonholonomic mobile robots (JAX).

  fuzzy-acs plan      plan a path on a map, report its length (and the gap to the exact optimum)
  fuzzy-acs follow    plan (or read a plan) and drive a differential-drive robot along it
  fuzzy-acs navigate  plan, refine and follow in one measured run: reached, collided, time to goal,
                      minimum clearance, length driven, cross-track error
  fuzzy-acs study     run a declared study (maps x queries x grid x seeds) into a folder, and report it

With no MAP they use the built-in 379 x 275 px map (1 px = 2 cm), start (50, 50), goal (250, 250).
Run 'fuzzy-acs plan --help', 'fuzzy-acs follow --help' or 'fuzzy-acs navigate --help' for the options.
"""

_PLAN_HELP = """\
Plan a path with the Fuzzy-Ant Colony System.

Units: coordinates, spacing and radii are pixels: x = column, y = row counted from the first row
of the file (MovingAI convention). With no MAP the built-in 379 x 275 px map (1 px = 2 cm) is used
with the thesis's start (50, 50) and goal (250, 250). MAP may be an image (PNG/PGM/BMP, dark =
obstacle, see --threshold), a ROS map_server YAML, a MovingAI .map or a 0/1 text matrix
(1 = obstacle); with a MAP, --start and --goal are required. Maps that carry no resolution
(MovingAI, matrices: 1 m per cell; plain images: 2 cm per pixel) take --resolution M (m/px); a ROS
YAML and the built-in map carry their own (a different --resolution is an error). The printed
line names the resolution and the robot radius used.

Presets: 'thesis' (the thesis's settings: 10 ants, 100 iterations, rho 0.05, alpha 2, cap 10),
'default' (the best settings found: goal-aware term, local search), 'acs1997', 'mmas'.
The default waypoint cap is max(10, 2h + 2), h = fewest moves from start to goal.

Prints one line: the length in px, the number of moves, the gap to the optimum (--optimal) and the
compile and run times. Runs longer than a few seconds report progress on stderr. With --refine the
line gives the refined length, the colony's lattice length, and the lattice path's gap to the
lattice optimum (the refined path is any-angle and may be shorter than that optimum).
"""


_FOLLOW_HELP = """\
Plan a path (as 'fuzzy-acs plan' does, same options) or read one (--waypoints PLAN.json), then
drive the thesis's differential-drive robot (40 cm diameter, 1 px = 2 cm on the built-in map)
along it with pure pursuit, as a jax.lax.scan rollout. Reports whether the goal was reached, the
time, the cross-track error and the footprint's minimum clearance (collision when negative).

Units: map coordinates in pixels; the controller in metres and seconds (--lookahead m, --speed
m/s, --max-omega rad/s, --goal-radius m, --dt s); the trajectory in the JSON in map pixels
[x, y, theta (rad)], one pose per step until the goal. A plan that finds no path prints
"nothing to follow" and exits 0; a --waypoints file of a failed plan is an error (status 2).
With --waypoints the map's resolution is the plan file's (its "resolution_m") unless --resolution
is given.
"""

_NAVIGATE_HELP = """\
Plan a path (as 'fuzzy-acs plan' does, same options; --refine to shorten it any-angle), then
drive the thesis's differential-drive robot (40 cm diameter) along it with pure pursuit (as
'fuzzy-acs follow' does, same options), and report the verdict.

The robot planned for is the robot that drives: by default the obstacles are inflated by its
20 cm footprint radius in the map's resolution on every map (plan alone uses 0 px on MovingAI
and matrix maps); --robot-radius PX overrides the planning radius only (a path planned for a
smaller radius than the footprint's is checked against the footprint: an error naming the segment
unless --allow-collisions, which then drives it and reports any collision).

Units: map coordinates, spacing and radii in pixels; the controller in metres and seconds
(--lookahead m, --speed m/s, --max-omega rad/s, --goal-radius m, --dt s). --resolution M gives
metres per pixel to maps that carry none (MovingAI and matrices default to 1 m per cell, plain
images to 2 cm per pixel); a ROS YAML and the built-in map carry their own (a different value is
an error). The printed line names the resolution and the robot radius used.

Prints one line: reached or not, the time to the goal, the length driven, the maximum
cross-track error, the footprint's minimum clearance (COLLISION when negative), the resolution,
the robot radius and the times. --json writes, in this order: "reached", "collided",
"time_to_goal_s", "min_clearance_m", "path_length_m" (driven, m), "cross_track_max_m",
"resolution_m", "robot_radius_m", "reason" (empty on a clean arrival), then "plan" and "follow"
(the JSON 'fuzzy-acs plan' and 'fuzzy-acs follow' write; "follow" is null when the plan found no
path), "timing" (load_s, plan_s, follow_s, total_s), "versions" and "provenance". Numbers that do
not exist (no path, goal not reached) are null, never NaN. --plot and --gif draw the follow figure
and animation (the plan figure, still, when there is no path).
"""

_NAVIGATE_EXIT = """\
exit status:
  0  done, whatever the verdict: also when the robot does not reach the goal or collides
     ("reached": false / "collided": true) and when the planner finds no path (then "follow" is
     null, "reason" says why and the "plan" section has success: false)
  2  bad input: one line on stderr names the value and the allowed range (the arguments, output
     names and formats included, are checked before anything is computed or written)
  1  an unexpected internal error (please report it, with the command line)
"""


class _UsageError(Exception):
    """A bad argument found by the command's own checks (exit 2, one line on stderr)."""


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error (argparse prints the usage block first by default)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _int_in(name, lo, hi=None, why=""):
    def parse(text):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if v < lo:
            raise argparse.ArgumentTypeError(f"{name} must be >= {lo}, got {v}")
        if hi is not None and v > hi:
            raise argparse.ArgumentTypeError(f"{name} must be <= {hi}{why}, got {v}")
        return v
    return parse


def _positive_int(name):
    return _int_in(name, 1)


def _number(name):
    def parse(text):
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if v != v:
            raise argparse.ArgumentTypeError(f"{name} must not be NaN")
        return v
    return parse


def _fraction(name):
    def parse(text):
        v = _number(name)(text)
        if not 0.0 < v <= 1.0:
            raise argparse.ArgumentTypeError(f"{name} must be in (0, 1], got {v:g}")
        return v
    return parse


def _resolution(text):
    v = _number("--resolution")(text)
    if not (0.0 < v < float("inf")):
        raise argparse.ArgumentTypeError(f"--resolution must be a finite number > 0 (metres per pixel), got {text}")
    return v


def _seed(text):
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--seed must be an integer, got {text!r}") from None
    if not 0 <= v < 2 ** 32:
        raise argparse.ArgumentTypeError(f"--seed must be an integer in [0, 2**32), got {v}")
    return v


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    from . import __version__

    try:
        jax_v = version("jax")
    except PackageNotFoundError:  # pragma: no cover
        jax_v = "unknown"
    return f"fuzzy-acs {__version__} (jax {jax_v}, Python {sys.version.split()[0]})"


def _add_planning_args(p):
    p.add_argument("map", nargs="?", metavar="MAP", help="map file (default: the built-in 379 x 275 px thesis-like map)")
    p.add_argument("--start", nargs=2, type=int, metavar=("X", "Y"),
                   help="start pixel, x = column, y = row (default on the built-in map: 50 50)")
    p.add_argument("--goal", nargs=2, type=int, metavar=("X", "Y"),
                   help="goal pixel, x = column, y = row (default on the built-in map: 250 250)")
    p.add_argument("--spacing", type=_positive_int("--spacing"), default=10,
                   help="lattice spacing in px, >= 1 (default 10)")
    p.add_argument("--radius", type=_number("--radius"), default=150.0,
                   help="reach radius of one move in px, >= spacing (default 150)")
    p.add_argument("--resolution", type=_resolution, default=None, metavar="M",
                   help="metres per pixel, > 0, for maps that carry none: MovingAI .map and matrix maps (else 1 m "
                        "per cell), plain images (else 0.02 m per pixel); a ROS YAML and the built-in map carry "
                        "their own (a different value is an error)")
    p.add_argument("--robot-radius", type=_number("--robot-radius"), default=None,
                   help="robot radius in px for obstacle inflation (default: 20 cm in the map's resolution, "
                        "i.e. 10 px on the built-in map; 0 for MovingAI and matrix maps unless --resolution is "
                        "given; navigate: the driving robot's 20 cm on every map)")
    p.add_argument("--contact", choices=CONTACTS, default=None,
                   help="contact convention of the collision rule: 'forbidden' (default): a move may not touch a "
                        "blocked pixel's square, edges and corners included (a zero-clearance contact is a "
                        "collision); 'allowed': the any-angle benchmarks' rule (GPPC, Anya, Theta*): a move may "
                        "touch blocked squares' edges and corners but not cross one, pass between two diagonally "
                        "touching ones or run along an edge two share. follow checks the path with the "
                        "convention it was planned with (with --waypoints: the plan file's; 'forbidden' for a "
                        "file that names none)")
    p.add_argument("--nodes", choices=("lattice", "connected", "bridged"), default="lattice",
                   help="node set: 'lattice' (default: the free lattice points, start and goal); 'connected': "
                        "plus the fewest extra nodes that join the lattice wherever the free space is joined "
                        "(one-cell doors at coarse spacing); 'bridged': plus nodes where the lattice's detours are "
                        "long (shorter paths, more nodes). Extra nodes use the same collision rule")
    p.add_argument("--cost", choices=("length", "turn", "clearance"), default="length",
                   help="what the colony minimises: 'length' (default, px); 'clearance': each move's length x "
                        "(1 + w_clear x the fuzzy danger membership of its own clearance, d_sc / d_sa), the 'safe' "
                        "preset's cost (--param w_clear=W); or 'turn': length + w_turn x (sum of "
                        "heading changes, rad) + w_moves x moves (thesis future work 5.2.1); set the weights with "
                        "--param w_turn=PX_PER_RAD --param w_moves=PX; with --optimal the exact turn-aware optimum "
                        "(lifted graph, size-limited) is computed too and the gap is under that cost")
    p.add_argument("--threshold", type=_fraction("--threshold"), default=0.5,
                   help="image maps only (PNG/PGM/BMP; ignored for YAML, .map and matrix maps): a pixel darker "
                        "than this fraction of white is an obstacle, in (0, 1] (default 0.5)")
    p.add_argument("--preset", default="default", choices=("thesis", "default", "safe", "acs1997", "mmas"),
                   help="named settings (default: default; safe: the default under the clearance cost)")
    p.add_argument("--ants", type=_positive_int("--ants"), help="ants per iteration, >= 1 (preset: 10)")
    p.add_argument("--iters", type=_positive_int("--iters"), help="iterations, >= 1 (preset: 100)")
    p.add_argument("--max-steps", type=_int_in("--max-steps", 1, MAX_STEPS_LIMIT,
                                                " (a path never needs more moves than the lattice has nodes)"),
                   help=f"waypoint cap: moves per ant, 1 to {MAX_STEPS_LIMIT} (preset rule: max(10, 2h + 2), "
                        "max(10, 4h + 4) with --cost turn; thesis: 10)")
    p.add_argument("--seed", type=_seed, default=0, help="random seed, integer in [0, 2**32) (default 0)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="override a colony parameter, e.g. --param alpha=2 --param q0=0.5 (repeatable)")
    p.add_argument("--refine", nargs="?", const="continuous", choices=REFINE_CHOICES, default=None,
                   help="after the colony, shorten its best path any-angle: 'shortcut' = exact string pulling over "
                        "the path's vertices, points along it and the obstacle corners near it (never longer, every "
                        "segment checked with the collision rule); 'continuous' (the default of a bare --refine) = "
                        "the shortcut, then a smooth optax pass that trades a little length for clearance and "
                        "smoothness, kept only when every segment passes the collision rule. length and waypoints "
                        "are then the refined path's (points on a 1/64 px grid); lattice_length and "
                        "lattice_waypoints keep the colony's; the gap to the optimum stays the lattice path's")


def _add_cache_arg(p):
    p.add_argument("--no-compile-cache", action="store_true",
                   help="do not read or write the persistent compilation cache (see 'compilation cache' below; "
                        "also $FUZZY_ACS_COMPILE_CACHE=off)")


def _cache_epilog(epilog: str) -> str:
    from .compile_cache import help_text

    return epilog + "\n" + help_text()


def _add_follow_args(p):
    """The pure pursuit and rollout options 'follow' and 'navigate' share (metres, seconds, radians)."""
    p.add_argument("--lookahead", type=_number("--lookahead"), default=0.2, help="lookahead distance in m, > 0 (default 0.2)")
    p.add_argument("--speed", type=_number("--speed"), default=0.3, help="linear speed in m/s, > 0 (default 0.3)")
    p.add_argument("--max-omega", type=_number("--max-omega"), default=2.0,
                   help="angular speed limit in rad/s, > 0 (default 2)")
    p.add_argument("--goal-radius", type=_number("--goal-radius"), default=0.1,
                   help="stop within this distance of the goal, m, > 0 (default 0.1)")
    p.add_argument("--dt", type=_number("--dt"), default=0.1, help="time step in s, > 0 (default 0.1, MATLAB's)")
    p.add_argument("--horizon", type=_positive_int("--horizon"),
                   help="steps, >= 1 (default: three times the path's driving time, at least 1000)")
    p.add_argument("--mode", choices=("matlab", "geometric"), default="matlab",
                   help="matlab: omega = 2 sin(alpha) / L_d (MATLAB's controllerPurePursuit); geometric: times v "
                        "(default matlab)")
    p.add_argument("--integrator", choices=("exact", "euler"), default="exact",
                   help="exact arc about the ICC (thesis) or forward Euler (MATLAB's example robot) (default exact)")
    p.add_argument("--allow-collisions", action="store_true",
                   help="follow waypoints even where a segment crosses an obstacle inflated by the robot radius "
                        "(by default that is an error naming the segment)")


def build_parser() -> argparse.ArgumentParser:
    raw = argparse.RawDescriptionHelpFormatter
    parser = _Parser(prog="fuzzy-acs", description=_TOP_HELP, epilog=_cache_epilog(_EXIT_CODES), formatter_class=raw)
    parser.add_argument("--version", action="version", version=_version(),
                        help="print the package and jax versions and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    p = sub.add_parser("plan", help="plan a path on a map and report its length (and the optimum)",
                       description=_PLAN_HELP, epilog=_cache_epilog(_EXIT_CODES), formatter_class=raw)
    _add_planning_args(p)
    _add_cache_arg(p)
    p.add_argument("--optimal", action="store_true", help="also compute the exact lattice optimum and the gap to it")
    p.add_argument("--json", metavar="OUT", help="write the result as JSON (written atomically; folders are created)")
    p.add_argument("--plot", metavar="OUT.png", help="write a figure: map, pheromone, best path, optimum, convergence "
                   f"(format from the extension: {', '.join('.' + f for f in PLOT_FORMATS[:4])}, ...)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")

    f = sub.add_parser("follow", help="plan (or read a planned path) and follow it with pure pursuit",
                       description=_FOLLOW_HELP, epilog=_cache_epilog(_EXIT_CODES), formatter_class=raw)
    _add_planning_args(f)
    _add_cache_arg(f)
    f.add_argument("--waypoints", metavar="PLAN.json", help="follow the waypoints of a 'fuzzy-acs plan --json' file "
                   "instead of planning (its map is used unless MAP is given; the planning options are then unused)")
    _add_follow_args(f)
    f.add_argument("--json", metavar="OUT", help="write reached, collided, the metrics and the trajectory as JSON")
    f.add_argument("--plot", metavar="OUT.png", help="write a figure: map, path, trajectory with footprints, start, "
                   "goal, first collision, v and omega (format from the extension, e.g. .png .pdf .svg)")
    f.add_argument("--gif", metavar="OUT.gif", help="write an animation of the robot driving (.gif, Pillow)")
    f.add_argument("--quiet", action="store_true", help="print nothing but errors")

    n = sub.add_parser("navigate", help="plan, refine and follow in one run, and report the verdict",
                       description=_NAVIGATE_HELP, epilog=_cache_epilog(_NAVIGATE_EXIT), formatter_class=raw)
    _add_planning_args(n)
    _add_cache_arg(n)
    _add_follow_args(n)
    n.add_argument("--optimal", action="store_true", help="also compute the exact lattice optimum and the gap to it")
    n.add_argument("--closed-loop", action="store_true",
                   help="drive every ant's path with this robot and controller inside the colony (one XLA program): "
                        "the colony keeps and reinforces the path the robot drives fastest with enough clearance "
                        "(time to goal + a penalty below 5 cm clearance; a collision is never the best), then the "
                        "robot follows it; use with --preset safe (its walk) or default. Not with --cost turn")
    n.add_argument("--json", metavar="OUT", help="write the verdict, then the plan and follow sections, as JSON "
                   "(written atomically; folders are created)")
    n.add_argument("--plot", metavar="OUT.png", help="write the follow figure: map, path, trajectory with footprints, "
                   "start, goal, first collision, v and omega (the plan figure when there is no path; format from "
                   "the extension, e.g. .png .pdf .svg)")
    n.add_argument("--gif", metavar="OUT.gif", help="write an animation of the robot driving (.gif, Pillow; one still "
                   "frame of the plan figure when there is no path)")
    n.add_argument("--quiet", action="store_true", help="print nothing but errors")
    _add_study_parsers(sub, raw)
    return parser


_STUDY_HELP = """\
Studies: every query x every grid point x every seed of a TOML declaration, as a few compiled
programs (one per shape bucket), sharded over the local devices, chunked to a memory budget, and
stored as a folder: study.json (the resolved spec, versions, devices, platform, git commit, host,
times, compiles, layout) and one Parquet file per finished chunk. Rerunning the same command
resumes (finished chunks are skipped); a folder made from another spec is refused.

  fuzzy-acs study run demo.toml --out runs/demo
  fuzzy-acs study report runs/demo --by query,q0 --plot demo.png

The spec's keys are in the README ("Studies"). Bad specs exit 2 naming the key and the file,
before anything compiles.
"""

_STUDY_RUN_HELP = _STUDY_HELP + """
Devices: the chunks are sharded over the local devices (all by default, or --devices N). On CPU,
--devices N makes N host devices (or set JAX_NUM_CPU_DEVICES=N, or
XLA_FLAGS=--xla_force_host_platform_device_count=N, before JAX starts).

Several processes or hosts (JAX's own engine, jax.distributed): start the same command in every
process with --coordinator HOST:PORT --num-processes P --process-id I (I = 0 .. P-1; process 0
serves the coordinator), or --distributed under Slurm / Kubernetes / MPI (auto-detected). Each
process runs the chunks with chunk % P == I and writes its own files into the shared --out folder:

  fuzzy-acs study run s.toml --out /shared/s --coordinator node0:8476 --num-processes 2 --process-id 0
  fuzzy-acs study run s.toml --out /shared/s --coordinator node0:8476 --num-processes 2 --process-id 1
"""


def _memory(text):
    v = _number("--memory-gb")(text)
    if not (0 < v < float("inf")):
        raise argparse.ArgumentTypeError(f"--memory-gb must be a number > 0, got {text}")
    return v


def _add_study_parsers(sub, raw):
    st = sub.add_parser("study", help="run a declared study into a folder, or report one",
                        description=_STUDY_HELP, epilog=_cache_epilog(_EXIT_CODES), formatter_class=raw)
    ss = st.add_subparsers(dest="study_command", metavar="STUDY_COMMAND")
    r = ss.add_parser("run", help="run (or resume) a study", description=_STUDY_RUN_HELP,
                      epilog=_cache_epilog(_EXIT_CODES), formatter_class=raw)
    _add_cache_arg(r)
    r.add_argument("spec", metavar="SPEC.toml", help="the study declaration")
    r.add_argument("--out", required=True, metavar="FOLDER", help="the study folder (made if absent; resumed if "
                   "it holds this study; refused if it holds another)")
    r.add_argument("--memory-gb", type=_memory, default=None,
                   help="memory budget of one chunk's arrays over the local devices, GB (default 2); sets the chunk "
                        "size when the folder is made (a resume keeps it)")
    r.add_argument("--devices", type=_positive_int("--devices"), help="local devices to shard over (default all)")
    r.add_argument("--coordinator", metavar="HOST:PORT", help="jax.distributed coordinator (process 0's address)")
    r.add_argument("--num-processes", type=_positive_int("--num-processes"), help="processes in all (with --coordinator)")
    r.add_argument("--process-id", type=_int_in("--process-id", 0), help="this process, 0 .. P-1 (with --coordinator)")
    r.add_argument("--distributed", action="store_true",
                   help="call jax.distributed.initialize() with auto-detection (Slurm, Kubernetes, MPI)")
    r.add_argument("--max-chunks", type=_int_in("--max-chunks", 0), help="stop after this many chunks (rerun to resume)")
    r.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    rep = ss.add_parser("report", help="a markdown table (and a figure) of a study folder", formatter_class=raw,
                        description="Success share, median / p90 gap to the exact optimum and median length per "
                                    "group (failed runs count as an infinite gap), and a figure: gap distributions "
                                    "per group and, when histories were kept, convergence bands.")
    rep.add_argument("folder", metavar="FOLDER", help="a study folder")
    rep.add_argument("--by", default="query", help="comma-separated group columns, e.g. query,q0 (default query)")
    rep.add_argument("--plot", metavar="OUT.png", help="write the figure (format from the extension)")
    rep.add_argument("--partial", action="store_true", help="report an unfinished study's finished chunks")


def _cmd_study(args) -> int:
    if args.study_command is None:
        build_parser().parse_args(["study", "--help"])
        return 0
    from . import study as study_lib
    from .study_spec import SpecError

    try:
        if args.study_command == "report":
            return _study_report(args, study_lib)
        return _study_run(args, study_lib)
    except (_UsageError, SpecError, study_lib.StudyError, ValueError) as err:
        print(f"fuzzy-acs study {args.study_command}: error: {err}", file=sys.stderr)
        return 2


def _study_run(args, study_lib) -> int:
    import jax

    from .study_spec import load_spec, resolve

    dist = (args.coordinator, args.num_processes, args.process_id)
    if any(v is not None for v in dist) and not all(v is not None for v in dist):
        raise _UsageError("--coordinator, --num-processes and --process-id go together")
    if args.coordinator is not None and args.process_id >= args.num_processes:
        raise _UsageError(f"--process-id must be < --num-processes ({args.num_processes}), got {args.process_id}")
    _check_output("--out", os.path.join(args.out, "study.json"))
    spec = load_spec(args.spec)
    if args.devices is not None and jax.config.jax_platforms in (None, "", "cpu"):
        try:  # on CPU, N host devices; must come before the backend starts
            jax.config.update("jax_num_cpu_devices", max(args.devices, jax.config.jax_num_cpu_devices))
        except RuntimeError:
            pass
    if args.coordinator is not None:
        jax.distributed.initialize(args.coordinator, num_processes=args.num_processes, process_id=args.process_id)
    elif args.distributed:
        jax.distributed.initialize()
    study = resolve(spec)  # every check before anything compiles
    res = study_lib.run_study(study, args.out, memory_gb=args.memory_gb or study_lib.DEFAULT_MEMORY_GB,
                              devices=args.devices, progress=not args.quiet, max_chunks=args.max_chunks)
    if not args.quiet:
        state = "finished" if res.finished else "not finished (rerun the same command to resume)"
        print(f"study {spec.name!r}: {state}; this process ran {res.chunks_run} chunks ({res.colonies} colonies) "
              f"in {res.wall_s:.1f} s, {res.compiles} compiles ({res.compile_s:.1f} s); "
              f"{res.chunks_skipped} chunks were already done -> {res.folder}")
    return 0


def _study_report(args, study_lib) -> int:
    from .study_report import plot_report, report

    if args.plot is not None:
        ext = os.path.splitext(args.plot)[1].lower().lstrip(".")
        if ext not in PLOT_FORMATS:
            raise _UsageError(f"--plot {args.plot!r}: use one of " + " ".join("." + f for f in PLOT_FORMATS))
        _check_output("--plot", args.plot)
    by = [c.strip() for c in args.by.split(",") if c.strip()]
    df = study_lib.load_results(args.folder, allow_partial=args.partial)
    if df.empty:
        raise _UsageError(f"{args.folder}: no finished chunk yet")
    print(report(df, by))
    if args.plot:
        plot_report(df, by, args.plot)
    return 0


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
        if path is None:
            continue
        target = _check_output(flag, path)
        if target in seen:
            raise _UsageError(f"{flag} and {seen[target]} name the same file {path!r}")
        seen[target] = flag


def _check_follow_numbers(args) -> None:
    for name, v in (("--lookahead", args.lookahead), ("--speed", args.speed), ("--max-omega", args.max_omega),
                    ("--goal-radius", args.goal_radius), ("--dt", args.dt)):
        if not (v > 0 and v != float("inf")):
            raise _UsageError(f"{name} must be a finite number > 0, got {v}")


def _check_planning(args) -> None:
    if args.map is not None and (args.start is None or args.goal is None):
        raise _UsageError("--start X Y and --goal X Y are required with a MAP")


# ----------------------------------------------------------------------------------------------
# Progress on stderr
# ----------------------------------------------------------------------------------------------
class _Progress:
    """What the command is doing, on stderr, once a run has taken ``after`` s (nothing for quick runs).

    On a terminal one status line is rewritten every second and erased when done; otherwise (a
    log) a line is printed every ``every`` s.

    ``stage(text)`` names what is being done; ``planner.plan`` calls it (its ``progress``
    callback), and a long colony run reports its iterations through it.
    """

    def __init__(self, command: str, enabled: bool, after: float = 3.0, every: float = 10.0):
        self.command, self.enabled, self.after, self.every = command, enabled, after, every
        self.text = "working"
        self._stop = threading.Event()
        self._t0 = time.perf_counter()
        self._thread = None
        self._drawn = False

    def stage(self, text: str) -> None:
        self.text = str(text)

    def _run(self):
        wait, tty = self.after, sys.stderr.isatty()
        while not self._stop.wait(wait):
            line = f"fuzzy-acs {self.command}: {self.text} ({time.perf_counter() - self._t0:.0f} s)"
            if tty:  # one status line, rewritten in place and erased at the end
                sys.stderr.write("\r\033[K" + line)
                sys.stderr.flush()
                self._drawn = True
            else:  # logs: a line every ``every`` s
                print(line, file=sys.stderr, flush=True)
            wait = 1.0 if tty else self.every

    def __enter__(self):
        if self.enabled:
            self._thread = threading.Thread(target=self._run, name="fuzzy-acs-progress", daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if self._drawn:
            sys.stderr.write("\r\033[K")
            sys.stderr.flush()
        return False


# ----------------------------------------------------------------------------------------------
# Commands
# ----------------------------------------------------------------------------------------------
def _parse_overrides(items):
    out = {}
    for item in items:
        if "=" not in item:
            raise _UsageError(f"--param expects NAME=VALUE, got {item!r}")
        name, value = item.split("=", 1)
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise _UsageError(f"--param {name}: value must be a number, got {value!r}") from None
    return out


def _planning_kwargs(args, progress: _Progress) -> dict:
    """The keywords of ``planner.plan`` (and ``navigate``) from the shared planning options."""
    kwargs = _parse_overrides(args.param)
    return dict(resolution_m=args.resolution, spacing=args.spacing, radius=args.radius,
                robot_radius=args.robot_radius, contact=args.contact or CONTACTS[0], nodes=args.nodes,
                cost=args.cost, preset=args.preset, seed=args.seed, refine=args.refine or False,
                n_ants=args.ants, n_iters=args.iters, max_steps=args.max_steps, progress=progress.stage, **kwargs)


def _plan_from_args(args, m, optimal: bool, progress: _Progress):
    """``planner.plan`` with the planning options the subcommands share (m: the loaded MAP or None)."""
    from .planner import plan

    kwargs = _planning_kwargs(args, progress)
    progress.stage("planning (building the lattice, compiling and running the colony)")
    return plan(m, args.start, args.goal, optimal=optimal, **kwargs)


def _load_map_arg(args, path, resolution_m=None):
    """The map file ``path`` read with --threshold, at --resolution (else ``resolution_m``); None for no path."""
    from . import maps as maps_lib
    from .planner import with_resolution

    if path is None:
        return None
    return with_resolution(maps_lib.load_map(path, threshold=args.threshold),
                           args.resolution if args.resolution is not None else resolution_m)


def _error(command: str, err: Exception) -> int:
    """The one line on stderr for bad input; status 2."""
    text = str(err).replace("pass allow_collisions=True", "pass --allow-collisions")
    print(f"fuzzy-acs {command}: error: {text}", file=sys.stderr)
    return 2


def _cmd_plan(args) -> int:
    from . import maps as maps_lib
    from .problem import ProblemError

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
    try:
        with _Progress(command, not args.quiet) as progress:
            if args.json:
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
        print(res.summary())
    return 0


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
    return wp, map_path, contact, res


def _check_any_angle(path, m, contact) -> bool:
    """An any-angle (refined) path checked with the exact collision rule; True when it was.

    ``follow`` itself checks such points with the same exact rule (``following.check_segments``
    snaps them to the 1/64 px grid), so this check only comes first, on the same inflated map and
    with the same contact convention, to name ``--allow-collisions`` in the error; ``follow`` is
    then told not to check again. Lattice paths and points off that grid return False: ``follow``
    checks them. (``navigate`` leaves the whole check to ``follow``.)
    """
    import numpy as np

    from .following import _path_and_map, _resolve_contact
    from .geometry import EXACT_SCALE, segments_feasible
    from .kinematics import DiffDrive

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


def _cmd_follow(args) -> int:
    from . import PursuitParams
    from . import maps as maps_lib
    from .following import follow
    from .problem import ProblemError

    try:
        _check_follow_numbers(args)
        if not args.waypoints:
            _check_planning(args)
        _check_outputs(args)
        wp = map_path = res_m = None
        contact = None  # a plan made here is checked with its own convention
        if args.waypoints:
            wp, map_path, contact, res_m = _load_waypoints(args.waypoints)
            if args.contact is not None and args.contact != contact:
                raise _UsageError(f"--contact {args.contact} but the plan in {args.waypoints} was made with contact "
                                  f"{contact}: leave --contact out to check it with the plan's convention")
        params = PursuitParams(lookahead_m=args.lookahead, v_m_s=args.speed, max_omega=args.max_omega,
                               goal_radius_m=args.goal_radius)
        with _Progress("follow", not args.quiet) as progress:
            if wp is not None:
                if args.map is None and map_path and not os.path.exists(map_path):
                    raise _UsageError(f"the map of the plan in {args.waypoints}, {map_path!r}, does not exist; "
                                      "give it as MAP")
                m = _load_map_arg(args, args.map or map_path, res_m)
                if m is None:  # the built-in map
                    from .planner import with_resolution

                    m = with_resolution(maps_lib.builtin_map(), args.resolution or res_m)
                path = wp
            else:
                m = _load_map_arg(args, args.map)
                path = _plan_from_args(args, m, False, progress)
                if not path.success:
                    if not args.quiet:
                        print(f"nothing to follow: {path.reason}")
                    return 0
                m = path.problem.map  # at --resolution
            allow = args.allow_collisions or _check_any_angle(path, m, contact)
            progress.stage("following the path (compiling and running the rollout)")
            res = follow(path, m, params=params, dt=args.dt, horizon=args.horizon, mode=args.mode,
                         integrator=args.integrator, allow_collisions=allow, contact=contact)
    except (_UsageError, maps_lib.MapError, ProblemError, ValueError) as err:
        return _error("follow", err)
    return _emit(res, args, "follow")


def _cmd_navigate(args) -> int:
    from . import DiffDrive, PursuitParams
    from . import maps as maps_lib
    from .navigate import navigate
    from .problem import ProblemError

    try:
        _check_follow_numbers(args)
        _check_planning(args)
        _check_outputs(args)
        params = PursuitParams(lookahead_m=args.lookahead, v_m_s=args.speed, max_omega=args.max_omega,
                               goal_radius_m=args.goal_radius)
        with _Progress("navigate", not args.quiet) as progress:
            m = _load_map_arg(args, args.map)
            progress.stage("planning (building the lattice, compiling and running the colony)")
            res = navigate(m, args.start, args.goal, robot=DiffDrive(), pursuit=params, dt=args.dt,
                           horizon=args.horizon, mode=args.mode, integrator=args.integrator,
                           allow_collisions=args.allow_collisions, optimal=args.optimal,
                           closed_loop=args.closed_loop, **_planning_kwargs(args, progress))
    except (_UsageError, maps_lib.MapError, ProblemError, ValueError) as err:
        return _error("navigate", err)
    return _emit(res, args, "navigate")


#: What the command's start-up took (``_start_jax``): ``import_s`` and ``compile_cache_dir``; the
#: JSON's "timing" gains them, and ``command_s`` (from the CLI's start to the result).
_STARTUP: dict = {}
_FIRST_CALL = True


def _start_jax(args) -> None:
    """Turns the persistent compilation cache on (unless --no-compile-cache or
    $FUZZY_ACS_COMPILE_CACHE=off) before anything compiles, and imports JAX and the planner,
    timed (``_STARTUP``)."""
    from . import compile_cache

    _STARTUP.clear()
    compiles = args.command in ("plan", "follow", "navigate") or (
        args.command == "study" and getattr(args, "study_command", None) == "run")
    if not compiles:
        return
    import fuzzy_acs_jax as pkg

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
    _start_jax(args)
    if args.command == "plan":
        return _cmd_plan(args)
    if args.command == "study":
        return _cmd_study(args)
    if args.command == "navigate":
        return _cmd_navigate(args)
    return _cmd_follow(args)


def run() -> None:
    """The ``fuzzy-acs`` console script: :func:`main`, then the process ends at once with its status.

    A finished command has written and closed all it writes (results go to a temp file, then a
    rename; JAX's persistent cache stores an executable when it is compiled), so what the
    interpreter would do at exit is only tearing down: ~0.2 s here, most of it freeing the XLA
    client, of a command that takes ~1.5 s (issue 10). stdout and stderr are flushed first. An
    exception is not caught here: it ends the process the usual way, with its traceback.
    """
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(int(code))


if __name__ == "__main__":
    run()
