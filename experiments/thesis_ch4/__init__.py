"""The thesis's Chapter 4 over seeds: each experiment of NOTES.md 1.7, 64 seeds each, as studies.

On the built-in map (thesis start (50, 50) and goal (250, 250), spacing 10, radius 150, robot
radius 10 px) with the ``thesis`` preset (10 ants, 100 iterations, rho = xi = 0.05, q0 = 0.9,
c1 = c2 = 0.5, literal deposit Q = 1), two studies (:func:`fuzzy_acs_jax.study.run_study`):

* ``thesis_ch4_params``: alpha {1, 2, 4} x beta1 {1, 2} x beta2 {1, 2} (tau0 = 1, Q = 1): the
  beta experiment (beta1 = 2, beta2 = 1 vs beta1 = 1, beta2 = 2), the alpha claim and the
  best-of-8 (Table 4-2) distribution;
* ``thesis_ch4_deposit``: variant {thesis, acs1997} x deposit_q (13 values from 1 to 4096: powers
  of sqrt(2) around the path length, and the straight start-goal line) x tau0 {1, 2} (alpha = 2,
  beta1 = beta2 = 1): the alpha = 2 / tau0 = 2 and tau0 = 1 experiments, and the search for a
  reading of the deposit scale Q and the update order under which tau0 changes the convergence
  as the thesis reports. Every update is linear in (tau, tau0, Q) and the choices depend only on
  ratios of tau within a row, so a run depends on Q / tau0 only: (tau0 = 2, Q = 2q) is the run
  (tau0 = 1, Q = q) with the same seed, which the ladder checks.

Each colony keeps its best cost per iteration and its distinct ant paths per iteration
(``n_paths``, the "trails remaining"). What a study row does not keep is rerun with
``colony.init`` and ``colony.run`` in pieces of a few iterations (one compiled piece): the
pheromone (``pheromone.true_tau``) of a representative seed at chosen iterations, and for every
seed of the thesis order at tau0 = 1 and each Q, the share of ants reaching the goal per
iteration and whether the trail the colony is left with reaches the goal.

Writes (to ``--results``, default ``docs/results/``; with ``--small``, default ``<runs>/results``
so a smoke run never replaces the full run's files; ``--no-results``: nothing): the page
``thesis_ch4.md`` (each claim of Chapter 4 and whether it holds here, with numbers; the report is
also printed to stdout with the device and versions) and the figures ``thesis_ch4_pheromone.png``,
``thesis_ch4_best_cost.png``, ``thesis_ch4_trails.png``, ``thesis_ch4_deposit.png``,
``thesis_ch4_best_of_8.png`` beside it.

The study folders go to ``--runs`` (default: a fresh folder under ``tempfile.gettempdir()``, so
nothing is left in the repository; give ``--runs`` to keep them, and a rerun with the same
settings resumes from the files there; ``--out`` is the old name). On CPU, when JAX has not
started yet, the script asks for one JAX device per core (``JAX_NUM_CPU_DEVICES``, at most 8)
and the studies shard over them.

Modules: ``specs`` (constants, the studies, ``run_all``, row selection), ``measures`` (trails,
settling, sign and rank tests, bootstrap, the deposit table), ``reruns`` (pheromone snapshots and
per-seed reruns), ``figures``, ``claims`` (one function per claim), ``details`` (the sections
behind the claims), ``report`` (the assembler and the page's headline), ``__main__`` (main).

Run: ``python experiments/thesis_ch4 [--seeds 64] [--iters 100] [--runs DIR] [--results DIR]``
(about 2 minutes on 2 cores); ``--small`` is the test suite's smoke run (4 seeds, 10 iterations,
one study, about 20 s).
"""
