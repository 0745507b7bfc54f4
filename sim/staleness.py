"""Whether a measurement's record is older than the code it measures.

A record (``docs/results/<name>.json``) keeps the commit it was measured at
(``versions.ridgeflow``, a short hash, ``+changes`` when the tree had uncommitted
edits).  The code a measurement depends on is the module of its ``ridgeflow``
subcommand and every project module that module imports, directly or through others
(read with :mod:`ast`, so lazy imports count), plus the files it reads that are not
Python (:data:`DATA_PATHS`); ``./tasks test`` depends on the whole tree.  A record is
*stale* when one of those files differs between its commit and the checkout's working
tree.  Python files are compared by their syntax tree without docstrings, so a change
to a comment or a docstring leaves every record current; other files byte for byte.

Works only in a git checkout that holds the record's commit.
"""

from __future__ import annotations

import ast
import functools
import subprocess
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Staleness", "FOLDERS", "DATA_PATHS", "module_files", "module_imports",
           "dependencies", "record_staleness"]

#: The source folders of the one installed package: ``<folder>/`` is ``ridgeflow.<folder>``.
FOLDERS = ("golden", "hdl", "sim")

#: Files other than Python that every measurement may read (bundled sequences, the
#: register description the sensor is built from).
DATA_PATHS = ("golden/data", "hdl/sensor/registers.rdl")

#: What ``./tasks test`` depends on: everything it runs.
WHOLE_TREE = ("golden", "hdl", "sim", "tests", "tasks", "pyproject.toml")

#: Modules that only render or check the documentation: never part of a measurement.
_REPORTING = ("ridgeflow.sim.report", "ridgeflow.sim.staleness", "ridgeflow.sim.cli.cmd_report")


@dataclass(frozen=True)
class Staleness:
    """The verdict on one record.

    Attributes
    ----------
    stale : bool
        True when the record cannot be trusted to describe the checkout.
    reason : str
        Why (empty when current): the changed files, or why it cannot be told.
    """
    stale: bool
    reason: str = ""


def module_files(root) -> dict[str, Path]:
    """``{dotted module name: path}`` of every module of the package under ``root``."""
    root = Path(root)
    mods = {}
    for folder in FOLDERS:
        for path in sorted((root / folder).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            mods["ridgeflow." + ".".join(parts)] = path
    return mods


def module_imports(name, path, modules) -> set[str]:
    """The project modules (keys of ``modules``, from :func:`module_files`) that module
    ``name`` at ``path`` imports, anywhere in its body; importing ``a.b.c`` imports the
    packages ``a.b`` and ``a`` too."""
    is_pkg = path.name == "__init__.py"
    deps = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".")
                base = base[:len(base) - node.level + (1 if is_pkg else 0)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
        else:
            continue
        for t in targets:
            while t:                    # importing a.b.c imports a.b and a too
                if t in modules and t != name:
                    deps.add(t)
                t = t.rpartition(".")[0]
    return deps


@functools.lru_cache(maxsize=4)
def _graph(root):
    modules = module_files(root)
    return modules, {m: module_imports(m, p, modules) for m, p in modules.items()}


def dependencies(root, module) -> list[str]:
    """The files (relative to ``root``, sorted) that ``module`` and everything it
    imports from the project are made of, the reporting modules left out."""
    root = Path(root).resolve()
    modules, graph = _graph(root)
    if module not in modules:
        raise KeyError(f"no module {module} under {root}")
    seen, todo = set(), [module]
    while todo:
        m = todo.pop()
        if m in seen or m in _REPORTING:
            continue
        seen.add(m)
        todo.extend(graph[m])
    return sorted(str(modules[m].relative_to(root)) for m in seen)


def _git(root, *args):
    return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True,
                          timeout=120)


def _without_docstrings(source) -> str | None:
    """``ast.dump`` of ``source`` with every docstring removed (None: not Python)."""
    try:
        tree = ast.parse(source)
    except (SyntaxError, ValueError):
        return None
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if (body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                    and isinstance(body[0].value.value, str)):
                node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree)


@functools.lru_cache(maxsize=None)
def _at_commit(root, commit, path):
    """``(exists, code)`` of ``path`` at ``commit`` (a commit's files never change)."""
    old = _git(root, "show", f"{commit}:{path}")
    if old.returncode != 0:
        return False, None
    return True, _without_docstrings(old.stdout) if path.endswith(".py") else None


def _code_changed(root, commit, path) -> bool:
    """Whether ``path`` at ``commit`` and in the working tree differ as code."""
    now = Path(root) / path
    existed, old = _at_commit(str(root), commit, path)
    if not existed or not now.is_file():
        return True                     # added or removed since
    if not path.endswith(".py"):
        return True                     # git listed it as changed
    new = _without_docstrings(now.read_text())
    return old is None or new is None or old != new


def record_staleness(root, record, paths) -> Staleness:
    """Whether ``record`` (a loaded ``docs/results/*.json``) is older than the last
    change to ``paths`` (files or folders relative to ``root``) in the checkout."""
    commit = (record.get("versions") or {}).get("ridgeflow")
    if not commit:
        return Staleness(True, "the record names no commit")
    commit = commit.split("+", 1)[0]
    if _git(root, "cat-file", "-e", f"{commit}^{{commit}}").returncode != 0:
        return Staleness(True, f"its commit {commit} is not in this checkout")
    listed = _git(root, "diff", "--name-only", commit, "--", *paths)
    if listed.returncode != 0:
        return Staleness(True, f"git diff failed: {listed.stderr.strip()}")
    changed = [p for p in listed.stdout.split() if _code_changed(root, commit, p)]
    if not changed:
        return Staleness(False)
    shown = ", ".join(changed[:3]) + (f" and {len(changed) - 3} more" if len(changed) > 3 else "")
    return Staleness(True, f"measured at {commit}; changed since: {shown}")
