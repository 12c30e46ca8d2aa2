"""The README's and docs' examples run, their links resolve, and the reference pages match the code.

A fenced block whose info string has the word ``run`` (```` ```python run ````, ```` ```bash run ````)
is executed: Python in a fresh interpreter, bash with ``bash -euo pipefail`` and the venv's ``bin``
first on PATH (the ``fuzzy-acs`` console script), each from a scratch folder that mirrors the
repository root (its top-level entries linked, the package and ``out/`` not), so that paths such as
``examples/maps/arena.map`` resolve as in a clone and outputs land in a fresh ``out/``. Blocks
without the tag (install and test commands, long benchmarks) are not run. Runnable examples keep
their settings small: the whole file should stay under a minute on two cores.
"""
import dataclasses
import os
import re
import subprocess
import sys

import pytest

from conftest import REPO

DOCS = os.path.join(REPO, "docs")
README = os.path.join(REPO, "README.md")
MAX_README_LINES = 200
#: top-level entries of the repository a runnable block does not see in its scratch root
NOT_MIRRORED = {".git", ".venv", "out", "runs", "build", "fuzzy_acs_jax", "__pycache__", ".pytest_cache",
                ".hypothesis"}
BLOCK_TIMEOUT_S = 300
#: a README results block <!-- results:NAME --> ... <!-- /results:NAME -->
RESULTS_BLOCK = re.compile(r"<!-- results:(?P<name>[\w.-]+) -->\n(?P<body>.*?)<!-- /results:(?P=name) -->", re.S)
FENCE = re.compile(r"^(?P<indent>[ \t]*)(?P<fence>`{3,}|~{3,})(?P<info>.*)$")
LINK = re.compile(r"!?\[[^\]]*\]\((?P<target>[^)\s]+)(?:\s+\"[^\"]*\")?\)")
ANCHOR_TAG = re.compile(r"<a\s+(?:id|name)=\"([^\"]+)\"")


def markdown_files():
    """README.md, CHANGELOG.md and every page under docs/ (results pages included)."""
    files = [README] + [p for p in [os.path.join(REPO, "CHANGELOG.md")] if os.path.isfile(p)]
    for dp, _, names in os.walk(DOCS):
        files += [os.path.join(dp, n) for n in sorted(names) if n.endswith(".md")]
    return files


def rel(path):
    return os.path.relpath(path, REPO).replace(os.sep, "/")


def code_blocks(text):
    """[(first line number of the code, language, tags, code)] of the fenced blocks of a markdown text."""
    out, lines, i = [], text.splitlines(), 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        indent, fence, words = m["indent"], m["fence"], m["info"].split()
        body, j = [], i + 1
        while j < len(lines) and not re.match(rf"^[ \t]*{re.escape(fence[0])}{{{len(fence)},}}\s*$", lines[j]):
            body.append(lines[j][len(indent):] if lines[j].startswith(indent) else lines[j].lstrip())
            j += 1
        out.append((i + 2, words[0] if words else "", set(words[1:]), "\n".join(body) + "\n"))
        i = j + 1
    return out


def prose(text, code_spans=False):
    """The text's lines with fenced blocks blanked, and inline code spans too unless ``code_spans``."""
    lines, in_fence, fence = text.splitlines(), False, ""
    for k, line in enumerate(lines):
        m = FENCE.match(line)
        if m and (not in_fence or m["fence"].startswith(fence)):
            in_fence, fence = (not in_fence), m["fence"]
            lines[k] = ""
        elif in_fence:
            lines[k] = ""
        elif not code_spans:
            lines[k] = re.sub(r"`[^`]*`", "", line)
    return lines


def runnable_blocks():
    blocks = []
    for path in markdown_files():
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
        for line, lang, tags, code in code_blocks(text):
            if "run" in tags:
                blocks.append(pytest.param(lang, code, id=f"{rel(path)}:{line}"))
    return blocks


def mirror_root(folder):
    """A scratch folder whose entries link to the repository's top-level entries."""
    os.makedirs(folder, exist_ok=True)
    for name in os.listdir(REPO):
        if name not in NOT_MIRRORED and not name.endswith(".egg-info"):
            os.symlink(os.path.join(REPO, name), os.path.join(folder, name))
    return folder


