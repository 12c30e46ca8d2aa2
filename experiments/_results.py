"""Results pages: ``docs/results/<name>.md``, written by the experiments themselves, and the
README's result blocks kept equal to their headlines.

A script builds its tables as it prints them, then calls :func:`write_results`, which writes the
page atomically (a temporary file beside it, then ``os.replace``): a title, the device, the jax /
jaxlib / numpy / python versions, the git commit and the command line, a short **Headline**
table (3-6 rows, the one the README shows), then the script's own sections. :func:`add_args`
gives every script the same flags: ``--results DIR`` (the folder of the pages, default
``docs/results``), ``--no-results``, and for the scripts that run studies ``--runs DIR`` (where
the study folders go; the old ``--out`` still works there, with a deprecation note).

README.md holds blocks ``<!-- results:NAME -->`` ... ``<!-- /results:NAME -->``;
:func:`sync_readme` replaces the inside of each with the Headline section of
``docs/results/NAME.md`` and a link to the page (a block whose page does not exist, or has no
Headline yet, is left alone). Run ``python experiments/_results.py --sync-readme`` (``--check``: exit 1 when a block
differs, write nothing).

Importable from a script run as a file (``sys.path`` holds experiments/) and from the
``thesis_ch4`` package (its ``__main__`` puts experiments/ on the path).
"""
from __future__ import annotations

import argparse
import contextlib
import io
import os
import re
import shlex
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
RESULTS_DIR = os.path.join(REPO, "docs", "results")
README = os.path.join(REPO, "README.md")
HEADLINE = "Headline"
_BLOCK = re.compile(r"(<!-- results:(?P<name>[\w.-]+) -->\n)(?P<body>.*?)(<!-- /results:(?P=name) -->)", re.DOTALL)


# ----------------------------------------------------------------------------------------------
# Flags
# ----------------------------------------------------------------------------------------------
def add_args(ap: argparse.ArgumentParser, runs: bool = False) -> None:
    """``--results DIR`` and ``--no-results``; with ``runs``, ``--runs DIR`` (study folders) and the
    deprecated ``--out`` (the same)."""
    ap.add_argument("--results", metavar="DIR", default=None,
                    help="folder of the results page (default docs/results; with --small: no page unless given)")
    ap.add_argument("--no-results", action="store_true", help="write no results page")
    if runs:
        ap.add_argument("--runs", metavar="DIR", default=None,
                        help="keep the study folders here (default: a temporary folder; a rerun with the same "
                             "settings resumes from them)")
        ap.add_argument("--out", dest="runs_deprecated", default=None, help=argparse.SUPPRESS)


def runs_folder(args) -> str | None:
    """``--runs``, or the deprecated ``--out`` (with a note on stderr)."""
    old = getattr(args, "runs_deprecated", None)
    if old is not None:
        print("note: --out is deprecated here, use --runs (the study folders)", file=sys.stderr)
        if args.runs is None:
            args.runs = old
    return args.runs


def results_folder(args, small: bool = False) -> str | None:
    """Where the page goes: None with ``--no-results``, or for a smoke run without ``--results``
    (a smoke run never replaces a full run's page); else ``--results`` or docs/results."""
    if getattr(args, "no_results", False):
        return None
    if args.results:
        return args.results
    return None if small else RESULTS_DIR


# ----------------------------------------------------------------------------------------------
# Pages
# ----------------------------------------------------------------------------------------------
class _Tee(io.TextIOBase):
    def __init__(self, *streams):
        self.streams = streams

    def write(self, text):
        for s in self.streams:
            s.write(text)
        return len(text)

    def flush(self):
        for s in self.streams:
            s.flush()


@contextlib.contextmanager
def recorded():
    """Inside the block, what is printed to stdout is printed and also kept:
    ``with recorded() as rec: ...; rec.getvalue()`` (the tables as printed, for the page)."""
    buf = io.StringIO()
    with contextlib.redirect_stdout(_Tee(sys.stdout, buf)):
        yield buf


def md_table(header, rows) -> str:
    """A markdown table: ``header`` a sequence of column names, ``rows`` of cell sequences."""
    lines = ["| " + " | ".join(map(str, header)) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(map(str, r)) + " |" for r in rows]
    return "\n".join(lines)


def command_line(script: str, argv=None) -> str:
    """``python experiments/<script> <args>``: the path relative to the repository when inside it."""
    path = os.path.abspath(script)
    if os.path.basename(path) == "__main__.py":  # a package run as a folder
        path = os.path.dirname(path)
    rel = os.path.relpath(path, REPO)
    shown = path if rel.startswith("..") else rel
    args = list(sys.argv[1:] if argv is None else argv)
    return shlex.join(["python", shown, *map(str, args)])


def provenance_lines() -> tuple[str, str]:
    """(one-line provenance for the page's head, a short one for the headline)."""
    import jax

    from fuzzy_acs_jax.util import provenance

    p = provenance()
    v = p["versions"]
    n_dev = len(p["devices"])
    commit = p["git_commit"] or "unknown"
    long = (f"Device: {v['device']} ({n_dev} JAX device(s), {jax.default_backend()}), {os.cpu_count()} CPU core(s); "
            f"jax {v['jax']}, jaxlib {v['jaxlib']}, numpy {v['numpy']}, python {v['python']}, "
            f"fuzzy_acs_jax {v['fuzzy_acs_jax']}; git {commit}; written {p['time']}.")
    short = f"{v['device']}, {os.cpu_count()} CPU core(s), jax {v['jax']}, git {commit[:7]}{'+dirty' * commit.endswith('+dirty')}"
    return long, short


