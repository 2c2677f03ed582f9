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


#: the layers, lowest first: a module imports only from its own layer or lower ones (the
#: data flows one way: describe -> form -> run -> analyse or compile -> present). The
#: modules at the top of the package (the public API, __main__, demo, examples) may import
#: any layer; version.py imports nothing and any layer may read it.
LAYERS = [("core",), ("contract",), ("numeric",), ("analysis", "report"), ("run",),
          ("form",), ("describe", "studies"), ("control",), ("files",)]
TOP = {"__init__", "__main__", "version", "demo", "examples"}


def _layer_of(module: str) -> int | None:
    """The floor of dynsim.<folder>...; None for a top-level module."""
    parts = module.split(".")
    for floor, names in enumerate(LAYERS):
        if len(parts) > 1 and parts[1] in names:
            return floor
    return None


def _imports(path: Path, tree) -> list[tuple[int, str]]:
    """(line, imported dynsim module or name) for every import in the file, deferred too."""
    rel = path.relative_to(SRC.parent).with_suffix("")
    here = list(rel.parts)
    package = here[:-1] if here[-1] != "__init__" else here[:-1]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("dynsim"):
                continue
            names = [f"{target}.{a.name}" for a in node.names] if not node.module else [target]
            out += [(node.lineno, n) for n in names]
        elif isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.startswith("dynsim")]
    return out


def test_a_module_imports_only_from_its_own_or_lower_layers():
    """Every folder of src/dynsim is a layer of LAYERS; no import goes up."""
    folders = {p.name for p in SRC.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert folders == {n for names in LAYERS for n in names}, "a folder with no layer"
    tops = {p.stem for p in SRC.glob("*.py")}
    assert tops <= TOP, f"modules at the top of the package beyond the API: {tops - TOP}"
    upward = []
    for path, tree in _modules():
        rel = path.relative_to(SRC).as_posix()
        mine = _layer_of(".".join(["dynsim", *path.relative_to(SRC).parts]))
        if mine is None:
            continue
        for line, target in _imports(path, tree):
            if target in ("dynsim.version", "dynsim.version.__version__"):
                continue
            theirs = _layer_of(target)
            if theirs is None or theirs > mine:
                upward.append(f"{rel}:{line} imports {target}")
    assert not upward, "imports that go up a layer:\n" + "\n".join(upward)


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
        if rel.startswith("report/") or rel in ("run/simulate.py", "files/cli.py",
                                                 "__main__.py"):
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
    for name in ("run/simulate.py",):
        for k, line in enumerate((SRC / name).read_text().splitlines(), 1):
            if pattern.search(line):
                offenders.append(f"{name}:{k}: {line.strip()}")
    assert not offenders, "private fields read across stages:\n" + "\n".join(offenders)
