"""Named settings: ``thesis`` (the thesis's experiments), ``default`` (the best found), and the
textbook variants ``acs1997`` and ``mmas``.

A preset is a function of the problem, because some values are length scales of the map (the
deposit Q, textbook tau0) and the default waypoint cap follows the problem. Nothing is derived
silently later: :func:`get_preset` returns concrete :class:`Params` and :class:`ColonyConfig`.

Default waypoint cap (``max_steps``): ``max(10, 2 h + 2)`` (``4 h + 4`` under the turn-aware cost) where h is the fewest moves from start
to goal on the move graph (:func:`optimum.fewest_moves`; 10 when unreachable), and never more than
the n_nodes - 1 moves a walk without revisits can make. Long paths on large maps stay possible,
and the walk loop stops early when every ant is done, so a generous cap costs little. The
``thesis`` preset keeps the thesis's cap of 10 (or n_nodes - 1 on a map with fewer nodes).
"""
from __future__ import annotations

from typing import NamedTuple

from ..graph import Problem, fewest_moves
from .params import COSTS, ColonyConfig, Params

__all__ = ["Preset", "PRESETS", "get_preset", "default_max_steps"]


PRESETS = ("thesis", "default", "safe", "acs1997", "mmas")

#: The ``safe`` preset's clearance band [m beyond the robot radius] and weight (see get_preset).
SAFE_BAND_M = 0.1
SAFE_W_CLEAR = 4.0


class Preset(NamedTuple):
    name: str
    params: Params
    config: ColonyConfig
    notes: str


def default_max_steps(problem: Problem, h: int | None = None, cost: str = "length") -> int:
    """The waypoint cap rule: ``max(10, 2 h + 2)`` (``max(10, 4 h + 4)`` under ``cost="turn"``),
    h = fewest moves start -> goal (computed when not given; None = unreachable)."""
    h = fewest_moves(problem) if h is None else h
    k = 4 if cost == "turn" else 2
    return _fit(10 if h is None else max(10, k * h + k), problem)


def _fit(cap: int, problem: Problem | None) -> int:
    """The cap, at most the n_nodes - 1 moves of a walk without revisits."""
    return cap if problem is None else max(1, min(cap, problem.n_nodes - 1))


def get_preset(name: str, problem: Problem | None = None, cost: str = "length") -> Preset:
    """Concrete settings of a named preset for ``problem`` (needed by all but ``thesis``).

    ``cost="clearance"`` gives ``safe``'s settings for ``default`` (and for another preset its own,
    with ``cost="clearance"``: set ``w_clear``). ``cost="turn"`` (the turn-aware cost of the thesis's future work 5.2.1, ``ColonyConfig.cost``)
    gives the preset's settings for that cost: every preset sets ``cost="turn"``; the default cap
    rule doubles (``max(10, 4 h + 4)``: a path that turns less takes more, shorter moves round
    obstacles; at ``2 h + 2`` 5 of 8 colonies on room-32-32-4 found no path); ``default`` also
    takes alpha = 2, beta3 = 3 and rho = xi = 0.2 (tuned on map_queries seed 1 of room-32-32-4
    and random-64-64-20 and a built-in query (60, 240) -> (300, 60), seeds 1000 .. 1015, apart
    from quality.py's turn rows). Set the weights with ``params.replace(w_turn=..., w_moves=...)``.

    * ``thesis``: docs/thesis.md section 1.7 and 3: 10 ants, 100 iterations, rho = 0.05, alpha = 2,
      beta1 = beta2 = 1, tau0 = 1 (the appendix code), local update with rho (xi = rho),
      c1 = c2 = 0.5 (silent in the thesis), eta_fuzzy = 1 - mu with no floor, q0 = 0.9 (the ACS
      value of the cited paper; the thesis gives none), literal deposit 1 / L (Q = 1), cap 10, the
      goal taken when visible, no goal term, no local search. The literal deposit with tau0 = 1
      puts the best trail *below* tau0, so evaporation and local updates, not the deposit, steer
      the colony; kept literal because that is what the thesis's formulas say (docs/thesis.md section 3
      "deposit scale").
    * ``default``: chosen by ``experiments/tune_default.py`` on its tuning set (the built-in map,
      the shared benchmark maps and generated 512 x 512 random maps, seeds and queries apart from
      ``experiments/quality.py``'s; docs/design/colony.md): textbook ACS update (acs1997), the goal term in
      its ``excess`` form on the move graph's exact cost-to-go (``goal_metric="graph"``: the
      wavefront h joins places the move graph does not, and the ratio form ``1 / (l + h)`` goes
      flat on large maps, where no ant of 10 x 100 arrived on 512 x 512 random maps), beta3 = 8,
      band weights, the drop/move local search, q0 = 0.5, tau0 = 1 / (h L) with L the
      straight-line distance, and the backtracking walk (``dead_end="backtrack"``: an ant at a
      dead end steps back instead of failing) with the cap rule above and a step budget of
      ``BACKTRACK_BUDGET`` (4) x the cap. An ant fails only when the cap or the budget cuts its
      depth-first search; a colony fails only when every ant of every iteration does.
    * ``safe``: ``default`` planning under the clearance cost (``cost="clearance"``:
      each move costs ``l x (1 + w_clear x mu)``, mu the thesis's linear danger membership of the
      move's own clearance), w_clear = 4, d_sc = 0, d_sa = 0.1 m in the map's resolution (the band
      beyond the robot radius inside which a move pays: 5 px on the built-in map; a length of the
      robot's world, not of the lattice). Chosen by ``experiments/tune_safe.py`` (d_sc 0-0.15 m x
      d_sa 0.1-0.4 m x w_clear 2-8 on navigation.py's maps with query seed 1 and colony seeds
      100, 101, apart from its report): the most runs reached without a collision at MATLAB's
      0.5 m lookahead (65 %) among the points with a median length at most 5 % above the
      optimum. With ``cost="turn"`` it is the default's turn-aware preset (one cost at a time).
    * ``acs1997``: Dorigo & Gambardella 1997 (alpha = 1, beta = 2 on the goal term, rho = xi = 0.1,
      q0 = 0.9, tau0 = 1 / (h L) with L the straight-line distance).
    * ``mmas``: Stuetzle & Hoos 2000 (alpha = 1, rho = 0.02, q0 = 0, p_best = 0.05, trails start
      at tau_max = 1 / (rho L)).
    """
    if name not in PRESETS:
        raise ValueError(f"preset must be one of {PRESETS}, got {name!r}")
    if cost not in COSTS:
        raise ValueError(f"cost must be one of {COSTS}, got {cost!r}")
    if name == "safe" or (name == "default" and cost == "clearance"):
        if cost == "turn":
            return get_preset("default", problem, "turn")._replace(name=name)
        if problem is None:
            raise ValueError(f"preset {name!r} depends on the problem: pass problem=")
        base = get_preset("default", problem)
        params = base.params.replace(w_clear=SAFE_W_CLEAR, d_sc=0.0, d_sa=SAFE_BAND_M / problem.map.resolution_m)
        return Preset(name, params, base.config.replace(cost="clearance"),
                      "the default under the clearance cost")
    pre = _preset(name, problem, cost)
    if cost == "length":
        return pre
    config = pre.config.replace(cost=cost)
    params = pre.params
    if name == "default":  # cost == "turn" here: "clearance" took the branch above
        params = params.replace(alpha=2.0, beta3=3.0, rho=0.2, xi=0.2)
    return pre._replace(params=params, config=config,
                        notes=pre.notes + ("; turn-aware cost" if cost == "turn" else "; clearance cost (set w_clear)"))


