"""The CLI's persistent compilation cache (fuzzy_acs_jax.compile_cache): a second run is a hit and
plans the same path; off (the flag or the environment) writes nothing; an unwritable folder warns
and the command still succeeds; importing the package turns nothing on.

The commands run as subprocesses (the cache is per process, set before the first compile), on a
12 x 12 matrix map with 2 ants x 3 iterations; the independent ones run side by side."""
import json
import os
import subprocess
import sys
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from fuzzy_acs_jax import cli
from fuzzy_acs_jax.util import compile_cache

SMALL = ("--start", "1", "1", "--goal", "10", "10", "--spacing", "1", "--radius", "3", "--ants", "2",
         "--iters", "3", "--quiet")


def _env(tmp, **extra):
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("JAX_COMPILATION_CACHE", "JAX_PERSISTENT_CACHE", "FUZZY_ACS_COMPILE_CACHE"))}
    env["XDG_CACHE_HOME"] = str(tmp / "xdg")  # the default folder, were anything to fall back to it
    env.update(extra)
    return env


def _start(map_path, out, env, *flags):
    return subprocess.Popen([sys.executable, "-m", "fuzzy_acs_jax.cli", "plan", str(map_path), *SMALL,
                             "--json", str(out), *flags], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _finish(proc, out):
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    return json.loads(out.read_text()), stderr


def _files(folder):
    return sorted(f for _, _, fs in os.walk(folder) for f in fs) if os.path.exists(folder) else []


def _runs(tmp):
    """Every subprocess of this file: the first cached run beside the independent ones, then the second."""
    m = tmp / "room.txt"
    rows = np.zeros((12, 12), int)
    rows[2:9, 6] = 1
    m.write_text("\n".join(" ".join(map(str, r)) for r in rows))
    cache = tmp / "cache"
    (tmp / "a_file").write_text("not a folder")
    cases = {
        "first": (_env(tmp / "c", FUZZY_ACS_COMPILE_CACHE=str(cache)), ()),
        "env_off": (_env(tmp / "off", FUZZY_ACS_COMPILE_CACHE="off"), ()),
        "flag_off": (_env(tmp / "flag", FUZZY_ACS_COMPILE_CACHE=str(tmp / "flag_cache")), ("--no-compile-cache",)),
        "unwritable": (_env(tmp / "bad", FUZZY_ACS_COMPILE_CACHE=str(tmp / "a_file" / "xla")), ()),
    }
    procs = {name: _start(m, tmp / f"{name}.json", env, *flags) for name, (env, flags) in cases.items()}
    importer = subprocess.Popen(
        [sys.executable, "-c", "import fuzzy_acs_jax, jax; print(jax.config.jax_compilation_cache_dir, "
                               "fuzzy_acs_jax.compile_cache.enabled_dir())"],
        env=_env(tmp / "imp"), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    res = {name: _finish(p, tmp / f"{name}.json") for name, p in procs.items()}
    res["files_after_first"] = _files(cache)
    res["second"] = _finish(_start(m, tmp / "second.json", cases["first"][0]), tmp / "second.json")
    # a truncated entry (a full disk, a kill): the next run warns once and writes it anew
    entry = next(os.path.join(d, f) for d, _, fs in os.walk(cache) for f in fs if f.startswith("jit__solve"))
    size = os.path.getsize(entry)
    with open(entry, "r+b") as fh:
        fh.truncate(size // 3)
    res["broken"] = _finish(_start(m, tmp / "broken.json", cases["first"][0]), tmp / "broken.json")
    res["repaired_size"] = (os.path.getsize(entry) if os.path.exists(entry) else None, size)
    res["after"] = _finish(_start(m, tmp / "after.json", cases["first"][0]), tmp / "after.json")
    res["import"] = importer.communicate(timeout=300)[0].split()
    res["tmp"], res["cache"] = tmp, cache
    return res


def _check_second_run_is_a_cache_hit_with_the_same_path(runs):
    first, _ = runs["first"]
    second, _ = runs["second"]
    assert any(f.startswith("jit__solve") for f in runs["files_after_first"]), runs["files_after_first"]
    assert first["timing"]["compile_cache"] == "miss" and second["timing"]["compile_cache"] == "hit"
    # the traced program too: stored by the first run, loaded by the second (nothing traced again)
    assert first["timing"]["traced"] == "miss" and second["timing"]["traced"] == "hit"
    assert any(f.endswith(".jaxexport") for f in runs["files_after_first"]), runs["files_after_first"]
    assert first["timing"]["compile_cache_dir"] == str(runs["cache"])
    assert second["success"] and second["waypoints"] == first["waypoints"] and second["length"] == first["length"]
    for key in ("import_s", "build_s", "trace_s", "lower_s", "xla_s", "compile_s", "run_s", "total_s", "command_s"):
        assert second["timing"][key] >= 0.0, key
    assert not os.path.exists(runs["tmp"] / "c" / "xdg")  # the named folder, not the default one


def _check_a_broken_entry_is_rewritten(runs):
    broken, stderr = runs["broken"]
    after, after_err = runs["after"]
    assert broken["success"] and broken["waypoints"] == runs["first"][0]["waypoints"]
    assert "Error reading persistent compilation cache entry" in stderr
    assert runs["repaired_size"][0] is not None and runs["repaired_size"][0] > runs["repaired_size"][1] // 3
    assert "Error reading" not in after_err and after["timing"]["compile_cache"] == "hit"


def _check_off_writes_nothing(runs, name):
    data, _ = runs[name]
    assert data["success"] and data["timing"]["compile_cache"] == "off" and data["timing"]["traced"] == "off"
    assert data["timing"]["compile_cache_dir"] is None
    assert data["waypoints"] == runs["first"][0]["waypoints"]
    tmp = runs["tmp"]
    assert not os.path.exists(tmp / name.replace("env_", "").replace("_off", "") / "xdg")
    assert not os.path.exists(tmp / "flag_cache")


def _check_unwritable_folder_warns_once_and_runs_without(runs):
    data, stderr = runs["unwritable"]
    assert data["success"] and data["timing"]["compile_cache"] == "off"
    assert data["waypoints"] == runs["first"][0]["waypoints"]
    warnings = [ln for ln in stderr.splitlines() if "compilation cache" in ln]
    assert len(warnings) == 1 and "cannot be written" in warnings[0] and "a_file" in warnings[0]


def _check_import_turns_nothing_on(runs):
    assert runs["import"] == ["None", "None"]
    assert not os.path.exists(runs["tmp"] / "imp" / "xdg")


def test_cli_cache_end_to_end(tmp_path):
    """One test (one set of subprocesses, whichever xdist worker runs it)."""
    runs = _runs(tmp_path)
    _check_second_run_is_a_cache_hit_with_the_same_path(runs)
    _check_a_broken_entry_is_rewritten(runs)
    for name in ("env_off", "flag_off"):
        _check_off_writes_nothing(runs, name)
    _check_unwritable_folder_warns_once_and_runs_without(runs)
    _check_import_turns_nothing_on(runs)


def test_folder_order(monkeypatch, tmp_path):
    for var in ("JAX_COMPILATION_CACHE_DIR", compile_cache.ENV):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "x"))
    assert compile_cache.cache_dir() == str(tmp_path / "x" / "fuzzy-acs-jax" / "xla")
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert compile_cache.cache_dir() == os.path.join(os.path.expanduser("~"), ".cache", "fuzzy-acs-jax", "xla")
    monkeypatch.setenv(compile_cache.ENV, str(tmp_path / "mine"))
    assert compile_cache.cache_dir() == str(tmp_path / "mine")
    monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", str(tmp_path / "jax"))  # JAX's own variable wins
    assert compile_cache.cache_dir() == str(tmp_path / "jax")
    assert compile_cache.cache_dir(str(tmp_path / "arg")) == str(tmp_path / "arg")
    for off in ("off", "OFF", "0", "no", "false", "none"):
        monkeypatch.setenv(compile_cache.ENV, off)
        assert compile_cache.disabled_by_env()


def test_help_says_where_and_how_to_turn_it_off(capsys):
    for args in (["--help"], ["plan", "--help"], ["follow", "--help"], ["navigate", "--help"],
                 ["study", "run", "--help"]):
        assert cli.main(args) == 0
        text = " ".join(capsys.readouterr().out.split())
        assert "compilation cache" in text and "FUZZY_ACS_COMPILE_CACHE=off" in text, args
        assert compile_cache.cache_dir() in text or "off (" in text
        if args != ["--help"]:
            assert "--no-compile-cache" in text, args


class _Out(NamedTuple):
    total: jax.Array
    draws: jax.Array


compile_cache.register_result_type(_Out)


def _program(tree, key):
    """A small program with what the colony's has: a pytree in (dataclass, floats), a typed key,
    a NamedTuple out."""
    return _Out(total=tree["a"].sum() * tree["w"], draws=jax.random.uniform(key, (3,)))


def test_traced_program_on_disk_gives_the_same_bits_and_survives_a_broken_file(tmp_path, monkeypatch):
    jitted = jax.jit(_program)
    args = ({"a": jnp.arange(6.0).reshape(2, 3), "w": 0.5}, jax.random.key(3))
    want = jitted(*args)
    path = str(tmp_path / "traced" / "p.jaxexport")
    exe, parts = compile_cache._via_traced(path, jitted, args)
    assert parts["traced"] == "miss" and os.path.exists(path)
    again, parts = compile_cache._via_traced(path, jitted, args)
    assert parts["traced"] == "hit"
    for got in (exe(*args), again(*args)):
        assert type(got) is _Out
        for g, w in zip(got, want):
            np.testing.assert_array_equal(np.asarray(g), np.asarray(w))
    with open(path, "wb") as f:  # a truncated or foreign file is a miss, written anew
        f.write(b"not a program")
    exe, parts = compile_cache._via_traced(path, jitted, args)
    assert parts["traced"] == "miss"
    np.testing.assert_array_equal(np.asarray(exe(*args).draws), np.asarray(want.draws))
    assert compile_cache._load_traced(path) is not None
    assert not [f for f in os.listdir(tmp_path / "traced") if f.endswith(".tmp")]  # no temp file left


def test_traced_path_follows_the_source_and_only_an_enabled_cache(tmp_path, monkeypatch):
    args = (jnp.zeros(3), 1.0)
    monkeypatch.setattr(compile_cache, "_enabled", None)
    assert compile_cache.traced_path(("k", 1), args) is None  # JAX's own cache setting keeps no traced program
    monkeypatch.setattr(compile_cache, "_enabled", str(tmp_path))
    monkeypatch.setattr(compile_cache, "persistent_cache_on", lambda: True)
    one = compile_cache.traced_path(("k", 1), args)
    assert one.startswith(str(tmp_path / compile_cache.TRACED_SUBDIR))
    assert compile_cache.traced_path(("k", 1), args) == one
    assert compile_cache.traced_path(("k", 2), args) != one                      # another static key
    assert compile_cache.traced_path(("k", 1), (jnp.zeros(4), 1.0)) != one       # another shape
    assert compile_cache.traced_path(("k", 1), (jnp.zeros(3, jnp.int32), 1.0)) != one  # another dtype
    assert compile_cache.traced_path(("k", object()), args) is None              # no stable text
    monkeypatch.setattr(compile_cache, "source_digest", lambda: "edited source")
    assert compile_cache.traced_path(("k", 1), args) != one                      # an edited package


def test_colony_through_the_traced_program_is_the_colony(tmp_path):
    """plan()'s colony as a traced program (jax.export, flat leaves, the key as key data) gives the
    bits of the directly compiled one."""
    from fuzzy_acs_jax import colony, maps
    from fuzzy_acs_jax.colony import presets
    from fuzzy_acs_jax.graph import build

    occ = np.zeros((16, 16), bool)
    occ[3:12, 8] = True
    prob = build.build_problem(maps.from_array(occ), (2, 2), (13, 13), spacing=2, radius=6.0, robot_radius=0.0)
    pre = presets.get_preset("default", prob)
    config = pre.config.replace(n_ants=3, n_iters=4)
    args = (prob.graph, pre.params, jax.random.key(5))
    want = jax.jit(colony.make_solver(config))(*args)
    exe, parts = compile_cache._via_traced(str(tmp_path / "c.jaxexport"), colony.make_solver(config), args)
    got = exe(*args)
    assert parts["traced"] == "miss" and type(got) is colony.ColonyResult and bool(want.success)
    for g, w in zip(got, want):
        np.testing.assert_array_equal(np.asarray(g), np.asarray(w))


def test_source_digest_covers_every_subpackage():
    """A traced program is keyed by the source of the whole package, not of the cache's own folder."""
    root = compile_cache.package_root()
    assert os.path.basename(root) == "fuzzy_acs_jax"
    folders = {os.path.relpath(os.path.dirname(p), root).split(os.sep)[0] for p in compile_cache.source_files(root)}
    subpackages = {d for d in os.listdir(root) if os.path.isfile(os.path.join(root, d, "__init__.py"))}
    assert len(subpackages) >= 6 and subpackages <= folders and "." in folders
