import os

os.environ.setdefault("MPLBACKEND", "Agg")
# Compile-time, not run-time: the suite compiles hundreds of small programs, and XLA's CPU backend
# at optimisation level 0 compiles them ~40 % faster. Results are the same bits on this project's
# jax versions (the golden run passes either way); FUZZY_ACS_TEST_XLA_OPT=default tests the
# default level. Benchmarks (experiments/) never run under this flag.
TEST_XLA_OPT = "" if os.environ.get("FUZZY_ACS_TEST_XLA_OPT") == "default" else "--xla_backend_optimization_level=0"
os.environ.setdefault("XLA_FLAGS", f"--xla_force_host_platform_device_count=1 {TEST_XLA_OPT}".strip())
# Compile once per test run, not once per test and worker: the two pytest-xdist workers compile
# many of the same programs (the shared fixtures' colonies, plan() on the same small problems).
# JAX's persistent compilation cache, in a folder shared by this run's workers (xdist's run id)
# and fresh for every run, serves the repeats with the executables XLA compiled (the same bits).
# FUZZY_ACS_TEST_CACHE=off turns it off.
# The CLI's own cache (fuzzy_acs_jax.compile_cache) uses that folder too; with the test cache off,
# main() in-process must not write the user's ~/.cache either.
if os.environ.get("FUZZY_ACS_TEST_CACHE") == "off":
    os.environ.setdefault("FUZZY_ACS_COMPILE_CACHE", "off")
if os.environ.get("FUZZY_ACS_TEST_CACHE") != "off":
    import tempfile

    _RUN = os.environ.get("PYTEST_XDIST_TESTRUNUID") or f"pid{os.getpid()}"
    os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", os.path.join(tempfile.gettempdir(), f"fuzzy-acs-tests-{_RUN}"))
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0")
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES", "-1")

import numpy as np
import pytest
from hypothesis import settings

# Deterministic examples: CI on a clean clone must not go red by chance. Set
# FUZZY_ACS_HYPOTHESIS=explore to draw fresh random examples (what found the off-lattice start bug).
settings.register_profile("ci", derandomize=True, deadline=None)
settings.register_profile("explore", derandomize=False, deadline=None)
settings.load_profile(os.environ.get("FUZZY_ACS_HYPOTHESIS", "ci"))

from fuzzy_acs_jax import maps
from fuzzy_acs_jax.graph import build

TESTS = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(TESTS)
SHARED = os.path.join(REPO, "..", "shared", "maps")
SHARED = os.path.normpath(SHARED)

needs_shared = pytest.mark.skipif(not os.path.isdir(SHARED), reason="../shared/maps not present")


def shared(*parts):
    return os.path.join(SHARED, *parts)


@pytest.fixture(scope="session")
def thesis_problem():
    return build.build_problem(maps.builtin_map(), maps.THESIS_START, maps.THESIS_GOAL,
                                 spacing=10, radius=150, robot_radius=10)


@pytest.fixture(scope="session")
def small_problem():
    """A 40 x 40 map with two blocks, an off-lattice start and goal; cheap to compile."""
    occ = np.zeros((40, 40), bool)
    occ[8:30, 12:16] = True
    occ[14:40, 24:28] = True
    m = maps.from_array(occ, resolution_m=1.0, source="small")
    return build.build_problem(m, (3, 35), (37, 3), spacing=3, radius=10, robot_radius=1)
