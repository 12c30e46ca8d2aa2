"""The argument parser of the ``fuzzy-acs`` command: value types and flags."""
from __future__ import annotations

import argparse
import sys

from .. import __version__
from ..colony import COSTS, PRESETS
from ..dynamic import REPLANNERS, TRIGGERS
from ..graph import NODE_CHOICES
from ..pipeline import PLAN_DEFAULTS
from ..pipeline.planning import MAP_COLONY
from ..pursuit import NAVIGATE_PURSUIT, THESIS_PURSUIT
from ..util import help_text
from .help import (
    _EXIT_CODES,
    _FOLLOW_HELP,
    _NAVIGATE_EXIT,
    _NAVIGATE_HELP,
    _PLAN_HELP,
    _STUDY_HELP,
    _STUDY_RUN_HELP,
    _TOP_HELP,
)

__all__ = ["build_parser", "CONTROLLERS", "MAX_STEPS_LIMIT", "PLOT_FORMATS", "CONTACTS", "REFINE_CHOICES"]

#: ``--controller``: the named settings the follower starts from (the flags given replace their
#: fields). pure: the thesis's plain pure pursuit; regulated: ``NAVIGATE_PURSUIT``; tuned: that,
#: then tuned for the path by gradient.
CONTROLLERS = {"pure": THESIS_PURSUIT, "regulated": NAVIGATE_PURSUIT, "tuned": NAVIGATE_PURSUIT}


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


    try:
        jax_v = version("jax")
    except PackageNotFoundError:  # pragma: no cover
        jax_v = "unknown"
    return f"fuzzy-acs {__version__} (jax {jax_v}, Python {sys.version.split()[0]})"


#: the planning options' defaults: plan()'s signature is their one declaration
_D = PLAN_DEFAULTS


def _add_planning_args(p, preset: str = _D["preset"]):
    p.add_argument("map", nargs="?", metavar="MAP", help="map file (default: the built-in 379 x 275 px thesis-like map)")
    p.add_argument("--start", nargs=2, type=int, metavar=("X", "Y"),
                   help="start pixel, x = column, y = row (default on the built-in map: 50 50)")
    p.add_argument("--goal", nargs=2, type=int, metavar=("X", "Y"),
                   help="goal pixel, x = column, y = row (default on the built-in map: 250 250)")
    p.add_argument("--spacing", type=_positive_int("--spacing"), default=_D["spacing"],
                   help="lattice spacing in px, >= 1 (default: 10 on the built-in map; on any other map chosen "
                        "from it: the robot radius in px, or coarser so the lattice has at most about 60k nodes; "
                        "the summary line says what was chosen)")
    p.add_argument("--radius", type=_number("--radius"), default=_D["radius"],
                   help="reach radius of one move in px, >= spacing (default: 150 on the built-in map, else 8 x "
                        "the spacing)")
    p.add_argument("--memory-gb", type=_number("--memory-gb"), default=_D["memory_gb"], metavar="G",
                   help="the most memory the build may need, GB (default half of this machine's): a larger "
                        "estimate (from the map's size, --spacing and --radius) is refused before anything is "
                        "built, naming the setting to change")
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
    p.add_argument("--nodes", choices=NODE_CHOICES, default=_D["nodes"],
                   help="node set: 'auto' (default: 'lattice' on the built-in map; on any other 'corners' where "
                        "the obstacles have few corners (rooms, corridors), else 'connected', so a path is found "
                        "wherever the free space joins start and goal); 'lattice': the free lattice points, start "
                        "and goal; 'connected': plus the fewest extra nodes that join the lattice wherever the free "
                        "space is joined (one-cell doors at coarse spacing); 'bridged': plus nodes where the "
                        "lattice's detours are long (shorter paths, more nodes); 'corners': a coarse lattice plus "
                        "the obstacles' convex corners, moves tangent there (the ants go corner to corner). Extra "
                        "nodes use the same collision rule")
    p.add_argument("--cost", choices=COSTS, default=_D["cost"],
                   help="what the colony minimises: 'length' (default, px); 'clearance': each move's length x "
                        "(1 + w_clear x the fuzzy danger membership of its own clearance, d_sc / d_sa), the 'safe' "
                        "preset's cost (--param w_clear=W); or 'turn': length + w_turn x (sum of "
                        "heading changes, rad) + w_moves x moves (thesis future work 5.2.1); set the weights with "
                        "--param w_turn=PX_PER_RAD --param w_moves=PX; with --optimal the exact turn-aware optimum "
                        "(lifted graph, size-limited) is computed too and the gap is under that cost")
    p.add_argument("--threshold", type=_fraction("--threshold"), default=0.5,
                   help="image maps only (PNG/PGM/BMP; ignored for YAML, .map and matrix maps): a pixel darker "
                        "than this fraction of white is an obstacle, in (0, 1] (default 0.5)")
    p.add_argument("--preset", default=preset, choices=PRESETS,
                   help=f"named settings (default: {preset}; safe: the default under the clearance cost, paths that "
                        "keep off the obstacles)")
    p.add_argument("--ants", type=_positive_int("--ants"),
                   help=f"ants per iteration, >= 1 (default: the preset's 10; {MAP_COLONY['n_ants']} under the default "
                        "preset on any map but the built-in one)")
    p.add_argument("--iters", type=_positive_int("--iters"),
                   help=f"iterations, >= 1 (default: the preset's 100; {MAP_COLONY['n_iters']} under the default preset "
                        "on any map but the built-in one)")
    p.add_argument("--max-steps", type=_int_in("--max-steps", 1, MAX_STEPS_LIMIT,
                                                " (a path never needs more moves than the lattice has nodes)"),
                   help=f"waypoint cap: moves per ant, 1 to {MAX_STEPS_LIMIT} (preset rule: max(10, 2h + 2), "
                        "max(10, 4h + 4) with --cost turn; thesis: 10)")
    p.add_argument("--seed", type=_seed, default=_D["seed"],
                   help=f"random seed, integer in [0, 2**32) (default {_D['seed']})")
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


