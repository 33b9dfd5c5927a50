"""The package's shape (issue 24): no import cycles between its modules, lazy (function-level)
imports included, and reading a scenario imports no integrator (the plant step is asked of
plantstep.py, the drive train's spec is drive.py's)."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "tdetsm_cli"
INTEGRATORS = {  # the modules that step a plant or a loop
    "tdetsm_cli.plant.plant",
    "tdetsm_cli.plant.eventplant",
    "tdetsm_cli.plant.drivetrain",
    "tdetsm_cli.loop.simulation",
    "tdetsm_cli.loop.engines",
    "tdetsm_cli.plant.compiled",
}


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def import_graph() -> dict[str, set[str]]:
    """Module -> the package's modules it imports anywhere in its code (top level, inside a
    function, under TYPE_CHECKING: every import statement)."""
    mods = _modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for name, path in mods.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                    where = ".".join(base + ([node.module] if node.module else []))
                else:
                    where = node.module or ""
                targets = [f"{where}.{a.name}" for a in node.names] + [where]
            for t in targets:
                if t in mods and t != name:
                    graph[name].add(t)
                    break  # from X import a, b: one arrow to X (or to the submodule a)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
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

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_graph_finds_a_cycle_where_there_is_one():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_module_imports_itself_back_lazy_imports_included():
    graph = import_graph()
    assert len(graph) > 40 and graph["tdetsm_cli.loop.engines"]  # the walk found the package
    assert cycles(graph) == []


def test_reading_a_scenario_imports_no_integrator(tmp_path):
    """Loading scenarios with a drive train and a planned trajectory, and making a variant,
    in a fresh interpreter: no module that steps a plant is imported."""
    code = (
        "import json, sys\n"
        "from tdetsm_cli import load_scenario\n"
        "load_scenario('scara-flex').variant({'control.gamma': 0.5})\n"
        "load_scenario('track', {'robot.urdf': 'ur5'})\n"
        "print(json.dumps(sorted(m for m in sys.modules if m.startswith('tdetsm_cli'))))\n"
    )
    out = subprocess.run(  # from a folder without the sources: the installed package
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=tmp_path
    )
    assert out.returncode == 0, out.stderr
    loaded = set(json.loads(out.stdout))
    assert "tdetsm_cli.scenario.scenarios" in loaded and "tdetsm_cli.plant.plantstep" in loaded
    assert loaded & INTEGRATORS == set()
