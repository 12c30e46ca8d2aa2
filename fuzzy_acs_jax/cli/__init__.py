"""The ``fuzzy-acs`` command line."""

from ..util import compat
from .commands import main, run
from .parser import CONTACTS, MAX_STEPS_LIMIT, PLOT_FORMATS, REFINE_CHOICES, build_parser

__all__ = ["CONTACTS", "MAX_STEPS_LIMIT", "PLOT_FORMATS", "REFINE_CHOICES", "build_parser", "main", "run"]

__getattr__ = compat.forward("cli")  # the private names of 0.1's flat module, for one release, with a warning
