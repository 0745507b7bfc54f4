"""The shape of the code: one package, no import circles, layers that import downwards.

Reads the sources with :mod:`ast` (no imports run), so a lazy import inside a function
counts as much as one at the top of a module.
"""

from __future__ import annotations

import ast
import tomllib
from pathlib import Path

import pytest

from ridgeflow.sim.staleness import FOLDERS, module_files, module_imports

ROOT = Path(__file__).resolve().parents[1]


MODULES = module_files(ROOT)
GRAPH = {m: module_imports(m, p, MODULES) for m, p in MODULES.items()}


def _without_packages(graph):
    """The graph between modules only: a package's ``__init__`` is not a dependency."""
    packages = {m for m, p in MODULES.items() if p.name == "__init__.py"}
    return {m: {d for d in deps if d not in packages} for m, deps in graph.items()}


def _cycles(graph) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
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


def test_the_graph_is_read():
    assert len(MODULES) > 80
    assert "ridgeflow.golden.flow.config" in GRAPH["ridgeflow.hdl.flow.stage_tops"]


def test_no_import_circles():
    cycles = _cycles(_without_packages(GRAPH))
    assert not cycles, "\n".join(" <-> ".join(c) for c in cycles)


def test_the_cycle_finder_finds_a_circle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == [["a", "b", "c"]]


@pytest.mark.parametrize("layer, forbidden", [
    ("ridgeflow.golden", ("ridgeflow.hdl", "ridgeflow.sim")),
    # the hardware takes its camera as a parameter: the scene generator is not its business
    ("ridgeflow.hdl", ("ridgeflow.sim", "ridgeflow.golden.obstacle.scene",
                       "ridgeflow.golden.obstacle.families")),
    ("ridgeflow.sim.harness", ("ridgeflow.sim.cli",)),
    ("ridgeflow.sim.toolchain", ("ridgeflow.sim.cli", "ridgeflow.sim.harness")),
])
def test_layers_import_downwards(layer, forbidden):
    bad = sorted(f"{m} -> {d}" for m, deps in GRAPH.items()
                 if m == layer or m.startswith(layer + ".")
                 for d in deps if d.startswith(forbidden))
    assert not bad, "\n".join(bad)


def test_only_the_command_line_imports_the_command_line():
    bad = sorted(f"{m} -> {d}" for m, deps in GRAPH.items()
                 if not m.startswith("ridgeflow.sim.cli")
                 for d in deps if d.startswith("ridgeflow.sim.cli"))
    assert not bad, "\n".join(bad)


def test_every_package_is_installed():
    """pyproject.toml lists every folder with an ``__init__.py`` under ridgeflow."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    packages = {m for m, p in MODULES.items() if p.name == "__init__.py"}
    assert set(config["packages"]) == packages
    assert config["package-dir"] == {f"ridgeflow.{f}": f for f in FOLDERS}
