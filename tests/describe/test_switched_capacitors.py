"""Ideal switches that join capacitors: the jump at the closing (issue 24, item 4).

An ideal switch closing across capacitors at different voltages (or across a battery, or
shorting one) moves charge in no time. What the impulse cannot change is the charge on
each cut-set it does not cross: joining C1 at v1 to C2 at v2 gives both
v+ = (C1 v1 + C2 v2) / (C1 + C2) and dissipates C1 C2 (v1 - v2)^2 / (2 (C1 + C2)) whatever
the switch's resistance (the two-capacitor paradox; the ideal switch is the limit
Ron -> 0 of a resistive one, modes._joined). While closed the joined voltages are one.
Checked against these closed forms at part values across six decades, against the
stage's exact recurrence, and against a resistive switch with Ron -> 0 (the project's
second method, no jump at all).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import dynsim as ds
from dynsim import examples
from tests.helpers import switched_capacitor_stage

decade = st.floats(min_value=-6.0, max_value=0.0)
volts = st.floats(min_value=-10.0, max_value=10.0)
slow = settings(max_examples=12, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])


def sharing(Ron=0):
    """C1 (discharged by R through its own resistor) joined to C2 by S1 (input s)."""
    s = ds.inputs("s")
    C1, C2, R = ds.parameters("C1 C2 R")
    net = ds.Network("share").add(ds.Capacitor(C1, "a", name="C1"),
                                  ds.Resistor(R, "a", name="R1"),
                                  ds.Switch(s, "a", "b", name="S1", Ron=Ron),
                                  ds.Capacitor(C2, "b", name="C2"))
    return net, s, (C1, C2, R)


@pytest.fixture(scope="module")
def joined():
    net, s, p = sharing()
    return net.state_space(outputs=["S1.i", "C1.energy", "C2.energy"]), s, p


def test_the_joined_model_carries_the_charge_sharing_at_the_closing(joined):
    ss, s, (C1, C2, R) = joined
    assert ss.state_names == ["C1.v", "C2.v"]
    (ev,) = ss.events
    assert ev.name == "S1 closes" and ev.direction == 1 and ev.at_start
    assert sp.simplify(ev.expression - (s - sp.Rational(1, 2))) == 0
    v1, v2 = ss.states
    share = (C1 * v1 + C2 * v2) / (C1 + C2)
    assert {str(k) for k in ev.reset} == {"C1.v", "C2.v"}
    for value in ev.reset.values():
        assert sp.simplify(value - share) == 0
    # closed, the two are one capacitor C1 + C2 discharged through R
    closed = {s: 1}
    assert sp.simplify(ss.f[0].subs(closed) + v1 / (R * (C1 + C2))) == 0
    assert sp.simplify(ss.f[1].subs(closed) - ss.f[0].subs(closed)) == 0
    assert "event S1 closes: where s - 1/2 rises through 0" in str(ss)


@slow
@given(decade, decade, decade, volts, volts)
@example(-6.0, 0.0, -3.0, 4.0, 0.0)
@example(0.0, -6.0, 0.0, -10.0, 10.0)
def test_joining_conserves_the_charge_and_dissipates_the_paradox_energy(joined, c1, c2, r,
                                                                        v1, v2):
    ss, s, (C1, C2, R) = joined
    vals = {C1: 10.0**c1, C2: 10.0**c2, R: 10.0**(r + 3)}
    tau = vals[R] * vals[C1]
    at = 0.5 * tau
    res = ss.simulate((0, 2 * tau), x0={"C1.v": v1, "C2.v": v2},
                      inputs={s: ds.signals.step(1.0, at=at)}, params=vals,
                      rtol=1e-10, atol=1e-12)
    assert res.status == "ok", res.message
    (ev,) = [e for e in res.events if e.name == "S1 closes"]
    assert ev.t == pytest.approx(at, rel=1e-12)
    # before: C1 alone through R, C2 holding its charge
    b1 = v1 * math.exp(-at / tau)
    assert ev.before["C1.v"] == pytest.approx(b1, rel=1e-8, abs=1e-10)
    assert ev.before["C2.v"] == pytest.approx(v2, rel=1e-12, abs=1e-12)
    q = vals[C1] * ev.before["C1.v"] + vals[C2] * ev.before["C2.v"]
    after = q / (vals[C1] + vals[C2])
    scale = max(abs(v1), abs(v2), 1e-9)
    assert abs(ev.after["C1.v"] - after) <= 1e-12 * scale
    assert abs(ev.after["C2.v"] - after) <= 1e-12 * scale
    lost = (vals[C1] * vals[C2] / (2 * (vals[C1] + vals[C2]))
            * (ev.before["C1.v"] - ev.before["C2.v"]) ** 2)
    energy = sum(vals[C] * ev.before[f"{n}.v"] ** 2 / 2 for C, n in ((C1, "C1"), (C2, "C2")))
    kept = (vals[C1] + vals[C2]) * after**2 / 2
    assert energy - kept == pytest.approx(lost, rel=1e-9, abs=1e-15 * max(energy, 1e-300))
    # after: the two as one capacitor through R, read off the dense output
    tc = vals[R] * (vals[C1] + vals[C2])
    t = np.linspace(at * (1 + 1e-9), 2 * tau, 7)
    exact = after * np.exp(-(t - at) / tc)
    for name in ("C1.v", "C2.v"):
        assert np.max(np.abs(res.at(t, name) - exact)) <= 1e-8 * scale + 1e-10  # atol


def test_a_switch_closed_from_the_start_joins_the_capacitors_at_t0(joined):
    ss, s, (C1, C2, R) = joined
    vals = {C1: 1e-6, C2: 3e-6, R: 1e3}
    res = ss.simulate((0, 1e-3), x0={"C1.v": 4.0, "C2.v": 0.0}, inputs={s: 1.0},
                      params=vals, rtol=1e-10, atol=1e-12)
    assert res.status == "ok"
    (ev,) = res.events
    assert ev.t == 0.0 and ev.before == {"C1.v": 4.0, "C2.v": 0.0}
    assert ev.after["C1.v"] == pytest.approx(1.0, rel=1e-14)
    assert res["C2.v"][0] == pytest.approx(1.0, rel=1e-14)
    assert res["C1.v"][-1] == pytest.approx(math.exp(-1e-3 / 4e-3), rel=1e-8)
    # consistent voltages at the start: nothing to record
    res = ss.simulate((0, 1e-3), x0={"C1.v": 2.0, "C2.v": 2.0}, inputs={s: 1.0},
                      params=vals, rtol=1e-10, atol=1e-12)
    assert res.events == []


def test_a_capacitor_switched_onto_a_battery_takes_its_voltage_and_one_shorted_falls_to_0():
    s = ds.inputs("s")
    V, R, C = ds.parameters("V R C")
    onto = ds.Network("charge").add(ds.VoltageSource(V, "a", name="V1"),
                                    ds.Switch(s, "a", "b", name="S1"),
                                    ds.Capacitor(C, "b", name="C1"), ds.Resistor(R, "b"))
    ss = onto.state_space()
    (ev,) = ss.events
    assert sp.simplify(next(iter(ev.reset.values())) - V) == 0
    res = ss.simulate((0, 3), x0={"C1.v": 0.0}, params={V: 2.0, R: 1.0, C: 1.0},
                      inputs={s: ds.signals.pulse(1.0, period=2, duty=0.5, at=0.5)})
    assert [e.t for e in res.events] == [0.5, 2.5]
    assert res.events[0].after["C1.v"] == 2.0
    assert res.events[1].before["C1.v"] == pytest.approx(2 * math.exp(-1), rel=1e-6)
    shorted = ds.Network("dump").add(ds.VoltageSource(V, "a", name="V1"),
                                     ds.Resistor(R, "a", "b"),
                                     ds.Capacitor(C, "b", name="C1"),
                                     ds.Switch(s, "b", name="S1"))
    ss = shorted.state_space(outputs=["S1.i"])
    (ev,) = ss.events
    assert list(ev.reset.values()) == [0]
    assert sp.simplify(ss.outputs["S1.i"].subs(s, 1) - V / R) == 0


@pytest.fixture(scope="module")
def stage():
    """dynsim.examples.switched_capacitor(), with the load current as an output."""
    ex = examples.switched_capacitor()
    by_name = {p.name: p for p in ex.values}
    return (ex.net.state_space(outputs=["R.i"]), ex.s,
            tuple(by_name[n] for n in ("V_in", "C1", "C2", "R")))


@slow
@given(decade, decade)
@example(-6.0, 0.0)
@example(0.0, -6.0)
def test_a_switched_capacitor_stage_follows_its_exact_recurrence(stage, c1, c2):
    ss, (s1, s2), (V, C1, C2, R) = stage
    T, n = 1e-3, 12
    vals = {V: 5.0, C1: 10.0**c1, C2: 10.0**c2, R: 1e-3 / 10.0**c2}  # R C2 = T
    res = ss.simulate((0, n * T), x0={"C1.v": 0.0, "C2.v": 0.0}, params=vals,
                      inputs={s1: ds.signals.pulse(1.0, period=T, duty=0.4),
                              s2: ds.signals.pulse(1.0, period=T, duty=0.4, at=T / 2)},
                      t_eval=[k * T for k in range(1, n + 1)], rtol=1e-10, atol=1e-12)
    assert res.status == "ok", res.message
    assert len(res.events) == 2 * n
    exact = switched_capacitor_stage(5.0, vals[C1], vals[C2], vals[R], T, n)
    assert np.max(np.abs(np.asarray(res["C2.v"]) - exact)) <= 1e-8 * 5.0
    # the load current is the output voltage over R at every point
    assert np.allclose(res["R.i"], np.asarray(res["C2.v"]) / vals[R], rtol=1e-12, atol=0)


def test_the_ideal_switch_is_the_limit_of_a_resistive_one():
    """A switch with Ron > 0 and Roff = inf has no jump (its own netlist per mode, the
    charge flowing through Ron): with Ron = 1e-7 R it meets the ideal run to ~Ron/R."""
    vals_of = {}
    runs = []
    for Ron in (0, 1e-4):
        net, s, (C1, C2, R) = sharing(Ron=Ron)
        ss = net.state_space()
        assert bool(ss.events) == (Ron == 0)
        vals_of = {C1: 1e-6, C2: 2e-6, R: 1e3}
        runs.append(ss.simulate((0, 3e-3), x0={"C1.v": 3.0, "C2.v": -1.0},
                                inputs={s: ds.signals.step(1.0, at=1e-3)}, params=vals_of,
                                t_eval=[1.5e-3, 2e-3, 3e-3], rtol=1e-10, atol=1e-12))
    ideal, resistive = runs
    for name in ("C1.v", "C2.v"):
        assert np.allclose(ideal[name], resistive[name], rtol=0, atol=1e-6)


def test_the_jump_follows_the_model_into_other_states_parameters_and_loops(joined):
    ss, s, (C1, C2, R) = joined
    vals = {C1: 1e-6, C2: 3e-6, R: 1e3}
    x0 = {"C1.v": 4.0, "C2.v": 0.0}
    inputs = {s: ds.signals.pulse(1.0, period=4e-3, duty=0.5, at=1e-3)}
    kw = dict(params=vals, rtol=1e-10, atol=1e-12, t_eval=[2e-3, 4e-3, 6e-3, 8e-3])
    ref = ss.simulate((0, 8e-3), x0=x0, inputs=inputs, **kw)
    v1, v2 = ss.states
    charges = ss.in_states([("q1", C1 * v1), ("q2", C2 * v2)])
    assert [e.name for e in charges.events] == ["S1 closes"]
    got = charges.simulate((0, 8e-3), x0={"q1": 4e-6, "q2": 0.0}, inputs=inputs,
                           **{**kw, "atol": 1e-18})  # (charges of microcoulombs)
    assert np.allclose(np.asarray(got["q1"]) / 1e-6, ref["C1.v"], rtol=1e-8, atol=1e-10)
    assert np.allclose(np.asarray(got["q2"]) / 3e-6, ref["C2.v"], rtol=1e-8, atol=1e-10)
    fixed = ss.subs(vals)
    assert not fixed.events[0].reset[v1].free_symbols & {C1, C2}
    again = fixed.simulate((0, 8e-3), x0=x0, inputs=inputs, rtol=1e-10, atol=1e-12,
                           t_eval=kw["t_eval"])
    assert np.allclose(again["C2.v"], ref["C2.v"], rtol=1e-12, atol=1e-14)
    loop = ds.interconnect({"plant": ss}, inputs={"gate": "plant.s"})
    assert [e.name for e in loop.events] == ["plant: S1 closes"]
    gate = next(u for u in loop.inputs if u.name == "gate")
    closed = loop.simulate((0, 8e-3), x0={"C1.v": 4.0, "C2.v": 0.0},
                           inputs={gate: inputs[s]}, **kw)
    assert np.allclose(closed["C2.v"], ref["C2.v"], rtol=1e-12, atol=1e-14)


def test_equilibria_trim_and_linearize_see_the_closed_switch_join_the_capacitors(joined):
    ss, s, (C1, C2, R) = joined
    closed = ss.equilibria(inputs={s: 1})
    assert len(closed) == 1 and not closed.free[0]
    assert all(v == 0 for v in closed[0].values())
    opened = ss.equilibria(inputs={s: 0})  # open, C2 keeps whatever charge it holds
    assert len(opened) == 1 and [str(x) for x in opened.free[0]] == ["C2.v"]
    with pytest.raises(ds.ModelError, match="S1 closes holds where s - 1/2 > 0.*give its "
                                            "input a value"):
        ss.equilibria()
    vals = {C1: 1e-6, C2: 3e-6, R: 1e3}
    op = ss.trim(fixed={s: 1}, guess={"C1.v": 1.0, "C2.v": 2.0}, params=vals)
    assert all(abs(v) < 1e-9 for v in op.x0.values()) and len(op.x0) == 2
    with pytest.raises(ds.ModelError, match="linearize that mode's own model"):
        ss.linearize(x0={"C1.v": 0, "C2.v": 0}, u0={s: 1}, params=vals)
    lin = ss.linearize(x0={"C1.v": 0, "C2.v": 0}, u0={s: 0}, params=vals)
    assert sorted(np.linalg.eigvals(np.array(lin.A, dtype=float))) == \
        pytest.approx([-1000.0, 0.0])


def test_what_would_lose_the_jump_is_refused_by_name(joined):
    ss, s, (C1, C2, R) = joined
    vals = {C1: 1e-6, C2: 3e-6, R: 1e3}
    with pytest.raises(ds.ModelError, match="average: the model carries events of its own "
                                            r"\(S1 closes\)"):
        ds.average(ss, s, 0.5)
    with pytest.raises(ds.ModelError, match="expm.*events of its own"):
        ss.simulate((0, 1e-3), x0={"C1.v": 1.0}, inputs={s: 1.0}, params=vals, method="expm")
    with pytest.raises(ds.ModelError, match="sensitivities of a model with events of its "
                                            "own"):
        ds.sensitivities(ss, (0, 1e-3), x0={"C1.v": 1.0}, inputs={s: 1.0}, params=vals,
                         wrt=[R])
    with pytest.raises(ValueError, match="at_start=True cannot be terminal"):
        ds.Event(s - 1, terminal=True, at_start=True)
