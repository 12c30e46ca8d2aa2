"""Benchmark: 1024 pure-pursuit rollouts x 3000 steps in one JAX call vs two NumPy baselines.

Usage:
    python experiments/bench_rollout.py [--robots 1024] [--steps 3000] [--loop-robots 8]
        [--cpu-devices N] [--seed 0]

What is timed (all with the same controller, robot and step, ``matlab`` mode, exact-arc
integrator, the thesis robot's wheel limits, the default parameters, no map):

* JAX, ``jax.jit(jax.vmap(rollout))`` over start poses and paths, one device;
* JAX, ``rollout_batch`` (the same code with the robots on the minor axis), one device;
* JAX, ``rollout_batch`` with the robots sharded over ``--cpu-devices`` host devices (one call);
* NumPy loop: ``fuzzy_acs_jax.baselines.numpy_pursuit.simulate_loop``, one robot at a time (the shape of
  MATLAB's example), stopping at the goal as MATLAB's ``while`` does; only ``--loop-robots``
  robots are timed and the total is scaled to all robots (said so in the table);
* NumPy vectorised: ``simulate_vectorized`` across all robots, until all are done or the horizon.

JAX always runs every robot for the full horizon (frozen after the goal) and also computes the
metrics (cross-track, smoothness, length); the NumPy baselines compute poses only, so the
comparison favours NumPy. Compile time is measured apart (``lower().compile()``); runs are
timed after a warm-up with ``block_until_ready``; the best of ``--repeats`` runs is reported.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _results  # noqa: E402  experiments/_results.py: the results page


def _parse():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--robots", type=int, default=1024)
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--waypoints", type=int, default=16, help="max_waypoints (padding)")
    p.add_argument("--loop-robots", type=int, default=8)
    p.add_argument("--cpu-devices", type=int, default=os.cpu_count() or 1)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--seed", type=int, default=0)
    _results.add_args(p)
    return p.parse_args()


ARGS = _parse()
if ARGS.cpu_devices > 1 and "xla_force_host_platform_device_count" not in os.environ.get(
    "XLA_FLAGS", ""
):
    # must be set before jax is imported; only affects the CPU platform
    os.environ["XLA_FLAGS"] = (
        os.environ.get("XLA_FLAGS", "")
        + f" --xla_force_host_platform_device_count={ARGS.cpu_devices}"
    ).strip()

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from jax.sharding import AxisType, NamedSharding, PartitionSpec  # noqa: E402

from fuzzy_acs_jax.baselines import numpy_pursuit as ref
from fuzzy_acs_jax.pursuit import DiffDrive, PursuitConfig, PursuitParams, rollout, rollout_batch


def make_problem(n: int, m: int, seed: int):
    """Random polylines (m - 6 .. m waypoints, 5-11 m segments, turns up to +-100 deg) and
    starts 0.3 m off the first waypoint with any heading: about 90 m of path, so that most
    robots need most of the 3000-step horizon (0.3 m/s x 0.1 s)."""
    rng = np.random.default_rng(seed)
    n_valid = rng.integers(max(2, m - 6), m + 1, size=n)
    wps = np.zeros((n, m, 2))
    for i in range(n):
        heading = rng.uniform(-np.pi, np.pi)
        pts = [rng.uniform(-5, 5, size=2)]
        for _ in range(n_valid[i] - 1):
            heading += rng.uniform(-1.75, 1.75)
            pts.append(pts[-1] + rng.uniform(5, 11) * np.array([np.cos(heading), np.sin(heading)]))
        pts = np.array(pts)
        wps[i, : n_valid[i]] = pts
        wps[i, n_valid[i] :] = pts[-1]
    start = np.concatenate(
        [wps[:, 0] + rng.normal(0, 0.3, (n, 2)), rng.uniform(-np.pi, np.pi, (n, 1))], axis=1
    )
    return wps, n_valid, start


def best_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        times.append(time.perf_counter() - t0)
    return min(times)


def jax_rows(args, params, robot, config):
    """Times the three JAX variants -> (rows, metrics of vmap, batch, sharded or None)."""
    rows = []

    def jax_case(name, fn, call_args):
        compiled_t0 = time.perf_counter()
        compiled = jax.jit(fn).lower(*call_args).compile()
        t_compile = time.perf_counter() - compiled_t0
        jax.block_until_ready(compiled(*call_args))  # warm-up
        t_run = best_time(lambda: compiled(*call_args), ARGS.repeats)
        rows.append((name, t_run, t_compile))
        return jax.device_get(compiled(*call_args))

    def vmapped(w, nv, s):
        return jax.vmap(lambda a, b, c: rollout(a, b, c, params, robot, config)[1])(w, nv, s)

    def batched(w, nv, s):
        return rollout_batch(w, nv, s, params, robot, config)[1]

    m_vmap = jax_case("JAX `jit(vmap(rollout))`, 1 device", vmapped, args)
    m_batch = jax_case("JAX `rollout_batch`, 1 device", batched, args)
    n_dev = len(jax.devices())
    m_shard = None
    if n_dev > 1 and args[0].shape[0] % n_dev == 0:
        mesh = jax.make_mesh((n_dev,), ("robots",), axis_types=(AxisType.Auto,))
        sh = NamedSharding(mesh, PartitionSpec("robots"))
        sharded = tuple(jax.device_put(a, sh) for a in args)
        m_shard = jax_case(f"JAX `rollout_batch`, robots sharded over {n_dev} devices", batched, sharded)
    return rows, m_vmap, m_batch, m_shard


def numpy_baselines(wps, n_valid, start, params, robot, config):
    """(vectorised result, its time, loop step counts, loop subset time, scaled loop time)."""
    n, t_steps = wps.shape[0], config.horizon
    kw = dict(
        lookahead=float(params.lookahead_m),
        v=float(params.v_m_s),
        max_omega=float(params.max_omega),
        goal_radius=float(params.goal_radius_m),
        dt=config.dt,
        mode=config.mode,
        integrator=config.integrator,
        track_width=float(robot.track_width_m),
        wheel_radius=float(robot.wheel_radius_m),
        max_wheel_speed=float(robot.max_wheel_speed),
    )
    t0 = time.perf_counter()
    vec = ref.simulate_vectorized(wps, n_valid, start, horizon=t_steps, **kw)
    t_vec = time.perf_counter() - t0
    k = min(ARGS.loop_robots, n)
    loop_steps = []
    t0 = time.perf_counter()
    for i in range(k):
        out = ref.simulate_loop(wps[i, : n_valid[i]], start[i], max_steps=t_steps, **kw)
        loop_steps.append(out["steps"])
    t_loop_subset = time.perf_counter() - t0
    return vec, t_vec, loop_steps, t_loop_subset, t_loop_subset * n / k


def main():
    n, t_steps, m = ARGS.robots, ARGS.steps, ARGS.waypoints
    wps, n_valid, start = make_problem(n, m, ARGS.seed)
    params = PursuitParams()
    robot = DiffDrive()
    config = PursuitConfig(horizon=t_steps, max_waypoints=m)
    args = (
        jnp.asarray(wps, jnp.float32),
        jnp.asarray(n_valid, jnp.int32),
        jnp.asarray(start, jnp.float32),
    )
    rows, m_vmap, m_batch, m_shard = jax_rows(args, params, robot, config)
    vec, t_vec, loop_steps, t_loop_subset, t_loop = numpy_baselines(wps, n_valid, start, params, robot, config)
    k = len(loop_steps)
    n_dev = len(jax.devices())

    # agreement
    steps_jax = np.asarray(m_batch.steps)
    same_steps = float(np.mean(steps_jax == vec["steps"]))
    same_vmap = bool(
        np.array_equal(np.asarray(m_vmap.steps), steps_jax)
        and np.allclose(m_vmap.final_distance_to_goal_m, m_batch.final_distance_to_goal_m, atol=1e-3)
    )
    same_shard = None if m_shard is None else bool(np.array_equal(np.asarray(m_shard.steps), steps_jax))
    loop_match = float(np.mean(np.asarray(loop_steps) == steps_jax[:k]))

    with _results.recorded() as rec:
        dev = jax.devices()[0]
        print(f"# bench_rollout: {n} rollouts x {t_steps} steps (max_waypoints {m})\n")
        print(
            f"device: {dev.platform} ({dev.device_kind}), {n_dev} device(s) visible, "
            f"{os.cpu_count()} CPU cores; jax {jax.__version__}, numpy {np.__version__}; "
            f"python {sys.version.split()[0]}\n"
        )
        robot_steps = n * t_steps
        print("| method | run time [s] | compile [s] | us / robot-step | speedup vs NumPy loop | speedup vs NumPy vectorised |")
        print("|---|---:|---:|---:|---:|---:|")
        for name, t_run, t_comp in rows:
            print(
                f"| {name} | {t_run:.3f} | {t_comp:.2f} | {1e6 * t_run / robot_steps:.3f} | "
                f"{t_loop / t_run:.0f}x | {t_vec / t_run:.1f}x |"
            )
        print(
            f"| NumPy vectorised over {n} robots (until all done) | {t_vec:.3f} | - | "
            f"{1e6 * t_vec / robot_steps:.3f} | {t_loop / t_vec:.1f}x | 1.0x |"
        )
        print(
            f"| NumPy loop, one robot at a time ({k} robots timed: {t_loop_subset:.2f} s, scaled x{n / k:g}) "
            f"| {t_loop:.1f} | - | {1e6 * t_loop / robot_steps:.3f} | 1x | {t_vec / t_loop:.2f}x |"
        )
        print()
        print(
            f"Robots reaching the goal within the horizon: {np.mean(m_batch.reached):.1%}; mean steps "
            f"driven {np.mean(steps_jax):.0f} of {t_steps} (the NumPy loop stops at the goal, JAX "
            f"always runs the full horizon). Loop subset mean steps {np.mean(loop_steps):.0f}."
        )
        print(
            f"Agreement: step counts JAX (f32) == NumPy vectorised (f64) for {same_steps:.1%} of "
            f"robots; == NumPy loop for {loop_match:.0%} of the timed subset; vmap == rollout_batch: "
            f"{same_vmap}; sharded == single device: {same_shard}."
        )
        print(
            "\nMethod: best of "
            f"{ARGS.repeats} runs after a warm-up, `block_until_ready`; compile = `lower().compile()`; "
            "the `us / robot-step` column divides by robots x horizon for every row (the NumPy rows "
            "stop early at the goal, so they are credited with steps they did not run)."
        )
    us = lambda t: f"{1e6 * t / (n * t_steps):.3f}"  # noqa: E731
    head = [(name, f"{t_run:.3f}", us(t_run), f"{t_vec / t_run:.1f}x") for name, t_run, _ in rows]
    head += [(f"NumPy vectorised over {n} robots", f"{t_vec:.3f}", us(t_vec), "1.0x"),
             ("NumPy loop, one robot at a time (scaled)", f"{t_loop:.1f}", us(t_loop), f"{t_vec / t_loop:.2f}x")]
    _results.write_results(
        "bench_rollout", [(None, rec.getvalue())],
        (("method", "run time (s)", "us / robot-step", "vs NumPy vectorised"), head),
        title=f"Rollout benchmark: {n} pure-pursuit rollouts x {t_steps} steps", folder=_results.results_folder(ARGS),
        script=__file__)


if __name__ == "__main__":
    main()
