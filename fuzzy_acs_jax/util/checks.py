"""One way to validate: the checks every settings class runs at construction.

Settings classes (``Params``, ``ColonyConfig``, ``PursuitParams``, ``PursuitConfig``, ``DiffDrive``)
call these from ``__post_init__``, so a bad value fails where it is written, before anything
compiles, with a message naming the field, the value and the allowed range.

Pytree dataclasses are registered with :func:`pytree_dataclass`: its unflatten builds the object
without calling ``__init__``, so JAX's own tree operations (tracers under ``jit`` / ``vmap``,
``in_axes`` specs of 0 / None, ``tree_map`` results) never run the checks; only a user's
construction or ``.replace(...)`` does. Values that are not concrete (tracers, e.g. parameters
built inside a jitted or differentiated function) are not checked.
"""
from __future__ import annotations

import dataclasses
from typing import Iterable, Sequence

import jax
import numpy as np

__all__ = ["check_range", "check_int", "check_choice", "check_bool", "check_type", "float_leaf", "pytree_dataclass", "range_text"]


_F32 = np.finfo(np.float32)


def float_leaf(owner: str, name: str, value):
    """A swept number as the colony will see it: a Python float, or a float32 array for a sweep.

    One type per kind of value, so a 2, a 2.0 and a ``np.float64(2.0)`` give the same program (no
    recompile). Tracers and None (an ``in_axes`` spec) pass unchanged; bools, strings and other
    objects are refused.
    """
    if value is None or isinstance(value, jax.core.Tracer):
        return value
    if isinstance(value, (bool, np.bool_, str, bytes)) or (isinstance(value, np.ndarray) and value.dtype == bool):
        raise ValueError(f"{owner} {name} must be a number or an array of numbers, got {value!r}")
    if isinstance(value, (int, float, np.integer, np.floating)):
        return float(value)
    try:
        arr = np.asarray(value, dtype=np.float32) if not isinstance(value, jax.Array) else value.astype(np.float32)
    except (TypeError, ValueError):
        raise ValueError(f"{owner} {name} must be a number or an array of numbers, got {value!r}") from None
    return float(arr) if arr.ndim == 0 else arr


def _concrete(value) -> np.ndarray | None:
    """The value as a float64 array, or None when it cannot be checked (a tracer, not numeric)."""
    if value is None or isinstance(value, jax.core.Tracer):
        return None
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"expected a number or an array of numbers, got {value!r}") from None


def range_text(lo=None, hi=None, lo_open=False, hi_open=False) -> str:
    """``[0, 1]``, ``(0, inf)`` and the like."""
    left = "(" if lo_open or lo is None else "["
    right = ")" if hi_open or hi is None else "]"
    return f"{left}{'-inf' if lo is None else f'{lo:g}'}, {'inf' if hi is None else f'{hi:g}'}{right}"


def check_range(owner: str, name: str, value, lo=None, hi=None, *, lo_open=False, hi_open=False,
                error=ValueError):
    """Every entry of ``value`` (a number or an array of them, as in a sweep) is finite and in the
    range. Returns ``value`` unchanged. ``owner`` names the class or option in the message."""
    v = _concrete(value) if not isinstance(value, (int, float)) else np.float64(value)
    if v is None:
        return value
    bad = ~np.isfinite(v)
    if lo is not None:
        bad |= (v <= lo) if lo_open else (v < lo)
    if hi is not None:
        bad |= (v >= hi) if hi_open else (v > hi)
    if np.any(bad):
        first = float(v[bad].ravel()[0]) if v.ndim else float(v)
        raise error(f"{owner} {name} = {first!r} is outside the allowed range "
                    f"{range_text(lo, hi, lo_open, hi_open)}")
    # the programs run in float32: a value must not overflow there, nor, where 0 is excluded,
    # fall below its smallest normal number (the CPU flushes subnormals to 0, log(0) = -inf)
    small = lo_open and lo == 0
    bad = (np.abs(v) > _F32.max) | (small & (v < _F32.tiny))
    if np.any(bad):
        first = float(v[bad].ravel()[0]) if v.ndim else float(v)
        raise error(f"{owner} {name} = {first!r} is outside what float32 holds: the allowed range is "
                    f"[{_F32.tiny:.3g}, {_F32.max:.3g}]" if small else f"[{-_F32.max:.3g}, {_F32.max:.3g}]")
    return value


def check_int(owner: str, name: str, value, lo: int = 1, hi: int | None = None, *, error=ValueError) -> int:
    """A Python or NumPy integer (not a bool) in [lo, hi]."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise error(f"{owner} {name} must be an integer, got {value!r}")
    if value < lo or (hi is not None and value > hi):
        raise error(f"{owner} {name} = {value!r} is outside the allowed range [{lo}, {'inf)' if hi is None else f'{hi}]'}")
    return int(value)


def check_choice(owner: str, name: str, value, allowed: Sequence[str], *, error=ValueError):
    """``value`` is one of ``allowed`` (exact, case-sensitive: 'MMAS' is not 'mmas')."""
    if value not in allowed:
        raise error(f"{owner} {name} must be one of {tuple(allowed)}, got {value!r}")
    return value


def check_type(value, cls, what: str, *, error=ValueError):
    """``value`` when it is an instance of ``cls`` (a class or a tuple of them), else
    ``error(f"{what}, got <its type>")``; ``what`` names the argument and the type, e.g.
    ``"navigate robot must be a fuzzy_acs_jax.DiffDrive"``."""
    if not isinstance(value, cls):
        raise error(f"{what}, got {type(value).__name__}")
    return value


def check_bool(owner: str, name: str, value, *, error=ValueError):
    if not isinstance(value, (bool, np.bool_)):
        raise error(f"{owner} {name} must be True or False, got {value!r}")
    return bool(value)


def pytree_dataclass(cls=None, *, meta_fields: Iterable[str] = ()):
    """Registers a frozen dataclass as a pytree whose unflatten skips ``__post_init__``.

    Data fields are the dataclass fields not in ``meta_fields``; leaves keep their key paths
    (``jax.tree_util.tree_flatten_with_path`` names the field).
    """
    def wrap(c):
        meta = tuple(meta_fields)
        names = tuple(f.name for f in dataclasses.fields(c) if f.name not in meta)

        def flatten_with_keys(obj):
            children = [(jax.tree_util.GetAttrKey(n), getattr(obj, n)) for n in names]
            return children, tuple(getattr(obj, m) for m in meta)

        def flatten(obj):
            return [getattr(obj, n) for n in names], tuple(getattr(obj, m) for m in meta)

        def unflatten(aux, children):
            obj = object.__new__(c)
            for n, v in zip(names, children):
                object.__setattr__(obj, n, v)
            for m, v in zip(meta, aux):
                object.__setattr__(obj, m, v)
            return obj

        jax.tree_util.register_pytree_with_keys(c, flatten_with_keys, unflatten, flatten)
        return c

    return wrap if cls is None else wrap(cls)
