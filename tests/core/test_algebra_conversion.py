"""Converting SymEngine results back to SymPy gives exactly the objects SymPy itself would
build (the fast path that skips SymPy's flatten must not change a single node)."""

from __future__ import annotations

import pytest
import symengine as se
import sympy as sp
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import dynsim as ds
from dynsim.core.algebra import SymbolTable

t = ds.t
x, y = ds.coordinates("x y")
a, b = ds.parameters("a b")
u = ds.inputs("u")
LEAVES = [x, y, x.diff(t), y.diff(t), a, b, u, sp.Integer(2), sp.Rational(-3, 7),
          sp.Float(0.25), sp.pi]


def _expressions():
    leaf = st.sampled_from(LEAVES)

    def extend(inner):
        return st.one_of(
            st.tuples(inner, inner).map(lambda p: p[0] + p[1]),
            st.tuples(inner, inner).map(lambda p: p[0] * p[1]),
            # integer powers only: SymEngine writes sqrt(1/x) as 1/sqrt(x), which differs
            # from SymPy's branch for x < 0 (both are NaN in a real model there)
            st.tuples(inner, st.sampled_from([2, -1, 3])).map(
                lambda p: p[0] ** p[1]),
            inner.map(sp.sin), inner.map(sp.cos),
            st.tuples(st.sampled_from([2, -1, sp.Rational(3, 2)]), inner).map(
                lambda p: p[0] * p[1]),
        )

    return st.recursive(leaf, extend, max_leaves=12)


@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(_expressions(), _expressions())
def test_round_trip_is_sympys_own_construction(e1, e2):
    table = SymbolTable([x, y])
    expr = sp.expand(e1 * e2) + e1 - e2
    # (2 - 2)**-1 and the like make zoo and nan, which are no expressions to convert
    assume(not expr.has(sp.nan, sp.zoo, sp.oo, -sp.oo))
    backend = table.to_backend(expr)
    fast = table.to_sympy(backend)
    # the reference: SymEngine's own conversion, then the user's atoms substituted
    plain = sp.sympify(se.sympify(backend))
    reference = plain.xreplace({sp.sympify(k): v for k, v in _atoms(table).items()})
    assert sp.srepr(fast) == sp.srepr(reference)
    assert sp.simplify(fast - expr) == 0


def _atoms(table):
    return {table.backend_of(atom): atom for atom in table.atoms}
