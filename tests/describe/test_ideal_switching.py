"""Ideal switches and diodes: each mode is a netlist of its own (describe/network/modes.py).

The per-mode laws are compared exactly with the course notes' boost converter (example
2.3.13: switch closed, L i' = Vin and C v' = -v/R; switch open, L i' = Vin - v and
C v' = i - v/R) and with discontinuous conduction (both off: i = 0 held by Kirchhoff's
current law). The joined model must pick the mode complementarity gives (an ideal diode
conducts with i >= 0 at v = Vf, blocks with i = 0 at v <= Vf), and refuse, naming the
parts, what ideal elements cannot do (an impulse: an inductor current with no path, a
source shorted); a switch that shorts a capacitor discharges it at its closing.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from dynsim import examples

T = 5e-5


def law(ss, **at):
    """The model's rates at a state (by state name) and input values, as numbers."""
    sub = {x: at[n] for x, n in zip(ss.states, ss.state_names) if n in at}
    sub.update({u: at[u.name] for u in ss.inputs if u.name in at})
    return [sp.sympify(e).xreplace(sub) for e in ss.f]


def test_each_mode_of_the_boost_has_the_notes_equations_exactly():
    ex = examples.boost()
    L, C, R, Vin = ex.values
    closed = ex.net.in_mode(S="closed", D="blocking").state_space()
    i, v = closed.states
    assert closed.state_names == ["L.i", "C.v"]
    assert sp.simplify(closed.f[0] - Vin / L) == 0
    assert sp.simplify(closed.f[1] + v / (R * C)) == 0
    opened = ex.net.in_mode(S="open", D="conducting").state_space()
    i, v = opened.states
    assert sp.simplify(opened.f[0] - (Vin - v) / L) == 0
    assert sp.simplify(opened.f[1] - (i - v / R) / C) == 0
    # both off: the inductor hangs between the source and the open elements, so KCL
    # fixes its current at 0 and it is no state of this mode
    dcm = ex.net.in_mode(S=False, D=False).state_space(outputs=["L.i", "sw.v", "D.v"])
    assert dcm.state_names == ["C.v"]
    v = dcm.states[0]
    assert dcm.outputs["L.i"] == 0
    assert sp.simplify(dcm.outputs["sw.v"] - Vin) == 0  # no current: no drop across L
    assert sp.simplify(dcm.outputs["D.v"] - (Vin - v)) == 0


def test_the_switched_boost_takes_the_mode_complementarity_gives():
    ex = examples.boost()
    ss = ex.net.state_space()
    assert ss.state_names == ["L.i", "C.v"]
    val = {p.name: x for p, x in ex.values.items()}
    L, C, R, Vin = val["L"], val["C"], val["R"], val["V_in"]

    def rates(**at):
        out = law(ss, **at)
        return [float(sp.sympify(e).subs({p: x for p, x in ex.values.items()})) for e in out]

    # closed: the diode blocks (v_D = -v < 0)
    assert rates(s=1, **{"L.i": 2.0, "C.v": 20.0}) == pytest.approx([Vin / L, -20 / (R * C)])
    # open with current: the diode conducts
    assert rates(s=0, **{"L.i": 2.0, "C.v": 20.0}) == pytest.approx(
        [(Vin - 20) / L, (2.0 - 20 / R) / C])
    # open, no current, output above the input: the diode blocks and i stays at 0
    assert rates(s=0, **{"L.i": 0.0, "C.v": 20.0}) == pytest.approx([0.0, -20 / (R * C)])
    # open, no current, output below the input: the diode starts conducting
    assert rates(s=0, **{"L.i": 0.0, "C.v": 5.0}) == pytest.approx(
        [(Vin - 5) / L, -5 / (R * C)])


def test_discontinuous_conduction_holds_the_inductor_current_at_exactly_zero():
    ex = examples.boost()
    L = next(p for p in ex.values if p.name == "L")
    ss = ex.net.state_space(outputs=["D.i", "D.v"])
    res = ss.simulate(40 * T, x0={"L.i": 0.0, "C.v": 12.0}, params={**ex.values, L: 20e-6},
                      inputs={ex.s: ds.signals.pulse(1.0, period=T, duty=0.3)},
                      rtol=1e-9, atol=1e-12)
    assert res.status == "ok"
    i = res["L.i"]
    # never a reverse current: the crossing is located to the tolerance, and then held
    assert i.min() >= -1e-9 * i.max()
    held = np.isclose(i, 0.0, atol=1e-9 * i.max()) & (res.t > T)
    assert held.mean() > 0.1  # part of every period in discontinuous conduction
    assert np.all(res["D.v"][held] <= 1e-9)  # blocking: at or below Vf = 0


