"""Named settings: ``thesis`` (the thesis's experiments), ``default`` (the best found), and the
textbook variants ``acs1997`` and ``mmas``.

A preset is a function of the problem, because some values are length scales of the map (the
deposit Q, textbook tau0) and the default waypoint cap follows the problem. Nothing is derived
silently later: :func:`get_preset` returns concrete :class:`Params` and :class:`ColonyConfig`.

Default waypoint cap (``max_steps``): ``max(10, 2 h + 2)`` where h is the fewest moves from start
to goal on the move graph (:func:`optimum.fewest_moves`; 10 when unreachable), and never more than
the n_nodes - 1 moves a walk without revisits can make. Long paths on large maps stay possible,
and the walk loop stops early when every ant is done, so a generous cap costs little. The
``thesis`` preset keeps the thesis's cap of 10 (or n_nodes - 1 on a map with fewer nodes).
"""
from __future__ import annotations

from typing import NamedTuple

from .optimum import fewest_moves
from .params import ColonyConfig, Params
from .problem import Problem

__all__ = ["Preset", "PRESETS", "get_preset", "default_max_steps"]

PRESETS = ("thesis", "default", "acs1997", "mmas")


class Preset(NamedTuple):
    name: str
    params: Params
    config: ColonyConfig
    notes: str


def default_max_steps(problem: Problem, h: int | None = None) -> int:
    """The waypoint cap rule: ``max(10, 2 h + 2)``, h = fewest moves start -> goal (computed
    when not given; None = unreachable)."""
    h = fewest_moves(problem) if h is None else h
    return _fit(10 if h is None else max(10, 2 * h + 2), problem)


def _fit(cap: int, problem: Problem | None) -> int:
    """The cap, at most the n_nodes - 1 moves of a walk without revisits."""
    return cap if problem is None else max(1, min(cap, problem.n_nodes - 1))


def get_preset(name: str, problem: Problem | None = None) -> Preset:
    """Concrete settings of a named preset for ``problem`` (needed by all but ``thesis``).

    * ``thesis``: NOTES.md section 1.7 and 3: 10 ants, 100 iterations, rho = 0.05, alpha = 2,
      beta1 = beta2 = 1, tau0 = 1 (the appendix code), local update with rho (xi = rho),
      c1 = c2 = 0.5 (silent in the thesis), eta_fuzzy = 1 - mu with no floor, q0 = 0.9 (the ACS
      value of the cited paper; the thesis gives none), literal deposit 1 / L (Q = 1), cap 10, the
      goal taken when visible, no goal term, no local search. The literal deposit with tau0 = 1
      puts the best trail *below* tau0, so evaporation and local updates, not the deposit, steer
      the colony; kept literal because that is what the thesis's formulas say (NOTES.md section 3
      "deposit scale").
    * ``default``: chosen by ``experiments/tune_default.py`` on the built-in map and
      ``experiments/quality.py`` on the benchmark maps (see README): textbook ACS update
      (acs1997), the length-aware goal term ``1 / (l_ij + h(j))`` with the obstacle-aware
      wavefront h (with the straight-line h, ants on the maze-like AR0500SR queries almost never
      reached the goal: 0-9 % of ants, half the runs without any path), band weights, the
      drop/move local search, q0 = 0.5, tau0 = 1 / (h L) with L the straight-line distance.
    * ``acs1997``: Dorigo & Gambardella 1997 (alpha = 1, beta = 2 on the goal term, rho = xi = 0.1,
      q0 = 0.9, tau0 = 1 / (h L) with L the straight-line distance).
    * ``mmas``: Stuetzle & Hoos 2000 (alpha = 1, rho = 0.02, q0 = 0, p_best = 0.05, trails start
      at tau_max = 1 / (rho L)).
    """
    if name not in PRESETS:
        raise ValueError(f"preset must be one of {PRESETS}, got {name!r}")
    if name == "thesis":
        params = Params(alpha=2.0, beta1=1.0, beta2=1.0, beta3=0.0, rho=0.05, xi=0.05, q0=0.9, tau0=1.0,
                        c1=0.5, c2=0.5, deposit_q=1.0, eta_floor=0.0)
        config = ColonyConfig(n_ants=10, n_iters=100, max_steps=_fit(10, problem), variant="thesis", membership="linear",
                              polar="band_pod", goal_when_visible=True, local_search="none")
        return Preset(name, params, config, "the thesis's settings (NOTES.md 1.7, 3)")
    if problem is None:
        raise ValueError(f"preset {name!r} depends on the problem: pass problem=")
    length = max(problem.straight_line(), 1.0)
    h = fewest_moves(problem)  # one relaxation serves the cap and tau0
    cap = default_max_steps(problem, h)
    hops = max(h or 1, 1)
    if name == "default":
        params = Params(alpha=1.0, beta1=0.0, beta2=1.0, beta3=8.0, rho=0.1, xi=0.1, q0=0.5,
                        tau0=1.0 / (hops * length), c1=0.5, c2=0.5, deposit_q=1.0)
        config = ColonyConfig(n_ants=10, n_iters=100, max_steps=cap, variant="acs1997", membership="linear",
                              polar="band", goal_metric="wavefront", goal_when_visible=True,
                              local_search="drop_move", ls_passes=2)
        return Preset(name, params, config, "tuned on the built-in map (experiments/tune_default.py)")
    if name == "acs1997":
        params = Params(alpha=1.0, beta1=0.0, beta2=0.0, beta3=2.0, rho=0.1, xi=0.1, q0=0.9,
                        tau0=1.0 / (hops * length), deposit_q=1.0)
        config = ColonyConfig(max_steps=cap, variant="acs1997", goal_when_visible=True)
        return Preset(name, params, config, "Dorigo & Gambardella 1997")
    params = Params(alpha=1.0, beta1=0.0, beta2=0.0, beta3=2.0, rho=0.02, q0=0.0,
                    tau0=1.0 / (0.02 * length), deposit_q=1.0, mmas_p_best=0.05)
    config = ColonyConfig(max_steps=cap, variant="mmas", goal_when_visible=True)
    return Preset(name, params, config, "Stuetzle & Hoos 2000")
