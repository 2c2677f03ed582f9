"""The linear fast path (dynsim.numeric.lti): an LTI model's numeric sparse matrices and its
exact response to piecewise-constant inputs by the matrix exponential, checked against
closed-form solutions, the symbolic linearization and the compiled integrators."""

import numpy as np
import pytest
import scipy.linalg as sla
import sympy as sp

import dynsim as ds
from dynsim import examples
from dynsim.core.signals import pulse, sine, step
from dynsim.numeric import lti


def _rest(ss):
    return {x: 0.0 for x in ss.state_names}


def test_one_mass_step_response_is_the_closed_form():
    """m x'' + c x' + k x = F0 from rest: the underdamped step response
    x = F0/k (1 - e^{-zeta w t} (cos wd t + zeta/sqrt(1 - zeta^2) sin wd t))."""
    ex = examples.mass_chain(1)
    ss = ex.net.state_space()
    m, k, c, F0 = 2.0, 50.0, 1.5, 3.0
    t = np.linspace(0.0, 4.0, 401)
    res = ss.simulate(4.0, x0=_rest(ss), params={ex.m: m, ex.k: k, ex.c: c},
                      inputs={ex.F: F0}, method="expm", t_eval=t)
    w = np.sqrt(k / m)
    zeta = c / (2 * np.sqrt(k * m))
    wd = w * np.sqrt(1 - zeta**2)
    exact = F0 / k * (1 - np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2)
                                                   * np.sin(wd * t)))
    assert res.status == "ok" and res.stats["method"] == "expm"
    assert np.max(np.abs(res["x1"] - exact)) < 1e-13 * F0 / k * 10
    assert np.array_equal(res.t, t)


def test_rc_pulse_response_is_exact_at_and_between_the_edges():
    """An RC section driven by a pulse: v relaxes exponentially toward the held input on each
    segment, v(b) = u + (v(a) - u) e^{-(b - a)/(RC)}, edge by edge."""
    ex = examples.rc_ladder(1)
    ss = ex.net.state_space()
    R, C = 1e3, 1e-6  # tau = 1 ms
    sig = pulse(5.0, period=2e-3, duty=0.25, at=0.5e-3)
    times = np.sort(np.random.default_rng(3).uniform(0, 6e-3, 57))
    res = ss.simulate(6e-3, x0={"C1.v": 1.0}, params={ex.R: R, ex.C: C}, inputs={ex.u: sig},
                      method="expm", t_eval=times)
    edges = np.r_[0.0, sig.breakpoints(0.0, 6e-3)]
    v = [1.0]
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        u = float(sig(0.5 * (a + b)))
        v.append(u + (v[-1] - u) * np.exp(-(b - a) / (R * C)))
    expected = []
    for tk in times:
        j = np.searchsorted(edges, tk, side="right") - 1
        a = edges[j]
        b_next = edges[j + 1] if j + 1 < len(edges) else 6e-3
        u = float(sig(0.5 * (a + b_next)))
        expected.append(u + (v[j] - u) * np.exp(-(tk - a) / (R * C)))
    assert np.max(np.abs(res["C1.v"] - np.array(expected))) < 1e-13
    assert np.allclose(res["u"], sig(times), rtol=0, atol=0)


def test_lti_form_equals_the_symbolic_linearization():
    """J, K (E = I here after the unit rows) give the linearization's A and B exactly, and
    the form's C, D the outputs' Jacobians, on a chain with a relative measurement (a
    non-diagonal mass matrix)."""
    ex = examples.mass_chain(4, relative=True)
    ss = ex.net.state_space()
    vals = {ex.m: 1.5, ex.k: 20.0, ex.c: 0.25}
    lin = ss.linearize(x0=_rest(ss), u0={ex.F: 0.0}, params=vals)
    form = lti.form(ss, ss.contract.resolve_params(vals))
    A, B, _ = form.explicit()
    assert np.allclose(A, lin.arrays()[0], rtol=1e-14, atol=1e-14)
    assert np.allclose(B, lin.arrays()[1], rtol=1e-14, atol=1e-14)
    assert np.array_equal(form.C.toarray(), lin.arrays()[2])
    assert np.array_equal(form.D.toarray(), lin.arrays()[3])


def test_exponential_matches_the_compiled_integrator_on_a_coupled_chain():
    """The exact response and DOP853 at rtol 1e-12 agree to the integrator's accuracy, on a
    chain with a non-diagonal mass matrix, a step input and a nonzero start."""
    ex = examples.mass_chain(5, relative=True)
    ss = ex.net.state_space()
    vals = {ex.m: 1.0, ex.k: 40.0, ex.c: 0.3}
    x0 = {**_rest(ss), "x3": 0.02, "x5_dot": -0.1}
    sig = step(2.0, at=0.7) + step(-1.0, at=2.2)
    t = np.linspace(0, 5, 251)
    exact = ss.simulate(5.0, x0=x0, params=vals, inputs={ex.F: sig}, method="expm", t_eval=t)
    ref = ss.simulate(5.0, x0=x0, params=vals, inputs={ex.F: sig}, method="DOP853",
                      rtol=1e-12, atol=1e-14, t_eval=t)
    assert np.max(np.abs(exact.states - ref.states)) < 1e-10
    assert np.max(np.abs(exact._outputs - ref._outputs)) < 1e-10


