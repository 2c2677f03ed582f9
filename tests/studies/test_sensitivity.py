"""Forward sensitivities (dynsim/sensitivity.py): the augmented model is the variational
equation, exactly; its solution is the derivative of the run with respect to parameters and
initial values (against central finite differences at tight tolerances)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from dynsim.core.errors import ModelError
from dynsim.examples import n_link_pendulum
from dynsim.studies.sensitivity import sensitivities, sensitivity_model


def test_the_augmented_rates_are_the_variational_equation_exactly():
    """x' = -a x^2 + b: s_a' = -2 a x s_a - x^2 and s_b' = -2 a x s_b + 1."""
    x = sp.Symbol("x")
    a, b = ds.parameters("a b")
    sm = sensitivity_model(ds.StateSpace([-a * x**2 + b], [x]), [a, b])
    E, phi = sm.model.implicit
    sa, sb = sm.model.states[1:]
    assert E == sp.eye(3)
    assert sp.simplify(phi[1] - (-2 * a * x * sa - x**2)) == 0
    assert sp.simplify(phi[2] - (-2 * a * x * sb + 1)) == 0


def test_a_mass_matrix_that_depends_on_the_parameter_enters_on_the_left():
    """m v' = -k x: with E = diag(1, m), d/dm gives m s_v' + v' = -k s_x, i.e. the row
    (K, E) = ([0, 1], m) on the left and -k s_x on the right."""
    x = ds.coordinates("x")
    m, k = ds.parameters("m k")
    ss = ds.Lagrangian(T=m * x.diff(ds.t)**2 / 2, V=k * x**2 / 2).equations().state_space()
    E, phi = sensitivity_model(ss, [m]).model.implicit
    assert E[3, 1] == 1 and E[3, 3] == m and E[2, 2] == 1
    sx = sensitivity_model(ss, [m]).model.states[2]
    assert sp.simplify(phi[3] + k * sx) == 0


@pytest.fixture(scope="module")
def double():
    ex = n_link_pendulum(2)
    ss = ex.model.equations().state_space()
    vals = {**{m: 1.0 for m in ex.m}, **{l: 1.0 for l in ex.l}, ex.g: 9.81}
    x0 = dict(zip(ss.states, [np.pi / 2, np.pi / 2, 0.0, 0.0]))
    return ex, ss, vals, x0


@pytest.mark.slow
def test_double_pendulum_sensitivities_are_the_finite_difference_derivatives(double):
    """To every parameter and to q0(0), against central differences (h = 1e-5, rtol 1e-13):
    agreement to 1e-6 relative to the sensitivity's size."""
    ex, ss, vals, x0 = double
    te = np.linspace(0, 4, 41)
    wrt = [*ex.l, *ex.m, ex.g, "x0:q0"]
    S = sensitivities(ss, 4.0, wrt, x0=x0, params=vals, t_eval=te, rtol=1e-12, atol=1e-12)

    def run(v, x=x0):
        return ss.simulate(4.0, x0=x, params=v, rtol=1e-13, atol=1e-14, t_eval=te)

    h = 1e-5
    for w in wrt:
        if w == "x0:q0":
            a = run(vals, {**x0, ex.q[0]: np.pi / 2 + h})
            b = run(vals, {**x0, ex.q[0]: np.pi / 2 - h})
        else:
            a, b = run({**vals, w: vals[w] + h}), run({**vals, w: vals[w] - h})
        for st in ss.state_names:
            fd = (a[st] - b[st]) / (2 * h)
            assert np.abs(S.of(st, w) - fd).max() <= 1e-6 * (1 + np.abs(fd).max()), (w, st)
    np.testing.assert_array_equal(S["q0"], S.trajectory["q0"])


def test_output_sensitivities_follow_the_outputs_expressions():
    """An output y = k x^2: dy/dk = x^2 + 2 k x s_k, against finite differences."""
    x = sp.Symbol("x")
    a, k = ds.parameters("a k")
    ss = ds.StateSpace([-a * x], [x], outputs=[k * x**2])
    te = np.linspace(0, 1, 11)
    S = sensitivities(ss, 1.0, [a, k], x0={x: 2.0}, params={a: 1.5, k: 3.0}, t_eval=te,
                      rtol=1e-12, atol=1e-14)
    y = ss.output_names[0]
    xs = 2.0 * np.exp(-1.5 * te)
    np.testing.assert_allclose(S.of(y, k), xs**2, rtol=1e-9)
    np.testing.assert_allclose(S.of(y, a), 3.0 * 2 * xs * (-te * xs), rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(S.of("x", a), -te * xs, rtol=1e-8, atol=1e-12)


def test_bad_sensitivity_requests_are_named(double):
    ex, ss, vals, x0 = double
    with pytest.raises(ModelError, match="'mass' is not a parameter"):
        sensitivity_model(ss, ["mass"])
    with pytest.raises(ModelError, match="'x0:q7' names the initial value of 'q7'"):
        sensitivity_model(ss, ["x0:q7"])
    with pytest.raises(ModelError, match="asked for twice"):
        sensitivity_model(ss, [ex.g, "g"])


def test_non_smooth_models_and_events_are_refused_not_differentiated_wrongly():
    """At a switch or an event the sensitivities jump; those jumps are not computed, so such
    models are refused rather than given sensitivities that are wrong after the switch."""
    x = sp.Symbol("x")
    a = ds.parameters("a")
    friction = ds.StateSpace([-a * sp.sign(x)], [x])
    with pytest.raises(ModelError, match="non-smooth terms .it switches where x = 0"):
        sensitivity_model(friction, [a])
    smooth = ds.StateSpace([-a * x], [x])
    with pytest.raises(ModelError, match="with events are not available"):
        sensitivities(smooth, 1.0, [a], x0={x: 1.0}, params={a: 1.0},
                      events=[ds.Event(x - 0.5)])
