"""Fixed-step symplectic integration (csrc/solvers.c dynsim_fixed): Gauss-Legendre 4 and 6
and Stormer-Verlet converge at their orders; on a Kepler orbit the energy error stays bounded
(no drift) where DOP853 drifts; what they cannot do is refused by name."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from dynsim.errors import ModelError


@pytest.fixture(scope="module")
def oscillator():
    q, p = ds.coordinates("q p")
    return ds.Hamiltonian((p**2 + q**2) / 2, [q], [p]).state_space(), q, p


@pytest.mark.parametrize("method, order", [("gauss4", 4), ("gauss6", 6), ("verlet", 2)])
def test_each_method_converges_at_its_order(oscillator, method, order):
    """q = cos t, p = -sin t at t = 5: halving the step divides the error by 2^order."""
    ss, q, p = oscillator
    errs = []
    for h in (0.1, 0.05):
        r = ss.simulate(5.0, x0={q: 1.0, p: 0.0}, method=method, step=h)
        errs.append(abs(r["q"][-1] - np.cos(5.0)) + abs(r["p"][-1] + np.sin(5.0)))
        assert r.stats["steps"] == round(5.0 / h) and r.t[-1] == 5.0
    assert 2**order * 0.7 < errs[0] / errs[1] < 2**order * 1.4


ORBIT = ds.examples.kepler(0.6)
energy = ORBIT.energy


@pytest.fixture(scope="module")
def kepler():
    return ORBIT.model, ORBIT.x0


def test_the_kepler_energy_error_stays_bounded_where_dop853_drifts(kepler):
    """e = 0.6, 200 periods (E = -1/2): Gauss-Legendre 6 with 400 steps a period keeps
    |E + 1/2| below 1e-10 and no larger at the end than at the start; DOP853 at rtol 1e-10
    drifts (its error grows along the run)."""
    ss, x0 = kepler
    P = 2 * np.pi
    n = 200
    te = np.arange(0, n + 1) * P  # (at step ends: the state itself, no interpolation)
    g = ss.simulate(n * P, x0=x0, method="gauss6", step=P / 400, t_eval=te)
    err = np.abs(energy(g) + 0.5)
    assert err.max() < 1e-10
    assert err[-20:].max() < 3 * err[:20].max() + 1e-13  # bounded: no growth
    d = ss.simulate(n * P, x0=x0, method="DOP853", rtol=1e-10, atol=1e-12, t_eval=te)
    derr = np.abs(energy(d) + 0.5)
    assert derr[-20:].mean() > 5 * derr[:20].mean()  # drift


def test_what_a_symplectic_method_cannot_do_is_refused(kepler, oscillator):
    ss, x0 = kepler
    with pytest.raises(ModelError, match="takes a fixed step: give step="):
        ss.simulate(1.0, x0=x0, method="gauss6")
    with pytest.raises(ModelError, match="step= is the fixed step"):
        ss.simulate(1.0, x0=x0, method="RK45", step=0.1)
    with pytest.raises(ModelError, match="no event location"):
        ss.simulate(1.0, x0=x0, method="gauss4", step=0.1, events=[ds.Event(ss.states[0])])
    x, y = ds.coordinates("xm ym")
    px, py = ds.coordinates("p_xm p_ym")
    B = ds.parameters("B")
    magnetic = ds.Hamiltonian(((px + B * y / 2)**2 + (py - B * x / 2)**2) / 2, [x, y],
                              [px, py]).state_space()
    with pytest.raises(ModelError, match="needs a separable model"):
        magnetic.simulate(1.0, x0={x: 1, y: 0, px: 0, py: 1}, params={B: 1.0},
                          method="verlet", step=0.01)
    # a step far too large for the pericenter: the stage iteration cannot settle
    with pytest.raises(ds.SimulationError, match="did not converge") as info:
        ss.simulate(50.0, x0=x0, method="gauss6", step=3.0)
    assert info.value.result.t[-1] < 50.0


def test_a_sampled_controller_is_refused_by_the_fixed_step_methods():
    """The fixed-step loop does not apply sample updates: refused, not run wrongly."""
    x = sp.Symbol("x")
    u = sp.Symbol("u_held")
    model = ds.StateSpace.from_implicit(sp.eye(2), [-x + u, 0], [x, u],
                                        updates={u: -0.5 * x}, sample_time=0.1)
    with pytest.raises(ModelError, match="sampled controller"):
        model.simulate(1.0, x0={x: 1.0, u: 0.0}, method="gauss4", step=0.01)
