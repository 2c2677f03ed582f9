"""A 1000-state model through the symbolic pipeline (issue 10): the chain of 500 masses,
springs and dampers, linearized, has exactly the eigenvalues of the discrete chain."""

from __future__ import annotations

import numpy as np

from dynsim import examples

from ..helpers import chain_eigenvalues


def test_a_1000_state_chain_has_the_closed_form_eigenvalues():
    ex = examples.mass_chain(500)
    ss = ex.net.state_space()
    assert len(ss.states) == 1000
    lin = ss.linearize(x0={x: 0.0 for x in ss.state_names}, u0={ex.F: 0.0}, params=ex.values)
    got = np.linalg.eigvals(np.array(lin.A, dtype=float))
    expected = chain_eigenvalues(500)
    np.testing.assert_allclose(np.sort(got.real), np.sort(expected.real), atol=1e-9)
    np.testing.assert_allclose(np.sort(np.abs(got.imag)), np.sort(np.abs(expected.imag)),
                               atol=1e-8)
