"""JAX's persistent compilation cache for this package: compile once per machine, not per command.

``fuzzy-acs`` turns it on before anything compiles (``--no-compile-cache`` or
``FUZZY_ACS_COMPILE_CACHE=off`` turn it off); a library user opts in::

    >>> import fuzzy_acs_jax
    >>> fuzzy_acs_jax.enable_compile_cache()        # before the first plan(); returns the folder
    '/home/me/.cache/fuzzy-acs-jax/xla'

Nothing happens on ``import fuzzy_acs_jax``. The folder is, first match wins:

1. the ``path`` argument;
2. ``$JAX_COMPILATION_CACHE_DIR`` when it is set (JAX's own variable; the test suite sets one);
3. ``$FUZZY_ACS_COMPILE_CACHE`` when it names a folder (``off`` / ``0`` / ``no`` / ``false`` / ``none``:
   no cache at all);
4. ``$XDG_CACHE_HOME/fuzzy-acs-jax/xla``, else ``~/.cache/fuzzy-acs-jax/xla``.

A hit gives the executable XLA compiled before: the same bits, the same results. A folder that
cannot be created or written is not an error: one warning on stderr, and the run goes on without
the cache.
"""
from __future__ import annotations

import collections
import os
import sys
import tempfile
import threading
import time

__all__ = ["enable_compile_cache", "default_cache_dir", "cache_dir", "disabled_by_env", "ENV", "OFF_VALUES",
           "CacheEvents", "help_text", "persistent_cache_on",
           "disable_compile_cache", "enabled_dir", "compiled"]

#: The environment variable: ``off`` turns the CLI's cache off, anything else names the folder.
ENV = "FUZZY_ACS_COMPILE_CACHE"
#: Values of :data:`ENV` that mean "no cache".
OFF_VALUES = ("off", "0", "no", "false", "none")

_lock = threading.Lock()
_enabled: str | None = None  # the folder this process caches in, once enabled
_warned = False


