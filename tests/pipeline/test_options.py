"""plan()'s signature is the one declaration of the planning options: navigate() and the CLI follow it."""
import inspect

from fuzzy_acs_jax import navigate, plan
from fuzzy_acs_jax.cli import build_parser, commands
from fuzzy_acs_jax.pipeline import PLAN_DEFAULTS

OWN = {"closed_loop"}  # navigate's own closed_loop is a switch (plan's takes the built ClosedLoop)
#: navigate's own defaults where they differ from plan's (docs/results/navigation.md: safe drives best)
NAVIGATE_DEFAULTS = {**PLAN_DEFAULTS, "preset": "safe"}


def test_plan_defaults_are_plans_keywords():
    kw = {n: q.default for n, q in inspect.signature(plan).parameters.items() if q.kind is q.KEYWORD_ONLY}
    assert PLAN_DEFAULTS == kw and {"spacing", "radius", "nodes", "preset", "seed", "refine"} <= set(kw)


def test_navigate_shows_and_forwards_every_planning_keyword():
    sig = inspect.signature(navigate).parameters
    for name in PLAN_DEFAULTS:
        assert name in sig, name
        if name not in OWN:
            assert sig[name].default == NAVIGATE_DEFAULTS[name], name
    assert any(q.kind is q.VAR_KEYWORD for q in sig.values())  # the colony parameter overrides


def test_cli_defaults_are_plans_and_its_keywords_are_plans_keywords():
    parser = build_parser()
    for command in ("plan", "navigate"):
        args = parser.parse_args([command])
        for name, flag in commands.PLAN_FLAGS.items():
            assert getattr(args, flag) == (NAVIGATE_DEFAULTS if command == "navigate" else PLAN_DEFAULTS)[name], \
                (command, flag)
        kwargs = commands._planning_kwargs(args, commands._Progress(command, False))
        assert set(kwargs) <= set(PLAN_DEFAULTS)
