"""Swept parameters (a pytree of floats) and static configuration (shapes and code paths).

What sets a shape or a branch is :class:`ColonyConfig`: frozen, hashable, closed over by ``jit``.
Every number a study sweeps is a leaf of :class:`Params`, so ``jax.vmap`` over a batch of Params
is a parameter sweep and changing a value never recompiles (STYLE.md "static vs swept"). Both
check themselves when constructed or ``replace``d (:mod:`fuzzy_acs_jax.validation`), so a bad
value fails where it is written, before anything compiles.
"""
from __future__ import annotations

import dataclasses

import jax
import numpy as np

from ..util import check_bool, check_choice, check_int, check_range, float_leaf, pytree_dataclass

__all__ = ["Params", "ColonyConfig", "VARIANTS", "MEMBERSHIPS", "POLAR_MODES", "LOCAL_SEARCH", "GOAL_METRICS", "GOAL_FORMS", "EVAPORATION", "DEAD_ENDS", "COSTS", "BACKTRACK_BUDGET", "PARAM_RANGES"]


VARIANTS = ("thesis", "acs1997", "mmas")
MEMBERSHIPS = ("linear", "sigmoid", "polar_mean")
POLAR_MODES = ("band_pod", "band", "pod")
LOCAL_SEARCH = ("none", "drop_move")
GOAL_METRICS = ("euclidean", "wavefront", "graph")
GOAL_FORMS = ("ratio", "excess")
EVAPORATION = ("lazy", "eager")
DEAD_ENDS = ("stop", "backtrack")
COSTS = ("length", "turn", "clearance")
#: default step budget of a backtracking walk, in multiples of max_steps (``walk_steps = 0``)
BACKTRACK_BUDGET = 4

#: name: (lo, hi, lo_open) of every Params field; hi None = unbounded.
PARAM_RANGES = {
    "alpha": (0.0, None, False), "beta1": (0.0, None, False), "beta2": (0.0, None, False),
    "beta3": (0.0, None, False), "rho": (0.0, 1.0, False), "xi": (0.0, 1.0, False),
    "q0": (0.0, 1.0, False), "tau0": (0.0, None, True), "c1": (0.0, None, False),
    "c2": (0.0, None, False), "deposit_q": (0.0, None, True), "d_sc": (0.0, None, False),
    "d_sa": (0.0, None, True), "eta_floor": (0.0, 1.0, False), "d_th": (0.0, None, True),
    "band_frac1": (0.0, 1.0, False), "band_frac2": (0.0, 1.0, False), "w1": (0.0, None, False),
    "w2": (0.0, None, False), "w3": (0.0, None, False), "mmas_p_best": (0.0, 1.0, True),
    "w_turn": (0.0, None, False), "w_moves": (0.0, None, False), "w_clear": (0.0, None, False),
}
_HI_OPEN = {"mmas_p_best"}  # p_best = 1 would make tau_min 0: the open interval (0, 1)


