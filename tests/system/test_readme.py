"""The README is the front page: its two commands first, and a link to every page of the site.

Its examples run with those of the documentation (``test_examples.py``); here: the two commands open
it (the second is the one ``.ci/run`` runs), and it links to every page of ``mkdocs.yml``'s nav and
to nothing that is not there.
"""

from __future__ import annotations

import re

from conftest import ROOT

README = (ROOT / "README.md").read_text()


def _nav_pages() -> set[str]:
    nav = (ROOT / "mkdocs.yml").read_text().split("\nnav:\n", 1)[1]
    return set(re.findall(r"([\w/.-]+\.md)$", nav, re.M))


def test_the_readme_opens_with_its_two_commands():
    blocks = re.findall(r"```(\w+)\n(.*?)```", README, re.S)
    assert blocks[:2] == [
        ("bash", "python3 -m pip install . && coverplan demo --out coverplan-demo\n"),
        ("bash", "python3 -m pip install -e '.[test]' && python3 -m pytest -q -n 2\n"),
    ]
    assert README.index("```bash") < README.index("\n## ")  # before any section
    assert blocks[1][1].strip() in (ROOT / ".ci" / "run").read_text().splitlines()


def test_the_readme_links_to_every_page_of_the_site():
    linked = set(re.findall(r"\]\(docs/([\w/.-]+\.md)\)", README))
    pages = _nav_pages()
    assert len(pages) > 20
    assert pages - linked == set(), f"pages the README does not link to: {sorted(pages - linked)}"
    assert linked - pages == set(), f"links to pages that are not in the site: {sorted(linked - pages)}"
    assert all((ROOT / "docs" / p).is_file() for p in linked)
