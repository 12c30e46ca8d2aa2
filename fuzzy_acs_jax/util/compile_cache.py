"""JAX's persistent compilation cache for this package: compile once per machine, not per command.

``fuzzy-acs`` turns it on before anything compiles (``--no-compile-cache`` turns it off); importing the
package turns nothing on, so a library user opts in::

    >>> fuzzy_acs_jax.enable_compile_cache()        # before the first plan(); returns the folder
    '/home/me/.cache/fuzzy-acs-jax/xla'

Which folder, what a hit gives, the traced programs: docs/design/performance.md, "The compile cache".
"""
from __future__ import annotations

import collections
import contextlib
import functools
import hashlib
import os
import sys
import tempfile
import threading
import time

__all__ = ["enable_compile_cache", "default_cache_dir", "cache_dir", "disabled_by_env", "ENV", "OFF_VALUES", "CacheEvents", "help_text", "persistent_cache_on", "disable_compile_cache", "enabled_dir", "compiled", "register_result_type", "source_digest", "traced_path", "TRACED_SUBDIR"]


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
        _repair_broken_entries()
        _enabled = folder
        return folder


def _repair_broken_entries() -> None:
    """An entry that fails to load (truncated by a full disk or a kill, or from another jaxlib) is
    deleted, so the program JAX then compiles is written in its place: JAX itself warns and
    recompiles, but never overwrites an existing entry, so the warning and the compile would come
    back on every run. Wraps a private JAX function; on a JAX without it, nothing is repaired."""
    try:
        from jax._src import compilation_cache as cc
    except ImportError:
        return
    read = getattr(cc, "get_executable_and_time", None)
    if read is None or getattr(read, "_repairs", False):
        return

    @functools.wraps(read)
    def get(cache_key, *args, **kwargs):
        try:
            return read(cache_key, *args, **kwargs)
        except Exception:
            backend = kwargs.get("backend", args[1] if len(args) > 1 else None)
            cache = cc._get_cache(backend) if hasattr(cc, "_get_cache") else None
            folder = getattr(cache, "path", None)
            if folder is not None:
                with contextlib.suppress(OSError):
                    os.unlink(os.path.join(str(folder), f"{cache_key}-cache"))
            raise

    get._repairs = True
    cc.get_executable_and_time = get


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


#: The subfolder of the compilation cache that keeps traced programs (:func:`compiled`).
TRACED_SUBDIR = "traced"


def register_result_type(cls) -> None:
    """Lets a traced program that returns the NamedTuple ``cls`` be kept on disk
    (``jax.export`` serialises only the output types it was told about; once per type)."""
    from jax import export

    try:
        export.register_namedtuple_serialization(cls, serialized_name=f"{cls.__module__}.{cls.__qualname__}")
    except ValueError:  # registered already (a reloaded module)
        pass


def package_root() -> str:
    """The folder of the whole package (``fuzzy_acs_jax/``), not this subpackage's."""
    return os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def source_files(root: str) -> list[str]:
    """Every ``*.py`` file under root, subpackages included, in a fixed order."""
    out = []
    for folder, dirs, files in os.walk(root):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        out += [os.path.join(folder, name) for name in sorted(files) if name.endswith(".py")]
    return out


@functools.lru_cache(maxsize=1)
def source_digest() -> str:
    """sha256 of everything a traced program depends on besides its key and arguments: this
    package's Python source (every ``*.py`` file, by name and content), the jax and jaxlib versions,
    the default backend and the x64 flag. An edited source file gives new keys, so a program traced
    from the old code is never used."""
    import jax
    import jaxlib

    h = hashlib.sha256()
    root = package_root()
    for path in source_files(root):
        h.update(os.path.relpath(path, root).encode() + b"\0")
        with open(path, "rb") as f:
            h.update(f.read() + b"\0")
    h.update(repr((jax.__version__, jaxlib.__version__, jax.default_backend(),
                   bool(jax.config.jax_enable_x64))).encode())
    return h.hexdigest()


def traced_path(static_key, args) -> str | None:
    """The file that keeps the traced program of ``static_key`` for arguments shaped like ``args``,
    in the folder of :func:`enable_compile_cache`; None when that was not called (a cache set
    through JAX's own config or variable, as the test suite's, keeps executables only: code that
    patches this package's functions at run time, as tests do, must not meet a program traced
    from the unpatched source), when the cache is off, or when the key has no stable text (a repr
    with a memory address would never match again)."""
    folder = _enabled
    if folder is None or not persistent_cache_on():
        return None
    text = repr((static_key, _signature(args)))
    if " at 0x" in text:
        return None
    name = hashlib.sha256((source_digest() + "\0" + text).encode()).hexdigest()[:40]
    return os.path.join(folder, TRACED_SUBDIR, name + ".jaxexport")


def _is_key(x) -> bool:
    import jax

    dtype = getattr(x, "dtype", None)
    return dtype is not None and jax.numpy.issubdtype(dtype, jax.dtypes.prng_key)


