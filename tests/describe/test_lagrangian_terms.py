"""The derivatives of an energy by its terms (describe/lagrangian._TermIndex): d(T - V)/ds
from the terms that hold s only equals SymEngine's derivative of the whole sum exactly
(their difference expands to 0), including the term -(V) that SymEngine keeps
undistributed; and a chain's derivation touches each term a bounded number of times, not
once per coordinate."""

from __future__ import annotations

import symengine as se
from hypothesis import given, settings
from hypothesis import strategies as st

from dynsim.core.algebra import SymbolTable
from dynsim.describe.lagrangian import _TermIndex

X = se.symbols("x0:6")
V = se.symbols("v0:6")
K = se.symbols("k0:3")


@settings(max_examples=60, deadline=None)
@given(springs=st.lists(st.tuples(st.integers(0, 5), st.integers(0, 5), st.integers(0, 2)),
                        min_size=1, max_size=8),
       masses=st.lists(st.tuples(st.integers(0, 5), st.integers(1, 5)), min_size=1,
                       max_size=6),
       scale=st.sampled_from([1, -1, se.Rational(1, 2), -3]))
def test_the_indexed_derivative_is_symengines_derivative_of_the_whole(springs, masses, scale):
    table = SymbolTable([], backend="symengine")
    T = sum((m * V[i] ** 2 / 2 for i, m in masses), se.Integer(0))
    Vp = sum((K[k] * (X[a] - X[b]) ** 2 / 2 for a, b, k in springs), se.Integer(0))
    L = T - scale * Vp  # (-V: a number times a sum, kept so by SymEngine)
    index = _TermIndex(table, L)
    for s in (*X, *V, *K):
        assert se.expand(index.diff(s) - L.diff(s)) == 0


def test_each_derivative_of_a_chains_energy_reads_only_its_neighbours():
    """The potential of a chain of 200 springs, held as -(V): a derivative by one position
    reads the two springs at it, not all 200."""
    n = 200
    x = se.symbols(f"y0:{n + 1}")
    k = se.Symbol("k")
    Vp = sum((k * (x[i + 1] - x[i]) ** 2 / 2 for i in range(n)), se.Integer(0))
    index = _TermIndex(SymbolTable([], backend="symengine"), -Vp)
    held = {s: sum(len(g) for g in index.scaled.get(s, {}).values()) for s in x}
    assert max(held.values()) == 2 and held[x[0]] == 1
    assert se.expand(index.diff(x[7]) - (-Vp).diff(x[7])) == 0
