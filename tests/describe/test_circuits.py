"""Circuits as junction netlists give exactly Kirchhoff's and modified nodal analysis.

Every netlist below is written as a SPICE user types it (each part between two nodes,
"<node>.v" the potential against ground), and compared with equations written by hand
(KCL at the nodes, KVL around the meshes) or with modified nodal analysis assembled
independently here from its element stamps (Ho, Ruehli and Brennan, "The modified nodal
approach to network analysis", 1975).
"""

from __future__ import annotations

import pytest
import sympy as sp

import dynsim as ds
from tests.helpers import assert_power_balance, same

t, s = ds.t, ds.s


def mna_transfer(nodes, parts, u, output):
    """V_output(s) / U(s) from the MNA system (G + s C) x = b, x = (node voltages,
    voltage-source currents, inductor currents). ``parts``: (kind, value, a, b) with kind
    R, C, L, V (value: the source's input), and ("M", M, L_a, L_b) for a mutual pair."""
    idx = {n: k for k, n in enumerate(nodes)}
    branch = [p for p in parts if p[0] in ("V", "L")]
    size = len(nodes) + len(branch)
    G, Cm, b = sp.zeros(size, size), sp.zeros(size, size), sp.zeros(size, 1)

    def stamp(M, a, c, y):
        for n1, n2, sign in ((a, a, 1), (c, c, 1), (a, c, -1), (c, a, -1)):
            if n1 in idx and n2 in idx:
                M[idx[n1], idx[n2]] += sign * y

    row = {}
    for kind, val, a, c in parts:
        if kind == "R":
            stamp(G, a, c, 1 / val)
        elif kind == "C":
            stamp(Cm, a, c, val)
        elif kind in ("V", "L"):
            k = len(nodes) + branch.index((kind, val, a, c))
            row[(kind, val, a, c)] = k
            for n, sign in ((a, 1), (c, -1)):
                if n in idx:
                    G[idx[n], k] += sign   # the branch current leaves a, enters c
                    G[k, idx[n]] += sign   # v_a - v_c ...
            if kind == "V":
                b[k] = val                 # ... = u
            else:
                Cm[k, k] -= val            # ... = s L i
    for kind, val, la, lb in parts:
        if kind == "M":
            ka, kb = row[("L", *la)], row[("L", *lb)]
            Cm[ka, kb] -= val
            Cm[kb, ka] -= val
    x = (G + s * Cm).LUsolve(b)
    return sp.simplify(x[idx[output]] / u)


def test_series_rlc_netlist_equals_mna_and_ohms_law():
    R, L, C = ds.parameters("R L C")
    u = ds.inputs("u")
    net = ds.Network("RLC").add(ds.VoltageSource(u, "in", name="V1"), ds.Resistor(R, "in", "a"),
                                ds.Inductor(L, "a", "b"), ds.Capacitor(C, "b"))
    ss = net.state_space(outputs=["R.i", "C.v", "b.v", "a.v"])
    # physical states, no integrators of voltages: a stable circuit has no zero eigenvalue
    assert ss.state_names == ["L.i", "C.v"]
    iL, vC = ss.states
    assert same(ss.f, sp.Matrix([(u - R * iL - vC) / L, iL / C]))  # KVL, C v' = i
    lin = ss.linearize()
    assert same(lin.transfer_function(input=u, output="R.i"), 1 / (R + L * s + 1 / (C * s)))
    mna = mna_transfer(["in", "a", "b"], [("V", u, "in", "ground"), ("R", R, "in", "a"),
                                          ("L", L, "a", "b"), ("C", C, "b", "ground")], u, "b")
    assert same(lin.transfer_function(input=u, output="b.v"), mna)
    assert same(lin.transfer_function(input=u, output="C.v"), mna)
    mna_a = mna_transfer(["in", "a", "b"], [("V", u, "in", "ground"), ("R", R, "in", "a"),
                                            ("L", L, "a", "b"), ("C", C, "b", "ground")], u, "a")
    assert same(lin.transfer_function(input=u, output="a.v"), mna_a)
    assert all(e.real < 0 for e in ss.linearize().subs({R: 1, L: 1, C: 1}).eigenvalues())