def render(title: str, sections, headline, command: str, note: str | None = None) -> str:
    """The page's text (see :func:`write_results`)."""
    long, short = provenance_lines()
    header, rows = headline
    out = [f"# {title}", "", f"Written by `{command}`. {long}", ""]
    if note:
        out += [note, ""]
    out += [f"## {HEADLINE}", "", md_table(header, rows), "", f"_Run on {short}._", ""]
    for heading, body in sections:
        if body.startswith("# "):  # the printed output's own title: the page has one
            body = body.split("\n", 1)[1].lstrip("\n") if "\n" in body else ""
        if heading is None and not body.startswith("## "):
            heading = "Results"  # every section under a heading: the Headline ends at the next one
        if heading:
            out += [f"## {heading}", ""]
        out += [body.rstrip("\n"), ""]
    return "\n".join(out).rstrip("\n") + "\n"


def write_text_atomic(path: str, text: str) -> None:
    """``text`` to ``path``: a temporary file in the same folder, then ``os.replace``."""
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".md", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_results(name: str, sections, headline, *, title: str, folder: str | None, script: str,
                  argv=None, note: str | None = None) -> str | None:
    """Writes ``<folder>/<name>.md`` atomically and returns its path (None when ``folder`` is None:
    no page).

    ``sections``: [(heading or None, markdown text)], in order (a text that opens with a ``#`` title
    loses it; one with neither heading nor ``##`` heading goes under "Results"); ``headline``: (header, rows), the
    short table the README shows (3-6 rows); ``script``: the caller's ``__file__`` (the command
    line shown is ``python <script> <argv or sys.argv[1:]>``); ``note``: a paragraph under the
    provenance line."""
    if folder is None:
        return None
    header, rows = headline
    if not 1 <= len(rows) <= 8:
        raise ValueError(f"headline of {name}: {len(rows)} rows (keep it short: 3-6)")
    path = os.path.join(folder, f"{name}.md")
    write_text_atomic(path, render(title, sections, (header, rows), command_line(script, argv), note))
    print(f"wrote {path}", file=sys.stderr)
    return path


def headline_of(page_text: str) -> str | None:
    """The body of a page's Headline section (without its heading), or None."""
    m = re.search(rf"^## {HEADLINE}\n\n(.*?)(?=^## |\Z)", page_text, re.DOTALL | re.MULTILINE)
    return m.group(1).strip("\n") if m else None


# ----------------------------------------------------------------------------------------------
# README
# ----------------------------------------------------------------------------------------------
def block_body(name: str, readme: str = README, folder: str = RESULTS_DIR) -> str | None:
    """What the README block of ``name`` holds when in sync: the page's headline and a link to the
    page; None when the page does not exist or has no Headline (not yet written by its script)."""
    page = os.path.join(folder, f"{name}.md")
    if not os.path.isfile(page):
        return None
    with open(page, encoding="utf-8") as fh:
        head = headline_of(fh.read())
    if head is None:
        return None
    link = os.path.relpath(page, os.path.dirname(os.path.abspath(readme))).replace(os.sep, "/")
    return f"{head}\n\nFull results: [{link}]({link})\n"


def readme_blocks(text: str) -> dict[str, str]:
    """{name: the block's inside} of every results block of a README text."""
    return {m.group("name"): m.group("body") for m in _BLOCK.finditer(text)}


def sync_readme(readme: str = README, folder: str = RESULTS_DIR, write: bool = True) -> list[str]:
    """Replaces the inside of every ``<!-- results:NAME -->`` block of ``readme`` with
    :func:`block_body` (blocks without a page are left alone); returns the names that changed (with
    ``write=False`` it only says which would)."""
    with open(readme, encoding="utf-8") as fh:
        text = fh.read()
    changed = []

    def sub(m):
        body = block_body(m.group("name"), readme, folder)
        if body is None or body == m.group("body"):
            return m.group(0)
        changed.append(m.group("name"))
        return m.group(1) + body + m.group(4)

    new = _BLOCK.sub(sub, text)
    if write and changed:
        write_text_atomic(readme, new)
    return changed


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sync-readme", action="store_true", help="replace README.md's results blocks")
    ap.add_argument("--check", action="store_true", help="with --sync-readme: write nothing, exit 1 if out of date")
    ap.add_argument("--readme", default=README)
    ap.add_argument("--results", default=RESULTS_DIR, metavar="DIR")
    args = ap.parse_args(argv)
    if not args.sync_readme:
        ap.print_help()
        return 2
    changed = sync_readme(args.readme, args.results, write=not args.check)
    verb = "out of date" if args.check else "updated"
    print(f"{args.readme}: {len(changed)} block(s) {verb}" + (f": {', '.join(changed)}" if changed else ""))
    return 1 if args.check and changed else 0


if __name__ == "__main__":
    raise SystemExit(main())