@pytree_dataclass
@dataclasses.dataclass(frozen=True)
class Params:
    """Colony hyper-parameters; each field a float (or an array of them in a sweep).

    Attributes (docs/thesis.md sections 1.4-1.6, 2, 3):
      alpha: pheromone exponent (>= 0).
      beta1: fuzzy attractiveness exponent (>= 0).
      beta2: polar histogram attractiveness exponent (>= 0).
      beta3: goal-directed term ``1 / (l_ij + |j - goal|)`` exponent (>= 0; 0 = off, the thesis).
      rho: evaporation / global update rate in [0, 1] (eq. 2.18).
      xi: local update rate in [0, 1] (textbook ACS: 0.1; the thesis uses rho here).
      q0: exploitation probability in [0, 1] (ACS state transition rule).
      tau0: initial pheromone and local-update target (> 0).
      c1, c2: weights of the iteration-best and global-best deposits (>= 0).
      deposit_q: Q in the deposit ``Q / L`` (> 0); the literal thesis reading is Q = 1.
      d_sc, d_sa: fuzzy safe distance and band, pixels of robot clearance (d_sc >= 0, d_sa > 0).
      eta_floor: lower bound of the fuzzy attractiveness in [0, 1] (0 excludes moves with mu = 1).
      d_th: polar obstacle density range, pixels (> 0; thesis: 1.5 m = 75 px).
      band_frac1, band_frac2: distance band edges as fractions of the reach radius
        (thesis Table 4-1: 50 and 100 of 150 px, i.e. 1/3 and 2/3).
      w1, w2, w3: the band weights (thesis: 1, 2, 3).
      mmas_p_best: MAX-MIN AS p_best in (0, 1) (Stuetzle & Hoos 2000: 0.05).
      w_turn: pixels per radian of heading change in the turn-aware cost (>= 0; thesis section
        5.2.1 future work, :mod:`fuzzy_acs_jax.turn_cost`). Used only with ``ColonyConfig(cost="turn")``.
      w_moves: pixels per move in the turn-aware cost (>= 0). Used only with ``cost="turn"``.
      w_clear: weight of the clearance cost, ``length x (1 + w_clear x mu(move clearance))`` (>= 0;
        from the thesis's fuzzy membership). Used only with ``cost="clearance"``.

    Scalars are stored as Python floats and sweep arrays as float32 (one program for 2, 2.0 and
    ``np.float64(2.0)``); every value must be finite in float32, and those that must be > 0 at
    least float32's smallest normal number (1.2e-38).

    An ant that does not reach the goal within the waypoint cap costs +inf (the thesis's "very
    large cost", section 3.3), so it is never a best ant and deposits nothing.
    """

    alpha: float = 1.0
    beta1: float = 1.0
    beta2: float = 1.0
    beta3: float = 0.0
    rho: float = 0.05
    xi: float = 0.05
    q0: float = 0.9
    tau0: float = 1.0
    c1: float = 0.5
    c2: float = 0.5
    deposit_q: float = 1.0
    d_sc: float = 0.0
    d_sa: float = 20.0
    eta_floor: float = 0.05
    d_th: float = 75.0
    band_frac1: float = 1.0 / 3.0
    band_frac2: float = 2.0 / 3.0
    w1: float = 1.0
    w2: float = 2.0
    w3: float = 3.0
    mmas_p_best: float = 0.05
    w_turn: float = 0.0
    w_moves: float = 0.0
    w_clear: float = 0.0

    def __post_init__(self):
        for name, (lo, hi, lo_open) in PARAM_RANGES.items():
            value = float_leaf("parameter", name, getattr(self, name))
            object.__setattr__(self, name, value)
            check_range("parameter", name, value, lo, hi, lo_open=lo_open, hi_open=name in _HI_OPEN)
        f1, f2 = self.band_frac1, self.band_frac2
        if not any(v is None or isinstance(v, jax.core.Tracer) for v in (f1, f2)) and np.any(np.asarray(f1) > np.asarray(f2)):
            raise ValueError(f"parameter band_frac1 ({f1}) must be <= band_frac2 ({f2})")

    def replace(self, **changes) -> "Params":
        """A copy with some fields changed (scalars, or arrays for a sweep); validated."""
        unknown = set(changes) - set(PARAM_RANGES)
        if unknown:
            raise ValueError(f"unknown parameter(s) {sorted(unknown)}; choose from {sorted(PARAM_RANGES)}")
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return {f.name: np.asarray(getattr(self, f.name)).tolist() for f in dataclasses.fields(self)}