def two_mesh():
    """The notes' two-mesh circuit (source, R1, L1 | shared C | L2, R2, L1-L2 coupled)."""
    R1, R2, L1, L2, C, Mu = ds.parameters("R1 R2 L1 L2 C M")
    u = ds.inputs("u")
    net = ds.Network("two meshes").add(
        ds.VoltageSource(u, "a", name="V1"), ds.Resistor(R1, "a", "b"),
        ds.Inductor(L1, "b", "c"), ds.Capacitor(C, "c"), ds.Inductor(L2, "c", "d"),
        ds.Resistor(R2, "d"), ds.MutualInductance("L1", "L2", L12=Mu))
    return net, (R1, R2, L1, L2, C, Mu, u)


def test_two_mesh_netlist_equals_the_notes_loop_equations_and_mna():
    net, (R1, R2, L1, L2, C, Mu, u) = two_mesh()
    ss = net.state_space(outputs=["c.v", "V1.i"])
    assert ss.state_names == ["L1.i", "C.v", "L2.i"]
    ia, vC, ib = ss.states
    # the notes' mesh equations with mesh currents ia (through L1), ib (through L2):
    # L1 ia' + M ib' = u - R1 ia - vC,  M ia' + L2 ib' = vC - R2 ib,  C vC' = ia - ib
    Lm = sp.Matrix([[L1, Mu], [Mu, L2]])
    di = Lm.LUsolve(sp.Matrix([u - R1 * ia - vC, vC - R2 * ib]))
    assert same(ss.f, sp.Matrix([di[0], (ia - ib) / C, di[1]]))
    assert same(ss.outputs["V1.i"], -ia)  # the source delivers ia: SPICE's sign
    # the loop-charge view: the same circuit written as a Lagrangian in mesh charges
    qa, qb = ds.coordinates("q_a q_b")
    ia_, ib_ = qa.diff(t), qb.diff(t)
    loops = ds.Lagrangian(T=L1 * ia_**2 / 2 + Mu * ia_ * ib_ + L2 * ib_**2 / 2,
                          V=(qa - qb) ** 2 / (2 * C), D=R1 * ia_**2 / 2 + R2 * ib_**2 / 2,
                          forces={qa: u})
    mapped = loops.equations().state_space().in_states(
        [("L1.i", ia_), ("C.v", (qa - qb) / C), ("L2.i", ib_)])
    assert same(mapped.f.subs(dict(zip(mapped.states, ss.states, strict=True))), ss.f)
    parts = [("V", u, "a", "ground"), ("R", R1, "a", "b"), ("L", L1, "b", "c"),
             ("C", C, "c", "ground"), ("L", L2, "c", "d"), ("R", R2, "d", "ground"),
             ("M", Mu, (L1, "b", "c"), (L2, "c", "d"))]
    mna = mna_transfer(["a", "b", "c", "d"], parts, u, "c")
    assert same(ss.linearize().transfer_function(input=u, output="c.v"), mna)


def test_rc_ladder_netlist_equals_mna():
    n = 3
    Rs = ds.parameters(" ".join(f"R{k}" for k in range(n)))
    Cs = ds.parameters(" ".join(f"C{k}" for k in range(n)))
    u = ds.inputs("u")
    net = ds.Network("ladder").add(ds.VoltageSource(u, "n0", name="V1"))
    parts = [("V", u, "n0", "ground")]
    for k in range(n):
        net.add(ds.Resistor(Rs[k], f"n{k}", f"n{k + 1}"), ds.Capacitor(Cs[k], f"n{k + 1}"))
        parts += [("R", Rs[k], f"n{k}", f"n{k + 1}"), ("C", Cs[k], f"n{k + 1}", "ground")]
    ss = net.state_space(outputs=[f"n{n}.v"])
    assert ss.state_names == [f"C{k}.v" for k in range(n)]
    mna = mna_transfer([f"n{k}" for k in range(n + 1)], parts, u, f"n{n}")
    assert same(ss.linearize().transfer_function(input=u, output=f"n{n}.v"), mna)


