"""form/change_of_states.py: the new states of in_states are the names and expressions the
user gave, paired by name even where a candidate fixed whatever the states is skipped."""

from __future__ import annotations

import sympy as sp

import dynsim as ds


def test_a_skipped_fixed_candidate_leaves_the_others_their_own_states():
    """in_states([c = k, x, y], drop_dependent=True): c is fixed (no state) and skipped; x and
    y are the model's own states again, the very symbols (a shifted pairing of names and
    expressions made x a new real symbol named x, unequal to the model's x)."""
    x, y = sp.symbols("x y")
    k = ds.parameters("k", positive=True)
    ss = ds.StateSpace([-x + y, -y], [x, y])
    moved = ss.in_states([("c", k), ("x", x), ("y", y)], drop_dependent=True)
    assert list(moved.states) == [x, y]
    assert all(a == b for a, b in zip(moved.states, [x, y], strict=True))
    assert sp.simplify(moved.f - sp.Matrix([-x + y, -y])) == sp.zeros(2, 1)