def test_a_forward_voltage_and_on_resistance_enter_the_conducting_mode():
    ex = examples.boost(Vf=sp.Rational(7, 10), Ron=sp.Rational(1, 20))  # Roff = inf: ideal
    L, C, R, Vin = ex.values
    m = ex.net.in_mode(S="open", D="conducting").state_space(outputs=["D.v", "D.i"])
    i, v = m.states
    assert sp.simplify(m.f[0] - (Vin - sp.Rational(7, 10) - i / 20 - v) / L) == 0
    assert sp.simplify(m.f[0].subs(i, 0) - (Vin - sp.Rational(7, 10) - v) / L) == 0
    assert sp.simplify(m.outputs["D.v"] - (sp.Rational(7, 10) + i / 20)) == 0
    closed = ex.net.in_mode(S="closed", D="blocking").state_space()
    assert sp.simplify(closed.f[0] - (Vin - closed.states[0] / 20) / L) == 0


def test_an_ideal_rectifier_with_a_resistive_load_is_max_of_the_input_exactly():
    ex = examples.half_wave_rectifier(capacitor=False)
    ss = ex.net.state_space(outputs=["out.v", "D.i", "D.v"])
    assert ss.state_names == []  # no reactive part: the outputs are laws of the input
    v, R = ex.s, next(iter(ex.values))
    for x in (-3.0, -0.25, 0.25, 2.0):
        assert float(ss.outputs["out.v"].subs(v, x)) == max(x, 0.0)
        assert float(ss.outputs["D.v"].subs(v, x)) == min(x, 0.0)
        assert sp.simplify(ss.outputs["D.i"].subs(v, x) - max(x, 0.0) / R) == 0
    ex = examples.half_wave_rectifier(capacitor=False, Vf=0.7)
    ss = ex.net.state_space(outputs=["out.v"])
    for x in (-1.0, 0.5, 0.7, 2.0):
        assert float(ss.outputs["out.v"].subs(ex.s, x)) == pytest.approx(max(x - 0.7, 0.0),
                                                                       abs=1e-15)


def test_outputs_named_by_a_mapping_keep_the_users_names_as_on_the_resistive_path():
    """{"vout": "out.v"} publishes "vout" (the law of out.v), for ideal and resistive
    diodes alike; a quantity a mode does not define is named with its source."""
    for Ron in (0, 1e-3):
        ex = examples.half_wave_rectifier(capacitor=False, Ron=Ron,
                                          Roff=1e9 if Ron else math.inf)
        ss = ex.net.state_space(outputs={"vout": "out.v", "iD": "D.i"})
        assert list(ss.outputs) == ["vout", "iD"]
        ref = ex.net.state_space(outputs=["out.v", "D.i"])
        for x in (-2.0, 1.5):
            for mine, theirs in (("vout", "out.v"), ("iD", "D.i")):
                at = {ex.s: x, **ex.values}
                a = float(ss.outputs[mine].subs(at))
                assert a == float(ref.outputs[theirs].subs(at))
        vout = float(ss.outputs["vout"].subs({ex.s: 1.5, **ex.values}))
        assert vout == pytest.approx(1.5 * 100 / (100 + Ron), rel=1e-12)
    ex = examples.half_wave_rectifier(capacitor=False)
    with pytest.raises(ds.ModelError, match="'vx' \\(nowhere.v\\) is not defined"):
        ex.net.state_space(outputs={"vx": "nowhere.v"})


def test_an_ideal_full_bridge_with_a_resistive_load_gives_the_absolute_value():
    v = ds.inputs("v_in")
    R = ds.parameters("R")
    net = ds.Network("bridge").add(
        ds.VoltageSource(v, "a", name="Vs"), ds.Diode("a", "p", name="D1"),
        ds.Diode("ground", "p", name="D2"), ds.Diode("n", "a", name="D3"),
        ds.Diode("n", "ground", name="D4"), ds.Resistor(R, "p", "n"))
    ss = net.state_space(outputs=["R.v", "D1.i", "D4.i"])
    for x in (-4.0, -1.0, 1.0, 4.0):
        assert float(ss.outputs["R.v"].subs(v, x)) == abs(x)
        assert sp.simplify(ss.outputs["D1.i"].subs(v, x) - max(x, 0) / R) == 0
        assert sp.simplify(ss.outputs["D4.i"].subs(v, x) - max(x, 0) / R) == 0


