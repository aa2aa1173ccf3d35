"""The import graph of ``src/coverplan``, read from the source: no circle, no arrow up a floor, few positional bags.

Every import counts, the ones inside functions too (they are arrows all the
same).  The floors, lowest first, are the table below; a module may import
its own floor or lower ones, never a higher one.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"

#: floor of each part (the longest matching prefix wins); lowest first
FLOORS = {
    # ground: errors, the door's checks of loose values, registries, resources, the clock, lazy faces, how kernels compile
    "coverplan.exceptions": 0,
    "coverplan.choices": 0,
    "coverplan.resources": 0,
    "coverplan.clock": 0,
    "coverplan.lazy": 0,
    "coverplan.checks": 0,
    "coverplan.jit.compile": 0,
    # the machine's geometry, the TSP engine, raw input, committing files, the shop's drills
    "coverplan.machine": 1,
    "coverplan.neighbours": 1,
    "coverplan.tsp": 1,
    "coverplan.jit": 1,  # the face and the cache folder (whether the machine's kernels are cached)
    "coverplan.io": 1,  # the face: names only
    "coverplan.io.read.pointset": 1,
    "coverplan.io.read.text": 1,
    "coverplan.io.write.files": 1,
    "coverplan.io.write.points": 1,
    "coverplan.drill": 1,  # bits, tool maps, bit life (numpy only): used by order/ and kinematics/ alike
    # costs, kinematics, split; the readers
    "coverplan.metrics": 2,
    "coverplan.kinematics": 2,
    "coverplan.split": 2,
    "coverplan.io.read": 2,
    # order, the plan record, the oracle
    "coverplan.order": 3,
    "coverplan.plan": 3,
    "coverplan.optimum": 3,
    # writers of one kind: pictures, head programs, the G-code program, the report
    "coverplan.pictures": 4,
    "coverplan.io.write": 4,
    # all outputs together; the planner; the warm-up process (it plans)
    "coverplan.io.write.outputs": 5,
    "coverplan.planner": 5,
    "coverplan.jit.warmup": 5,
    "coverplan.jit.__main__": 5,
    "coverplan.verify": 6,
    "coverplan.calibration": 6,
    "coverplan.sweep": 6,
    # the face
    "coverplan.cli": 7,
    "coverplan.__main__": 7,
    "coverplan": 7,
}

#: the readers: they import no machine model and no kinematics
READERS = (
    "coverplan.io.read.pointset",
    "coverplan.io.read.text",
    "coverplan.io.read.points",
    "coverplan.io.read.tsplib",
)
READERS += (
    "coverplan.io.read.excellon",
    "coverplan.io.read.excellon.prepare",
    "coverplan.io.read.excellon.settings",
    "coverplan.io.read.excellon.tools",
    "coverplan.io.read.excellon.routs",
    "coverplan.io.read.excellon.parse",
    "coverplan.io.read.excellon.plausible",
    "coverplan.io.read.excellon.reader",
    "coverplan.io.read.panel",
    "coverplan.io.write.files",
    "coverplan.io.read.csvfile",
)


def _modules() -> dict[str, Path]:
    mods = {}
    for f in sorted((SRC / "coverplan").rglob("*.py")):
        parts = f.relative_to(SRC).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        mods[name] = f
    return mods


MODULES = _modules()


def _is_package(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


def _imports(name: str) -> set[str]:
    """The coverplan modules ``name`` imports (a ``from X import y`` of a submodule y counts as X.y)."""
    tree = ast.parse(MODULES[name].read_text(encoding="utf-8"))
    here = name if _is_package(name) else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == "coverplan")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split(".")
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.split(".")[0] != "coverplan":
                continue
            subs = [f"{mod}.{a.name}" for a in node.names if f"{mod}.{a.name}" in MODULES]
            if subs:
                out.update(subs)
            if len(subs) < len(node.names):
                out.add(mod)
    return {m for m in out if m in MODULES and m != name}


GRAPH = {m: _imports(m) for m in MODULES}


def floor(name: str) -> int:
    best = max((p for p in FLOORS if name == p or name.startswith(p + ".")), key=len)
    return FLOORS[best]


def test_every_module_has_a_floor():
    for m in MODULES:
        assert any(m == p or m.startswith(p + ".") for p in FLOORS), m


def test_no_arrow_up_a_floor():
    up = [
        f"{a} (floor {floor(a)}) imports {b} (floor {floor(b)})" for a in GRAPH for b in GRAPH[a] if floor(b) > floor(a)
    ]
    assert not up, "\n".join(up)


def test_no_import_circle():
    seen, stack, cycles = set(), [], []

    def visit(m):
        if m in stack:
            cycles.append(" -> ".join(stack[stack.index(m) :] + [m]))
            return
        if m in seen:
            return
        seen.add(m)
        stack.append(m)
        for n in sorted(GRAPH[m]):
            visit(n)
        stack.pop()

    for m in sorted(GRAPH):
        visit(m)
    assert not cycles, "\n".join(cycles)


@pytest.mark.parametrize("reader", READERS)
def test_readers_import_no_machine_model(reader):
    bad = {m for m in GRAPH[reader] if m.startswith(("coverplan.machine", "coverplan.kinematics"))}
    assert not bad, bad


@pytest.mark.parametrize("face", ["coverplan.cli.app", "coverplan.sweep"])
def test_the_cli_and_the_sweep_import_no_kinematics(face):
    bad = {
        (a, b)
        for a in GRAPH
        if a == face or a.startswith(face + ".")
        for b in GRAPH[a]
        if b.startswith("coverplan.kinematics")
    }
    assert not bad, bad


def _decorated_by(fn, names) -> bool:
    for d in fn.decorator_list:
        d = d.func if isinstance(d, ast.Call) else d
        if (isinstance(d, ast.Attribute) and d.attr in names) or (isinstance(d, ast.Name) and d.id in names):
            return True
    return False


def test_no_bag_of_positional_parameters():
    """No function but a numba kernel or a click command takes more than 8 positional parameters."""
    bags = []
    for name, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            if _decorated_by(node, {"njit", "jit", "command", "group"}):
                continue
            args = node.args.posonlyargs + node.args.args
            n = len(args) - int(bool(args) and args[0].arg in ("self", "cls"))
            if n > 8:
                bags.append(f"{name}.{node.name}: {n}")
    assert not bags, "\n".join(bags)


def _registry_refs():
    """Every ``"module:name"`` string of the registries in :mod:`coverplan.choices` (their modules load on first use)."""
    from coverplan import choices

    for key, fmt in choices.INPUT_FORMATS.items():
        yield f"INPUT_FORMATS[{key}].reader", fmt.reader
    for key, out in choices.OUTPUTS.items():
        yield f"OUTPUTS[{key}].render", out.render
        if out.files is not None:
            yield f"OUTPUTS[{key}].files", out.files


@pytest.mark.parametrize("where, ref", list(_registry_refs()))
def test_every_registry_string_names_a_function_of_a_module_of_the_house(where, ref):
    import importlib

    module, _, name = ref.partition(":")
    full = importlib.util.resolve_name(module, "coverplan")
    assert full in MODULES, f"{where}: {ref} names no module of src/coverplan"
    assert callable(getattr(importlib.import_module(full), name, None)), f"{where}: {full} has no function {name}"