def default_cache_dir() -> str:
    """``$XDG_CACHE_HOME/fuzzy-acs-jax/xla``, else ``~/.cache/fuzzy-acs-jax/xla``."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "fuzzy-acs-jax", "xla")


def disabled_by_env() -> bool:
    """True when ``$FUZZY_ACS_COMPILE_CACHE`` says off."""
    return os.environ.get(ENV, "").strip().lower() in OFF_VALUES


def cache_dir(path: str | None = None) -> str:
    """The folder :func:`enable_compile_cache` would use (see the module's order); nothing is made."""
    if path:
        return os.path.abspath(os.path.expanduser(path))
    jax_dir = os.environ.get("JAX_COMPILATION_CACHE_DIR")
    if jax_dir:
        return os.path.abspath(os.path.expanduser(jax_dir))
    env = os.environ.get(ENV, "").strip()
    if env and env.lower() not in OFF_VALUES:
        return os.path.abspath(os.path.expanduser(env))
    return default_cache_dir()


def help_text() -> str:
    """The lines ``--help`` prints about the cache (where it is, how to turn it off)."""
    where = "off ($%s=%s)" % (ENV, os.environ.get(ENV)) if disabled_by_env() else cache_dir()
    return ("compilation cache: the XLA programs are compiled once per machine and kept in\n"
            f"  {where}\n"
            f"  (${ENV}=DIR picks another folder, ${ENV}=off or --no-compile-cache turns it off;\n"
            "  $JAX_COMPILATION_CACHE_DIR, when set, is used as it is)\n")


def _writable(folder: str) -> str | None:
    """None when ``folder`` exists (made here if absent) and a file can be written in it; else why not."""
    try:
        os.makedirs(folder, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError as err:
        return err.strerror or str(err)
    return None


def _warn(text: str) -> None:
    global _warned
    if not _warned:
        _warned = True
        print(f"fuzzy-acs: warning: {text}", file=sys.stderr, flush=True)


def enable_compile_cache(path: str | None = None) -> str | None:
    """Turns JAX's persistent compilation cache on for this process; returns the folder.

    Call it before the first compile (later compiles are cached; programs already compiled are
    not). ``path`` overrides the folder (else see the module's order; ``$FUZZY_ACS_COMPILE_CACHE=off``
    only matters to the CLI, which then does not call this). Every program is kept, however quick
    to compile (JAX keeps only those over 1 s by default; the small colonies compile in less).

    Returns None, with one warning on stderr, when the folder cannot be created or written: the
    run then goes on without the cache. A second call returns the first call's folder.
    """
    global _enabled
    with _lock:
        if _enabled is not None:
            return _enabled
        folder = cache_dir(path)
        why = _writable(folder)
        if why is not None:
            _warn(f"the compilation cache folder {folder!r} cannot be written ({why}); running without it "
                  f"(set {ENV}=DIR to use another folder, or {ENV}=off)")
            return None
        import jax

        jax.config.update("jax_compilation_cache_dir", folder)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", -1)
        jax.config.update("jax_enable_compilation_cache", True)
        CacheEvents.install()
        _enabled = folder
        return folder


def enabled_dir() -> str | None:
    """The folder this process caches in (None when :func:`enable_compile_cache` was not called
    or failed; a cache set through JAX's own config is not counted)."""
    return _enabled


def persistent_cache_on() -> bool:
    """Whether JAX's persistent cache is on in this process (a folder set and not disabled)."""
    import jax

    return bool(getattr(jax.config, "jax_compilation_cache_dir", None)) and bool(
        getattr(jax.config, "jax_enable_compilation_cache", True))


def disable_compile_cache() -> None:
    """Turns JAX's persistent compilation cache off for this process (also one that
    ``$JAX_COMPILATION_CACHE_DIR`` set): nothing is read or written. Call it before the first compile."""
    import jax

    jax.config.update("jax_enable_compilation_cache", False)


class CacheEvents:
    """Counts JAX's persistent-cache events (``jax.monitoring``): compile requests that used the
    cache and hits among them. ``snapshot()`` before and ``verdict(before)`` after a compile say
    whether it was served from the cache: ``"hit"``, ``"miss"`` or ``"off"``."""

    requests = 0
    hits = 0
    _installed = False

    @classmethod
    def install(cls) -> None:
        if cls._installed:
            return
        try:
            from jax import monitoring
        except ImportError:  # pragma: no cover
            return

        def listener(event, **kwargs):
            if event == "/jax/compilation_cache/compile_requests_use_cache":
                cls.requests += 1
            elif event == "/jax/compilation_cache/cache_hits":
                cls.hits += 1

        monitoring.register_event_listener(listener)
        cls._installed = True

    @classmethod
    def snapshot(cls) -> tuple[int, int]:
        cls.install()  # also counts a cache enabled through JAX's own config
        return cls.requests, cls.hits

    @classmethod
    def verdict(cls, before: tuple[int, int]) -> str:
        """``"hit"`` (every cached compile since ``before`` was a hit), ``"miss"`` (one at least was
        compiled), ``"off"`` (nothing went through the cache: it is off, or nothing compiled)."""
        requests, hits = cls.requests - before[0], cls.hits - before[1]
        if requests == 0 or not persistent_cache_on():
            return "off"
        return "hit" if hits == requests else "miss"


#: Programs compiled in this process, by (static key, the arguments' structure, shapes, dtypes and
#: weak types): a second call with the same shapes reuses the executable (no trace, lower or compile).
_COMPILED: "collections.OrderedDict" = collections.OrderedDict()
_COMPILED_MAX = 16


def _signature(args):
    import jax
    import numpy as np

    leaves, treedef = jax.tree.flatten(args)
    return treedef, tuple((tuple(np.shape(x)), str(getattr(x, "dtype", type(x).__name__)),
                           bool(getattr(x, "weak_type", False))) for x in leaves)


def compiled(static_key, jitted, args: tuple, timing: dict | None = None):
    """``jitted.trace(*args).lower().compile()``, kept per process by ``static_key`` (the static
    settings that made ``jitted``) and the arguments' shapes (an executable refuses arguments of
    another weak type, so those count too; the 16 most recent are kept).

    ``timing`` (optional) gains ``compile_s`` (all of it), ``trace_s``, ``lower_s``, ``xla_s``
    (XLA's compile, or the persistent cache's load) and ``compile_cache``: ``"hit"`` / ``"miss"``
    (JAX's persistent cache), ``"off"`` (not in use) or ``"memory"`` (compiled earlier in this process).
    """
    t = time.perf_counter()
    sig = (static_key, _signature(args))
    exe = _COMPILED.get(sig)
    if exe is not None:
        _COMPILED.move_to_end(sig)
        parts = dict(trace_s=0.0, lower_s=0.0, xla_s=0.0, compile_cache="memory")
    else:
        before = CacheEvents.snapshot()
        traced = jitted.trace(*args)
        t1 = time.perf_counter()
        lowered = traced.lower()
        t2 = time.perf_counter()
        exe = lowered.compile()
        parts = dict(trace_s=t1 - t, lower_s=t2 - t1, xla_s=time.perf_counter() - t2,
                     compile_cache=CacheEvents.verdict(before))
        _COMPILED[sig] = exe
        while len(_COMPILED) > _COMPILED_MAX:
            _COMPILED.popitem(last=False)
    if timing is not None:
        timing.update(parts, compile_s=time.perf_counter() - t)
    return exe
