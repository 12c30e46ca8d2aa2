"""Figures (matplotlib only here; headless with the Agg backend when no display is set)."""
from __future__ import annotations

import os
import textwrap

import numpy as np

from . import maps as maps_lib

__all__ = ["plot_plan", "draw_map", "draw_pheromone", "plot_follow", "animate_follow", "pose_clearance_m", "plot_scene_run",
           "animate_scene_run", "scene_frames"]


_PHEROMONE = (0.0, 0.55, 0.6)  # teal: apart from the paths (red, green), start (blue) and goal (orange)


def _plt():
    import matplotlib

    if not os.environ.get("DISPLAY") and not os.environ.get("MPLBACKEND"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def map_title(m) -> str:
    """'<file name>, W x H px at R m/px' for a figure's title."""
    name = os.path.basename(str(m.source)) if m.source else "map"
    return f"{name}, {m.width} x {m.height} px at {m.resolution_m:g} m/px"


def draw_map(ax, problem):
    """Obstacles (black), their inflation by the robot radius (grey), start and goal."""
    occ = problem.map.occupied
    img = np.ones(occ.shape + (3,))
    img[problem.inflated & ~occ] = (0.78, 0.78, 0.82)
    img[occ] = (0.0, 0.0, 0.0)
    ax.imshow(img, origin="upper", interpolation="nearest")
    ax.fill([], [], color="k", label="obstacle")
    ax.fill([], [], color=(0.78, 0.78, 0.82), label=f"inflated by the robot radius ({float(problem.robot_radius):g} px)")
    ax.plot(*problem.start_xy, "o", color="tab:blue", ms=8, label="start")
    ax.plot(*problem.goal_xy, "*", color="tab:orange", ms=12, label="goal")
    ax.set_xlabel("x (px)")
    ax.set_ylabel("y (px)")


def draw_pheromone(ax, problem, tau, top: int = 400) -> int:
    """The ``top`` trails carrying pheromone above the untouched level, wider and darker when stronger.

    The untouched level is the most common value (edges no ant has reinforced since the start;
    the lazy evaporation keeps them equal, up to rounding): those edges are background and are
    not drawn, so ties do not fill the figure with arbitrary edges. The others are drawn under
    the paths with width and opacity growing with log(tau / background). With the ``acs1997``
    variant (the ``default`` preset) the local update pulls every explored edge back to tau0, so
    only the best trail carries pheromone: it is drawn as a wide band under the best path.

    Returns:
      the number of edges drawn.
    """
    from matplotlib.collections import LineCollection

    tau = np.asarray(tau, dtype=np.float64)
    nbr = np.asarray(problem.graph.nbr)
    xy = np.asarray(problem.graph.xy)
    valid = (nbr >= 0) & np.isfinite(tau) & (tau > 0)
    if not valid.any():
        return 0
    # Most common level, binned at 1e-4 relative so rounding noise does not split the background.
    bins = np.round(np.log(tau[valid]) / 1e-4)
    values, counts = np.unique(bins, return_counts=True)
    background = float(np.max(tau[valid][bins == values[np.argmax(counts)]]))
    above = valid & (tau > background * (1.0 + 1e-4))
    n = min(top, int(above.sum()))
    if n == 0:
        return 0
    vals = np.where(above, tau, -np.inf).ravel()
    idx = np.argpartition(-vals, n - 1)[:n]
    rows, cols = np.unravel_index(idx, nbr.shape)
    v = tau[rows, cols]
    rel = np.log(v / background)
    strength = rel / max(float(rel.max()), 1e-12)
    order = np.argsort(strength)  # strongest drawn last, on top
    rows, cols, strength = rows[order], cols[order], strength[order]
    segs = np.stack([xy[rows], xy[nbr[rows, cols]]], axis=1)
    colors = np.zeros((n, 4))
    colors[:, :3] = _PHEROMONE
    colors[:, 3] = 0.2 + 0.55 * strength
    ax.add_collection(LineCollection(segs, colors=colors, linewidths=1.0 + 6.0 * strength, zorder=1.5,
                                     capstyle="round"))
    ax.plot([], [], "-", color=_PHEROMONE, lw=5, alpha=0.6,
            label=f"pheromone above background ({n}{'' if n == int(above.sum()) else ' strongest'} edges)")
    return n


def _legend_below(ax, ncol: int = 3):
    """A legend under the axes (outside them), so it never hides the map."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.11), ncol=ncol, fontsize=8,
                  frameon=False)


def plot_plan(result, path: str | None = None, *, dpi: int = 120):
    """One figure: map, inflated obstacles, pheromone trails, best path, optimum; convergence.

    Args:
      result: a :class:`pipeline.PlanResult`.
      path: where to save a PNG (written to a temporary file and renamed), or None.
    Returns:
      the matplotlib Figure.
    """
    plt = _plt()
    prob = result.problem
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(13, 6.0), gridspec_kw={"width_ratios": [1.45, 1]})
    draw_map(ax, prob)
    if result.colony is not None:
        draw_pheromone(ax, prob, result.colony.tau)
    if result.optimum is not None and result.optimum.success:
        w = result.optimum.waypoints
        ax.plot(w[:, 0], w[:, 1], "--", color="tab:green", lw=2,
                label=f"lattice optimum (length) {result.optimum.length:.2f} px")
    if result.success and result.refined is not None:
        w = result.lattice_waypoints
        ax.plot(w[:, 0], w[:, 1], ":", color="tab:red", lw=1.5, label=f"colony's lattice path {result.lattice_length:.2f} px")
        w = result.waypoints
        ax.plot(w[:, 0], w[:, 1], "-o", color="tab:red", lw=2, ms=4,
                label=f"refined ({result.refine}, any-angle) {result.length:.2f} px")
    elif result.success:
        w = result.waypoints
        ax.plot(w[:, 0], w[:, 1], "-o", color="tab:red", lw=2, ms=4, label=f"best {result.length:.2f} px")
    ax.set_xlim(-0.5, prob.map.width - 0.5)
    ax.set_ylim(prob.map.height - 0.5, -0.5)
    title = f"{map_title(prob.map)}\n{result.preset} preset, seed {result.seed}"
    if not result.success:
        title += " - no path"
    ax.set_title(title, fontsize=10)
    _legend_below(ax, ncol=2)

    col = result.colony
    if col is not None:
        it = np.arange(1, len(col.best_history) + 1)
        best = np.where(np.isfinite(col.best_history), col.best_history, np.nan)
        ib = np.where(np.isfinite(col.iter_best_history), col.iter_best_history, np.nan)
        ax2.plot(it, ib, ".", color="0.6", ms=3, label="iteration best")
        ax2.plot(it, best, "-", color="tab:red", lw=2, label="best so far")
        what = {"length": "path length (px)", "turn": "turn-aware cost", "clearance": "clearance cost"}[result.config.cost]
        if result.optimal_cost is not None and np.isfinite(result.optimal_cost):  # the optimum of the plotted cost
            ax2.axhline(result.optimal_cost, color="tab:green", ls="--", label="lattice optimum of this cost")
        ax2.set_xlabel("iteration")
        ax2.set_ylabel(f"colony's {what}" if result.refined is None else f"colony's lattice {what}")
        ax3 = ax2.twinx()
        ax3.step(it, col.n_paths, where="mid", color="tab:purple", alpha=0.5, lw=1)
        ax3.set_ylabel("distinct ant paths (trails)", color="tab:purple")
        ax3.set_ylim(0, max(int(np.max(col.n_paths)), 1) + 1)
        _legend_below(ax2, ncol=3)
    else:
        ax2.text(0.5, 0.5, textwrap.fill(str(result.reason), 48), ha="center", va="center", transform=ax2.transAxes)
        ax2.set_axis_off()
    ax2.set_title("convergence")
    fig.tight_layout()
    if path is not None:
        _save(fig, path, dpi)
    return fig


def _save(fig, path, dpi):
    plt = _plt()
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    tmp = os.path.join(folder, f".tmp-{os.getpid()}-{os.path.basename(path)}")
    # bbox "tight": the legends sit outside the axes and must not be cut off.
    fig.savefig(tmp, dpi=dpi, format=os.path.splitext(path)[1].lstrip(".").lower() or "png", bbox_inches="tight",
                pad_inches=0.15)
    os.replace(tmp, path)
    plt.close(fig)


def pose_clearance_m(result) -> np.ndarray:
    """Footprint clearance [m] of the start pose and every driven pose of a ``FollowResult``.

    The rollout's rule (negative = the disk overlaps a blocked pixel or leaves the map): the
    bilinear distance field at the centre minus half a pixel, capped by the distance to the map
    edge, times the resolution, minus the footprint radius. f64 here, f32 in the rollout.

    Returns:
      float [1 + steps]: the start pose first.
    """

    occ = np.asarray(result.map.occupied, bool)
    h, w = occ.shape
    dist = np.minimum(maps_lib.distance_field(occ).astype(np.float64), float(h + w))
    pts = np.vstack([np.asarray(result.start_pose_px, np.float64)[None, :2], np.asarray(result.poses_px)[:, :2]])
    px, py = pts[:, 0], pts[:, 1]
    x, y = np.clip(px, 0.0, w - 1.0), np.clip(py, 0.0, h - 1.0)
    x0 = np.clip(np.floor(x), 0, max(w - 2, 0)).astype(int)
    y0 = np.clip(np.floor(y), 0, max(h - 2, 0)).astype(int)
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    fx, fy = x - x0, y - y0
    top = (1 - fx) * dist[y0, x0] + fx * dist[y0, x1]
    bottom = (1 - fx) * dist[y1, x0] + fx * dist[y1, x1]
    d = (1 - fy) * top + fy * bottom - 0.5
    edge = np.minimum(np.minimum(px + 0.5, w - 0.5 - px), np.minimum(py + 0.5, h - 0.5 - py))
    return result.map.resolution_m * np.minimum(d, edge) - float(result.robot.footprint_radius_m)


def _first_collision(result):
    """(x px, y px, time s) of the first pose whose footprint overlaps an obstacle, or None."""
    if not result.metrics.get("collided"):
        return None
    clear = pose_clearance_m(result)
    hit = np.nonzero(clear < 0)[0]
    i = int(hit[0]) if len(hit) else int(np.argmin(clear))  # f32 rollout vs f64 here: take the worst
    if i == 0:
        return float(result.start_pose_px[0]), float(result.start_pose_px[1]), 0.0
    return float(result.poses_px[i - 1, 0]), float(result.poses_px[i - 1, 1]), float(result.times_s[i - 1])


def _draw_follow_map(ax, result, trajectory: bool = True):
    """Map, planned path, start and goal, the trajectory (unless ``trajectory`` is False)."""
    occ = result.map.occupied
    img = np.ones(occ.shape + (3,))
    img[occ] = 0.0
    ax.imshow(img, origin="upper", interpolation="nearest")
    w = result.waypoints_px
    ax.plot(w[:, 0], w[:, 1], "--o", color="tab:green", lw=1.5, ms=4, label="planned path")
    p = result.poses_px
    if trajectory:
        ax.plot(p[:, 0], p[:, 1], "-", color="tab:blue", lw=1.5, label="trajectory")
    sx, sy = result.start_pose_px[0], result.start_pose_px[1]
    ax.plot(sx, sy, "o", color="tab:blue", mec="k", ms=9, zorder=4, label="start")
    ax.plot(w[-1, 0], w[-1, 1], "*", color="tab:orange", mec="k", ms=14, zorder=4, label="goal")
    ax.set_xlim(-0.5, result.map.width - 0.5)
    ax.set_ylim(result.map.height - 0.5, -0.5)
    ax.set_xlabel("x (px)")
    ax.set_ylabel("y (px)")


def _mark_collision(ax, result):
    hit = _first_collision(result)
    if hit is not None:
        x, y, t = hit
        ax.plot(x, y, "X", color="red", mec="k", ms=13, zorder=5, label=f"first collision, t = {t:.1f} s")


def plot_follow(result, path: str | None = None, *, dpi: int = 120, footprints: int = 12):
    """Map, path, start, goal, trajectory with the robot's footprint at intervals, the first
    collision (if any); v and omega over time."""
    plt = _plt()
    from matplotlib.patches import Circle

    fig = plt.figure(figsize=(13, 6.0))
    gs = fig.add_gridspec(2, 2, width_ratios=[1.45, 1])
    ax = fig.add_subplot(gs[:, 0])
    _draw_follow_map(ax, result)
    r_px = float(result.robot.footprint_radius_m) / result.map.resolution_m
    p = result.poses_px
    for i in np.linspace(0, len(p) - 1, min(footprints, len(p))).round().astype(int) if len(p) else []:
        ax.add_patch(Circle((p[i, 0], p[i, 1]), r_px, fill=False, color="tab:blue", alpha=0.6, lw=1))
        ax.plot([p[i, 0], p[i, 0] + r_px * np.cos(p[i, 2])], [p[i, 1], p[i, 1] + r_px * np.sin(p[i, 2])],
                color="tab:blue", lw=1)
    ax.plot([], [], "o", mfc="none", color="tab:blue", ms=9, label="footprint")
    _mark_collision(ax, result)
    m = result.metrics
    ax.set_title(f"{map_title(result.map)}\npure pursuit: {'reached' if m['reached'] else 'not reached'}"
                 f"{', COLLISION' if m['collided'] else ''}, lookahead {float(result.params.lookahead_m):.2f} m",
                 fontsize=10)
    _legend_below(ax, ncol=3)
    av = fig.add_subplot(gs[0, 1])
    aw = fig.add_subplot(gs[1, 1], sharex=av)
    av.plot(result.times_s, result.commands[:, 0], color="tab:blue")
    av.set_ylabel("v (m/s)")
    av.ticklabel_format(useOffset=False)
    av.set_ylim(min(0.0, float(np.min(result.commands[:, 0], initial=0.0))) - 0.02,
                float(np.max(result.commands[:, 0], initial=0.0)) * 1.25 + 0.02)
    aw.plot(result.times_s, result.commands[:, 1], color="tab:red")
    aw.set_ylabel("omega (rad/s)")
    aw.set_xlabel("time (s)")
    av.set_title("commands")
    fig.tight_layout()
    if path is not None:
        _save(fig, path, dpi)
    return fig


def animate_follow(result, path: str, *, fps: int = 15, max_frames: int = 120, dpi: int = 80):
    """A GIF of the robot (footprint and heading) driving, its trajectory drawn as it goes (Pillow).

    The map, path and legend are drawn once; each frame redraws only the moving artists on a
    copy of that background (blitting; a full redraw per frame was several times slower).
    """
    plt = _plt()
    from matplotlib.patches import Circle
    from PIL import Image

    fig, ax = plt.subplots(figsize=(7, 6.0), dpi=dpi)
    _draw_follow_map(ax, result, trajectory=False)
    r_px = float(result.robot.footprint_radius_m) / result.map.resolution_m
    p = result.poses_px
    if len(p) == 0:
        p = np.asarray(result.start_pose_px, np.float64)[None, :]
    times = result.times_s if len(result.times_s) else np.zeros(1)
    frames = np.linspace(0, len(p) - 1, min(max_frames, len(p))).round().astype(int)
    (trail,) = ax.plot([], [], "-", color="tab:blue", lw=1.5, label="trajectory", animated=True)
    body = Circle((p[0, 0], p[0, 1]), r_px, fill=True, color="tab:blue", alpha=0.5, animated=True)
    ax.add_patch(body)
    (head,) = ax.plot([], [], color="k", lw=2, animated=True)
    hit = _first_collision(result)
    (crash,) = ax.plot([], [], "X", color="red", mec="k", ms=13, zorder=5, animated=True,
                       label="first collision" if hit is not None else None)
    _legend_below(ax, ncol=4)
    title = ax.set_title(" ")
    title.set_animated(True)
    fig.tight_layout()
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    images = []
    for i in frames:
        trail.set_data(p[: i + 1, 0], p[: i + 1, 1])
        body.center = (p[i, 0], p[i, 1])
        head.set_data([p[i, 0], p[i, 0] + r_px * np.cos(p[i, 2])], [p[i, 1], p[i, 1] + r_px * np.sin(p[i, 2])])
        t = float(times[min(i, len(times) - 1)])
        if hit is not None and t >= hit[2]:
            crash.set_data([hit[0]], [hit[1]])
        title.set_text(f"t = {t:.1f} s")
        canvas.restore_region(background)
        for artist in (trail, body, head, crash, title):
            fig.draw_artist(artist)
        buf = canvas.buffer_rgba()
        images.append(Image.frombuffer("RGBA", canvas.get_width_height(), bytes(buf), "raw", "RGBA", 0, 1))
    plt.close(fig)
    _save_gif(images, path, fps)


def _save_gif(images, path: str, fps: int) -> None:
    """PIL frames to ``path`` as a looping GIF, atomically (a temporary file, then a rename)."""
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    tmp = os.path.join(folder, f".tmp-{os.getpid()}-{os.path.basename(path)}")
    try:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _disc_tracks(run, times):
    """f64[D, T, 2]: every moving disc's centre (px) at ``times`` (host NumPy)."""
    obs = run.scene.obstacles
    return np.array([[o.position(float(t)) for t in times] for o in obs]).reshape(len(obs), len(times), 2)


def _separation_m(run, tracks):
    """f64[T]: the footprint's gap to the nearest disc at each pose (m; inf without discs)."""
    res, p = run.map.resolution_m, run.poses_px
    if not len(run.scene.obstacles):
        return np.full(len(p), np.inf)
    r = np.array([o.radius_m for o in run.scene.obstacles])[:, None]
    gap = np.hypot(tracks[..., 0] - p[None, :, 0], tracks[..., 1] - p[None, :, 1]) * res - r
    return gap.min(axis=0) - float(run.robot.footprint_radius_m)


def _draw_scene_map(ax, run, t=None):
    """The static map, the blocks (all of them, or those active at ``t``), the static plan, start and goal."""
    occ = run.map.occupied
    img = np.ones(occ.shape + (3,))
    for b in run.scene.blocked:
        if t is None or b.active(t):
            img[b.mask(occ.shape)] = (0.93, 0.55, 0.45)
    img[occ] = 0.0 if run.learnt is None else 0.72  # unknown map: the truth grey, what was learnt black
    if run.learnt is not None:
        img[run.learnt] = 0.0
        ax.fill([], [], color=(0.72,) * 3, label="obstacle, never sensed")
        ax.fill([], [], color="k", label="obstacle, learnt from the sensor")
    ax.imshow(img, origin="upper", interpolation="nearest")
    if run.scene.blocked:
        ax.fill([], [], color=(0.93, 0.55, 0.45), label="block (appears / disappears)")
    w = np.asarray(run.plan.waypoints, float) if run.plan.success else np.zeros((0, 2))
    if len(w):
        ax.plot(w[:, 0], w[:, 1], "--", color="tab:green", lw=1.2,
                label="plan on the static map" if run.learnt is None else "first plan (the map unknown)")
    s, g = run.plan.problem.start_xy, run.plan.problem.goal_xy
    ax.plot(*s, "o", color="tab:blue", mec="k", ms=9, zorder=4, label="start")
    ax.plot(*g, "*", color="tab:orange", mec="k", ms=14, zorder=4, label="goal")
    ax.set_xlim(-0.5, run.map.width - 0.5)
    ax.set_ylim(run.map.height - 0.5, -0.5)
    ax.set_xlabel("x (px)")
    ax.set_ylabel("y (px)")


def plot_scene_run(run, path: str | None = None, *, dpi: int = 120, snapshots: int = 6):
    """A run through a scene: map, blocks, the discs' tracks with their positions and the robot's
    footprint at ``snapshots`` common times, the trajectory, the last plan; the separation from the
    nearest disc and the clearance-free speed over time."""
    plt = _plt()
    from matplotlib.patches import Circle

    fig = plt.figure(figsize=(13, 6.0))
    gs = fig.add_gridspec(2, 2, width_ratios=[1.45, 1])
    ax = fig.add_subplot(gs[:, 0])
    _draw_scene_map(ax, run)
    p, times, res = run.poses_px, run.times_s, run.map.resolution_m
    tracks = _disc_tracks(run, times)
    cmap = plt.get_cmap("viridis")
    picks = np.linspace(0, len(p) - 1, min(snapshots, len(p))).round().astype(int)
    for k, o in enumerate(run.scene.obstacles):
        ax.plot(tracks[k, :, 0], tracks[k, :, 1], ":", color="tab:purple", lw=1,
                label="disc tracks" if k == 0 else None)
        for j, i in enumerate(picks):
            ax.add_patch(Circle(tuple(tracks[k, i]), o.radius_m / res, color=cmap(j / max(len(picks) - 1, 1)),
                                alpha=0.45, lw=0))
    r_px = float(run.robot.footprint_radius_m) / res
    for j, i in enumerate(picks):
        ax.add_patch(Circle((p[i, 0], p[i, 1]), r_px, fill=False, color=cmap(j / max(len(picks) - 1, 1)), lw=1.5))
    ax.plot(p[:, 0], p[:, 1], "-", color="tab:blue", lw=1.5, label="trajectory")
    if len(run.path_px) > 1:
        ax.plot(run.path_px[:, 0], run.path_px[:, 1], "-.", color="tab:red", lw=1.2, label="last plan")
    if run.metrics["collided"]:
        ax.plot(p[-1, 0], p[-1, 1], "X", color="red", mec="k", ms=13, zorder=5,
                label=f"collision ({run.metrics['collided_with']}), t = {times[-1]:.1f} s")
    ax.plot([], [], "o", mfc="none", color=cmap(0.5), ms=9, label="robot and discs at the same times (colour)")
    verdict = "reached" if run.metrics["reached"] else "COLLISION" if run.metrics["collided"] else "not reached"
    ax.set_title(f"{map_title(run.map)}\n{verdict}, {run.metrics['replans']} replans "
                 f"({run.settings['replanner']}), {len(run.scene.obstacles)} moving discs", fontsize=10)
    _legend_below(ax, ncol=3)
    a1 = fig.add_subplot(gs[0, 1])
    a2 = fig.add_subplot(gs[1, 1], sharex=a1)
    sep = _separation_m(run, tracks)
    if np.isfinite(sep).any():
        a1.plot(times, 100 * sep, color="tab:purple")
    else:
        a1.text(0.5, 0.5, "no moving discs", transform=a1.transAxes, ha="center", va="center")
    a1.axhline(0.0, color="red", lw=0.8)
    a1.set_ylabel("gap to nearest disc (cm)")
    a1.set_title("separation and speed")
    speed = np.hypot(*np.diff(p[:, :2], axis=0).T) * res / run.settings["dt"] if len(p) > 1 else np.zeros(0)
    a2.plot(times[1:], speed, color="tab:blue")
    a2.set_ylabel("speed (m/s)")
    a2.set_xlabel("time (s)")
    fig.tight_layout()
    if path is not None:
        _save(fig, path, dpi)
    return fig


def scene_frames(run, max_frames: int = 120) -> np.ndarray:
    """int[F]: the pose indices a scene run's animation shows (evenly spaced, first and last)."""
    return np.linspace(0, len(run.poses_px) - 1, min(max_frames, len(run.poses_px))).round().astype(int)


def animate_scene_run(run, path: str, *, beams=None, fps: int = 15, max_frames: int = 120, dpi: int = 80):
    """A GIF of a run through a scene: the robot, the discs, the blocks active at each time, the
    trajectory so far, the last plan, and with ``beams`` f32[F, B, 2] (each frame's beam ends, px,
    for :func:`scene_frames`' frames) the sensor's beams (Pillow)."""
    plt = _plt()
    from matplotlib.patches import Circle
    from PIL import Image

    p, times, res = run.poses_px, run.times_s, run.map.resolution_m
    frames = scene_frames(run, max_frames)
    tracks = _disc_tracks(run, times[frames])
    images = []
    fig, ax = plt.subplots(figsize=(7, 6.0), dpi=dpi)
    for n, i in enumerate(frames):
        ax.clear()
        _draw_scene_map(ax, run, t=float(times[i]))
        if beams is not None:
            ends = np.asarray(beams[n])
            xs = np.stack([np.full(len(ends), p[i, 0]), ends[:, 0], np.full(len(ends), np.nan)], 1).ravel()
            ys = np.stack([np.full(len(ends), p[i, 1]), ends[:, 1], np.full(len(ends), np.nan)], 1).ravel()
            ax.plot(xs, ys, "-", color="tab:red", lw=0.4, alpha=0.35, label="sensor beams")
        ax.plot(p[: i + 1, 0], p[: i + 1, 1], "-", color="tab:blue", lw=1.5, label="trajectory")
        if len(run.path_px) > 1 and n == len(frames) - 1:
            ax.plot(run.path_px[:, 0], run.path_px[:, 1], "-.", color="tab:red", lw=1.2, label="last plan")
        ax.add_patch(Circle((p[i, 0], p[i, 1]), float(run.robot.footprint_radius_m) / res, color="tab:blue",
                            alpha=0.5))
        for k, o in enumerate(run.scene.obstacles):
            ax.add_patch(Circle(tuple(tracks[k, n]), o.radius_m / res, color="tab:purple", alpha=0.6))
        ax.set_title(f"{map_title(run.map)}\nt = {times[i]:.1f} s", fontsize=9)
        fig.canvas.draw()
        buf = fig.canvas.buffer_rgba()
        images.append(Image.frombuffer("RGBA", fig.canvas.get_width_height(), bytes(buf), "raw", "RGBA", 0, 1))
    plt.close(fig)
    _save_gif(images, path, fps)
