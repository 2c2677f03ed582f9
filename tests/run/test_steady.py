"""Periodic steady states by shooting: against closed-form periodic solutions."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import dynsim as ds

t = ds.t


def test_forced_first_order_lag_has_its_closed_form_periodic_solution():
    # x' = -a x + cos(w t): the periodic solution x(t) = (a cos wt + w sin wt)/(a^2 + w^2),
    # x(0) = a/(a^2 + w^2); the Floquet multiplier of a lag over a period is exp(-a T)
    a, w = 2.0, 3.0
    x = ds.coordinates("x")
    ss = ds.StateSpace([-a * x + sp.cos(w * t)], [x])
    T = 2 * math.pi / w
    pss = ss.periodic_steady_state(T, guess={"x": 5.0})
    assert pss.state["x"] == pytest.approx(a / (a * a + w * w), abs=1e-9)
    assert pss.multipliers[0] == pytest.approx(math.exp(-a * T), rel=1e-5)
    assert pss.stable is True and pss.iterations <= 3
    tt = pss.trajectory.t
    np.testing.assert_allclose(pss.trajectory["x"],
                               (a * np.cos(w * tt) + w * np.sin(w * tt)) / (a * a + w * w),
                               atol=1e-8)


def test_rc_circuit_under_a_square_wave_settles_to_its_exponential_arcs():
    # v' = (u - v)/tau with u a pulse V for D T of each period T: on [0, D T] v rises from
    # v_lo toward V, then falls; the periodic v_lo = V (1 - e^{-DT/tau}) e^{-(1-D)T/tau} /
    # (1 - e^{-T/tau}); multiplier e^{-T/tau}
    V, T, D, tau = 5.0, 1.0, 0.3, 0.4
    v = ds.coordinates("v")
    u = ds.inputs("u")
    ss = ds.StateSpace([(u - v) / tau], [v], inputs=[u])
    pss = ss.periodic_steady_state(T, inputs={u: ds.signals.pulse(V, period=T, duty=D)})
    v_lo = (V * (1 - math.exp(-D * T / tau)) * math.exp(-(1 - D) * T / tau)
            / (1 - math.exp(-T / tau)))
    assert pss.state["v"] == pytest.approx(v_lo, abs=1e-9)
    assert pss.multipliers[0] == pytest.approx(math.exp(-T / tau), rel=1e-5)


def test_an_unstable_periodic_solution_is_found_and_called_unstable():
    # x' = x + cos t: periodic x = (sin t - cos t)/2 through x(0) = -1/2, multiplier e^{2 pi}
    x = ds.coordinates("x")
    ss = ds.StateSpace([x + sp.cos(t)], [x])
    pss = ss.periodic_steady_state(2 * math.pi)
    assert pss.state["x"] == pytest.approx(-0.5, abs=1e-8)
    assert pss.stable is False
    assert pss.multipliers[0] == pytest.approx(math.exp(2 * math.pi), rel=1e-4)


def test_a_drifting_state_has_no_isolated_periodic_solution():
    x = ds.coordinates("x")
    ss = ds.StateSpace([1 + sp.cos(t)], [x])
    with pytest.raises(ds.ModelError, match="multiplier at 1"):
        ss.periodic_steady_state(2 * math.pi)


@pytest.mark.parametrize("period", [0, -1.0, float("nan"), "T"])
def test_the_period_must_be_a_positive_number(period):
    x = ds.coordinates("x")
    ss = ds.StateSpace([-x + sp.cos(t)], [x])
    with pytest.raises(ds.ModelError, match="period must be a positive"):
        ss.periodic_steady_state(period)


@pytest.mark.slow
def test_a_diode_rectifier_settles_to_the_state_a_long_scipy_run_reaches():
    # half-wave rectifier, diode with series resistance into an RC load: a switched model
    # (the diode conducts while u > v); its multiplier is small (0.02), so 30 periods of an
    # independent SciPy run (fine steps, the switch resolved by them) reach the fixed point
    from scipy.integrate import solve_ivp

    Rs, R, C = 0.1, 1.0, 1.0
    v = ds.coordinates("v")
    u = sp.sin(2 * sp.pi * t)
    ss = ds.StateSpace([sp.Piecewise(((u - v) / Rs, u - v > 0), (0, True)) / C
                        - v / (R * C)], [v])
    pss = ss.periodic_steady_state(1.0, guess={"v": 0.5})

    def f(s, y):
        w = math.sin(2 * math.pi * s)
        return [(max(w - y[0], 0.0) / Rs) / C - y[0] / (R * C)]

    ref = solve_ivp(f, (0, 30), [0.5], rtol=1e-11, atol=1e-13, max_step=2e-4)
    assert pss.state["v"] == pytest.approx(ref.y[0, -1], abs=1e-7)
    assert pss.stable is True and 0 < pss.multipliers[0] < 0.1


@pytest.mark.slow
def test_the_seed_boost_needs_no_guess_the_probe_across_the_diodes_edge_is_taken_back():
    """Seeds review finding 3 (row 33): from the default start 0 the probe La.i = 1e-6
    lies where no mode of the ideal switch and diode is consistent (the diode would short
    the capacitor at C.v = 0); the shooting takes that probe on the other side and
    converges to the same periodic state as from a good guess."""
    L, La, C, rL, ra = ds.parameters("L L_a C r_L r_a")
    Vd, Ea, sw = ds.inputs("V_d E_a s")
    net = ds.Network("boost").add(
        ds.VoltageSource(Vd, "in", name="Vd"), ds.Inductor(L, "in", "x", name="L"),
        ds.Resistor(rL, "x", "sw", name="rL"), ds.Switch(sw, "sw", "ground", name="S"),
        ds.Diode("sw", "out", name="Dio"), ds.Capacitor(C, "out", name="C"),
        ds.Resistor(ra, "out", "p", name="ra"), ds.Inductor(La, "p", "q", name="La"),
        ds.VoltageSource(Ea, "q", name="Ea"))
    conv = net.state_space()
    pv = {L: 1e-3, La: 5e-3, C: 1e-4, rL: 0.05, ra: 0.5}
    T = 5e-5
    u = {Vd: 12.0, Ea: 10.0, sw: ds.signals.pulse(1.0, period=T, duty=0.5)}
    cold = conv.periodic_steady_state(T, inputs=u, params=pv)
    warm = conv.periodic_steady_state(T, guess={"L.i": 40.0, "C.v": 20.0, "La.i": 20.0},
                                      inputs=u, params=pv)
    for name, value in warm.state.items():
        assert cold.state[name] == pytest.approx(value, rel=1e-6, abs=1e-6)
    # the review's figures (found with a guess)
    assert warm.state["C.v"] == pytest.approx(22.49579241, rel=1e-8)
    assert cold.stable


# -- the period must be the inputs' (review F-2) ---------------------------------------
@pytest.fixture(scope="module")
def forced_lag():
    """x' = -x + u: with u = sin(2 pi f t) one periodic solution, of period 1/f."""
    x = sp.Symbol("x", real=True)
    u = ds.inputs("u")
    return ds.StateSpace([-x + u], [x], [u]), x, u