def _add_graph_cache_arg(p):
    p.add_argument("--no-graph-cache", action="store_true",
                   help="do not read or write the graph cache: the map's built lattice, moves and distance field, "
                        "kept beside the compilation cache (in its 'graphs' folder, at most 2 GB, keyed by the "
                        "map's cells, every lattice setting and the package's source) so that the next command "
                        "on the same map skips the build")


def _cache_epilog(epilog: str) -> str:

    return epilog + "\n" + help_text()


def _controller_default(field: str, unit: str) -> str:
    return (f"default: the --controller's, pure {float(getattr(THESIS_PURSUIT, field)):g}, regulated and tuned "
            f"{float(getattr(NAVIGATE_PURSUIT, field)):g} {unit}")


def _add_follow_args(p, controller: str):
    """The pure pursuit and rollout options 'follow' and 'navigate' share (metres, seconds, radians);
    ``controller`` is the command's default --controller."""
    n = NAVIGATE_PURSUIT
    p.add_argument("--controller", choices=tuple(CONTROLLERS), default=controller,
                   help="pure: the thesis's pure pursuit (0.2 m lookahead, 0.3 m/s); regulated: the fixed Regulated "
                        f"Pure Pursuit setting NAVIGATE_PURSUIT ({float(n.lookahead_m):g} m lookahead + "
                        f"{float(n.lookahead_gain_s):g} s x speed, {float(n.v_m_s):g} m/s, slowing on turns tighter "
                        f"than {float(n.curvature_slowdown_radius_m):g} m; docs/results/navigate_controller.md); "
                        "tuned: that setting tuned for the path by gradient first (seconds more). The flags below "
                        f"replace its numbers (default {controller})")
    p.add_argument("--lookahead", type=_number("--lookahead"),
                   help=f"lookahead distance in m, > 0 ({_controller_default('lookahead_m', 'm')})")
    p.add_argument("--speed", type=_number("--speed"), help=f"linear speed in m/s, > 0 "
                   f"({_controller_default('v_m_s', 'm/s')})")
    p.add_argument("--max-omega", type=_number("--max-omega"),
                   help=f"angular speed limit in rad/s, > 0 ({_controller_default('max_omega', 'rad/s')})")
    p.add_argument("--goal-radius", type=_number("--goal-radius"),
                   help=f"stop within this distance of the goal, m, > 0 ({_controller_default('goal_radius_m', 'm')})")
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
    _add_graph_cache_arg(p)
    p.add_argument("--optimal", action="store_true", help="also compute the exact lattice optimum and the gap to it")
    p.add_argument("--json", metavar="OUT", help="write the result as JSON (written atomically; folders are created)")
    p.add_argument("--plot", metavar="OUT.png", help="write a figure: map, pheromone, best path, optimum, convergence "
                   f"(format from the extension: {', '.join('.' + f for f in PLOT_FORMATS[:4])}, ...)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")

    f = sub.add_parser("follow", help="plan (or read a planned path) and follow it with pure pursuit",
                       description=_FOLLOW_HELP, epilog=_cache_epilog(_EXIT_CODES), formatter_class=raw)
    _add_planning_args(f)
    _add_cache_arg(f)
    _add_graph_cache_arg(f)
    f.add_argument("--waypoints", metavar="PLAN.json", help="follow the waypoints of a 'fuzzy-acs plan --json' file "
                   "instead of planning (its map is used unless MAP is given; the planning options are then unused)")
    _add_follow_args(f, "pure")
    f.add_argument("--json", metavar="OUT", help="write reached, collided, the metrics and the trajectory as JSON")
    f.add_argument("--plot", metavar="OUT.png", help="write a figure: map, path, trajectory with footprints, start, "
                   "goal, first collision, v and omega (format from the extension, e.g. .png .pdf .svg)")
    f.add_argument("--gif", metavar="OUT.gif", help="write an animation of the robot driving (.gif, Pillow)")
    f.add_argument("--quiet", action="store_true", help="print nothing but errors")

    n = sub.add_parser("navigate", help="plan, refine and follow in one run, and report the verdict",
                       description=_NAVIGATE_HELP, epilog=_cache_epilog(_NAVIGATE_EXIT), formatter_class=raw)
    _add_planning_args(n, "safe")
    _add_cache_arg(n)
    _add_graph_cache_arg(n)
    _add_follow_args(n, "regulated")
    n.add_argument("--optimal", action="store_true", help="also compute the exact lattice optimum and the gap to it")
    n.add_argument("--closed-loop", action="store_true",
                   help="drive every ant's path with this robot and controller inside the colony (one XLA program): "
                        "the colony keeps and reinforces the path the robot drives fastest with enough clearance "
                        "(time to goal + a penalty below 5 cm clearance; a collision is never the best), then the "
                        "robot follows it; use with --preset safe (its walk) or default. Not with --cost turn")
    _add_scene_args(n)
    n.add_argument("--json", metavar="OUT", help="write the verdict, then the plan and follow sections, as JSON "
                   "(written atomically; folders are created); with --scene the loop's verdict, settings, "
                   "trajectory, last plan and the static plan section")
    n.add_argument("--plot", metavar="OUT.png", help="write the follow figure: map, path, trajectory with footprints, "
                   "start, goal, first collision, v and omega (the plan figure when there is no path; format from "
                   "the extension, e.g. .png .pdf .svg)")
    n.add_argument("--gif", metavar="OUT.gif", help="write an animation of the robot driving (.gif, Pillow; one still "
                   "frame of the plan figure when there is no path)")
    n.add_argument("--quiet", action="store_true", help="print nothing but errors")
    _add_study_parsers(sub, raw)
    return parser


