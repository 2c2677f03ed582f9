"""A 1000-state model through the symbolic pipeline (issue 10): the chain of 500 masses,
springs and dampers, linearized, has exactly the eigenvalues of the discrete chain."""

from __future__ import annotations

import numpy as np
import pytest

from dynsim import examples

from ..helpers import chain_eigenvalues


@pytest.mark.slow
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


@pytest.mark.slow
def test_an_rc_ladder_in_capacitor_voltages_has_the_closed_form_eigenvalues():
    """n sections R-C from a voltage source, in the physical states C_k.v (the change of
    states from the node fluxes): C v_k' = (v_{k-1} - 2 v_k + v_{k+1}) / R, the last
    (v_{n-1} - v_n) / R, so A = -T / (R C) with the fixed-free T of the chain."""
    n = 120
    ex = examples.rc_ladder(n)
    R, C = ex.R, ex.C
    ss = ex.net.state_space()
    assert ss.state_names == [f"C{i}.v" for i in range(1, n + 1)]
    lin = ss.linearize(x0={x: 0.0 for x in ss.state_names}, u0={"u": 0.0},
                       params={R: 2.0, C: 0.5})
    got = np.sort(np.linalg.eigvals(np.array(lin.A, dtype=float)).real)
    lam = 2 - 2 * np.cos((2 * np.arange(1, n + 1) - 1) * np.pi / (2 * n + 1))
    np.testing.assert_allclose(got, np.sort(-lam / (2.0 * 0.5)), atol=1e-10)
    assert float(lin.B[0, 0]) == 1.0 and np.count_nonzero(np.array(lin.B, dtype=float)) == 1
