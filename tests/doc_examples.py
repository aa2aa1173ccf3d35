"""Running the examples of the documentation (README.md, docs/**/*.md) with Sybil.

A page is one document: its examples run in order, in one fresh work folder, sharing one Python
namespace, as a reader who types them one after another would.  The work folder ``work/`` has
``../shared`` beside it (a link to the shared data), so that the pages can say
``../shared/data/...`` as a reader in a checkout does.

What runs:

- a ```` ```python ```` block: executed (a block of ``>>>`` lines is a doctest, its output compared,
  ``...`` matching anything);
- a ```` ```bash ```` block: run by ``bash -euo pipefail`` in the work folder, with this interpreter's
  ``bin/`` first on ``PATH`` (``coverplan``, ``python3``, ``dask``); it must exit 0.  Two commands
  are not run again inside the tests: ``python3 -m pip install`` of this checkout (the environment
  under test is that install: its version must be this checkout's) and the project's own test command
  ``python3 -m pytest ...`` (which ``.ci/run`` runs: the block must be a line of it, verbatim);
- ``<!-- file: NAME -->`` on the line before a fenced block: the block is written to ``NAME`` in the
  work folder (a file the page shows and the reader saves), before the next example runs;
- ``<!-- files made -->`` before a list of ``- `NAME` ...`` items: the files and folders (``NAME/``)
  in the work folder after the examples above it must be exactly those listed (the files the page
  wrote with ``<!-- file: -->`` aside).

``<!-- examples: slow -->`` in a page marks its test ``slow`` (it starts a cluster or plans a sweep).
"""

from __future__ import annotations

import doctest
import os
import re
import subprocess
import sys
from importlib import metadata
from pathlib import Path

from sybil import Document, Region, Sybil
from sybil.parsers.markdown import CodeBlockParser, PythonCodeBlockParser

ROOT = Path(__file__).resolve().parents[1]
CI_SCRIPT = ROOT / ".ci" / "run"
SLOW_MARK = "<!-- examples: slow -->"

_FILE = re.compile(r"^<!-- file: (\S+) -->\n```[\w-]*\n(.*?)^```", re.M | re.S)
_FILES_MADE = re.compile(r"^<!-- files made -->\n\n?((?:- .*\n(?:  .*\n)*)+)", re.M)
_ITEM = re.compile(r"^- `([^`]+)`", re.M)
_PIP = re.compile(r"^python3 -m pip install (?:\.|-e '\.\[[\w,]+\]'|-e \.)$")
_PYTEST = re.compile(r"^python3 -m pytest\b")

#: what the examples' ``pip install`` of this checkout would install
VERSION = re.search(r'^version = "([^"]+)"', (ROOT / "pyproject.toml").read_text(), re.M).group(1)


class _Work:
    """The document's work folder and the files its pages wrote themselves."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.given: set[str] = set()


def _work(namespace: dict) -> _Work:
    return namespace["__work__"]


def _bash_commands(source: str) -> list[str]:
    """The commands of a block, one a line (a line ending in ``\\`` continues), comments dropped."""
    out, cur = [], ""
    for line in source.splitlines():
        if line.rstrip().endswith("\\"):
            cur += line.rstrip()[:-1] + " "
            continue
        cur += line
        cmd = re.sub(r"\s+#.*$", "", cur).strip() if not cur.lstrip().startswith("#") else ""
        if cmd:
            out.append(cmd)
        cur = ""
    return out


def _not_rerun(command: str) -> tuple[str, str | None]:
    """``command`` less the parts the tests do not run again, and the check that stands for them."""
    parts = [p.strip() for p in command.split("&&")]
    kept, problems = [], []
    for p in parts:
        if _PIP.match(p):
            try:
                installed = metadata.version("coverplan")
            except metadata.PackageNotFoundError:
                installed = None
            if installed != VERSION:
                problems.append(f"{p!r}: the coverplan under test is {installed}, this checkout is {VERSION}")
        elif _PYTEST.match(p):
            if command not in CI_SCRIPT.read_text().splitlines():
                problems.append(f"{command!r} is not a line of {CI_SCRIPT.relative_to(ROOT)}, which CI runs")
        else:
            kept.append(p)
    return " && ".join(kept), "; ".join(problems) or None


def evaluate_bash(example) -> str | None:
    work = _work(example.namespace)
    script = []
    for command in _bash_commands(example.parsed):
        kept, problem = _not_rerun(command)
        if problem:
            return problem
        if kept:
            script.append(kept)
    if not script:
        return None
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    env["COLUMNS"] = "100"
    r = subprocess.run(
        ["bash", "-euo", "pipefail", "-c", "\n".join(script)],
        cwd=work.folder,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    if r.returncode != 0:
        tail = "\n".join((r.stdout + r.stderr).strip().splitlines()[-25:])
        return f"the commands exited {r.returncode}:\n{example.parsed}\n--- output (last lines)\n{tail}"
    return None


def parse_files(document: Document):
    """``<!-- file: NAME -->`` blocks: write the block's text to NAME."""
    for m in _FILE.finditer(document.text):
        yield Region(m.start(), m.end(), (m.group(1), m.group(2)), _write_file)


def _write_file(example) -> str | None:
    name, text = example.parsed
    work = _work(example.namespace)
    path = work.folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    work.given.add(Path(name).parts[0])
    return None


def parse_files_made(document: Document):
    """``<!-- files made -->`` lists: the work folder must hold exactly the names listed."""
    for m in _FILES_MADE.finditer(document.text):
        yield Region(m.start(), m.end(), _ITEM.findall(m.group(1)), _check_files_made)


def _check_files_made(example) -> str | None:
    work = _work(example.namespace)
    listed = {n.rstrip("/") + ("/" if n.endswith("/") else "") for n in example.parsed}
    found = {p.name + ("/" if p.is_dir() else "") for p in work.folder.iterdir() if p.name not in work.given}
    if listed == found:
        return None
    return (
        f"the page lists the files {sorted(listed)}, the examples made {sorted(found)} "
        f"(missing: {sorted(found - listed)}, not made: {sorted(listed - found)})"
    )


SYBIL = Sybil(
    parsers=[
        parse_files,
        PythonCodeBlockParser(doctest_optionflags=doctest.ELLIPSIS),
        CodeBlockParser(language="bash", evaluator=evaluate_bash),
        parse_files_made,
    ]
)


def documents() -> list[Path]:
    """README.md and every page of docs/, in a fixed order."""
    return [ROOT / "README.md"] + sorted((ROOT / "docs").rglob("*.md"))


def run_document(path: Path, folder: Path, shared: Path) -> int:
    """Run every example of ``path`` in ``folder/work`` (the current directory meanwhile), with
    ``folder/shared`` a link to ``shared``; the number of examples run."""
    document = SYBIL.parse(path)
    work = folder / "work"
    work.mkdir()
    (folder / "shared").symlink_to(shared)
    document.namespace["__work__"] = _Work(work)
    here = os.getcwd()
    os.chdir(work)
    n = 0
    try:
        for example in document.examples():
            example.evaluate()
            n += 1
    finally:
        os.chdir(here)
    return n