def test_dc_motor_netlist_equals_the_two_hand_equations():
    R, L, Km, Kb, J, f = ds.parameters("R L K_m K_b J f")
    u = ds.inputs("u")
    net = ds.Network("servo").add(
        ds.VoltageSource(u, "a"),
        ds.DCMachine(R=R, L=L, Km=Km, Kb=Kb, p="a", n="ground", shaft="w", name="motor"),
        ds.Inertia(J, "w"), ds.RotationalDamper(f, "w"))
    assert net.state_space().state_names == ["w", "w_dot", "motor.i"]
    ss = net.state_space(states=["motor.i", "w.v"], outputs=["motor.torque", "motor.emf"])
    i, w = ss.states
    assert same(ss.f, sp.Matrix([(u - R * i - Kb * w) / L, (Km * i - f * w) / J]))
    G = ss.linearize().transfer_function(input=u, output="motor.torque")
    assert same(G, Km * (J * s + f) / ((L * s + R) * (J * s + f) + Km * Kb))


def test_solenoid_force_comes_from_the_magnetic_energy():
    m, k, R, L0, a0 = ds.parameters("m k R L_0 a")
    u = ds.inputs("u")
    net = ds.Network("actuator").add(
        ds.Mass(m, "x"), ds.Spring(k, "x"), ds.VoltageSource(u, "in"),
        ds.Resistor(R, "in", "coil"), ds.Solenoid(lambda x: L0 / (1 + x / a0), "x", "coil"))
    ss = net.state_space()
    assert ss.state_names == ["x", "x_dot", "solenoid.i"]
    x, v, i = ss.states
    Lx = L0 / (1 + x / a0)
    # m x'' + k x = i^2/2 dL/dx, and d(L(x) i)/dt + R i = u
    hand = sp.Matrix([v, (i**2 / 2 * sp.diff(Lx, x) - k * x) / m,
                      (u - R * i - sp.diff(Lx, x) * v * i) / Lx])
    assert same(ss.f, hand)


def test_rotor_winding_with_angle_dependent_mutual_inductance():
    L1, L2, M0, J = ds.parameters("L1 L2 M_0 J")
    u1, u2 = ds.inputs("u1 u2")
    net = ds.Network("rotating winding").add(
        ds.VoltageSource(u1, "s"), ds.Inductor(L1, "s", name="Ls"),
        ds.VoltageSource(u2, "r"), ds.Inductor(L2, "r", name="Lr"),
        ds.Inertia(J, "rotor"),
        ds.MutualInductance("Ls", "Lr", L12=lambda th: M0 * sp.cos(th), node="rotor"))
    ss = net.state_space()
    assert ss.state_names == ["rotor", "rotor_dot", "Ls.i", "Lr.i"]
    th, w, i1, i2 = ss.states
    Mth = M0 * sp.cos(th)
    dM = sp.diff(Mth, th)
    # torque i1 i2 dM/dtheta; d(L1 i1 + M i2)/dt = u1, d(L2 i2 + M i1)/dt = u2
    di = sp.Matrix([[L1, Mth], [Mth, L2]]).LUsolve(
        sp.Matrix([u1 - dM * w * i2, u2 - dM * w * i1]))
    assert same(ss.f, sp.Matrix([w, i1 * i2 * dM / J, di[0], di[1]]))


def test_current_source_feeds_the_node_it_points_to():
    R, C, Rs = ds.parameters("R C R_s")
    i = ds.inputs("i_s")
    net = ds.Network().add(ds.CurrentSource(i, "ground", "a", name="I"), ds.Resistor(Rs, "a"),
                           ds.Capacitor(C, "a", "b"), ds.Resistor(R, "b"))
    ss = net.state_space(outputs=["I.v", "a.v"])
    (vC,) = ss.states
    # KCL at a and b: i = v_a/Rs + C vC', C vC' = v_b/R, with vC = v_a - v_b
    assert same(ss.f[0], (Rs * i - vC) / ((Rs + R) * C))
    assert same(ss.outputs["a.v"], Rs * (R * i + vC) / (Rs + R))
    assert same(ss.outputs["I.v"], -ss.outputs["a.v"])  # v_ground - v_a


