"""Input signals: the compiled C evaluation agrees with the Python one everywhere, edges
included (a signal is right-continuous: at an edge it has its new value), and signals that
cannot be integrated (NaN numbers, 10^10 edges) are refused when made or simulated."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dynsim as ds
from dynsim.core.signals import MAX_EDGES, TooManyEdges

S = ds.signals
T_END = 4.0


@pytest.fixture(scope="module")
def carrier():
    """x' = u: a model that only carries the input, so that res['u'] is the C value."""
    x = sp.Symbol("x", real=True)
    u = ds.inputs("u")
    return ds.StateSpace([u], [x], inputs=[u]), x, u


num = st.floats(-5, 5, allow_nan=False)
when = st.floats(0, T_END)
period = st.floats(0.05, 2.0)
duty = st.floats(0.05, 0.95)

signals = st.one_of(
    st.builds(S.step, num, when),
    st.builds(S.ramp, num, when),
    st.builds(S.sine, num, st.floats(0.01, 5), st.floats(-3, 3)),
    st.builds(S.pulse, num, period, duty, when),
    st.builds(lambda v, ts: S.table(np.cumsum(ts), v), st.lists(num, min_size=5, max_size=5),
              st.lists(st.floats(0.05, 1.0), min_size=5, max_size=5)),
    st.builds(lambda a, b, c: a + 2 * b - c, st.builds(S.step, num, when),
              st.builds(S.pulse, num, period, duty, when), st.builds(S.ramp, num, when)),
    st.builds(lambda a, b: a * b, st.builds(S.sine, num, st.floats(0.01, 5), st.floats(-3, 3)),
              st.builds(S.step, num, when)),
)


