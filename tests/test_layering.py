"""The package's layering, read from its source with ``ast`` (no import runs).

Every module lives in a subpackage; module-level import cycles (imports inside functions and the
subpackages' ``__init__`` re-exports counted) and subpackage edges outside :data:`ALLOWED` fail.
Imports between the package's own modules sit at the top of their module.
"""
import ast
import os

PKG = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "fuzzy_acs_jax")

#: layer -> the layers it may import. ``root`` is ``fuzzy_acs_jax/__init__.py``; ``plotting`` is the
#: one root module (the deprecated 0.1 module paths live in ``util.compat``). The order:
#: util -> maps -> graph -> colony / exact / pursuit -> dynamic / plotting -> pipeline -> study / baselines -> cli.
ALLOWED = {
    "util": set(),
    "maps": {"util"},
    "graph": {"maps", "util"},
    "colony": {"graph", "maps", "util"},
    "exact": {"graph", "maps", "util"},
    "pursuit": {"maps", "util"},
    "dynamic": {"colony", "exact", "pursuit", "graph", "maps", "util"},
    "plotting": {"graph", "maps", "util"},
    "pipeline": {"dynamic", "colony", "exact", "pursuit", "graph", "maps", "plotting", "util"},
    "study": {"pipeline", "dynamic", "colony", "exact", "pursuit", "graph", "maps", "plotting", "util"},
    "baselines": {"colony", "pursuit", "graph", "maps", "util"},
    "cli": {"study", "pipeline", "dynamic", "colony", "exact", "pursuit", "graph", "maps", "plotting", "util", "root"},
    "root": {"cli", "study", "baselines", "pipeline", "dynamic", "colony", "exact", "pursuit", "graph", "maps", "plotting",
             "util"},
}
ROOT_MODULES = {"fuzzy_acs_jax", "fuzzy_acs_jax.plotting"}


def _modules():
    out = {}
    for dp, _, files in os.walk(PKG):
        for f in files:
            if f.endswith(".py"):
                rel = os.path.relpath(os.path.join(dp, f), os.path.dirname(PKG))[:-3].replace(os.sep, ".")
                name = rel[: -len(".__init__")] if rel.endswith(".__init__") else rel
                out[name] = os.path.join(dp, f)
    return out


MODULES = _modules()


def _is_pkg(name):
    return MODULES.get(name, "").endswith("__init__.py")


def _imports(name, path):
    """(target module, lineno, at top level) for every import of the package's own modules."""
    tree = ast.parse(open(path).read())
    top = {id(n) for n in tree.body}
    base = name if _is_pkg(name) else name.rsplit(".", 1)[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            mods = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = base.split(".")
                parts = parts[: len(parts) - (node.level - 1)]
                mod = ".".join(parts + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            mods = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in MODULES else mod for a in node.names]
        else:
            continue
        for m in mods:
            if m in MODULES:
                out.append((m, node.lineno, id(node) in top))
    return out


def _layer(name):
    if name == "fuzzy_acs_jax":
        return "root"
    parts = name.split(".")
    return parts[1] if len(parts) > 1 else "root"


def _edges():
    """Module -> modules whose import it runs (a target's enclosing packages too, unless they enclose the importer)."""
    edges = {m: set() for m in MODULES}
    for name, path in MODULES.items():
        for target, _, _ in _imports(name, path):
            if target != name:
                edges[name].add(target)
            parts = target.split(".")
            for i in range(2, len(parts)):
                pkg = ".".join(parts[:i])
                if not (name == pkg or name.startswith(pkg + ".")):
                    edges[name].add(pkg)
    return edges


def _cycles(edges):
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycles():
    assert _cycles(_edges()) == []


def test_the_cycle_check_finds_a_cycle():
    edges = _edges()
    edges["fuzzy_acs_jax.maps.fields"].add("fuzzy_acs_jax.colony.acs")
    assert any("fuzzy_acs_jax.maps.fields" in c for c in _cycles(edges))


def _bad_edges(extra=()):
    bad = []
    pairs = [(name, target, line) for name, path in MODULES.items() for target, line, _ in _imports(name, path)]
    for name, target, line in pairs + list(extra):
        a, b = _layer(name), _layer(target)
        if a != b and b not in ALLOWED[a]:
            bad.append(f"{name}:{line} ({a}) imports {target} ({b})")
    return bad


def test_subpackage_edges_follow_the_table():
    assert _bad_edges() == []


def test_the_table_refuses_an_upward_edge():
    assert len(_bad_edges([("fuzzy_acs_jax.maps.fields", "fuzzy_acs_jax.graph.types", 1)])) == 1


def test_every_module_lives_in_a_subpackage():
    loose = [m for m in MODULES if m.count(".") == 1 and not _is_pkg(m) and m not in ROOT_MODULES]
    assert loose == []
    assert len([m for m in MODULES if m.count(".") == 1 and _is_pkg(m)]) >= 6


def test_own_imports_sit_at_the_top_of_their_module():
    inner = [f"{name}:{line} imports {target}" for name, path in MODULES.items()
             for target, line, top in _imports(name, path) if not top]
    assert inner == []


def _body_lines(fn):
    body = fn.body
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
            and isinstance(body[0].value.value, str):
        body = body[1:]  # the docstring aside
    return body[-1].end_lineno - body[0].lineno + 1 if body else 0


def test_files_fit_in_a_head():
    """No module over 500 lines, no function body over 80 (docstring aside), baselines/ (the
    references, written as loops on purpose) aside."""
    long_files, long_functions = [], []
    for name, path in MODULES.items():
        if ".baselines" in name:
            continue
        src = open(path).read()
        if len(src.splitlines()) > 500:
            long_files.append(name)
        long_functions += [f"{name}.{n.name}" for n in ast.walk(ast.parse(src))
                           if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and _body_lines(n) > 80]
    assert long_files == [] and long_functions == []


def test_importing_the_package_starts_no_xla_backend():
    """A jnp value made at import would start the backend before a study process's
    ``jax.distributed.initialize`` (which then refuses to run)."""
    import subprocess
    import sys

    code = ("import fuzzy_acs_jax, fuzzy_acs_jax.cli\n"
            "from jax._src import xla_bridge as xb\n"
            "started = xb.backends_are_initialized() if hasattr(xb, 'backends_are_initialized') else bool(xb._backends)\n"
            "assert not started, 'importing fuzzy_acs_jax started the XLA backend'\n")
    subprocess.run([sys.executable, "-c", code], check=True)