class _FlatProgram:
    """A compiled traced program called like the original: flattens the arguments, passes typed
    keys as their key data, and returns the original output pytree."""

    def __init__(self, exe, key_impls):
        self._exe, self._impls = exe, key_impls

    def __call__(self, *args):
        import jax

        leaves = jax.tree.leaves(args)
        return self._exe(*[x if k is None else jax.random.key_data(x) for x, k in zip(leaves, self._impls)])


def _load_traced(path: str):
    """The deserialised program in ``path``, or None (absent, unreadable or from another jax)."""
    from jax import export

    try:
        with open(path, "rb") as f:
            return export.deserialize(bytearray(f.read()))
    except Exception:  # noqa: BLE001 - a broken or foreign file is a miss, to be written anew
        return None


def _store_traced(path: str, data: bytes) -> None:
    """Writes ``data`` to ``path`` whole or not at all (a temp file, then a rename)."""
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path), suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except OSError:
        pass  # an unwritable folder: the run goes on, the next one traces again


def _via_traced(path: str, jitted, args: tuple):
    """(program, timing parts) through the traced program in ``path``: loaded when it is there,
    else traced and lowered once by ``jax.export`` and stored. None when the program cannot be
    exported (an output type without serialisation, say): the caller then compiles directly."""
    import jax
    from jax import export

    t = time.perf_counter()
    leaves, treedef = jax.tree.flatten(args)
    impls = [jax.random.key_impl(x) if _is_key(x) else None for x in leaves]
    flat = [x if k is None else jax.random.key_data(x) for x, k in zip(leaves, impls)]
    exp = _load_traced(path)
    traced = "hit"
    if exp is None:
        traced = "miss"

        def flat_fn(*xs):
            xs = [x if k is None else jax.random.wrap_key_data(x, impl=k) for x, k in zip(xs, impls)]
            return jitted(*jax.tree.unflatten(treedef, xs))

        flat_fn.__name__ = flat_fn.__qualname__ = getattr(jitted, "__name__", "program")
        try:
            exp = export.export(jax.jit(flat_fn))(*flat)
            data = exp.serialize()
        except Exception:  # noqa: BLE001 - not exportable: compile the usual way
            return None
        _store_traced(path, data)

    def call(*xs):
        return exp.call(*xs)

    call.__name__ = call.__qualname__ = exp.fun_name
    t1 = time.perf_counter()
    lowered = jax.jit(call).trace(*flat).lower()
    t2 = time.perf_counter()
    exe = lowered.compile()
    return _FlatProgram(exe, impls), dict(trace_s=t1 - t, lower_s=t2 - t1, xla_s=time.perf_counter() - t2,
                                          traced=traced)


def compiled(static_key, jitted, args: tuple, timing: dict | None = None):
    """``jitted.trace(*args).lower().compile()``, kept per process by ``static_key`` (the static
    settings that made ``jitted``) and the arguments' shapes (an executable refuses arguments of
    another weak type, so those count too; the 16 most recent are kept).

    With the cache of :func:`enable_compile_cache` on, the traced and lowered program is kept on disk too
    (``jax.export``, in the cache folder's ``traced/``, keyed by ``static_key``, the arguments'
    shapes and :func:`source_digest`): a later process loads it instead of tracing and lowering
    the colony again (0.6-0.9 s of a CLI command), and the executable XLA compiled from it comes
    from the persistent cache. The same program, so the same bits (tested). The file holds
    StableHLO, written by this package in the user's own cache; nothing in it is evaluated as
    Python.

    ``timing`` (optional) gains ``compile_s`` (all of it), ``trace_s``, ``lower_s``, ``xla_s``
    (XLA's compile, or the persistent cache's load), ``compile_cache``: ``"hit"`` / ``"miss"``
    (JAX's persistent cache), ``"off"`` (not in use) or ``"memory"`` (compiled earlier in this
    process), and ``traced``: ``"hit"`` / ``"miss"`` (the traced program on disk) or ``"off"``.
    """
    t = time.perf_counter()
    sig = (static_key, _signature(args))
    exe = _COMPILED.get(sig)
    if exe is not None:
        _COMPILED.move_to_end(sig)
        parts = dict(trace_s=0.0, lower_s=0.0, xla_s=0.0, compile_cache="memory", traced="memory")
    else:
        before = CacheEvents.snapshot()
        path = traced_path(static_key, args)
        done = _via_traced(path, jitted, args) if path is not None else None
        if done is not None:
            exe, parts = done
        else:
            traced = jitted.trace(*args)
            t1 = time.perf_counter()
            lowered = traced.lower()
            t2 = time.perf_counter()
            exe = lowered.compile()
            parts = dict(trace_s=t1 - t, lower_s=t2 - t1, xla_s=time.perf_counter() - t2, traced="off")
        parts["compile_cache"] = CacheEvents.verdict(before)
        _COMPILED[sig] = exe
        while len(_COMPILED) > _COMPILED_MAX:
            _COMPILED.popitem(last=False)
    if timing is not None:
        timing.update(parts, compile_s=time.perf_counter() - t)
    return exe
