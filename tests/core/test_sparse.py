"""Matrices by their nonzero entries (dynsim/sparse.py): the dense view is the matrix, the
entries are exactly its nonzeros, and the pipeline built on them gives the equations the
dense form gives."""

from __future__ import annotations

import pytest
import symengine as se
import sympy as sp

from dynsim import examples
from dynsim.core.sparse import SparseRows
from tests.helpers import same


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


@pytest.mark.slow
def test_the_chains_mass_matrix_and_e_are_held_by_their_3n_entries():
    ex = examples.mass_chain(30)
    eom = ex.net.equations()
    assert len(list(eom.backend_mass.entries())) == 30  # m on the diagonal, nothing else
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


def _random_mesh(seed: int, n: int = 25):
    """Masses on random springs and dampers (local, with loops), and the edges used."""
    import numpy as np

    import dynsim as ds

    rng = np.random.default_rng(seed)
    net, springs, dampers, masses = ds.Network(f"mesh{seed}"), [], [], []
    for i in range(1, n + 1):
        m, k, c = ds.parameters(f"m{i} k{i} c{i}")
        j = 0 if i == 1 else int(rng.integers(max(0, i - 3), i))  # 0: the ground
        other = "ground" if j == 0 else f"x{j}"
        net.add(ds.Mass(m, f"x{i}", name=f"M{i}"), ds.Spring(k, f"x{i}", other, name=f"K{i}"),
                ds.Damper(c, f"x{i}", other, name=f"C{i}"))
        masses.append(m)
        springs.append((k, i, j))
        dampers.append((c, i, j))
    for q in range(5):
        a = int(rng.integers(1, n - 4))
        b = a + int(rng.integers(2, 5))
        k = ds.parameters(f"kl{q}")
        net.add(ds.Spring(k, f"x{a}", f"x{b}", name=f"L{q}"))
        springs.append((k, a, b))
    F = ds.inputs("F")
    net.add(ds.Force(F, f"x{n}", name="push"))
    return net, masses, springs, dampers, F


def test_random_networks_give_the_hand_assembled_equations_exactly():
    """On random meshes the sparse pipeline gives M = diag(m) and
    F_i = sum over the springs at i of -k (x_i - x_j), the dampers' -c (v_i - v_j), and the
    push: assembled here edge by edge, compared exactly (the difference expands to 0),
    and the implicit form's rows E x' = phi hold the same equations."""
    import dynsim as ds

    for seed in (11, 12):
        net, masses, springs, dampers, F = _random_mesh(seed)
        eom = net.equations()
        n = len(masses)
        q = {int(str(c.func)[1:]): c for c in eom.coordinates}
        x = {0: sp.S.Zero, **q}
        v = {0: sp.S.Zero, **{i: c.diff(ds.t) for i, c in q.items()}}
        hand = {i: sp.S.Zero for i in range(1, n + 1)}
        for k, a, b in springs:
            for i, j in ((a, b), (b, a)):
                if i:
                    hand[i] -= k * (x[i] - x[j])
        for c, a, b in dampers:
            for i, j in ((a, b), (b, a)):
                if i:
                    hand[i] -= c * (v[i] - v[j])
        hand[n] += F
        order = [int(str(c.func)[1:]) for c in eom.coordinates]
        assert eom.mass_matrix == sp.diag(*[masses[i - 1] for i in order])
        for row, i in enumerate(order):
            assert sp.expand(eom.forcing[row] - hand[i]) == 0, (seed, i)
        ss = net.state_space()
        E, phi = ss.implicit
        for row, i in enumerate(order):
            r = n + row  # the velocity rows follow the positions
            assert E[r, r] == masses[i - 1]
            assert sp.expand(phi[r] - hand[i]) == 0, (seed, i)
