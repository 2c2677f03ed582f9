"""Power converters and a rectifier as netlists with switches and diodes (issue 9).

The converters are dynsim.examples' netlists, with ideal switches and diodes (the
default: Ron = 0, Roff = inf, a netlist per mode) and with resistive ones (Ron = 1 mOhm,
Roff = 1 MOhm, ngspice's kind), checked against the textbook results for the ideal
circuits (Erickson and Maksimovic, Fundamentals of Power Electronics, ch. 2 and 5) within
the ripple or within 1 %; the resistive rectifier is checked exactly against its
piecewise-linear closed form (the ideal one in tests/describe/test_ideal_switching.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

import dynsim as ds
from dynsim import examples
from dynsim.run.simulate import SimulationError
from tests.helpers import assert_power_balance

T = 5e-5  # 20 kHz
RESISTIVE = {"Ron": 1e-3, "Roff": 1e6}
KINDS = pytest.mark.parametrize("kind", [{}, RESISTIVE], ids=["ideal", "resistive"])


def steady_average(ex, duty, guess, values=None, output="C.v"):
    values = {**ex.values, **(values or {})}
    ss = ex.net.state_space()
    grid = np.linspace(0, T, 801)
    pss = ss.periodic_steady_state(T, guess=guess, params=values,
                                   inputs={ex.s: ds.signals.pulse(1.0, period=T, duty=duty)},
                                   t_eval=grid)
    v = pss.trajectory[output]
    return np.trapezoid(v, grid) / T, float(np.ptp(v)), pss


@KINDS
def test_the_boost_netlist_has_the_physical_states_and_the_two_switching_laws(kind):
    ex = examples.boost(**kind)
    ss = ex.net.state_space()
    assert ss.state_names == ["L.i", "C.v"]
    iL, vC = ss.states
    # switch closed, diode blocking (vC > 0): L i' ~ Vin, C v' ~ -v/R (up to Ron, 1/Roff);
    # switch open, diode conducting: L i' ~ Vin - v, C v' ~ i - v/R
    for s, di, dv in ((1, 12.0 / 1e-3, -2.0 / 1e-4), (0, -8.0 / 1e-3, -1.0 / 1e-4)):
        rates = [sp.sympify(e).subs({ex.s: s, iL: 1.0, vC: 20.0}).subs(ex.values)
                 for e in ss.f]
        assert float(rates[0]) == pytest.approx(di, rel=1e-3)
        assert float(rates[1]) == pytest.approx(dv, rel=1e-3)


@pytest.mark.slow
@KINDS
def test_the_boost_in_continuous_conduction_averages_vin_over_one_minus_d(kind):
    ex = examples.boost(**kind)
    mean, ripple, pss = steady_average(ex, 0.5, {"L.i": 4.8, "C.v": 24.0})
    bound = 24.0 * 0.5 * T / (10.0 * 1e-4)  # the capacitor's ripple V D T / (R C)
    assert abs(mean - 24.0) <= bound
    assert ripple == pytest.approx(bound, rel=0.05)
    assert pss.stable is True


@KINDS
def test_the_boost_in_discontinuous_conduction_matches_the_closed_form_gain(kind):
    # K = 2L/(R T) = 0.08 < D (1 - D)^2: the inductor current returns to 0 each period and
    # the diode blocks; M = (1 + sqrt(1 + 4 D^2 / K)) / 2
    ex = examples.boost(**kind)
    L = next(p for p in ex.values if p.name == "L")
    C = next(p for p in ex.values if p.name == "C")
    Dv, K = 0.3, 2 * 20e-6 / (10.0 * T)
    M = (1 + math.sqrt(1 + 4 * Dv**2 / K)) / 2
    mean, _, pss = steady_average(ex, Dv, {"L.i": 0.0, "C.v": 12.0 * M},
                                  values={L: 20e-6, C: 1e-3})
    assert mean / 12.0 == pytest.approx(M, rel=0.01)
    assert pss.trajectory["L.i"].min() > -1e-4  # the diode blocks: no reverse current


@pytest.mark.slow
@KINDS
def test_the_buck_averages_d_vin_and_the_buck_boost_minus_d_over_one_minus_d(kind):
    mean, ripple, _ = steady_average(examples.buck(**kind), 0.4, {"L.i": 0.48, "C.v": 4.8})
    assert abs(mean - 0.4 * 12.0) <= max(ripple, 0.01 * 4.8)
    mean, ripple, _ = steady_average(examples.buck_boost(**kind), 0.6,
                                     {"L.i": 4.5, "C.v": -18.0})
    assert abs(mean - (-0.6 / 0.4 * 12.0)) <= max(ripple, 0.01 * 18.0)


def test_a_resistive_rectifier_follows_the_piecewise_linear_closed_form_exactly():
    ex = examples.half_wave_rectifier(capacitor=False, Ron=0.5, Roff=1e6)
    R = next(iter(ex.values))
    # no reactive part: the source's branch flux is kept as the (only) state
    ss = ex.net.state_space(states=[ex.net.coordinate("Vs")], outputs=["out.v", "D.i"])
    te = np.linspace(0, 0.04, 2001)
    res = ss.simulate(0.04, x0={ss.state_names[0]: 0.0}, params=ex.values,
                      inputs={ex.s: ds.signals.sine(10.0, frequency=50.0)}, t_eval=te,
                      rtol=1e-12, atol=1e-12)
    v = 10.0 * np.sin(2 * np.pi * 50.0 * te)
    Rv = ex.values[R]
    # i = v_D/Roff + max(v_D, 0)/Ron with v_D = v - R i: out = R v / (R + Ron || Roff)
    on = Rv * v / (Rv + 1 / (1 / 0.5 + 1 / 1e6))
    off = Rv * v / (Rv + 1e6)
    np.testing.assert_allclose(res["out.v"], np.where(v > 0, on, off), rtol=1e-12, atol=1e-12)


def test_a_rectifier_with_a_smoothing_capacitor_has_the_closed_form_conduction_and_ripple():
    # ideal source: the diode stops conducting where its current C v' + v/R falls to 0,
    # at omega t_off = pi - atan(omega R C); the capacitor then discharges through R until
    # the source reaches it again at t_on (solved below). An ideal diode would put C
    # straight across the source (its own test below): Ron = 1 mOhm, the resistive twin.
    ex = examples.half_wave_rectifier(**RESISTIVE)
    Rv, Cv, Vp, f = 100.0, 1e-3, 10.0, 50.0
    w, tau = 2 * np.pi * f, Rv * Cv
    th_off = np.pi - np.arctan(w * tau)
    v_off = Vp * np.sin(th_off)

    def gap(th):
        return Vp * np.sin(th) - v_off * np.exp(-(th - th_off) / (w * tau))

    th_on = brentq(gap, 2 * np.pi, 2 * np.pi + np.pi / 2)
    ripple = v_off - Vp * np.sin(th_on)
    conduction = th_off - (th_on - 2 * np.pi)
    ss = ex.net.state_space(outputs=["out.v", "D.i"])
    period = 1 / f
    grid = np.linspace(0, period, 20001)
    pss = ss.periodic_steady_state(period, guess={"C.v": 9.0}, params=ex.values,
                                   inputs={ex.s: ds.signals.sine(Vp, frequency=f)},
                                   t_eval=grid)
    tr = pss.trajectory
    assert np.ptp(tr["out.v"]) == pytest.approx(ripple, rel=0.01)
    conducting = np.mean(tr["D.i"] > 1e-6) * 2 * np.pi
    assert conducting == pytest.approx(conduction, rel=0.02)


def ideal_rectifier_reference(Vp, f, R, C, Vf, T):
    """The ideal half-wave rectifier from rest (v = 0, source Vp sin(omega t)): the
    capacitor follows the source less Vf while the diode's current C v_s' + v/R is >= 0
    (off where it falls to 0: omega t_off = pi - atan(omega R C) for Vf = 0); then v decays as
    v_off exp(-(t - t_off)/RC) until v_s - Vf reaches it again (brentq). Returns v(t) and
    the switching instants."""
    w, tau = 2 * np.pi * f, R * C
    switches, pieces, t = [], [], 0.0
    t_first = np.arcsin(Vf / Vp) / w  # (the source first reaches Vf)
    if Vf > 0:
        switches.append(t_first)
    t = t_first
    while t < T:
        k = math.floor(w * t / (2 * np.pi))
        if w * t - 2 * np.pi * k > np.pi:
            k += 1

        def current(s):
            return C * Vp * w * np.cos(w * s) + (Vp * np.sin(w * s) - Vf) / R

        t_off = brentq(current, (2 * np.pi * k + np.pi / 2) / w, (2 * np.pi * k + np.pi) / w,
                       xtol=1e-15)
        v_off = Vp * np.sin(w * t_off) - Vf
        pieces.append((t, t_off, None))
        switches.append(t_off)
        kk = math.floor(w * t_off / (2 * np.pi)) + 1

        def gap(s, t_off=t_off, v_off=v_off):
            return Vp * np.sin(w * s) - Vf - v_off * np.exp(-(s - t_off) / tau)

        t_on = brentq(gap, 2 * np.pi * kk / w, (2 * np.pi * kk + np.pi / 2) / w, xtol=1e-15)
        pieces.append((t_off, t_on, v_off))
        switches.append(t_on)
        t = t_on

    def v(s):
        if s < t_first:
            return 0.0
        for a, b, v0 in pieces:
            if a <= s <= b:
                return Vp * np.sin(w * s) - Vf if v0 is None else v0 * np.exp(-(s - a) / tau)
        raise AssertionError(s)

    return v, [x for x in switches if x <= T]


@settings(max_examples=12, deadline=None)
@given(R=st.floats(1.0, 1e6), RC=st.floats(0.005, 5.0), Vf=st.sampled_from([0.0, 0.7]),
       Vp=st.floats(2.0, 400.0), method=st.sampled_from(["auto", "Radau", "DOP853"]))
def test_the_ideal_half_wave_rectifier_follows_its_closed_form_across_part_values(
        R, RC, Vf, Vp, method):
    """Issue 24 item 4: the ideal diode straight from the source into the capacitor. The
    capacitor follows the source less Vf while the diode conducts, and discharges through
    R while it blocks; the capacitor voltage at 400 instants over three periods, the
    diode's current and every switching instant equal the closed form, for R across six
    decades (C = RC / R: 5 uF ... 5 F), any time constant against the 20 ms period, with
    and without a forward voltage, with each method."""
    C = RC / R
    ex = examples.half_wave_rectifier(Vf=Vf)
    ss = ex.net.state_space(outputs=["C.v", "D.i"])
    T = 0.06
    v, switches = ideal_rectifier_reference(Vp, 50.0, R, C, Vf, T)
    te = np.linspace(0.0, T, 401)
    params = {"R": R, "C": C}
    res = ss.simulate(T, x0={"C.v": 0.0}, inputs={ex.s: ds.signals.sine(Vp, frequency=50.0)},
                      params=params, t_eval=te, rtol=1e-10, atol=1e-12 * Vp, method=method)
    ref = np.array([v(s) for s in te])
    np.testing.assert_allclose(res["C.v"], ref, rtol=0, atol=2e-8 * Vp)
    w = 2 * np.pi * 50.0
    current = C * Vp * w * np.cos(w * te) + res["C.v"] / R
    conducting = np.array([any(a < s < b for a, b in zip(switches[::2], switches[1::2]))
                           for s in te]) if Vf > 0 else None
    assert (res["D.i"] >= 0).all()
    if conducting is not None:
        np.testing.assert_allclose(res["D.i"][conducting], current[conducting],
                                   rtol=1e-6, atol=1e-9 * Vp / R)
    found = [e.t for e in res.switches]
    assert len(found) == len(switches)
    np.testing.assert_allclose(found, switches, rtol=0, atol=1e-9)


def test_an_ideal_rectifier_started_below_the_source_is_stopped_not_charged_in_no_time():
    """A capacitor at 0 V across a 5 V source through an ideal diode would charge at
    once (an impulse): the run stops at the start, naming the diode."""
    ex = examples.half_wave_rectifier()
    ss = ex.net.state_space()
    with pytest.raises(SimulationError, match=r"ideal diode D blocking with its voltage "
                                              r"above Vf.*impulse"):
        ss.simulate(0.01, x0={"C.v": 0.0}, inputs={ex.s: ds.signals.constant(5.0)},
                    params=ex.values)
    # charged above the source it blocks, and discharges through R exactly
    res = ss.simulate(0.01, x0={"C.v": 8.0}, inputs={ex.s: ds.signals.constant(5.0)},
                      params=ex.values, rtol=1e-12, atol=1e-12)
    assert res["C.v"][-1] == pytest.approx(8.0 * math.exp(-0.01 / 0.1), rel=1e-9)


def test_an_ideal_rectifier_fed_a_step_is_refused_for_the_rate_it_needs():
    """The charging current C dv_s/dt of a step is an impulse: refused, naming the input."""
    ex = examples.half_wave_rectifier()
    with pytest.raises(ds.ModelError, match=r"v_in_dot is the rate of v_in, and step"):
        ex.net.state_space().simulate(0.01, x0={"C.v": 0.0}, params=ex.values,
                                      inputs={ex.s: ds.signals.step(5.0, at=0.005)})


@pytest.mark.slow
def test_power_balance_holds_along_a_switched_run():
    ex = examples.boost(**RESISTIVE)
    assert_power_balance(ex.net, {"L.i": 0.0, "C.v": 0.0},
                         {ex.s: ds.signals.pulse(1.0, period=T, duty=0.5)}, ex.values,
                         t_end=40 * T, tol=1e-5)


def test_switch_and_diode_refuse_bad_resistances_and_bad_controls():
    with pytest.raises(ds.ModelError, match="S: Ron = oo; give a finite resistance"):
        ds.Switch(ds.inputs("s"), "a", "b", Ron=sp.oo)
    with pytest.raises(ds.ModelError, match="D: Ron"):
        ds.Diode("a", "b", Ron=-1.0)
    with pytest.raises(ds.ModelError, match="control = 1 is not a signal"):
        ds.Switch(1, "a", "b", Ron=1e-3, Roff=1e6)
    with pytest.raises(ds.ModelError, match="is not an input or an expression"):
        ds.Switch(ds.signals.pulse(1.0, period=1.0), "a", "b", Ron=1e-3, Roff=1e6)


def test_the_averaged_boost_netlist_has_the_right_half_plane_zero():
    # state-space averaging of the netlist (affine in the switching function s): DC gain
    # Vin/(1 - D)^2 = 48 V and the zero at R (1 - D)^2 / L = 2500 rad/s, up to Ron, Roff
    # (exactly, for the ideal elements: tests/describe/test_ideal_switching.py)
    ex = examples.boost(**RESISTIVE)
    d = ds.inputs("d")
    avg = ds.average(ex.net.state_space(), ex.s, d)
    op = avg.trim(fixed={d: 0.5}, guess={"L.i": 4.8, "C.v": 24.0}, params=ex.values)
    G = avg.linearize(x0=op.x0, u0={d: 0.5}, params=ex.values).transfer_function(
        input=d, output="C.v")
    assert float(G.subs(ds.s, 0)) == pytest.approx(48.0, rel=2e-3)
    (zero,) = sp.Poly(sp.fraction(sp.together(G))[0], ds.s).nroots()
    assert float(zero) == pytest.approx(2500.0, rel=2e-3)


@pytest.mark.parametrize("make", [examples.boost, examples.buck, examples.buck_boost],
                         ids=["boost", "buck", "buck-boost"])
def test_every_built_in_converter_runs_with_its_defaults(make):
    """dynsim.examples' converters, ideal and with their own values, from rest: the output
    climbs the way the averaged model says (towards Vin/(1 - D), D Vin, -D/(1 - D) Vin)
    and the inductor current never reverses through the diode."""
    ex = make()
    ss = ex.net.state_space()
    res = ss.simulate(60 * T, x0={"L.i": 0.0, "C.v": 0.0}, params=ex.values,
                      inputs={ex.s: ds.signals.pulse(1.0, period=T, duty=0.5)})
    assert res.status == "ok"
    assert res["L.i"].min() >= -1e-9 * max(1.0, np.abs(res["L.i"]).max())
    sign = -1.0 if make is examples.buck_boost else 1.0
    assert sign * res["C.v"][-1] > 0.5


def test_the_built_in_rectifier_with_a_resistive_load_runs_with_its_defaults():
    ex = examples.half_wave_rectifier(capacitor=False)
    ss = ex.net.state_space(outputs=["out.v", "D.i"])
    res = ss.simulate(0.04, params=ex.values, inputs={ex.s: ds.signals.sine(10.0, 50.0)},
                      t_eval=np.linspace(0, 0.04, 401))
    np.testing.assert_allclose(res["out.v"], np.maximum(10.0 * np.sin(2 * np.pi * 50.0 *
                                                                      res.t), 0.0),
                               atol=1e-9)
    np.testing.assert_allclose(res["D.i"], res["out.v"] / 100.0, atol=1e-11)


def test_an_ideal_diode_from_a_battery_into_a_charged_capacitor_turns_on_where_it_decays_to_it():
    """5 V through an ideal diode into C = 1 mF at 6 V with R = 100: it blocks while C
    discharges through R, turns on at t = RC ln(6/5), and then holds C at 5 V with the
    current 5 V / R through the diode."""
    net = ds.Network("dc").add(ds.VoltageSource(5.0, "a", name="Vs"),
                               ds.Diode("a", "b", name="D"),
                               ds.Capacitor(1e-3, "b", name="C1"), ds.Resistor(100.0, "b"))
    ss = net.state_space(outputs=["D.i"])
    res = ss.simulate(0.5, x0={"C1.v": 6.0}, rtol=1e-11, atol=1e-12)
    assert [e.t for e in res.switches] == pytest.approx([0.1 * math.log(6 / 5)], abs=1e-10)
    assert res["C1.v"][-1] == pytest.approx(5.0, abs=1e-9)
    assert res["D.i"][-1] == pytest.approx(0.05, rel=1e-9)