@dataclasses.dataclass(frozen=True)
class ColonyConfig:
    """Static colony settings (hashable; a change recompiles).

    Attributes:
      n_ants: ants per iteration (> 0).
      n_iters: iterations (> 0).
      max_steps: waypoint cap: an ant that has not reached the goal after this many moves stops
        and costs +inf (thesis: 10).
      variant: ``"thesis"`` (ACS as docs/thesis.md section 1.6 states it: local update per step, then
        evaporation of every edge and the c1 / c2 deposit on the iteration-best and global-best
        paths), ``"acs1997"`` (Dorigo & Gambardella 1997: local update with xi, global update on
        the best-so-far path's edges only) or ``"mmas"`` (MAX-MIN AS, Stuetzle & Hoos 2000).
      membership: fuzzy shape, ``"linear"`` (docs/thesis.md section 3 reconstruction), ``"sigmoid"`` or
        ``"polar_mean"`` (the mean membership over the target's polar rays).
      polar: ``"band_pod"`` (band weight x (1 - POD)), ``"band"`` or ``"pod"``.
      goal_metric: h(j) of the goal term: ``"euclidean"``, ``"wavefront"`` or ``"graph"`` (the
        exact cost-to-go on the move graph; see attract.py).
      goal_form: how the goal term turns h into an attractiveness (attract.py): ``"ratio"``
        (``h(start) / (l_ij + h(j))``, A*-like) or ``"excess"`` (``exp(-(l_ij + h(j) - h(i)) /
        radius)``, the move's detour over the estimate in units of the reach radius: it
        discriminates as sharply far from the goal as near it, where the ratio form flattens out
        on large maps).
      goal_when_visible: take the goal as soon as it is a feasible candidate (the thesis preset;
        docs/thesis.md section 3 "reaching the goal").
      local_search: ``"none"`` or ``"drop_move"`` (drop a waypoint when the shortcut is feasible,
        move a waypoint to a neighbouring lattice node when that is shorter), applied to every
        ant's path before the global update, as ACS pairs with 2-opt / 3-opt.
      ls_passes: local search sweeps over the path (>= 1).
      roulette_block: block size of the two-level roulette wheel (>= 1).
      evaporation: ``"lazy"`` (one scalar per colony, the fast path) or ``"eager"`` (every edge
        each iteration, as the MATLAB code does); the same results up to rounding. The pheromone
        is kept in the log domain (see :mod:`fuzzy_acs_jax.updates`), so neither can overflow or
        underflow at any rho and alpha.
      early_exit: end an iteration's walk as soon as every ant is done (a ``while_loop``) instead
        of always running the walk budget (a ``scan``); the same results. Batched solvers
        (``make_solver(..., batched=True)``, ``sweep``) run one loop for the whole batch, which
        ends when the batch's slowest ant is done (``colony.step``'s ``batch_axis``: a predicate
        per colony would make the loop copy every colony's pheromone tables at every step).
      dead_end: what an ant with no unvisited feasible candidate does: ``"stop"`` (the thesis:
        it stops and costs +inf) or ``"backtrack"`` (it steps back to the previous node of its
        path, popping the last waypoint and its length; the dead end stays visited, so it is
        never entered again: a randomised depth-first search, see colony.walk and docs/design/colony.md
        "Dead ends").
      cost: what a path costs, the colony's objective: ``"length"`` (pixels; the thesis) or
        ``"turn"``, the turn-aware cost of the thesis's future work 5.2.1, ``length + w_turn x
        (sum of absolute heading changes, radians) + w_moves x moves`` (:mod:`turn_cost`; weights
        from Params). Under ``"turn"`` the ants know their incoming heading: a candidate's goal
        term gains the turn it costs, ``exp(-w_turn |dtheta| / r)`` with the goal exponent beta3
        (so with ``goal_form="excess"`` it is the move's detour under the turn-aware cost), the
        local search compares turn-aware costs, and every cost (best length, history, deposit
        Q / L) is the turn-aware one. ``"clearance"`` charges each move for passing near obstacles:
        ``l x (1 + w_clear x mu(c))``, c the move's own clearance (``MoveGraph.seg_clear``: the
        smallest over the pixels its segment touches) and mu the fuzzy danger membership of
        ``membership`` with d_sc, d_sa (:func:`attract.edge_cost`); a sum over moves, so the exact
        optimum covers it (``optimum.optimal_path(problem, cost=...)``).
      walk_steps: the step budget of a backtracking walk (forward moves + steps back); 0 = the
        default ``BACKTRACK_BUDGET x max_steps``. The path depth stays capped at ``max_steps``
        moves (a budget below max_steps caps it too). Not used by ``dead_end="stop"``, whose walk
        is at most ``max_steps`` steps (every step is a move). A batched solver's walk lasts
        as long as the batch's slowest ant, at most ``walk_budget`` steps.

    Limits: n_ants <= 100000, n_iters <= 10**7, max_steps <= 10**6 (a walk never revisits a node,
    so it needs at most n_nodes - 1 moves; ``solve`` checks that bound against the problem),
    walk_steps <= 10**7.
    """

    n_ants: int = 10
    n_iters: int = 100
    max_steps: int = 10
    variant: str = "thesis"
    membership: str = "linear"
    polar: str = "band_pod"
    goal_metric: str = "euclidean"
    goal_form: str = "ratio"
    goal_when_visible: bool = True
    local_search: str = "none"
    ls_passes: int = 2
    roulette_block: int = 16
    evaporation: str = "lazy"
    early_exit: bool = True
    dead_end: str = "stop"
    walk_steps: int = 0
    cost: str = "length"

    def __post_init__(self):
        own = "ColonyConfig"
        # NumPy integers and bools are stored as Python ones (hashing, JSON)
        for name, hi in (("n_ants", 100_000), ("n_iters", 10 ** 7), ("max_steps", 10 ** 6),
                         ("ls_passes", 16),
                         ("roulette_block", 4096)):
            object.__setattr__(self, name, check_int(own, name, getattr(self, name), 1, hi))
        object.__setattr__(self, "walk_steps", check_int(own, "walk_steps", self.walk_steps, 0, 10 ** 7))
        for name, allowed in (("variant", VARIANTS), ("membership", MEMBERSHIPS), ("polar", POLAR_MODES),
                              ("local_search", LOCAL_SEARCH), ("goal_metric", GOAL_METRICS), ("goal_form", GOAL_FORMS),
                              ("evaporation", EVAPORATION), ("dead_end", DEAD_ENDS), ("cost", COSTS)):
            check_choice(own, name, getattr(self, name), allowed)
        for name in ("goal_when_visible", "early_exit"):
            object.__setattr__(self, name, check_bool(own, name, getattr(self, name)))

    @property
    def walk_budget(self) -> int:
        """Steps of one iteration's walk (the scan length): ``max_steps`` for ``"stop"``;
        ``walk_steps`` (or ``BACKTRACK_BUDGET x max_steps`` when 0) for ``"backtrack"``."""
        if self.dead_end == "stop":
            return self.max_steps
        return self.walk_steps or BACKTRACK_BUDGET * self.max_steps

    def replace(self, **changes) -> "ColonyConfig":
        """A copy with some fields changed; validated."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)
