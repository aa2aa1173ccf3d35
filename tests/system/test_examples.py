"""Every example of the documentation runs: README.md and each page of docs/, and the docstrings' doctests.

One test a page (its examples share a work folder and a namespace, in order; see ``doc_examples.py``
for what runs and how), and one a source module whose docstrings hold ``>>>`` examples.  A page that
reads ``../shared`` skips, in one line, where it is absent.
"""

from __future__ import annotations

import doctest
import importlib
import re

import pytest
from conftest import ROOT, SHARED
from doc_examples import SLOW_MARK, SYBIL, documents, run_document


def _pages():
    """A parameter for each page with examples (a page without any has nothing to run)."""
    for path in documents():
        if any(True for _ in SYBIL.parse(path).examples()):
            marks = [pytest.mark.slow] if SLOW_MARK in path.read_text() else []
            yield pytest.param(path, marks=marks, id=str(path.relative_to(ROOT)))


@pytest.mark.parametrize("page", list(_pages()))
def test_the_examples_of_the_page_run(page, tmp_path):
    if "../shared" in page.read_text() and not SHARED.is_dir():
        pytest.skip(f"{SHARED} is absent: the examples of {page.name} read ../shared/data")
    run_document(page, tmp_path, SHARED)


def _modules_with_doctests() -> list[str]:
    src = ROOT / "src"
    found = []
    for path in sorted((src / "coverplan").rglob("*.py")):
        if re.search(r"^\s*>>> (?!.*doctest: \+SKIP)", path.read_text(), re.M):  # an example that runs
            parts = path.relative_to(src).with_suffix("").parts
            found.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return found


@pytest.mark.parametrize("module", _modules_with_doctests())
def test_the_docstring_examples_run(module):
    result = doctest.testmod(importlib.import_module(module), optionflags=doctest.ELLIPSIS, report=True)
    assert result.failed == 0, f"{result.failed} of the {result.attempted} doctests of {module} failed (above)"
