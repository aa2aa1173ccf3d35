"""MkDocs hook: reference tables made from the code at build time.

Two kinds of line in a page are replaced (the pages that use them are in ``docs/reference/``, the
one place that names coverplan's modules):

``<!-- help: coverplan CMD -->``
    the ``--help`` of ``coverplan CMD``, as the installed command prints it;
``<!-- table: MODULE.NAME -->``
    a table of the registry ``NAME`` of ``MODULE``: a dict whose values are strings (name, what) or
    dataclasses (name, then one column a field that is text, a flag or a tuple of names).
"""

from __future__ import annotations

import dataclasses
import importlib
import os
import re
import subprocess
import sys

_HELP = re.compile(r"^<!-- help: coverplan ([\w-]+) -->$", re.M)
_TABLE = re.compile(r"^<!-- table: ([\w.]+) -->$", re.M)
_REF = re.compile(r"^\.?[\w.]+:\w+$")


def _help(command: str) -> str:
    env = dict(os.environ, COLUMNS="110", TERM="dumb")
    r = subprocess.run(
        [sys.executable, "-m", "coverplan", command, "--help"], capture_output=True, text=True, env=env, check=True
    )
    return f"```text\n{r.stdout.rstrip()}\n```"


def _cell(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "—"
    if v is None:
        return "—"
    if isinstance(v, tuple):
        return ", ".join(f"`{x}`" for x in v) or "—"
    return str(v).replace("|", "\\|").replace("\n", " ")


def _table(dotted: str) -> str:
    module, name = dotted.rsplit(".", 1)
    registry = getattr(importlib.import_module(module), name)
    rows = list(registry.items())
    if all(isinstance(v, str) for _, v in rows):
        lines = ["| name | what |", "|---|---|"] + [f"| `{k}` | {_cell(v)} |" for k, v in rows]
        return "\n".join(lines)
    first = rows[0][1]
    columns = [
        f.name
        for f in dataclasses.fields(first)
        if all(isinstance(getattr(v, f.name), (str, bool, tuple, type(None))) for _, v in rows)
        and not any(_REF.match(str(getattr(v, f.name))) for _, v in rows)  # "module:function": code, not text
    ]
    lines = ["| name | " + " | ".join(c.replace("_", " ") for c in columns) + " |"]
    lines.append("|---|" + "---|" * len(columns))
    for k, v in rows:
        lines.append(f"| `{k}` | " + " | ".join(_cell(getattr(v, c)) for c in columns) + " |")
    return "\n".join(lines)


def on_page_markdown(markdown, page, config, files):
    if "<!-- help: " in markdown:
        markdown = _HELP.sub(lambda m: _help(m.group(1)), markdown)
    if "<!-- table: " in markdown:
        markdown = _TABLE.sub(lambda m: _table(m.group(1)), markdown)
    return markdown
