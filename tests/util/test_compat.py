"""The module paths of 0.1 (one flat package) still import for one release, with a warning, and
give the objects that live in the subpackages now."""
import importlib
import json
import os
import sys
import warnings

import pytest

import fuzzy_acs_jax
from conftest import TESTS
from fuzzy_acs_jax.util import compat

#: every top-level name each 0.1 module defined, and its __all__ (recorded from 0.1's source)
OLD = json.load(open(os.path.join(TESTS, "golden", "flat_modules_0.1.json")))
SUBPACKAGES = {"maps", "colony", "study", "cli"}  # same-named subpackages: no warning on import


def _fresh(name):
    for key in [k for k in sys.modules if k == name]:
        del sys.modules[key]
    return importlib.import_module(name)


@pytest.mark.parametrize("old", sorted(OLD))
def test_every_name_of_a_01_module_resolves_at_its_old_path(old):
    name = f"fuzzy_acs_jax.{old}"
    if old in SUBPACKAGES or old == "plotting":
        mod = importlib.import_module(name)
    else:
        with pytest.warns(DeprecationWarning, match=f"{name} moved to fuzzy_acs_jax"):
            mod = _fresh(name)
    missing = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        for n in OLD[old]["defined"] + OLD[old]["all"]:
            try:
                obj = getattr(mod, n)
            except AttributeError:
                missing.append(n)
                continue
            home = getattr(obj, "__module__", None)
            if callable(obj) and home and home.startswith("fuzzy_acs_jax"):
                assert home != name or old in SUBPACKAGES | {"plotting"}, (n, home)
    assert missing == []


def test_a_shim_gives_the_same_objects_as_the_new_paths():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        problem = importlib.import_module("fuzzy_acs_jax.problem")
        turn_cost = importlib.import_module("fuzzy_acs_jax.turn_cost")
    from fuzzy_acs_jax.exact import turn_optimum
    from fuzzy_acs_jax.graph import build_problem, lattice
    assert problem.build_problem is build_problem and problem._moves is lattice._moves
    assert turn_cost.turn_optimum is turn_optimum


def test_old_private_names_of_a_same_named_subpackage_warn():
    from fuzzy_acs_jax import colony
    from fuzzy_acs_jax.colony import walk
    with pytest.warns(DeprecationWarning, match="fuzzy_acs_jax.colony._walk moved to fuzzy_acs_jax.colony.walk"):
        assert colony._walk is walk._walk
    with pytest.raises(AttributeError):
        colony.no_such_name  # noqa: B018


def test_an_unknown_name_is_an_attribute_error_and_the_root_reaches_old_modules():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        assert fuzzy_acs_jax.planner.plan is fuzzy_acs_jax.plan
        with pytest.raises(AttributeError):
            fuzzy_acs_jax.problem.no_such_name  # noqa: B018
    with pytest.raises(AttributeError):
        fuzzy_acs_jax.no_such_module  # noqa: B018
    assert set(compat.MOVED) == set(OLD) - {"plotting"}
