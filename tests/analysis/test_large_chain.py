"""A 1000-state model through the symbolic pipeline (issue 10): the chain of 500 masses,
springs and dampers, linearized, has exactly the eigenvalues of the discrete chain."""

from __future__ import annotations

import numpy as np

import dynsim as ds


def test_a_1000_state_chain_has_the_closed_form_eigenvalues():
    n, mv, kv, cv = 500, 1.0, 100.0, 0.5
    m, k, c = ds.parameters("m k c")
    net = ds.Network("chain")
    prev = "ground"
    for i in range(1, n + 1):
        net.add(ds.Mass(m, f"x{i}", name=f"M{i}"), ds.Spring(k, f"x{i}", prev, name=f"K{i}"),
                ds.Damper(c, f"x{i}", prev, name=f"C{i}"))
        prev = f"x{i}"
    ss = net.state_space()
    assert len(ss.states) == 2 * n
    lin = ss.linearize(x0={x: 0.0 for x in ss.state_names}, params={m: mv, k: kv, c: cv})
    A = np.array(lin.A, dtype=float)
    # fixed-free chain: K = k T, C = c T, T's eigenvalues 2 - 2 cos((2j - 1) pi / (2n + 1));
    # each mode m s^2 + c lam s + k lam = 0
    lam = 2 - 2 * np.cos((2 * np.arange(1, n + 1) - 1) * np.pi / (2 * n + 1))
    expected = np.concatenate([np.roots([mv, cv * x, kv * x]) for x in lam])
    got = np.linalg.eigvals(A)
    np.testing.assert_allclose(np.sort(got.real), np.sort(expected.real), atol=1e-9)
    np.testing.assert_allclose(np.sort(np.abs(got.imag)), np.sort(np.abs(expected.imag)),
                               atol=1e-8)
