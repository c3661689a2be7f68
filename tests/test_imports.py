"""The package's layers (docs/architecture.md): data flows one way.

The import graph of every paperpbd module is read from the source with ``ast``
(module-level and function-level imports alike, without running anything): it has no
cycles, and every module imports only from its own layer or the layers below.
"""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parent.parent / "src"

#: the layers, lowest first: a module belongs to the layer of the longest prefix naming
#: it (the prefix itself or a module below it); the same table is in docs/architecture.md
LAYERS = [
    ("core", ("paperpbd.core", "paperpbd.errors")),
    ("pattern", ("paperpbd.pattern",)),
    ("model", ("paperpbd.sheet", "paperpbd.constraints", "paperpbd.model", "paperpbd.metrics",
               "paperpbd.material")),
    ("state", ("paperpbd.state",)),
    ("solvers", ("paperpbd.solvers",)),
    ("simulator", ("paperpbd.simulator",)),
    ("shaping", ("paperpbd.shaping",)),
    ("scene", ("paperpbd.scene", "paperpbd.scene_shaping", "paperpbd.scene_view",
               "paperpbd.scene_assembly",
               "paperpbd.progress")),
    ("render", ("paperpbd.render",)),
    ("cli", ("paperpbd.cli", "paperpbd.__main__", "paperpbd")),
]


def modules() -> dict[str, Path]:
    """Every module of the package: dotted name -> file."""
    out = {}
    for path in sorted((SRC / "paperpbd").rglob("*.py")):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _nearest_module(name: str, known) -> str | None:
    while name and name not in known:
        name = name.rpartition(".")[0]
    return name or None


def imports_of(name: str, path: Path, known) -> set[str]:
    """The paperpbd modules that ``name`` imports anywhere in its source: ``from a.b
    import c`` counts as importing the module a.b.c where one exists, else a.b."""
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base
                       for a in node.names]
        else:
            continue
        for t in targets:
            if t == "paperpbd" or t.startswith("paperpbd."):
                m = _nearest_module(t, known)
                if m is not None and m != name:
                    found.add(m)
    return found


def layer_of(module: str) -> int:
    best, best_len = None, -1
    for i, (_, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and len(p) > best_len:
                best, best_len = i, len(p)
    assert best is not None, f"{module} is in no layer: add it to LAYERS (and the docs)"
    return best


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    known = modules()
    return {m: imports_of(m, p, known) for m, p in known.items()}


def test_the_graph_is_read_from_the_source(graph):
    """The reader sees module-level, function-level and ``from pkg import module``
    imports (checked on edges that exist today)."""
    assert "paperpbd.core.geometry" in graph["paperpbd.simulator"]  # module level
    assert "paperpbd.core.kernels" in graph["paperpbd.core.topology"]  # inside a function
    assert "paperpbd.solvers.kernels" in graph["paperpbd.solvers.pd"]  # from pkg import mod
    assert "paperpbd.shaping" in graph["paperpbd.scene_shaping"]  # from pkg import name
    assert len(graph) > 40


def test_every_module_has_a_layer(graph):
    for m in graph:
        layer_of(m)


def test_no_import_cycles(graph):
    state: dict[str, int] = {}  # 1 on the current path, 2 done
    stack: list[str] = []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                cycle = stack[stack.index(n):] + [n]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if n not in state:
                visit(n)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_modules_import_only_from_their_layer_or_below(graph):
    bad = [f"{m} ({LAYERS[layer_of(m)][0]}) imports {n} ({LAYERS[layer_of(n)][0]})"
           for m in sorted(graph) for n in sorted(graph[m]) if layer_of(n) > layer_of(m)]
    assert not bad, "upward imports:\n" + "\n".join(bad)


def test_import_paperpbd_loads_no_renderer_and_sets_no_environment():
    """``import paperpbd`` alone, and a scene loaded and stepped through the package's
    names, import neither pyvista nor vtk; the import itself leaves the environment
    alone: the numba thread setting (core/jit.py) comes with the kernels."""
    code = """
import json, os, sys
env = dict(os.environ)
import paperpbd as pp
out = {"env_same": dict(os.environ) == env,
       "loaded": sorted(m for m in sys.modules if m.startswith("paperpbd"))}
out["omp_after_import"] = os.environ.get("OMP_WAIT_POLICY")
from paperpbd.scene import parse_scene
scene = parse_scene({"pattern": {"generator": "rectangle", "nx": 6, "ny": 3},
                              "steps": [{"grab": [0, 5]}, {"drag": {"vertex": 5,
                                         "to": [0.9, 0.0, 0.1], "frames": 1}}]})
pp.run_scene(scene)
out["omp_after_run"] = os.environ.get("OMP_WAIT_POLICY")
out["renderer"] = sorted(m for m in sys.modules if m.split(".")[0] in ("pyvista", "vtk",
                                                                       "vtkmodules"))
print(json.dumps(out))
"""
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    env["PYTHONPATH"] = str(SRC)
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=120)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out["env_same"]
    assert out["loaded"] == ["paperpbd"]
    assert out["omp_after_import"] is None and out["omp_after_run"] == "PASSIVE"
    assert out["renderer"] == []