def test_a_period_that_is_not_the_inputs_is_refused_naming_the_input(forced_lag):
    """R_EL18: x' = -x + sin(2 pi t) has one periodic solution, of period 1, x(0) =
    -2 pi/(1 + 4 pi^2); T = 0.7 and 2.5 were reported as 'periodic steady states'."""
    ss, x, u = forced_lag
    sine = ds.signals.sine(1, 1)
    for T in (0.7, 2.5):
        with pytest.raises(ds.ModelError, match=r"input u = sine\(.*has period 1; T = "
                                                 f"{T:g} is not a multiple"):
            ss.periodic_steady_state(T, guess={x: 0}, inputs={u: sine})
    pss = ss.periodic_steady_state(1.0, guess={x: 0}, inputs={u: sine})
    assert pss.state["x"] == pytest.approx(-2 * math.pi / (1 + 4 * math.pi**2), abs=1e-8)


@settings(max_examples=12, deadline=None)
@given(f=st.floats(0.5, 4.0), k=st.integers(1, 3), off=st.floats(0.05, 0.95))
def test_multiples_of_the_period_are_periodic_and_others_refused(forced_lag, f, k, off):
    """T = k/f is accepted, and the reported state truly repeats: a run of T from it
    returns to it (x(T) = x(0) to the shooting's tolerance); T = (k + off)/f, not a
    multiple, is refused."""
    ss, x, u = forced_lag
    sine = ds.signals.sine(1.0, f)
    with pytest.raises(ds.ModelError, match="is not a multiple"):
        ss.periodic_steady_state((k + off) / f, inputs={u: sine})
    T = k / f
    pss = ss.periodic_steady_state(T, inputs={u: sine})
    run = pss.trajectory
    assert run.t[-1] == pytest.approx(T)
    assert run["x"][-1] == pytest.approx(pss.state["x"], abs=1e-7)
    w = 2 * math.pi * f  # the closed form: x(0) = -w/(1 + w^2)
    assert pss.state["x"] == pytest.approx(-w / (1 + w * w), abs=1e-7)