@pytest.mark.slow
def test_power_balance_holds_along_an_ideal_switched_run():
    # supplied = dE/dt + dissipated: ideal elements dissipate nothing but Vf i
    from scipy.integrate import cumulative_trapezoid

    ex = examples.boost(Vf=0.5)
    L = next(p for p in ex.values if p.name == "L")
    ss = ex.net.state_space(outputs=["L.energy", "C.energy", "Vin.power", "R.power",
                                     "D.power", "S.power"])
    te = np.linspace(0, 40 * T, 40001)
    res = ss.simulate(40 * T, x0={"L.i": 0.0, "C.v": 12.0}, params={**ex.values, L: 40e-6},
                      inputs={ex.s: ds.signals.pulse(1.0, period=T, duty=0.4)}, t_eval=te,
                      rtol=1e-10, atol=1e-12)
    E = res["L.energy"] + res["C.energy"]
    work = cumulative_trapezoid(res["Vin.power"] - res["R.power"] - res["D.power"]
                                - res["S.power"], te, initial=0.0)
    # (the trapezoidal rule across the jumps of Vf i at the edges limits this to ~1e-4 of
    # E; the diode's loss is 6 % of E over the run, so leaving it out would fail)
    assert np.max(np.abs(E - E[0] - work)) / np.max(E) < 2e-4
    assert np.max(np.abs(res["S.power"])) == 0.0
    assert np.isclose(res["L.i"], 0.0, atol=1e-9).any()  # it enters discontinuous conduction


def test_a_state_with_no_consistent_mode_stops_the_run_with_a_message():
    ex = examples.boost()
    ss = ex.net.state_space()
    with pytest.raises(ds.SimulationError, match="no mode of the circuit's ideal switches"):
        ss.simulate(10 * T, x0={"L.i": 0.0, "C.v": -1.0}, params=ex.values,
                    inputs={ex.s: ds.signals.pulse(1.0, period=T, duty=0.5)})


def test_opening_a_switch_with_no_freewheeling_path_is_refused_by_name():
    L, R, V = ds.parameters("L R V")
    s = ds.inputs("s")
    net = ds.Network("chopper").add(ds.VoltageSource(V, "in", name="V1"),
                                    ds.Switch(s, "in", "a", name="S1"),
                                    ds.Inductor(L, "a", "b", name="L1"), ds.Resistor(R, "b"))
    with pytest.raises(ds.ModelError, match=r"with S1 open, L1.i is fixed.*would make it jump"
                                            r".*freewheeling"):
        net.state_space()
    # the freewheeling diode is the missing path
    net.add(ds.Diode("ground", "a", name="D1"))
    assert net.state_space().state_names == ["L1.i"]


def test_a_closed_switch_across_a_source_is_refused_and_across_a_capacitor_discharges_it():
    s = ds.inputs("s")
    V, R, C = ds.parameters("V R C")
    net = ds.Network("short").add(ds.VoltageSource(V, "a", name="V1"), ds.Resistor(R, "a"),
                                  ds.Switch(s, "a", name="S1"))
    with pytest.raises(ds.ModelError, match="with S1 closed.*V1, S1 form a loop of voltage"):
        net.state_space()
    # shorted, the capacitor falls to 0 at the closing (an event of the model's own, see
    # test_switched_capacitors.py) and stays there while closed
    net = ds.Network("dump").add(ds.VoltageSource(V, "a", name="V1"), ds.Resistor(R, "a", "b"),
                                 ds.Capacitor(C, "b", name="C1"), ds.Switch(s, "b", name="S1"))
    ss = net.state_space()
    (ev,) = ss.events
    assert ev.name == "S1 closes" and list(ev.reset.values()) == [0]
    assert sp.simplify(ss.f[0].subs(s, 1)) == 0
    # with Ron > 0 the capacitor discharges through it instead
    net = ds.Network("dump").add(ds.VoltageSource(V, "a", name="V1"), ds.Resistor(R, "a", "b"),
                                 ds.Capacitor(C, "b", name="C1"),
                                 ds.Switch(s, "b", name="S1", Ron=0.1))
    assert net.state_space().state_names == ["C1.v"]


def test_the_network_of_an_ideal_circuit_names_its_modes():
    ex = examples.boost()
    with pytest.raises(ds.ModelError, match=r'differ per mode.*net.in_mode\(S="closed", '
                                            r'D="conducting"\)'):
        ex.net.equations()
    with pytest.raises(ds.ModelError, match="give the mode of D too"):
        ex.net.in_mode(S="closed")
    with pytest.raises(ds.ModelError, match="'X' is not an ideal switching element"):
        ex.net.in_mode(S="closed", D="blocking", X="open")
    with pytest.raises(ds.ModelError, match="'closed' or 'open'"):
        ex.net.in_mode(S="shut", D="blocking")
    # (an expression of the quantities, parameters and inputs is an output of every mode;
    # a symbol that is none of those means nothing in a netlist per mode)
    with pytest.raises(ds.ModelError, match="x is not a quantity of the circuit"):
        ex.net.state_space(outputs=[sp.Symbol("x")])
    with pytest.raises(ds.ModelError, match="Ron = 2 is not below Roff = 1"):
        ds.Switch(ex.s, "a", "b", Ron=2, Roff=1)


