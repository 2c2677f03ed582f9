"""Ideal switching is decided by the topology and the signs of the part values, never by
their magnitudes (issue 24, item 4).

A boost or buck netlist with numeric L, C, R across six decades must derive exactly the
model its symbolic twin gives with those values substituted (the same modes, the same
laws), and its periodic steady state must satisfy the converters' exact balances
(Erickson and Maksimovic, Fundamentals of Power Electronics, ch. 2): the inductor's
volt-second balance gives mean(v_C) = D Vin for the buck and mean((1 - s) v_C) = Vin for
the boost in continuous conduction, the capacitor's charge balance mean(i_C) = 0, and the
averaged model's Vin/(1 - D) holds within the ripple. A mode that would put a capacitor
across a varying source through ideal elements is refused by name (seeds review F19:
the ideal bridge gave f = [nan] silently); the resistive bridge converges to the ideal
one's exact ripple as Ron -> 0.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

import dynsim as ds
from dynsim import examples

VIN = 12.0
decade = st.floats(min_value=-6.0, max_value=0.0)


def numeric_converter(kind: str, L: float, C: float, R: float) -> ds.Network:
    """The examples' boost or buck netlist with numbers for L, C, R, Vin."""
    s = ds.inputs("s")
    parts = [ds.VoltageSource(VIN, "in", name="Vin")]
    if kind == "boost":
        parts += [ds.Inductor(L, "in", "sw", name="L"), ds.Switch(s, "sw", "ground", name="S"),
                  ds.Diode("sw", "out", name="D")]
    else:
        parts += [ds.Switch(s, "in", "sw", name="S"), ds.Diode("ground", "sw", name="D"),
                  ds.Inductor(L, "sw", "out", name="L")]
    parts += [ds.Capacitor(C, "out", name="C"), ds.Resistor(R, "out", name="R")]
    return ds.Network(kind).add(*parts)


@pytest.fixture(scope="module")
def symbolic():
    """The examples' symbolic boost and buck, derived once: kind -> (example, model)."""
    out = {}
    for kind, make in (("boost", examples.boost), ("buck", examples.buck)):
        ex = make()
        out[kind] = (ex, ex.net.state_space())
    return out


def rates(ss, at: dict, s: int, values: dict | None = None) -> list:
    """The model's rates at a state (by name), exactly (rationals in, rationals out)."""
    sub = {x: sp.Rational(at[n]) for x, n in zip(ss.states, ss.state_names, strict=True)}
    sub.update({u: s for u in ss.inputs})
    return [sp.nsimplify(sp.sympify(e).xreplace(sub).xreplace(values or {}))
            for e in ss.f]


def exact_values(ex, L, C, R) -> dict:
    by = {p.name: p for p in ex.values}
    return {by["L"]: sp.Rational(repr(L)), by["C"]: sp.Rational(repr(C)),
            by["R"]: sp.Rational(repr(R)), by["V_in"]: sp.Rational(repr(VIN))}


def check_same_model(symbolic, kind, L, C, R):
    ex, ref = symbolic[kind]
    ss = numeric_converter(kind, L, C, R).state_space()
    assert ss.state_names == ref.state_names == ["L.i", "C.v"]
    values = exact_values(ex, L, C, R)
    # continuous conduction, discontinuous conduction (i = 0, output above / below the
    # source), both switch modes
    for at in ({"L.i": 2, "C.v": 20}, {"L.i": 0, "C.v": 20}, {"L.i": 0, "C.v": 5},
               {"L.i": sp.Rational(1, 1000), "C.v": sp.Rational(3, 2)}):
        for s in (0, 1):
            assert rates(ss, at, s) == rates(ref, at, s, values), (kind, at, s)


@pytest.mark.parametrize("kind", ["boost", "buck"])
def test_the_issue_values_derive_the_symbolic_twins_model_exactly(symbolic, kind):
    """L = 10 uH, C = 100 uF, R = 100 was refused ("D can never be conducting")."""
    check_same_model(symbolic, kind, 10e-6, 100e-6, 100.0)