def test_ideal_transformer_reflects_the_load_by_n_squared():
    R1, R2, L, n = ds.parameters("R1 R2 L n")
    u = ds.inputs("u")
    net = ds.Network("transformer").add(
        ds.VoltageSource(u, "p"), ds.Resistor(R1, "p", "a"),
        ds.Transformer(n, "a", "ground", "sec", "ground", name="T1"),
        ds.Resistor(R2, "sec"), ds.Inductor(L, "sec"))
    ss = net.state_space(outputs=["T1.v1", "T1.v2", "T1.i1", "T1.i2", "sec.v"])
    (iL,) = ss.states
    # v1 = n v2, i2 = -n i1, KCL at a: (u - v1)/R1 = i1; at sec: i2 + v2/R2 + iL = 0
    v2 = (n * u / R1 - iL) / (1 / R2 + n**2 / R1)
    assert same(ss.f[0], v2 / L)
    out = ss.outputs
    assert same(out["T1.v1"], n * out["T1.v2"])
    assert same(out["T1.i2"], -n * out["T1.i1"])
    assert same(out["T1.i1"], (u - n * v2) / R1)


@pytest.mark.parametrize("case", ["two meshes", "dc motor", "transformer"])
def test_power_balance_holds_along_circuit_simulations(case):
    if case == "two meshes":
        net, (R1, R2, L1, L2, C, Mu, u) = two_mesh()
        params = {R1: 1.0, R2: 2.0, L1: 0.1, L2: 0.2, C: 0.05, Mu: 0.05}
        x0 = {"L1.i": 0.1, "L2.i": -0.2, "C.v": 1.0}
        inputs = {u: ds.signals.sine(5.0, frequency=3.0)}
    elif case == "dc motor":
        R, L, Km, Kb, J, f = ds.parameters("R L K_m K_b J f")
        u = ds.inputs("u")
        net = ds.Network().add(ds.VoltageSource(u, "a"),
                               ds.DCMachine(R=R, L=L, Km=Km, Kb=Kb, p="a", shaft="w"),
                               ds.Inertia(J, "w"), ds.RotationalDamper(f, "w"))
        params = {R: 1.0, L: 0.01, Km: 0.06, Kb: 0.05, J: 0.01, f: 0.02}
        x0 = {"w": 0.0, "R.i": 0.0, "w_dot": 0.0}
        inputs = {u: ds.signals.step(12.0, at=0.1)}
    else:
        R1, R2, L, n, C = ds.parameters("R1 R2 L n C")
        u = ds.inputs("u")
        net = ds.Network().add(
            ds.VoltageSource(u, "p"), ds.Resistor(R1, "p", "a"), ds.Capacitor(C, "a"),
            ds.Transformer(n, "a", "ground", "sec", "ground", name="T1"),
            ds.Resistor(R2, "sec"), ds.Inductor(L, "sec"))
        params = {R1: 1.0, R2: 3.0, L: 0.2, n: 2.0, C: 0.01}
        x0 = {"L.i": 0.5, "C.v": 0.0}
        inputs = {u: ds.signals.sine(3.0, frequency=2.0)}
    assert_power_balance(net, x0, inputs, params)


def test_loops_of_capacitors_and_cut_sets_of_inductors_are_not_states():
    C1, C2, R, L1, L2 = ds.parameters("C1 C2 R L1 L2")
    u = ds.inputs("u")
    par = ds.Network().add(ds.VoltageSource(u, "in"), ds.Resistor(R, "in", "a"),
                           ds.Capacitor(C1, "a"), ds.Capacitor(C2, "a"))
    ss = par.state_space()
    assert ss.state_names == ["C1.v"]           # C2.v = C1.v is not a second state
    assert same(ss.f[0], (u - ss.states[0]) / (R * (C1 + C2)))
    series = ds.Network().add(ds.VoltageSource(u, "in"), ds.Resistor(R, "in", "a"),
                              ds.Inductor(L1, "a", "b"), ds.Inductor(L2, "b"))
    ss = series.state_space()
    assert ss.state_names == ["L1.i"]
    assert same(ss.f[0], (u - R * ss.states[0]) / (L1 + L2))