def test_the_averaged_ideal_boost_has_the_exact_gain_and_right_half_plane_zero():
    ex = examples.boost()
    d = ds.inputs("d")
    avg = ds.average(ex.net.state_space(), ex.s, d)
    op = avg.trim(fixed={d: 0.5}, guess={"L.i": 4.8, "C.v": 24.0}, params=ex.values)
    G = avg.linearize(x0=op.x0, u0={d: 0.5}, params=ex.values).transfer_function(
        input=d, output="C.v")
    assert float(G.subs(ds.s, 0)) == pytest.approx(48.0, rel=1e-9)  # Vin / (1 - D)^2
    (zero,) = sp.Poly(sp.fraction(sp.together(G))[0], ds.s).nroots()
    assert float(zero) == pytest.approx(2500.0, rel=1e-9)  # R (1 - D)^2 / L


def test_a_shockley_diode_with_its_junction_capacitance_gives_the_hand_written_kcl():
    # KCL at the anode a and the output: (v_in - v_a)/Rs = i_D + Cj (v_a - v_out)' and
    # i_D + Cj (v_a - v_out)' = C v_out' + v_out/R, i_D = Is (exp(v_D/(n Vt)) - 1)
    v = ds.inputs("v_in")
    R, C, Rs, Cj, Is = ds.parameters("R C R_s C_j I_s")
    parts = [ds.VoltageSource(v, "in", name="Vs"), ds.Resistor(Rs, "in", "a", name="Rs"),
             ds.Diode("a", "out", Is=Is, n=2, name="D"), ds.Resistor(R, "out", name="R1"),
             ds.Capacitor(C, "out", name="C1")]
    ss = ds.Network("rect").add(*parts, ds.Capacitor(Cj, "a", "out", name="Cj")).state_space(
        outputs=["D.i"])
    assert ss.state_names == ["C1.v", "Cj.v"]
    vo, vd = ss.states
    Vt = sp.Rational(2585, 100000)
    iD = Is * (sp.exp(vd / (2 * Vt)) - 1)
    feed = (v - vd - vo) / Rs
    assert sp.simplify(ss.f[0] - (feed - vo / R) / C) == 0
    assert sp.simplify(ss.f[1] - (feed - iD) / Cj) == 0
    assert sp.simplify(ss.outputs["D.i"] - iD) == 0
    # without a capacitance across it, its voltage solves a transcendental equation
    with pytest.raises(ds.ModelError, match="Shockley diode.*D.*add a capacitor across"):
        ds.Network("rect").add(*parts).state_space()


@pytest.mark.slow
def test_a_switch_controlled_by_a_state_regulates_the_buck_output():
    # a bang-bang voltage loop: the switch is closed while C1.v < 5 V (an expression of
    # the circuit's states by name); the output climbs to 5 V and stays there
    L, C, R, V = ds.parameters("L C R V")
    vc = sp.Symbol("C1.v", real=True)
    net = ds.Network("regulated buck").add(
        ds.VoltageSource(V, "in", name="Vin"), ds.Switch(5 - vc, "in", "sw", name="S"),
        ds.Diode("ground", "sw", name="D"), ds.Inductor(L, "sw", "out", name="L1"),
        ds.Capacitor(C, "out", name="C1"), ds.Resistor(R, "out", name="R1"))
    ss = net.state_space()
    res = ss.simulate(0.01, x0={"L1.i": 0.0, "C1.v": 0.0},
                      params={L: 1e-3, C: 1e-4, R: 10.0, V: 12.0}, rtol=1e-8)
    assert res.status == "ok"
    late = res.t > 0.005
    # (the chatter of a loop without hysteresis)
    assert np.max(np.abs(res["C1.v"][late] - 5.0)) < 0.05
    assert res["L1.i"].min() >= -1e-9


def test_an_output_named_like_a_state_is_that_state_in_every_mode():
    """outputs=["C.v"] of the switched boost is the state C.v itself (seeds review items
    32-34 asked for it and were refused: the modes' weighted copies s C.v + (1 - s) C.v)."""
    ex = examples.boost()
    ss = ex.net.state_space(outputs=["C.v", "L.i", "D.i"])
    assert ss.outputs["C.v"] == ss.states[ss.state_names.index("C.v")]
    assert ss.outputs["L.i"] == ss.states[ss.state_names.index("L.i")]
    res = ss.simulate(20 * T, x0={"L.i": 0.0, "C.v": 0.0}, params=ex.values,
                      inputs={ex.s: ds.signals.pulse(1.0, period=T, duty=0.5)})
    assert res.status == "ok"
    assert np.array_equal(res["C.v"], res.states[:, ss.state_names.index("C.v")])
