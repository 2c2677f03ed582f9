"""Linear models: stability, modes, transfer functions, python-control, affine terms."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import dynsim as ds
from dynsim.examples import pendulum
from tests.helpers import n_link_pendulum, same

t = ds.t


def oscillator(damped=True):
    x = ds.coordinates("x")
    M, B, K = ds.parameters("M B K")
    F = ds.inputs("F")
    D = B * x.diff(t) ** 2 / 2 if damped else 0
    ss = ds.Lagrangian(M * x.diff(t) ** 2 / 2, K * x**2 / 2, D, forces={x: F}).equations()\
        .state_space()
    return ss, x, M, B, K, F


def test_free_mass_is_unstable_not_marginal():
    x = ds.coordinates("x")
    m = ds.parameters("m")
    F = ds.inputs("F")
    lin = ds.Lagrangian(m * x.diff(t) ** 2 / 2, forces={x: F}).equations().state_space()\
        .linearize()
    assert lin.subs({m: 2}).stability() == "unstable"  # Jordan block at 0: x = x0 + v0 t
    assert lin.stability() == "unstable"


def test_undamped_oscillator_is_marginal():
    ss, x, M, B, K, F = oscillator(damped=False)
    lin = ss.linearize()
    assert lin.stability() == "marginal"
    assert lin.subs({M: 1, K: 4}).stability() == "marginal"


def test_two_decoupled_free_integrators_are_marginal():
    x, y = sp.symbols("x y", real=True)
    u = ds.inputs("u")
    lin = ds.StateSpace([u, 0], [x, y], inputs=[u]).linearize()
    assert lin.stability() == "marginal"  # double zero eigenvalue, no Jordan block


@settings(max_examples=25, deadline=None)
@given(st.floats(0.1, 10), st.floats(0.05, 5), st.floats(0.1, 10))
def test_second_order_modes_match_closed_form(Mv, Bv, Kv):
    ss, x, M, B, K, F = oscillator()
    lin = ss.linearize(params={M: Mv, B: Bv, K: Kv})
    wn, zeta = np.sqrt(Kv / Mv), Bv / (2 * np.sqrt(Kv * Mv))
    modes = lin.modes()
    assert lin.stability() == "stable"
    if zeta < 1 - 1e-6:
        for mode in modes:
            assert mode.natural_frequency == pytest.approx(wn, rel=1e-9)
            assert mode.damping_ratio == pytest.approx(zeta, rel=1e-9)
            assert mode.time_constant == pytest.approx(1 / (zeta * wn), rel=1e-9)
    prod = np.prod([m.eigenvalue for m in modes])
    assert prod.real == pytest.approx(Kv / Mv, rel=1e-9)


def test_to_control_poles_equal_eigenvalues():
    control = pytest.importorskip("control")
    qs, ms, ls, g, T, V = n_link_pendulum(3)
    vals = {**{m: 1.0 + 0.1 * i for i, m in enumerate(ms)},
            **{l: 0.5 + 0.2 * i for i, l in enumerate(ls)}, g: 9.81}
    lin = ds.Lagrangian(T, V).equations().state_space().linearize(params=vals)
    sys = lin.to_control()
    assert isinstance(sys, control.StateSpace)
    np.testing.assert_allclose(np.sort_complex(sys.poles()), np.sort_complex(lin.eigenvalues()),
                               rtol=1e-10, atol=1e-10)


def finite_difference_A(ss, vals, x0, h=1e-6):
    """df/dx by central differences of the nonlinear model's rates (an independent check)."""
    base = {ss.table.backend_of(p): float(v) for p, v in vals.items()}
    x0 = np.asarray(x0, dtype=float)
    cols = []
    for k in range(x0.size):
        rates = []
        for sign in (1, -1):
            xk = x0.copy()
            xk[k] += sign * h
            rates.append(ss._numeric_rates({**base, **dict(zip(ss._x, map(float, xk)))}))
        cols.append((rates[0] - rates[1]) / (2 * h))
    return np.column_stack(cols)