def _add_scene_args(n):
    g = n.add_argument_group("a changing world (--scene; docs/dynamic.md)")
    g.add_argument("--scene", metavar="SCENE.toml",
                   help="drive through this scene (moving discs, blocks that appear and disappear): after planning "
                        "the static map the robot senses them with a 360-degree 4 m lidar, slows for discs predicted "
                        "too close and replans; one XLA program. With [sensor] in the scene the map is unknown: the "
                        "robot plans on the empty map and learns the walls from that sensor")
    g.add_argument("--replanner", choices=REPLANNERS, default=None,
                   help="with --scene: colony (default; 10 ants x 10 iterations per replan), exact (the shortest path "
                        "on the belief's masked move graph, what an A* / D* Lite replanner gives) or none (plan once "
                        "and drive blind: the baseline)")
    g.add_argument("--replan", choices=TRIGGERS, default=None,
                   help="with --scene: replan when the path ahead is blocked (default) or every --period steps")
    g.add_argument("--period", type=_int_in("--period", 1, 100_000), default=None, metavar="STEPS",
                   help="with --scene: control steps between replans for --replan period, and between retries after "
                        "a replan found no path (default 20)")
    w = g.add_mutually_exclusive_group()
    w.add_argument("--warm-start", dest="warm_start", action="store_true", default=None,
                   help="with --scene: a colony replan keeps the last plan's pheromone, evaporated once (default)")
    w.add_argument("--cold-start", dest="warm_start", action="store_false",
                   help="with --scene: every colony replan starts from the initial pheromone tau0")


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
    r.add_argument("--coordinator-timeout", type=_int_in("--coordinator-timeout", 1, 86400), default=60, metavar="S",
                   help="give up when no coordinator answers within S seconds, 1 .. 86400 (default 60)")
    r.add_argument("--max-chunks", type=_int_in("--max-chunks", 0), help="stop after this many chunks (rerun to resume)")
    r.add_argument("--strict", action="store_true",
                   help="refuse to resume a folder whose last run used other code or versions (default: a warning)")
    r.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    rep = ss.add_parser("report", help="a markdown table (and a figure) of a study folder", formatter_class=raw,
                        description="Success share, median / p90 gap to the exact optimum and median length per "
                                    "group (failed runs count as an infinite gap), and a figure: gap distributions "
                                    "per group and, when histories were kept, convergence bands.")
    rep.add_argument("folder", metavar="FOLDER", help="a study folder")
    rep.add_argument("--by", default="query", help="comma-separated group columns, e.g. query,q0 (default query)")
    rep.add_argument("--plot", metavar="OUT.png", help="write the figure (format from the extension)")
    rep.add_argument("--partial", action="store_true", help="report an unfinished study's finished chunks")
