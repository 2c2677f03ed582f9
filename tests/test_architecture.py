"""The package's layering holds: the data flows one way, describe -> derive -> state space ->
analyse or compile -> simulate -> present, and stages talk through published contracts.

A function-level import of a dynsim module is how an import cycle hides; a read of another
object's private field is how a stage bypasses the contract. Both are checked statically.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

import dynsim

SRC = Path(dynsim.__file__).parent


def _modules():
    for path in sorted(SRC.rglob("*.py")):
        yield path, ast.parse(path.read_text(), filename=str(path))


@pytest.mark.slow
def test_no_deferred_imports_of_dynsim_modules():
    """Every import of a dynsim module sits at module level (no hidden import cycles)."""
    deferred = []
    for path, tree in _modules():
        for fn in ast.walk(tree):
            if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            for node in ast.walk(fn):
                if isinstance(node, ast.ImportFrom) and (
                    node.level > 0 or (node.module or "").startswith("dynsim")
                ):
                    deferred.append(f"{path.relative_to(SRC)}:{node.lineno}")
                elif isinstance(node, ast.Import) and any(
                    a.name.startswith("dynsim") for a in node.names
                ):
                    deferred.append(f"{path.relative_to(SRC)}:{node.lineno}")
    assert not deferred, f"function-level imports of dynsim modules: {deferred}"


@pytest.mark.slow
def test_core_does_not_import_presentation():
    """Only report/ (plots) is presentation; nothing below it imports it at module level,
    except the result object's .plot() convenience in simulate.py."""
    offenders = []
    for path, tree in _modules():
        rel = path.relative_to(SRC).as_posix()
        # the command line is a front end above everything (it writes the report)
        if rel.startswith("report/") or rel in ("simulate.py", "cli.py", "__main__.py"):
            continue
        for node in tree.body:
            if isinstance(node, ast.ImportFrom) and "report" in (node.module or ""):
                offenders.append(rel)
    assert not offenders, f"core modules importing report/: {offenders}"


def test_stages_read_models_through_the_contract():
    """Analysis, code generation, simulation and plots never read a StateSpace's or an
    EquationsOfMotion's private fields (model._x, eom._M, ...)."""
    pattern = re.compile(r"\b(model|ss|eom|self\.model)\._[a-zA-Z]")
    offenders = []
    for sub in ("analysis", "numeric", "report"):
        for path in sorted((SRC / sub).rglob("*.py")):
            for k, line in enumerate(path.read_text().splitlines(), 1):
                if pattern.search(line):
                    offenders.append(f"{path.relative_to(SRC)}:{k}: {line.strip()}")
    for name in ("simulate.py",):
        for k, line in enumerate((SRC / name).read_text().splitlines(), 1):
            if pattern.search(line):
                offenders.append(f"{name}:{k}: {line.strip()}")
    assert not offenders, "private fields read across stages:\n" + "\n".join(offenders)