def test_a_pulse_with_another_period_and_a_late_step_are_refused(forced_lag):
    """A pulse of period 0.5 does not repeat with T = 0.75; a step at t = 1 after t0 = 0
    never repeats (a step at or before t0 is a constant after it, accepted)."""
    ss, x, u = forced_lag
    with pytest.raises(ds.ModelError, match=r"pulse.*has period 0.5; T = 0.75"):
        ss.periodic_steady_state(0.75, inputs={u: ds.signals.pulse(1, period=0.5)})
    with pytest.raises(ds.ModelError, match=r"step.*switches at t = 1, after t0 = 0"):
        ss.periodic_steady_state(1.0, inputs={u: ds.signals.step(1, at=1.0)})
    pss = ss.periodic_steady_state(1.0, inputs={u: ds.signals.step(2, at=0.0)})
    assert pss.state["x"] == pytest.approx(2.0, abs=1e-8)  # x' = -x + 2 rests at 2


def test_a_product_repeating_faster_than_its_parts_is_accepted(forced_lag):
    """sin^2(2 pi t) repeats with T = 0.5 although each sine's period is 1: the parts'
    periods are sufficient, not necessary; the signal itself is sampled and passes."""
    ss, x, u = forced_lag
    s1 = ds.signals.sine(1, 1)
    pss = ss.periodic_steady_state(0.5, inputs={u: s1 * s1})
    assert pss.trajectory["x"][-1] == pytest.approx(pss.state["x"], abs=1e-7)


def test_a_python_function_input_is_sampled_warned_or_refused(forced_lag):
    """A Python function's period cannot be known: one that repeats with T at the samples
    is accepted with a ModelWarning that says so; one that does not is refused."""
    ss, x, u = forced_lag
    with pytest.warns(ds.ModelWarning, match="cannot tell the period of input u"):
        ss.periodic_steady_state(1.0, inputs={u: lambda s: math.cos(2 * math.pi * s)})
    with pytest.raises(ds.ModelError, match=r"input u .*u\(t \+ T\) differs"):
        ss.periodic_steady_state(1.0, inputs={u: lambda s: math.cos(2 * math.pi * s / 3)})


def test_an_explicit_time_dependence_of_another_period_is_refused():
    """x' = -x + cos(3 t) repeats with 2 pi/3: T = 1 is refused, naming the rate."""
    x = ds.coordinates("x")
    ss = ds.StateSpace([-x + sp.cos(3 * t)], [x])
    with pytest.raises(ds.ModelError, match=r"the rate of x.*period 2.0944; T = 1 is not"):
        ss.periodic_steady_state(1.0)
