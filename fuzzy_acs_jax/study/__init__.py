"""Declared studies (maps x queries x grid x seeds) and in-memory parameter sweeps."""

from ..util import compat
from .folder import StudyError
from .layout import DEFAULT_MEMORY_GB, Bucket, colony_bytes, plan_layout
from .reporting import plot_report, report, summarize
from .run import StudyRun, load_results, run_study
from .spec import MAX_SEEDS, STREAMS, Query, ResolvedQuery, ResolvedStudy, SpecError, StudySpec, load_spec, resolve
from .sweeps import SweepResult, batched_solve, gap_summary, sweep

__all__ = [
    "Bucket", "DEFAULT_MEMORY_GB", "MAX_SEEDS", "Query", "ResolvedQuery", "ResolvedStudy", "STREAMS", "SpecError",
    "StudyError", "StudyRun", "StudySpec", "SweepResult", "batched_solve", "colony_bytes", "gap_summary",
    "load_results", "load_spec", "plan_layout", "plot_report", "report", "resolve", "run_study", "summarize",
    "sweep"
]

__getattr__ = compat.forward("study")  # the private names of 0.1's flat module, for one release, with a warning
