"""Fixed-step symplectic integration (csrc/solvers.c dynsim_fixed): Gauss-Legendre 4 and 6
and Stormer-Verlet converge at their orders; on a Kepler orbit the energy error stays bounded
(no drift) where DOP853 drifts; what they cannot do is refused by name."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import example, given, settings
from hypothesis import strategies as st

import dynsim as ds
from dynsim.core.errors import ModelError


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


# -- output between the steps (references review F3) -----------------------------------
ECCENTRIC = ds.examples.kepler(0.9)  # the same model as ORBIT: one compiled library


def test_kepler_energy_between_the_steps_is_as_good_as_at_the_steps(kepler):
    """kepler_teval_interp.py (e = 0.9, h = T/1500): the t_eval samples between steps were
    filled by a cubic through the step's two ends, 1760x gauss6's energy error (2.4e-5 vs
    1.4e-8). Through four step points (degree 7) the samples between steps keep the
    method's error: within 3x of the step points' (measured 1.4x over 10 orbits)."""
    ss, _ = kepler
    P = 2 * np.pi
    h = P / 1500
    for method in ("gauss4", "gauss6"):
        steps = ss.simulate(2 * P, x0=ECCENTRIC.x0, method=method, step=h)
        between = ss.simulate(2 * P, x0=ECCENTRIC.x0, method=method, step=h,
                              t_eval=np.linspace(0, 2 * P, 801))
        at_steps = np.abs(energy(steps) + 0.5).max()
        assert np.abs(energy(between) + 0.5).max() < 3 * at_steps


@settings(max_examples=10, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=1, max_size=40))
@example([0.0008, 0.9992])  # (in the first and last steps, near perihelion)
def test_the_energy_at_random_instants_is_within_a_small_factor_of_the_steps(kepler, u):
    """gauss6, e = 0.6, 400 steps a period: |E + 1/2| at any instants of one orbit
    (mostly between steps) stays within 2x of its maximum at the steps (1.6x measured over
    5000 instants; the cubic Hermite first used was 1760x, the degree 7 one-sided in the
    first step 4.8x at t = P/1250, found by this test: the ends now take degree 9)."""
    ss, x0 = kepler
    P = 2 * np.pi
    te = np.unique(np.asarray(u) * P)
    ref = np.abs(energy(ss.simulate(P, x0=x0, method="gauss6", step=P / 400)) + 0.5).max()
    run = ss.simulate(P, x0=x0, method="gauss6", step=P / 400, t_eval=te)
    assert np.abs(energy(run) + 0.5).max() <= 2 * ref + 1e-15


@pytest.fixture(scope="module")
def quadrature():
    """x' = t^5: Gauss6 integrates it exactly at the steps (its quadrature is exact to
    degree 5), so the output between steps shows the interpolation's own error."""
    x = sp.Symbol("x", real=True)
    return ds.StateSpace([ds.t**5], [x])


@settings(max_examples=15, deadline=None)
@given(st.lists(st.floats(0.0, 2.0), min_size=1, max_size=30), st.integers(1, 9))
def test_output_between_steps_is_exact_for_a_degree_7_solution(quadrature, u, n):
    """x = t^6/6: the interpolant through four points' states and rates (degree 7)
    reproduces it to rounding at any instant, with any number of steps n >= 3; with
    fewer points (n = 1, 2: degree 3, 5) to its lower degree's error."""
    te = np.unique(np.asarray(u))
    run = quadrature.simulate(2.0, x0={"x": 0.0}, method="gauss6", step=2.0 / n, t_eval=te)
    exact = te**6 / 6
    tol = 1e-12 * 64 / 6 if n >= 3 else 0.5 * (2.0 / n) ** 4 * 20
    assert np.allclose(run["x"], exact, rtol=0, atol=tol)


def test_a_fixed_step_run_beyond_max_steps_is_refused_with_the_count_to_pass(oscillator):
    """References F5: the step count is known before the run; the refusal gives it (and
    the memory it would take), and passing it runs."""
    ss, q, p = oscillator
    with pytest.raises(ModelError, match=r"takes 50 steps.*pass max_steps=50 .*recording "
                                         r"51 points x 2 states"):
        ss.simulate(5.0, x0={q: 1.0, p: 0.0}, method="gauss4", step=0.1, max_steps=10)
    r = ss.simulate(5.0, x0={q: 1.0, p: 0.0}, method="gauss4", step=0.1, max_steps=50)
    assert r.stats["steps"] == 50
