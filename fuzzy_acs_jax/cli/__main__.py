"""``python -m fuzzy_acs_jax.cli``: the ``fuzzy-acs`` command."""
from .commands import run

run()