def test_node_potentials_and_part_variables_are_state_keys():
    R, C, L = ds.parameters("R C L")
    u = ds.inputs("u")
    net = ds.Network().add(ds.VoltageSource(u, "in"), ds.Resistor(R, "in", "a"),
                           ds.Inductor(L, "a", "b"), ds.Capacitor(C, "b"))
    ss = net.state_space(states=["b.v", "R.i"])
    assert ss.state_names == ["b.v", "R.i"]
    vb, i = ss.states
    assert same(ss.f, sp.Matrix([i / C, (u - R * i - vb) / L]))
    res = ss.simulate(1.0, x0={"b.v": 1.0, "R.i": 0.0}, inputs={u: 0.0},
                      params={R: 1.0, C: 0.5, L: 0.25}, rtol=1e-10, atol=1e-12)
    assert res["b.v"][0] == 1.0
    with pytest.raises(ds.ModelError, match="depends on .* not among the states"):
        net.state_space(states=["b.v"])


def test_netlist_topology_errors_name_the_parts():
    R, C, L = ds.parameters("R C L")
    u1, u2, i1, i2 = ds.inputs("u1 u2 i1 i2")
    with pytest.raises(ds.ModelError, match="V1, V2 form a loop of voltage sources"):
        ds.Network().add(ds.VoltageSource(u1, "a", name="V1"), ds.VoltageSource(u2, "a", name="V2"),
                         ds.Resistor(R, "a")).equations()
    with pytest.raises(ds.ModelError, match="V1, C form a loop of capacitors and voltage"):
        ds.Network().add(ds.VoltageSource(u1, "a", name="V1"), ds.Capacitor(C, "a"),
                         ds.Resistor(R, "a")).equations()
    with pytest.raises(ds.ModelError, match="form a cut-set of current sources"):
        ds.Network().add(ds.CurrentSource(i1, "ground", "m", name="I1"),
                         ds.CurrentSource(i2, "m", "a", name="I2"), ds.Resistor(R, "a"))\
            .equations()
    with pytest.raises(ds.ModelError, match="cut-set of inductors and current sources"):
        ds.Network().add(ds.CurrentSource(i1, "ground", "m", name="I1"),
                         ds.Inductor(L, "m", "a"), ds.Resistor(R, "a")).equations()
    with pytest.raises(ds.ModelError, match="node 'b' is connected to one part only \\(R\\)"):
        ds.Network().add(ds.VoltageSource(u1, "a"), ds.Resistor(R, "a", "b"),
                         ds.Capacitor(C, "a")).equations()
    with pytest.raises(ds.ModelError, match="'s', 't' are connected to 'ground' by no part"):
        ds.Network().add(ds.VoltageSource(u1, "p"), ds.Resistor(R, "p", "ground"),
                         ds.Transformer(2, "p", "ground", "s", "t"), ds.Resistor(R, "s", "t",
                                                                               name="RL"))\
            .equations()
    with pytest.raises(ds.ModelError, match="perfectly coupled"):
        ds.Network().add(ds.VoltageSource(u1, "a"), ds.Resistor(R, "a", "b"),
                         ds.Inductor(L, "b", name="L1"), ds.Inductor(L, "b", name="L2"),
                         ds.MutualInductance("L1", "L2", L12=L)).equations()
    with pytest.raises(ds.ModelError, match="k = 1, but a coupling coefficient is below 1"):
        ds.MutualInductance("L1", "L2", k=1)
    net = ds.Network().add(ds.VoltageSource(u1, "a"), ds.Resistor(R, "a"))
    with pytest.raises(ds.ModelError, match="'R.q' is not a node or part variable"):
        net.state_space(outputs=["R.q"])


