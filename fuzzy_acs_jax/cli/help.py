"""The help, epilog and exit-status texts of the ``fuzzy-acs`` command."""
from __future__ import annotations

_EXIT_CODES = """\
exit status:
  0  done; also when the goal cannot be reached: the result then says success: false and why
     (a JSON file, if asked for, is written with "success": false and the "reason")
  2  bad input: one line on stderr names the value and the allowed range (the arguments, output
     names and formats included, are checked before anything is computed or written)
  1  an OS error (disk full, read-only folder) or out of memory, in one line; else an unexpected
     internal error, with its traceback (please report it, with the command line)
  130, 143  interrupted (Ctrl-C) or terminated (SIGTERM): one line; finished files are complete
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
Plan a path (as 'fuzzy-acs plan' does, same options, but --preset safe by default; --refine to
shorten it any-angle), then drive the thesis's differential-drive robot (40 cm diameter) along
it (as 'fuzzy-acs follow' does, same options, but --controller regulated by default: the fixed
Regulated Pure Pursuit setting that reached the goal without a collision in every measured run,
docs/results/navigation.md), and report the verdict.

The robot planned for is the robot that drives: by default the obstacles are inflated by its
20 cm footprint radius in the map's resolution plus half a pixel on every map (plan alone uses 0 px on MovingAI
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

--scene SCENE.toml drives through a changing world instead (moving discs, blocks that appear and
disappear; docs/dynamic.md): the robot senses, slows for discs and replans (--replanner,
--replan, --period, --warm-start/--cold-start). The line and the JSON then give the loop's
verdict: "reached", "collided", "collided_with", "time_to_goal_s", "distance_m", "replans",
"min_clearance_m", "min_separation_m", "work_per_replan", then the settings, the trajectory and
the static "plan" section; --plot and --gif draw the run.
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


_STUDY_HELP = """\
Studies: every query x every grid point x every seed of a TOML declaration, as a few compiled
programs (one per shape bucket), sharded over the local devices, chunked to a memory budget, and
stored as a folder: study.json (the resolved spec, versions, devices, platform, git commit, host,
times, compiles, layout) and one Parquet file per finished chunk. Rerunning the same command
resumes (finished chunks are skipped); a folder made from another spec is refused.

  fuzzy-acs study run demo.toml --out runs/demo
  fuzzy-acs study report runs/demo --by query,q0 --plot demo.png

The spec's keys are in docs/studies.md. Bad specs exit 2 naming the key and the file,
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