@settings(max_examples=4, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(kind=st.sampled_from(["boost", "buck"]), a=decade, b=decade,
       c=st.floats(min_value=-1.0, max_value=5.0))
@pytest.mark.slow
def test_numeric_part_values_across_six_decades_give_the_symbolic_model(symbolic, kind, a,
                                                                         b, c):
    check_same_model(symbolic, kind, 10.0**a, 10.0**b, 10.0**c)


def steady(symbolic, kind, L, C, R, D):
    """The periodic steady state on a grid with a node at the switching instant D T, for
    a period short against L/R, sqrt(L C) and R C (continuous conduction, small ripple)."""
    ex, ss = symbolic[kind]
    T = 0.02 * min(L / R, np.sqrt(L * C), R * C)
    by = {p.name: p for p in ex.values}
    params = {by["L"]: L, by["C"]: C, by["R"]: R, by["V_in"]: VIN}
    v = VIN * D if kind == "buck" else VIN / (1 - D)
    i = v / R if kind == "buck" else v / (R * (1 - D))
    grid = np.linspace(0.0, T, 4001)
    pss = ss.periodic_steady_state(T, guess={"L.i": i, "C.v": v}, params=params,
                                   inputs={ex.s: ds.signals.pulse(1.0, period=T, duty=D)},
                                   t_eval=grid)
    return pss.trajectory, grid, T


def check_balances(symbolic, kind, L, C, R, D):
    """Over one period of the steady state, L (i(T) - i(0))/T is the mean inductor voltage
    and C (v(T) - v(0))/T the mean capacitor current (0 up to the shooting's residual):
    the buck's mean(v_L) = D Vin - mean(v_C), mean(i_C) = mean(i_L) - mean(v_C)/R; the
    boost's mean(v_L) = Vin - mean_off(v_C), mean(i_C) = mean_off(i_L) - mean(v_C)/R, each
    integral taken on its own side of the switching instant (the grid has a node there)."""
    tr, grid, T = steady(symbolic, kind, L, C, R, D)
    vC, iL = tr["C.v"], tr["L.i"]
    assert iL.min() > 0  # continuous conduction
    k = round(D * (len(grid) - 1))

    def mean(y, part=slice(None)):
        return np.trapezoid(y[part], grid[part]) / T

    off = slice(k, None)
    vL, iC = L * (iL[-1] - iL[0]) / T, C * (vC[-1] - vC[0]) / T
    if kind == "buck":
        assert D * VIN - mean(vC) == pytest.approx(vL, abs=1e-7 * VIN)
        assert mean(iL) - mean(vC) / R == pytest.approx(iC, abs=1e-7 * mean(iL))
    else:
        assert VIN - mean(vC, off) == pytest.approx(vL, abs=1e-7 * VIN)
        assert mean(iL, off) - mean(vC) / R == pytest.approx(iC, abs=1e-7 * mean(iL))
        # the averaged model's Vin/(1 - D), within the ripple V D T/(R C)
        ripple = VIN / (1 - D) * D * T / (R * C)
        assert abs(mean(vC) - VIN / (1 - D)) <= ripple
    # the shooting's residual is small: the closed forms hold to it
    assert abs(vL) <= 1e-5 * VIN


@pytest.mark.parametrize("kind", ["boost", "buck"])
def test_the_issue_values_keep_the_converters_balances(symbolic, kind):
    check_balances(symbolic, kind, 10e-6, 100e-6, 100.0, 0.5)


@settings(max_examples=30, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(kind=st.sampled_from(["boost", "buck"]), a=decade, b=decade,
       q=st.floats(-0.5, 1.0), D=st.sampled_from([0.25, 0.5, 0.75]))
# (refused as having a Floquet multiplier at 1, judged on J's singular values, which the
# states' units scale: L = 1 H, C = 1 uF, R = 1000)
@example(kind="boost", a=0.0, b=-6.0, q=0.0, D=0.5)
def test_the_steady_state_keeps_the_balances_across_six_decades(symbolic, kind, a, b, q, D):
    """L and C over six decades each; R = 10^q sqrt(L/C) keeps the time constants L/R,
    sqrt(L C), R C within a factor 100 of each other, so that one period short against the
    fastest still moves the slowest (a Floquet multiplier within 1e-6 of 1 would be refused
    as no isolated steady state)."""
    L, C = 10.0**a, 10.0**b
    check_balances(symbolic, kind, L, C, 10.0**q * np.sqrt(L / C), D)


# -- a capacitor across a varying source through ideal diodes ----------------------------

def bridge(**diode):
    C, R = ds.parameters("C R")
    vs = ds.inputs("v_s")
    net = ds.Network("bridge").add(
        ds.VoltageSource(vs, "p", "n", name="Vs"),
        ds.Diode("p", "out", name="D1", **diode), ds.Diode("n", "out", name="D2", **diode),
        ds.Diode("ground", "p", name="D3", **diode),
        ds.Diode("ground", "n", name="D4", **diode),
        ds.Capacitor(C, "out", name="C"), ds.Resistor(R, "out", name="R"))
    return net, C, R, vs


def ideal_bridge_extremes(Vp, f, R, C) -> tuple[float, float]:
    """The ideal bridge's periodic solution: the capacitor follows |v_s| up to the peak Vp
    and beyond it until the diodes' current C v' + v/R falls to 0 (omega t_off = pi -
    atan(omega R C)), then discharges through R until |v_s| reaches it again."""
    w, tau = 2 * np.pi * f, R * C
    th_off = np.pi - np.arctan(w * tau)
    v_off = Vp * np.sin(th_off)

    def gap(th):
        return Vp * abs(np.sin(th)) - v_off * np.exp(-(th - th_off) / (w * tau))

    th_on = brentq(gap, np.pi + 1e-12, 1.5 * np.pi)
    return Vp, Vp * abs(np.sin(th_on))


def extreme(ss, x0, inputs, params, t, y, pick) -> float:
    """The extreme (``pick``: np.max or np.min) of the state y near the grid point where
    it has it, from the dense output on a grid 1000 times finer around that point (not
    from the output points)."""
    k = int(np.argmax(y) if pick is np.max else np.argmin(y))
    lo, hi = t[max(k - 1, 0)], t[min(k + 1, len(t) - 1)]
    res = ss.simulate((t[0], hi), x0=x0, inputs=inputs, params=params,
                      t_eval=np.linspace(lo, hi, 2001), rtol=1e-12, atol=1e-12)
    return float(pick(res[ss.state_names[0]]))


@pytest.mark.slow  # (22 s: the longest of make test's; make test-slow and CI run it)
@settings(max_examples=10, deadline=None)
@given(R=st.floats(1.0, 1e6), RC=st.floats(0.004, 2.0), Vp=st.floats(1.0, 400.0),
       method=st.sampled_from(["auto", "Radau", "DOP853"]))
def test_the_ideal_bridge_with_a_capacitor_filter_has_the_closed_form_ripple(R, RC, Vp,
                                                                              method):
    """Seeds review F19 (the model was f = [nan], silently; then refused by name): the
    ideal bridge into C || R. Its diodes conduct in pairs (D1, D4 while v_s > 0), each pair
    turning on where |v_s| meets the capacitor and off where C |v_s|' + v/R falls to 0,
    the two of a pair at the same instant; the capacitor's value at every turn-off and
    turn-on, alternately, equals the closed form's Vp sin(pi - atan(omega R C)) and its
    bottom (ideal_bridge_extremes) to 1e-9, for
    R over six decades (C = RC / R) and any time constant against the 10 ms half
    period."""
    net, C, R_, vs = bridge()
    ss = net.state_space(outputs=["C.v"])
    _, bottom = ideal_bridge_extremes(Vp, 50.0, R, RC / R)
    v_off = Vp * np.sin(np.pi - np.arctan(2 * np.pi * 50.0 * RC))  # (at each turn-off)
    res = ss.simulate(0.1, x0={"C.v": 0.0}, inputs={vs: ds.signals.sine(Vp, 50.0)},
                      params={C: RC / R, R_: R}, rtol=1e-11, atol=1e-12 * Vp, method=method)
    assert res.status == "ok"
    sw = [(e.t, e.name, e.before["C.v"]) for e in res.switches]
    pairs = {("diode D1", "diode D4"), ("diode D2", "diode D3")}
    assert len(sw) % 2 == 0 and len(sw) >= 8
    for (t1, n1, v1), (t2, n2, v2) in zip(sw[::2], sw[1::2]):
        assert t1 == t2 and tuple(sorted((n1, n2))) in pairs
        assert v1 == v2 and min(abs(v1 - v_off), abs(v1 - bottom)) <= 1e-9 * Vp
    assert [abs(v - v_off) <= 1e-9 * Vp for _, _, v in sw[::2]] == \
        [True, False] * (len(sw) // 4) + [True] * (len(sw) // 2 % 2)


@pytest.mark.slow  # the 16-mode resistive bridge compiles for a minute on a cold cache
@pytest.mark.xfail(raises=(ds.SimulationError, ds.ModelError), strict=False, reason=(
    "known defect, recorded on issue 24: over the source's period (the period check now "
    "refuses T = 0.01, half of it), one of the Ron values stops, failing closed, with "
    "'the motion on the switching surface (-1/2)*C.v + (1/2)*v_s = 0 ... cannot be "
    "decided' at t = 0.0051"))
def test_the_resistive_bridge_converges_to_the_ideal_bridges_exact_ripple():
    """0.828166 V for 10 V at 50 Hz, R = 100, C = 1 mF (seeds review F19); the resistive
    diodes' error falls with Ron."""
    Ron = ds.parameters("R_on")
    net, C, R, vs = bridge(Ron=Ron, Roff=1e9)
    ss = net.state_space()
    top, bottom = ideal_bridge_extremes(10.0, 50.0, 100.0, 1e-3)
    assert top - bottom == pytest.approx(0.828166, abs=1e-6)
    # the source's period (the state repeats each half period too, which the period
    # check cannot see through the diodes: it asks for a multiple of the input's)
    grid = np.linspace(0.0, 0.02, 2001)
    inputs = {vs: ds.signals.sine(10.0, 50.0)}
    errors = []
    for r in (1e-3, 1e-4, 1e-5):
        params = {C: 1e-3, R: 100.0, Ron: r}
        pss = ss.periodic_steady_state(0.02, guess={"C.v": 9.5}, params=params, inputs=inputs,
                                       t_eval=grid, rtol=1e-12, atol=1e-12)
        v = pss.trajectory["C.v"]
        x0 = pss.state
        hi = extreme(ss, x0, inputs, params, grid, v, np.max)
        lo = extreme(ss, x0, inputs, params, grid, v, np.min)
        errors.append(abs((hi - lo) - (top - bottom)))
    assert errors[2] < errors[1] < errors[0]
    assert errors[2] < 1e-5


def test_a_joined_model_that_would_be_nan_everywhere_is_refused(monkeypatch):
    """The backstop: with the capacitor's following mode and the floating island's
    leakage limit switched off, the ideal bridge's joined law is NaN at every state (F19's
    f = [nan]), which join_modes refuses."""
    from dynsim.describe.network import modes

    monkeypatch.setattr(modes, "_following", lambda *args: None)
    monkeypatch.setattr(modes, "_floating", lambda *args: None)
    net, *_ = bridge()
    with pytest.raises(ds.ModelError, match=r"bridge: the rate of C.v has no consistent mode "
                                            r"at any state .*loop of voltage sources.*more"):
        net.state_space(outputs=["C.v"])