def test_large_model_uses_the_action_and_matches_the_dense_exponential():
    """Above the dense limit (240 states) the action of the exponential gives
    x(T) = expm(A T) x0 for the free chain, as the dense exponential of A does."""
    ex = examples.mass_chain(120)
    ss = ex.net.state_space()
    vals = {ex.m: 1.0, ex.k: 100.0, ex.c: 0.5}
    x0 = _rest(ss)
    x0["x60"] = 0.01
    res = ss.simulate(2.0, x0=x0, params=vals, inputs={ex.F: 0.0}, method="expm",
                      t_eval=[0.0, 0.5, 2.0])
    lin = ss.linearize(x0=_rest(ss), u0={ex.F: 0.0}, params=vals)
    A = lin.arrays()[0]
    z0 = np.array([x0[n] for n in ss.state_names])
    for k, tk in enumerate([0.0, 0.5, 2.0]):
        assert np.max(np.abs(res.states[k] - sla.expm(A * tk) @ z0)) < 1e-14


def test_without_t_eval_the_grid_holds_the_input_edges():
    """The default output times: evenly spaced, and every input edge among them."""
    ex = examples.rc_ladder(2)
    ss = ex.net.state_space()
    res = ss.simulate(1.0, x0=_rest(ss), params={ex.R: 1.0, ex.C: 0.1},
                      inputs={ex.u: step(1.0, at=0.1234)}, method="expm")
    assert 0.1234 in res.t and res.t[0] == 0.0 and res.t[-1] == 1.0
    assert len(res.t) == 1002  # 1001 evenly spaced and the edge


def test_an_unstable_run_that_overflows_returns_what_it_computed():
    """x' = 800 x leaves the doubles near t = 0.89: a SimulationError carrying the finite
    states computed before."""
    x = sp.Symbol("x")
    ss = ds.StateSpace([800 * x], [x])
    with pytest.raises(ds.SimulationError, match="not finite") as info:
        ss.simulate(2.0, x0={x: 1.0}, method="expm", t_eval=np.linspace(0, 2, 201))
    part = info.value.result
    assert 0 < len(part.t) < 201 and np.all(np.isfinite(part.states))
    assert np.allclose(part["x"], np.exp(800 * part.t), rtol=1e-12)


def test_refusals_name_what_is_not_linear():
    """A nonlinear rate (the pendulum's sin), a time-varying input, a floor of the state
    (derivative 0, not affine), explicit time, events and batches are refused, in words."""
    th, w = sp.symbols("th w")
    pend = ds.StateSpace([w, -sp.sin(th)], [th, w])
    with pytest.raises(ds.ModelError, match="rate equation of state w is not linear in th"):
        pend.simulate(1.0, x0={th: 0.1, w: 0.0}, method="expm")
    x = sp.Symbol("x")
    with pytest.raises(ds.ModelError, match="not affine"):
        ds.StateSpace([-x + sp.floor(x)], [x]).simulate(1.0, x0={x: 0.5}, method="expm")
    t = ds.t
    with pytest.raises(ds.ModelError, match="depends on time"):
        ds.StateSpace([-x + sp.cos(t)], [x]).simulate(1.0, x0={x: 0.5}, method="expm")
    ex = examples.rc_ladder(1)
    ss = ex.net.state_space()
    opts = dict(x0={"C1.v": 0.0}, params={ex.R: 1.0, ex.C: 1.0})
    with pytest.raises(ds.ModelError, match="signal for input u .*varies"):
        ss.simulate(1.0, inputs={ex.u: sine(1.0, 2.0)}, method="expm", **opts)
    with pytest.raises(ds.ModelError, match="takes no events"):
        ss.simulate(1.0, inputs={ex.u: 1.0}, method="expm",
                    events=[ds.Event(ss.states[0] - 0.5)], **opts)
    with pytest.raises(ds.ModelError, match="one model at a time"):
        ss.simulate(1.0, inputs={ex.u: 1.0}, method="expm", x0={"C1.v": [0.0, 1.0]},
                    params={ex.R: 1.0, ex.C: 1.0})


def test_linear_model_arrays_are_the_matrices_in_numbers():
    """LinearModel.arrays() gives A-D as floats, densely and sparsely, equal to the SymPy
    matrices' values; a symbolic model asks for values first."""
    ex = examples.mass_chain(3)
    ss = ex.net.state_space()
    lin = ss.linearize(x0=_rest(ss), u0={ex.F: 0.0}, params={ex.m: 0.5, ex.k: 3.0, ex.c: 0.1})
    dense = lin.arrays()
    sparse = lin.arrays(sparse=True)
    for name, M, S in zip("ABCD", dense, sparse, strict=True):
        sym = getattr(lin, name)
        assert np.array_equal(M, np.array(sym.evalf(), dtype=float).reshape(sym.shape))
        assert np.array_equal(S.toarray(), M)
    with pytest.raises(ds.ParameterError, match="arrays\\(\\) needs numeric values"):
        ss.linearize(x0=_rest(ss), u0={ex.F: 0.0}).arrays()
