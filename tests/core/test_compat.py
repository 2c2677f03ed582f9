"""The dependencies' internals dynsim relies on are bounded, checked, and named when missing."""

from __future__ import annotations

import tomllib
from pathlib import Path

import symengine as se
import sympy as sp
from packaging.requirements import Requirement
from packaging.version import Version

from dynsim.core import compat
from tests import conftest

PYPROJECT = Path(__file__).resolve().parents[2] / "pyproject.toml"


def _declared(name: str) -> Requirement:
    deps = tomllib.loads(PYPROJECT.read_text())["project"]["dependencies"]
    (req,) = [Requirement(d) for d in deps if Requirement(d).name == name]
    return req


def test_the_symengine_range_in_pyproject_is_the_one_compat_is_tested_on():
    """pyproject.toml's bound and compat.SYMENGINE_TESTED are one range, low included."""
    req = _declared("symengine")
    (lo_a, lo_b), (hi_a, hi_b) = compat.SYMENGINE_TESTED
    assert Version(f"{lo_a}.{lo_b}") in req.specifier
    assert Version(f"{hi_a}.{hi_b}") not in req.specifier
    assert Version(f"{hi_a}.{hi_b - 1}.99") in req.specifier
    assert compat.symengine_outside_tested_range() is None  # the suite runs on a tested one


def test_an_undefined_function_is_told_from_an_opaque_sympy_function():
    """f(k) is an undefined function; besselj(0, k), kept opaque by SymEngine, is not."""
    k = sp.Symbol("k")
    assert compat.is_undefined_function(se.sympify(sp.Function("f")(k)))
    assert not compat.is_undefined_function(se.sympify(sp.besselj(0, k)))
    assert not compat.is_undefined_function(se.sympify(sp.sin(k)))


def test_the_fast_sympy_sum_builds_the_constructors_object():
    """The sort-and-_from_args path (when SymPy still offers it) equals sp.Add and sp.Mul."""
    from dynsim.core.algebra import _sympy_add, _sympy_mul

    x, y, z = sp.symbols("x y z")
    terms = [sp.cos(x) * y, z**3, sp.Rational(2, 5), sp.exp(x + y)]
    assert _sympy_add(terms) == sp.Add(*terms) and _sympy_add(terms).args == sp.Add(*terms).args
    factors = [sp.cos(x), z**3, sp.Rational(2, 5), x + y]
    assert _sympy_mul(factors) == sp.Mul(*factors)


def test_a_dependency_outside_its_range_is_named(monkeypatch):
    """make test stops, naming SymEngine, when a release outside the range is installed."""
    real = conftest.metadata.version
    monkeypatch.setattr(conftest.metadata, "version",
                        lambda name: "0.99.0" if name == "symengine" else real(name))
    problems = conftest.dependency_problems()
    assert any(p.startswith("symengine 0.99.0 is installed") for p in problems), problems
    monkeypatch.setattr(conftest.metadata, "version", real)
    assert conftest.dependency_problems() == []