def test_linearized_A_agrees_with_finite_differences_of_the_nonlinear_model():
    qs, ms, ls, g, T, V = n_link_pendulum(3)
    vals = {**{m: 1.0 + 0.3 * i for i, m in enumerate(ms)},
            **{l: 0.7 + 0.1 * i for i, l in enumerate(ls)}, g: 9.81}
    ss = ds.Lagrangian(T, V).equations().state_space()
    x0 = {qs[0]: sp.pi}
    lin = ss.linearize(x0=x0, params=vals, affine=False)
    np.testing.assert_allclose(np.array(lin.A, dtype=float),
                               finite_difference_A(ss, vals, [np.pi] + [0.0] * 5),
                               rtol=1e-6, atol=1e-6)


def test_affine_linearization_away_from_equilibrium():
    ex = pendulum()
    ss = ex.model.equations().state_space()
    lin = ss.linearize(x0={ex.theta: sp.Rational(3, 10)}, affine=True)
    g, l = ex.g, ex.l
    assert same(lin.f0, sp.Matrix([0, -g / l * sp.sin(sp.Rational(3, 10))]))
    assert same(lin.A[1, 0], -g / l * sp.cos(sp.Rational(3, 10)))


def test_affine_term_includes_configuration_dependent_mass_matrix():
    qs, ms, ls, g, T, V = n_link_pendulum(2)
    vals = {ms[0]: 1.0, ms[1]: 2.0, ls[0]: 1.0, ls[1]: 0.5, g: 9.81}
    ss = ds.Lagrangian(T, V).equations().state_space()
    x0 = {qs[0]: 0.4, qs[1]: -0.3, qs[0].diff(t): 0.2, qs[1].diff(t): 0.5}
    lin = ss.linearize(x0=x0, params=vals, affine=True)
    np.testing.assert_allclose(np.array(lin.A, dtype=float),
                               finite_difference_A(ss, vals, [0.4, -0.3, 0.2, 0.5]),
                               rtol=1e-6, atol=1e-6)


def test_symbolic_five_link_linearization_matches_numeric():
    qs, ms, ls, g, T, V = n_link_pendulum(3)
    ss = ds.Lagrangian(T, V).equations().state_space()
    sym = ss.linearize()
    vals = {**{m: 1.0 + 0.1 * i for i, m in enumerate(ms)},
            **{l: 0.5 + 0.2 * i for i, l in enumerate(ls)}, g: 9.81}
    num = ss.linearize(params=vals)
    np.testing.assert_allclose(np.array(sym.subs(vals).A, dtype=float),
                               np.array(num.A, dtype=float), rtol=1e-12, atol=1e-12)


def test_mimo_transfer_matrix_and_output_choice():
    ss, x, M, B, K, F = oscillator()
    G = ss.linearize().transfer_function()
    assert G.shape == (2, 1)
    assert same(G[0], 1 / (M * ds.s**2 + B * ds.s + K))
    assert same(G[1], ds.s / (M * ds.s**2 + B * ds.s + K))
    with pytest.raises(ds.ModelError, match="'y' is not an output"):
        ss.linearize().transfer_function(output="y")


def test_frequency_response_equals_the_closed_form_and_python_control():
    ss, x, M, B, K, F = oscillator()
    lin = ss.linearize(params={M: 2.0, B: 0.3, K: 8.0})
    w = np.logspace(-1, 1, 9)
    G = lin.frequency_response(w, input=F, output="x")
    np.testing.assert_allclose(G, 1 / (8.0 - 2.0 * w**2 + 1j * 0.3 * w), rtol=1e-12)
    control = pytest.importorskip("control")
    ref = control.frequency_response(lin.to_control(), w)
    np.testing.assert_allclose(np.abs(G), np.squeeze(ref.magnitude)[0], rtol=1e-10)


def test_symbolic_stability_of_a_large_model_asks_for_numbers():
    qs, ms, ls, g, T, V = n_link_pendulum(3)
    lin = ds.Lagrangian(T, V).equations().state_space().linearize()
    with pytest.raises(ds.ParameterError, match="up to 4 states.*6.*subs"):
        lin.stability()