def test_review_findings_dependent_candidates_resistive_machines_and_feedthrough():
    # two inductors in series: one current, although there are two candidates
    u = ds.inputs("u")
    L1, L2, R = ds.parameters("L1 L2 R")
    net = ds.Network().add(ds.CurrentSource(u, "ground", "n1", name="I1"),
                           ds.Resistor(R, "n1"), ds.Inductor(L1, "n2", "n1"),
                           ds.Inductor(L2, "n2"))
    ss = net.state_space(outputs=["n2.v"])
    assert ss.state_names == ["L1.i"]
    (i,) = ss.states
    # KCL at n1: u = v1/R + i(L1 -> n1 ... ) with i through L1 from n2 to n1 = -i_L2
    v1 = R * (u + i)
    assert same(ss.f[0], -v1 / (L1 + L2))                # (L1 + L2) di/dt = v_n2 - v_n1 ...
    assert same(ss.outputs["n2.v"], -L2 * ss.f[0])      # v_n2 = L2 d(i_L2)/dt, i_L2 = -i
    # a DC machine without inductance: no flux integrators among the states
    Rm, Km, J, f = ds.parameters("R_m K_m J f")
    motor = ds.Network().add(ds.VoltageSource(u, "a"),
                             ds.DCMachine(R=Rm, L=0, Km=Km, Kb=Km, p="a", shaft="w"),
                             ds.Inertia(J, "w"), ds.RotationalDamper(f, "w"))
    ss = motor.state_space()
    assert ss.state_names == ["w", "w_dot"]
    w = ss.states[1]
    assert same(ss.f[1], (Km * (u - Km * w) / Rm - f * w) / J)
    # an input that reaches an output but no state is still an input (a feedthrough)
    fed = ds.Network().add(ds.CurrentSource(u, "ground", "a"), ds.Resistor(R, "a"),
                           ds.VoltageSource(1, "b"), ds.Resistor(R, "b", "c", name="Rb"),
                           ds.Capacitor(L1, "c"))
    ss = fed.state_space(outputs=["a.v"])
    assert u in ss.inputs
    assert same(ss.linearize(x0={"L1.v": 1}).D[0, 0], R)  # charged to the 1 V source


def test_a_source_across_the_primary_ties_the_secondary_instead():
    R2, L, n = ds.parameters("R2 L n")
    u = ds.inputs("u")
    net = ds.Network().add(ds.VoltageSource(u, "p", name="V1"),
                           ds.Transformer(n, "p", "ground", "s", "ground", name="T"),
                           ds.Resistor(R2, "s", "x"), ds.Inductor(L, "x"))
    ss = net.state_space(outputs=["T.i1", "T.i2", "s.v", "V1.i"])
    (i,) = ss.states
    assert same(ss.outputs["s.v"], u / n)                   # v2 = v1 / n
    assert same(ss.f[0], (u / n - R2 * i) / L)
    assert same(ss.outputs["T.i2"], -i)                     # the load draws i out of s
    assert same(ss.outputs["T.i1"], i / n)                  # i2 = -n i1
    assert same(ss.outputs["V1.i"], -i / n)
    with pytest.raises(ds.ModelError, match="loop of voltage sources"):
        ds.Network().add(ds.VoltageSource(u, "p"), ds.VoltageSource(u, "s", name="V2"),
                         ds.Transformer(n, "p", "ground", "s", "ground", name="T"),
                         ds.Resistor(R2, "s")).equations()
    C = ds.parameters("C")
    with pytest.raises(ds.ModelError, match="C and V1 form a loop of capacitors and voltage "
                                            "sources through a transformer"):
        ds.Network().add(ds.VoltageSource(u, "p", name="V1"),
                         ds.Transformer(n, "p", "ground", "s", "ground", name="T"),
                         ds.Capacitor(C, "s"), ds.Resistor(R2, "s")).equations()


def test_a_shockley_diode_needs_a_positive_emission_coefficient_and_one_model():
    """Reliability review EL11, EL12: n = 0 divided by zero inside exp(v/(n Vt)) later;
    Is with Ron mixed the Shockley and piecewise-linear models without a word."""
    with pytest.raises(ds.ModelError, match="D: the emission coefficient n = 0 must be "
                                            "positive"):
        ds.Diode("b", Is=1e-12, n=0, name="D")
    with pytest.raises(ds.ModelError, match="D: the thermal voltage Vt = 0 must be positive"):
        ds.Diode("b", Is=1e-12, Vt=0, name="D")
    with pytest.raises(ds.ModelError, match=r"D: Is \(Shockley's exponential diode\) and "
                                            r"Ron/Roff \(the piecewise-linear diode\) are two "
                                            "models"):
        ds.Diode("b", Is=1e-12, Ron=0.1, Roff=1e6, name="D")
    assert ds.Diode("b", Is=1e-12, n=2, name="D").n == 2