@settings(max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@pytest.mark.slow
@given(signals, st.lists(st.floats(0, T_END), min_size=1, max_size=20))
def test_c_and_python_evaluation_agree_on_and_between_edges(carrier, sig, times):
    ss, x, u = carrier
    te = np.unique(np.concatenate([times, sig.breakpoints(0.0, T_END)]))
    res = ss.simulate(T_END, x0={x: 0.0}, inputs={u: sig}, t_eval=te)
    np.testing.assert_allclose(res["u"], sig(te), rtol=1e-12, atol=1e-12)


def test_signals_are_right_continuous_at_their_edges():
    assert S.step(2.0, at=1.0)(1.0) == 2.0
    p = S.pulse(1.0, period=0.1, duty=0.3)
    edges = p.breakpoints(0.0, 1.0)
    values = p(np.array(edges))
    # edges: off at 0.03, on at 0.1, off at 0.13, ...
    np.testing.assert_array_equal(values, [0.0 if k % 2 == 0 else 1.0
                                           for k in range(len(edges))])


def test_pulse_edges_are_its_own_arithmetic():
    # 30 Hz: k/30 is not exact in binary; the edges and the evaluation use the same
    # expressions, so each edge is on its new side and just before it on the old one.
    p = S.pulse(1.0, period=1 / 30, duty=0.5)
    edges = np.array(p.breakpoints(0.0, 10.0))
    assert edges.size == 599
    new = p(edges)
    old = p(np.nextafter(edges, -np.inf))
    np.testing.assert_array_equal(new + old, 1.0)  # each edge flips the value


def test_a_pulse_with_too_many_edges_is_refused_with_the_count():
    p = S.pulse(1.0, period=1e-9)
    with pytest.raises(TooManyEdges, match=r"about 2e\+10 edges in \[0, 10\]"):
        p.breakpoints(0.0, 10.0)
    assert MAX_EDGES == 10_000_000
    assert len(S.pulse(1.0, period=1e-3).breakpoints(0.0, 1.0)) == 1999  # fine


@pytest.mark.parametrize("make, match", [
    (lambda: S.step(1.0, at=float("nan")), "step: at must be finite"),
    (lambda: S.constant(float("inf")), "constant: value must be finite"),
    (lambda: S.sine(1.0, frequency="fast"), "sine: frequency must be a real number"),
    (lambda: S.pulse(1.0, period=float("nan")), "pulse: period must be finite"),
    (lambda: S.pulse(1.0, duty=1.0), "0 < duty < 1"),
    (lambda: S.table([0, 1, float("nan")], [0, 1, 2]), r"table times\[2\] is nan"),
    (lambda: S.table([0, 1, 2], [0, float("inf"), 2]), r"table values\[1\] is inf"),
])
def test_signal_numbers_must_be_finite(make, match):
    with pytest.raises(ValueError, match=match):
        make()


# -- rates: Signal.rate and the "<u>_dot" inputs filled from it ------------------------------
def test_signal_rates_are_the_derivatives():
    """Signal.rate against central differences: sine, ramp, table, scaled, sums and
    products (the product rule); a step and a pulse only over a span they do not jump in
    (their rate at an edge is an impulse), a Python function not at all."""
    sig = ds.signals
    cases = [sig.sine(2.0, 3.0, 0.4), sig.ramp(1.5, at=0.2), 3 * sig.sine(1.0, 1.0),
             sig.table([0, 1, 2], [0, 2, 1]), sig.sine(1.0, 2.0) * sig.ramp(2.0),
             sig.sine(1.0, 1.0) + sig.constant(4.0) - sig.step(1.0, at=-1.0)]
    ts = np.array([0.13, 0.37, 0.61, 1.3, 1.77, 2.5])
    h = 1e-6
    for s in cases:
        np.testing.assert_allclose(s.rate(0.0, 3.0)(ts), (s(ts + h) - s(ts - h)) / (2 * h),
                                   atol=1e-6, err_msg=repr(s))
    assert sig.step(1.0, at=0.5).rate(0.0, 0.4)(0.3) == 0.0
    with pytest.raises(ValueError, match="jumps at t = 0.5"):
        sig.step(1.0, at=0.5).rate(0.0, 1.0)
    with pytest.raises(ValueError, match="jumps"):
        sig.pulse(1.0, period=0.1).rate(0.0, 1.0)
    with pytest.raises(ValueError, match="no known rate"):
        ds.signals.as_signal(lambda t: t).rate()


def _base_excited():
    """A mass on a spring and damper from a prescribed base motion u (ds.Displacement):
    its velocity is the input u_dot."""
    m, k, c = ds.parameters("m k c")
    u = ds.inputs("u")
    net = ds.Network("base").add(ds.Displacement(u, "b"), ds.Spring(k, "b", "x"),
                                 ds.Damper(c, "b", "x"), ds.Mass(m, "x"))
    return net.state_space(), u, {m: 1.0, k: 100.0, c: 2.0}


def test_a_rate_input_not_given_is_the_rate_of_its_signal():
    """u_dot left out is u's rate: the run is the very run with u_dot given as the sine's
    derivative by hand (the same steps and digits)."""
    ss, u, p = _base_excited()
    w = 2 * np.pi * 2.0
    x0 = {n: 0.0 for n in ss.state_names}
    auto = ss.simulate(2.0, x0=x0, inputs={u: ds.signals.sine(0.01, 2.0)}, params=p,
                       rtol=1e-10, atol=1e-12)
    hand = ss.simulate(2.0, x0=x0, inputs={u: ds.signals.sine(0.01, 2.0),
                                           "u_dot": ds.signals.sine(0.01 * w, 2.0,
                                                                    np.pi / 2)},
                       params=p, rtol=1e-10, atol=1e-12)
    np.testing.assert_array_equal(auto.states, hand.states)


def test_a_rate_input_of_a_jumping_signal_is_refused_naming_both():
    ss, u, p = _base_excited()
    with pytest.raises(ds.ModelError, match=r"input u_dot is the rate of u, and "
                                            r"step\(0.01, at=1.0\) jumps at t = 1"):
        ss.simulate(2.0, x0={n: 0.0 for n in ss.state_names},
                    inputs={u: ds.signals.step(0.01, at=1.0)}, params=p)


def test_an_equilibrium_under_a_constant_input_takes_its_rate_as_zero():
    """equilibria(inputs={u: 0.02}) with u_dot left out: the base held still at 0.02, so
    the mass rests on the spring there (x = u), as with u_dot = 0 given."""
    ss, u, p = _base_excited()
    eq = ss.equilibria(inputs={u: 0.02}, params=p)
    given = ss.equilibria(inputs={u: 0.02, "u_dot": 0}, params=p)
    assert len(eq) == len(given) == 1
    assert {str(k): float(v) for k, v in eq[0].items()} == \
        {str(k): float(v) for k, v in given[0].items()}
    assert any(float(v) == pytest.approx(0.02) for v in eq[0].values())
