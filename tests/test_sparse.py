"""Matrices by their nonzero entries (dynsim/sparse.py): the dense view is the matrix, the
entries are exactly its nonzeros, and the pipeline built on them gives the equations the
dense form gives."""

from __future__ import annotations

import symengine as se
import sympy as sp

from dynsim import examples
from dynsim.sparse import SparseRows

from .helpers import same


def test_sparse_rows_read_as_the_dense_matrix_and_hold_only_its_nonzeros():
    x, y = se.symbols("x y")
    zero = se.Integer(0)
    dense = [[x, zero, se.Integer(2)], [zero, zero, zero], [zero, y * x, zero]]
    S = SparseRows.from_dense(dense, zero)
    assert S.dense() == dense
    assert [list(r) for r in S] == dense and S[2][1] == y * x and S[1][0] == 0
    assert list(S.entries()) == [(0, 0, x), (0, 2, 2), (2, 1, y * x)]
    assert S[0].columns() == [0, 2] and S[0][-1] == 2 and S[2][0:2] == [zero, y * x]
    # an entry a map makes zero is dropped; a submatrix keeps the order asked for
    M = S.map(lambda e: e.subs({x: 0}))
    assert list(M.entries()) == [(0, 2, 2)]
    assert S.select([2, 0], [1, 0]).dense() == [[y * x, zero], [zero, x]]
    assert SparseRows.identity(2, se.Integer(1), zero).dense() == [[1, 0], [0, 1]]


def test_the_chains_mass_matrix_and_e_are_held_by_their_3n_entries():
    ex = examples.mass_chain(30)
    eom = ex.net.equations()
    assert len(list(eom._M.entries())) == 30  # m on the diagonal, nothing else
    assert eom.mass_matrix == ex.m * sp.eye(30)
    ss = ex.net.state_space()
    E, phi = ss.implicit
    assert E == sp.diag(*([1] * 30 + [ex.m] * 30))
    # the implicit form against the hand derivation: m x_i'' = k (x_{i-1} - 2 x_i + x_{i+1})
    # + c (the same in velocities), the last one free at its end and pushed by F
    xs, vs = ss.states[:30], ss.states[30:]
    for i in range(30):
        left = xs[i - 1] if i else 0
        lv = vs[i - 1] if i else 0
        if i < 29:
            hand = (ex.k * (left - 2 * xs[i] + xs[i + 1])
                    + ex.c * (lv - 2 * vs[i] + vs[i + 1]))
        else:
            hand = ex.k * (left - xs[i]) + ex.c * (lv - vs[i]) + ex.F
        assert same(phi[30 + i], hand), i