@pytest.mark.parametrize("lang, code", runnable_blocks())
def test_runnable_block(lang, code, tmp_path):
    assert lang in ("python", "bash"), f"a runnable block must be python or bash, got {lang!r}"
    root = mirror_root(str(tmp_path / "repo"))
    script = tmp_path / ("block.py" if lang == "python" else "block.sh")
    script.write_text(code)
    env = dict(os.environ, MPLBACKEND="Agg", FUZZY_ACS_NB_SMALL="1")
    env["PATH"] = os.path.dirname(sys.executable) + os.pathsep + env.get("PATH", "")
    cmd = [sys.executable, str(script)] if lang == "python" else ["bash", "-euo", "pipefail", str(script)]
    proc = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True, timeout=BLOCK_TIMEOUT_S)
    assert proc.returncode == 0, (f"exit status {proc.returncode}\n--- block\n{code}--- stdout\n{proc.stdout[-3000:]}"
                                  f"\n--- stderr\n{proc.stderr[-5000:]}")


def test_there_are_runnable_blocks():
    ids = [p.id for p in runnable_blocks()]
    assert any(i.startswith("README.md:") for i in ids) and len(ids) >= 4, ids


def test_readme_is_short():
    with open(README, encoding="utf-8") as fh:
        n = len(fh.read().splitlines())
    assert n <= MAX_README_LINES, f"README.md has {n} lines (at most {MAX_README_LINES}: details go to docs/)"


def test_readme_has_the_ci_test_command():
    with open(os.path.join(REPO, ".ci", "run"), encoding="utf-8") as fh:
        command = fh.read().strip().splitlines()[-1]
    with open(README, encoding="utf-8") as fh:
        readme = fh.read()
    assert command.startswith("python3 -m venv") and command in readme.splitlines()


def test_readme_results_blocks_name_experiments():
    with open(README, encoding="utf-8") as fh:
        blocks = {m["name"]: m["body"] for m in RESULTS_BLOCK.finditer(fh.read())}
    assert blocks, "README.md has no <!-- results:NAME --> blocks"
    for name, body in blocks.items():
        script = os.path.join(REPO, "experiments", name)
        assert os.path.isfile(script + ".py") or os.path.isdir(script), f"results block {name}: no experiments/{name}"
        assert "|---" in body and f"docs/results/{name}.md" in body, f"results block {name}: a table and its page's link"


def github_slug(heading):
    """The anchor GitHub makes of a heading's text."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading.strip().lower()).replace("`", "")
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def anchors(path):
    with open(path, encoding="utf-8") as fh:
        text = fh.read()
    seen, out = {}, set(ANCHOR_TAG.findall(text))
    for line in prose(text, code_spans=True):
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if m:
            slug = github_slug(m[1])
            out.add(slug if slug not in seen else f"{slug}-{seen[slug]}")
            seen[slug] = seen.get(slug, 0) + 1
    return out


def relative_links():
    """[(page, line, target path or None, anchor or None)] of every relative link outside code."""
    links = []
    for path in markdown_files():
        with open(path, encoding="utf-8") as fh:
            lines = prose(fh.read())
        for k, line in enumerate(lines, 1):
            for m in LINK.finditer(line):
                target = m["target"]
                if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
                    continue
                file_part, _, anchor = target.partition("#")
                dest = os.path.normpath(os.path.join(os.path.dirname(path), file_part)) if file_part else path
                links.append((path, k, dest, anchor or None))
    return links


def _pending_results_page(dest):
    """A results page the README links to that the experiments have not written yet."""
    return os.path.dirname(dest) == os.path.join(DOCS, "results") and not os.path.exists(dest)


def test_relative_links_resolve():
    bad = []
    for path, line, dest, anchor in relative_links():
        where = f"{rel(path)}:{line}"
        if _pending_results_page(dest):
            continue  # test_results_pages_exist
        if not os.path.exists(dest):
            bad.append(f"{where}: {rel(dest)} does not exist")
        elif anchor and dest.endswith(".md") and anchor not in anchors(dest):
            bad.append(f"{where}: {rel(dest)} has no heading or anchor #{anchor}")
    assert not bad, "\n".join(bad)


def test_results_pages_exist():
    """The pages the README's results blocks link to (each experiment writes its own)."""
    missing = sorted({rel(d) for _, _, d, _ in relative_links() if _pending_results_page(d)})
    if missing:
        pytest.skip(f"results pages not written yet by experiments/: {', '.join(missing)}")


def _cli_flags():
    import argparse

    from fuzzy_acs_jax.cli import build_parser

    flags, commands = set(), set()

    def walk(parser, prefix):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    commands.add(f"{prefix} {name}".strip())
                    walk(sub, f"{prefix} {name}")
            else:
                flags.update(s for s in action.option_strings if s.startswith("--") and s != "--help")

    walk(build_parser(), "")
    return flags, commands


