"""A griffe extension: coverplan's docstrings as the reader of the site should see them.

- A class docstring completed when its module is imported (``SolveParams`` appends the description
  of every field, kept once in the fields' metadata) is taken from the imported class, not from
  the source text.
- The docstrings name other objects as ``:class:`~coverplan.drill.toolmap.ToolMap``` (the reST roles
  numpydoc uses); mkdocstrings renders Markdown, where such a role would show as its raw text.  Each
  role becomes inline code of the name it shows (the last part after a ``~``, as Sphinx does), and a
  reST literal (double backquotes) becomes Markdown's single-backquote code.
"""

from __future__ import annotations

import importlib
import inspect
import re

import griffe

_ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|data|attr|obj|exc|const|ref|term):`(~?)([^`]+)`")
_LITERAL = re.compile(r"``([^`]+)``")


def _name(m: re.Match) -> str:
    text = m.group(2)
    if m.group(1):
        text = text.rsplit(".", 1)[-1]
    return f"`{text}`"


def markdown_of(text: str) -> str:
    """``text`` with its reST roles and literals written as Markdown code."""
    return _LITERAL.sub(r"`\1`", _ROLE.sub(_name, text))


def _runtime_docstring(obj) -> str | None:
    """The imported class's docstring when it is longer than its source's (completed at import)."""
    try:
        value = getattr(importlib.import_module(obj.module.path), obj.name)
    except Exception:  # noqa: BLE001 - a module that cannot be imported keeps its source docstring
        return None
    doc = inspect.cleandoc(value.__doc__ or "")
    return doc if obj.docstring is not None and len(doc) > len(obj.docstring.value) else None


class RolesAsCode(griffe.Extension):
    """Rewrites every docstring as it is loaded (statically or by inspection)."""

    def on_instance(self, *, node, obj, agent, **kwargs) -> None:
        if obj.is_class and obj.docstring is not None:
            doc = _runtime_docstring(obj)
            if doc is not None:
                obj.docstring.value = doc
        if obj.docstring is not None:
            obj.docstring.value = markdown_of(obj.docstring.value)
