"""The README's promises: its Python example runs as written (on a real board) and writes what it says."""

from __future__ import annotations

import re

from conftest import DATA, ROOT, assert_valid_plan

from coverplan.io import read_points
from coverplan.plan import read_plan_json


def _python_block() -> str:
    text = (ROOT / "README.md").read_text()
    return re.search(r"## Python\n.*?```python\n(.*?)```", text, re.S).group(1)


def test_python_example_runs(tmp_path, monkeypatch):
    board = DATA / "excellon" / "boards" / "ulx3s-NPTH.drl"
    code = _python_block()
    assert '"board.drl"' in code and "time_limit=120" in code
    code = code.replace('"board.drl"', repr(str(board))).replace("time_limit=120", "time_limit=10")
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md", "exec"), {})
    names = {p.name for p in tmp_path.iterdir()}
    assert {"plan.json", "plan.png", "plan.html", "steps.csv", "heads", "plan.ngc", "plan-linuxcnc"} <= names
    assert sorted(p.name for p in (tmp_path / "heads").iterdir()) == [f"head{r}.drl" for r in range(4)]
    from coverplan.io.read.panel import panelise

    panel = panelise(read_points(board), 3, 2, gap=(5.0, 5.0))
    assert_valid_plan(panel.xy, read_plan_json(tmp_path / "plan.json"))