def _preset(name: str, problem: Problem | None, cost: str) -> Preset:
    if name == "thesis":
        params = Params(alpha=2.0, beta1=1.0, beta2=1.0, beta3=0.0, rho=0.05, xi=0.05, q0=0.9, tau0=1.0,
                        c1=0.5, c2=0.5, deposit_q=1.0, eta_floor=0.0)
        config = ColonyConfig(n_ants=10, n_iters=100, max_steps=_fit(10, problem), variant="thesis", membership="linear",
                              polar="band_pod", goal_when_visible=True, local_search="none")
        return Preset(name, params, config, "the thesis's settings (docs/thesis.md 1.7, 3)")
    if problem is None:
        raise ValueError(f"preset {name!r} depends on the problem: pass problem=")
    length = max(problem.straight_line(), 1.0)
    h = fewest_moves(problem)  # one relaxation serves the cap and tau0
    cap = default_max_steps(problem, h, cost)
    hops = max(h or 1, 1)
    if name == "default":
        params = Params(alpha=1.0, beta1=0.0, beta2=1.0, beta3=8.0, rho=0.1, xi=0.1, q0=0.5,
                        tau0=1.0 / (hops * length), c1=0.5, c2=0.5, deposit_q=1.0)
        config = ColonyConfig(n_ants=10, n_iters=100, max_steps=cap, variant="acs1997", membership="linear",
                              polar="band", goal_metric="graph", goal_form="excess", goal_when_visible=True,
                              local_search="drop_move", ls_passes=2, dead_end="backtrack")
        return Preset(name, params, config, "tuned by experiments/tune_default.py (built-in, shared and generated maps)")
    if name == "acs1997":
        params = Params(alpha=1.0, beta1=0.0, beta2=0.0, beta3=2.0, rho=0.1, xi=0.1, q0=0.9,
                        tau0=1.0 / (hops * length), deposit_q=1.0)
        config = ColonyConfig(max_steps=cap, variant="acs1997", goal_when_visible=True)
        return Preset(name, params, config, "Dorigo & Gambardella 1997")
    params = Params(alpha=1.0, beta1=0.0, beta2=0.0, beta3=2.0, rho=0.02, q0=0.0,
                    tau0=1.0 / (0.02 * length), deposit_q=1.0, mmas_p_best=0.05)
    config = ColonyConfig(max_steps=cap, variant="mmas", goal_when_visible=True)
    return Preset(name, params, config, "Stuetzle & Hoos 2000")