def test_cli_page_names_every_flag():
    with open(os.path.join(DOCS, "cli.md"), encoding="utf-8") as fh:
        page = fh.read()
    flags, commands = _cli_flags()
    named = set(re.findall(r"(?<![\w-])--[a-z][a-z0-9-]*", page)) - {"--help"}
    assert not flags - named, f"docs/cli.md does not name {sorted(flags - named)}"
    assert not named - flags, f"docs/cli.md names flags that do not exist: {sorted(named - flags)}"
    assert all(f"fuzzy-acs {c}" in page for c in commands), sorted(c for c in commands if f"fuzzy-acs {c}" not in page)


def test_studies_page_names_every_spec_key():
    from fuzzy_acs_jax.study import Query, StudySpec

    with open(os.path.join(DOCS, "studies.md"), encoding="utf-8") as fh:
        tomls = [code for _, lang, _, code in code_blocks(fh.read()) if lang == "toml"]
    assert tomls, "docs/studies.md shows no TOML declaration"
    toml = "\n".join(tomls)
    top = {f.name for f in dataclasses.fields(StudySpec)} - {"queries", "source", "base_dir", "config", "grid"}
    query = {f.name for f in dataclasses.fields(Query)} - {"scen_buckets"}  # an alternative to scen_rows, in a comment
    missing = [k for k in sorted(top | query) if not re.search(rf"^{k} = ", toml, re.M)]
    missing += [t for t in ("[config]", "[grid]", "[[query]]") if t not in toml]
    missing += [] if "scen_buckets" in toml else ["scen_buckets"]
    assert not missing, f"docs/studies.md's TOML does not show {missing}"


#: a citation of the thesis notes in the package: "NOTES.md section 1.6", "docs/thesis.md sections 1.4-1.6, 2, 3"
CITATION = re.compile(r"(?:NOTES\.md|docs/thesis\.md)\)?`*\s+(?:sections?\s+)?"
                      r"(?P<list>\d+(?:\.\d+)?(?:\s*(?:-|,|and)\s*\d+(?:\.\d+)?)*)")


def _cited_sections():
    cited = {}
    pkg = os.path.join(REPO, "fuzzy_acs_jax")
    for dp, _, names in os.walk(pkg):
        for n in names:
            if not n.endswith(".py"):
                continue
            path = os.path.join(dp, n)
            with open(path, encoding="utf-8") as fh:
                text = fh.read()
            for m in CITATION.finditer(text):
                for part in re.split(r"\s*(?:,|and)\s*", m["list"]):
                    lo, _, hi = part.partition("-")
                    if hi and "." in lo and lo.split(".")[0] == hi.split(".")[0]:
                        major, a, b = lo.split(".")[0], int(lo.split(".")[1]), int(hi.split(".")[1])
                        numbers = [f"{major}.{k}" for k in range(a, b + 1)]
                    else:
                        numbers = [lo.strip()] + ([hi.strip()] if hi else [])
                    for num in numbers:
                        cited.setdefault(num, rel(path))
    return cited


def test_thesis_page_has_every_cited_section():
    cited = _cited_sections()
    assert cited, "no thesis-notes citations found in the package (the pattern may be stale)"
    have = {a[len("section-"):] for a in anchors(os.path.join(DOCS, "thesis.md")) if a.startswith("section-")}
    missing = {num: where for num, where in cited.items() if num not in have}
    assert not missing, f"docs/thesis.md lacks sections cited by the package: {missing}"


def _old_modules():
    """(0.1 module paths that are gone, those of them that are not also a top-level name now)."""
    import fuzzy_acs_jax
    from fuzzy_acs_jax.util import compat

    gone = sorted(set(compat.MOVED) - {"maps", "colony", "study", "cli"})  # subpackages of the same name now
    return gone, [m for m in gone if m not in fuzzy_acs_jax.__all__]  # sweep, navigate: functions now


def test_examples_use_current_module_paths():
    gone, not_names = (("|".join(x)) for x in _old_modules())
    pattern = re.compile(rf"(?:import|from)\s+fuzzy_acs_jax\.({gone})\b|fuzzy_acs_jax\.({not_names})\b"
                         rf"|from fuzzy_acs_jax import [^\n]*\b({not_names})\b")
    bad = []
    for path in markdown_files():
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
        for line, lang, _, code in code_blocks(text):
            if lang == "python" and pattern.search(code):
                bad.append(f"{rel(path)}:{line}: {pattern.search(code)[0]}")
    assert not bad, "examples import deprecated 0.1 module paths:\n" + "\n".join(bad)
