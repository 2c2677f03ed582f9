"""Networks of parts give exactly the equations derived by hand (Newton, Kirchhoff)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import cumulative_trapezoid

import dynsim as ds
from tests.helpers import same

t = ds.t


def quarter_car():
    M1, M2, K1, B1 = ds.parameters("M1 M2 K1 B1")
    fa = ds.inputs("f_a")
    net = ds.Network("quarter car")
    net.add(ds.Mass(M1, "x1"), ds.Spring(K1, "x1", "ground"), ds.Damper(B1, "x1", "x2"),
            ds.Mass(M2, "x2"), ds.Force(fa, "x2"))
    return net, (M1, M2, K1, B1, fa)


def test_quarter_car_equals_free_body_diagrams():
    net, (M1, M2, K1, B1, fa) = quarter_car()
    x1, x2 = net.coordinate("x1"), net.coordinate("x2")
    hand = ds.Newton([
        sp.Eq(M1 * x1.diff(t, 2), -K1 * x1 - B1 * (x1.diff(t) - x2.diff(t))),
        sp.Eq(M2 * x2.diff(t, 2), fa - B1 * (x2.diff(t) - x1.diff(t))),
    ], [x1, x2]).equations()
    eom = net.equations()
    assert same(eom.mass_matrix, hand.mass_matrix)
    assert same(eom.forcing, hand.forcing)
    ss = net.state_space(outputs=["K1.force", "x2", "B1.power"])
    assert same(ss.outputs["K1.force"], K1 * x1)
    assert same(ss.outputs["B1.power"], B1 * (x1.diff(t) - x2.diff(t)) ** 2)


def test_domain_example_1_mass_spring_damper_as_a_network():
    M, B, K = ds.parameters("M B K")
    fa = ds.inputs("f_a")
    net = ds.Network().add(ds.Mass(M, "x"), ds.Damper(B, "x"), ds.Spring(K, "x"),
                           ds.Force(fa, "x"))
    x = net.coordinate("x")
    (eq,) = net.equations().equations
    assert same(eq.lhs - eq.rhs, M * x.diff(t, 2) + B * x.diff(t) + K * x - fa)


def test_vertical_mass_on_spring_under_gravity():
    M, K, g = ds.parameters("M K g")
    net = ds.Network().add(ds.Mass(M, "x", gravity=g), ds.Spring(K, "x"))
    (eq,) = net.state_space().equilibria()
    assert same(eq[net.coordinate("x")], M * g / K)
    up = ds.Network().add(ds.Mass(M, "y", gravity=-g), ds.Spring(K, "y"))  # y measured up
    (eq,) = up.state_space().equilibria()
    assert same(eq[up.coordinate("y")], -M * g / K)


def test_dc_motor_network_equals_the_two_hand_equations():
    R, L, Km, Kb, J, f = ds.parameters("R L K_m K_b J f")
    u = ds.inputs("u")
    net = ds.Network("servo").add(
        ds.VoltageSource(u, "a"),
        ds.DCMachine(R=R, L=L, Km=Km, Kb=Kb, p="a", n="ground", shaft="w", name="motor"),
        ds.Inertia(J, "w"), ds.RotationalDamper(f, "w"))
    assert ds.DCMachine(R=R, L=L, Km=Km, Kb=Kb, p="a", shaft="w").name == "R"  # the default
    q, th = net.coordinate("a"), net.coordinate("w")
    i, w = q.diff(t), th.diff(t)
    hand = ds.Newton([sp.Eq(L * i.diff(t) + R * i + Kb * w, u),
                      sp.Eq(J * w.diff(t) + f * w, Km * i)], [q, th]).equations()
    assert net.equations().same_dynamics(hand)
    ss = net.state_space(states=[i, w], outputs=["motor.torque", "motor.emf"])
    assert same(ss.f, sp.Matrix([(u - R * i - Kb * w) / L, (Km * i - f * w) / J]))
    G = ss.linearize().transfer_function(input=u, output="motor.torque")
    s = ds.s
    assert same(G, Km * (J * s + f) / ((L * s + R) * (J * s + f) + Km * Kb))


def test_meshed_gears_give_one_state_with_reflected_inertia():
    J1, J2, N, B = ds.parameters("J1 J2 N B")
    tau = ds.inputs("tau")
    net = ds.Network("gearbox").add(
        ds.Inertia(J2, "load"), ds.RotationalDamper(B, "load"),
        ds.Gear(N, "motor", "load"), ds.Inertia(J1, "motor"), ds.Torque(tau, "motor"))
    th = net.coordinate("load")
    (eq,) = net.equations().equations
    assert net.state_space().state_names == ["load", "load_dot"]
    assert same(eq.lhs - eq.rhs, (J1 * N**2 + J2) * th.diff(t, 2) + B * th.diff(t) - N * tau)
    assert same(net.position("motor"), N * th)


def test_inconsistent_gear_loop_is_rejected():
    J = ds.parameters("J")
    net = ds.Network().add(ds.Inertia(J, "a"), ds.Gear(2, "a", "b", name="G1"),
                           ds.Gear(3, "b", "c", name="G2"), ds.Gear(5, "a", "c", name="G3"))
    with pytest.raises(ds.ModelError, match="loop of ideal transformers with inconsistent"):
        net.equations()
    ok = ds.Network().add(ds.Inertia(J, "a"), ds.Gear(2, "a", "b", name="G1"),
                          ds.Gear(3, "b", "c", name="G2"), ds.Gear(6, "a", "c", name="G3"))
    assert ok.state_space().state_names == ["a", "a_dot"]


def test_lever_between_a_spring_and_a_mass_by_hand_elimination():
    m, k, d1, d2 = ds.parameters("m k d1 d2")
    net = ds.Network("lever").add(ds.Mass(m, "b"), ds.Lever(d1, d2, "a", "b"),
                                  ds.Spring(k, "a"))
    xb = net.coordinate("b")
    # x_a = (d1/d2) x_b, so the spring reflects to the mass end as k (d1/d2)^2
    (eq,) = net.equations().equations
    assert same(eq.lhs - eq.rhs, m * xb.diff(t, 2) + k * (d1 / d2) ** 2 * xb)


def test_rack_and_pinion_and_pulley_transform_motion():
    J, m, r, k = ds.parameters("J m r k")
    F = ds.inputs("F")
    net = ds.Network().add(ds.Inertia(J, "shaft"), ds.RackPinion(r, "shaft", "rack"),
                           ds.Pulley("rack", "load"), ds.Mass(m, "load"), ds.Spring(k, "load"),
                           ds.Force(F, "rack"))
    th = net.coordinate("shaft")
    assert same(net.position("load"), -r * th)
    (eq,) = net.equations().equations
    assert same(eq.lhs - eq.rhs, (J + m * r**2) * th.diff(t, 2) + k * r**2 * th - r * F)


def test_series_rlc_loop_admittance():
    R, L, C = ds.parameters("R L C")
    u = ds.inputs("u")
    net = ds.Network("RLC").add(ds.VoltageSource(u, "loop"), ds.Resistor(R, "loop"),
                                ds.Inductor(L, "loop"), ds.Capacitor(C, "loop"))
    ss = net.state_space(outputs=["R.i", "C.v"])
    G = ss.linearize().transfer_function(input=u, output="R.i")
    s = ds.s
    assert same(G, 1 / (R + L * s + 1 / (C * s)))  # Ohm's law with impedances
    assert same(ss.linearize().transfer_function(input=u, output="C.v"),
                1 / (C * s) / (R + L * s + 1 / (C * s)))


def test_two_mesh_circuit_with_coupled_inductors_equals_kirchhoff():
    R1, R2, L1, L2, C, Mu = ds.parameters("R1 R2 L1 L2 C M")
    u = ds.inputs("u")
    net = ds.Network("two meshes").add(
        ds.VoltageSource(u, "a"), ds.Resistor(R1, "a"), ds.Inductor(L1, "a"),
        ds.Capacitor(C, "a", "b"), ds.Inductor(L2, "b"), ds.Resistor(R2, "b"),
        ds.MutualInductance("L1", "L2", L12=Mu))
    qa, qb = net.coordinate("a"), net.coordinate("b")
    ia, ib = qa.diff(t), qb.diff(t)
    kvl = ds.Newton([  # Kirchhoff's voltage law around each mesh
        sp.Eq(R1 * ia + L1 * ia.diff(t) + Mu * ib.diff(t) + (qa - qb) / C, u),
        sp.Eq(R2 * ib + L2 * ib.diff(t) + Mu * ia.diff(t) + (qb - qa) / C, 0),
    ], [qa, qb]).equations()
    eom = net.equations()
    assert same(eom.mass_matrix, kvl.mass_matrix)
    assert same(eom.forcing, kvl.forcing)
    assert eom.same_dynamics(kvl)
    k = ds.parameters("k")
    coupled = ds.Network().add(ds.VoltageSource(u, "a"), ds.Inductor(L1, "a"),
                               ds.Resistor(R1, "a"), ds.Inductor(L2, "b"), ds.Resistor(R2, "b"),
                               ds.MutualInductance("L1", "L2", k=k))
    assert same(coupled.equations().mass_matrix,
                sp.Matrix([[L1, k * sp.sqrt(L1 * L2)], [k * sp.sqrt(L1 * L2), L2]]))


def test_series_rlc_against_modified_nodal_analysis():
    # MNA of the same circuit, nodes 1 (source +), 2 (R-L), 3 (L-C): independent of loops
    Rv, Lv, Cv = 2.0, 0.5, 0.1
    R, L, C = ds.parameters("R L C")
    u = ds.inputs("u")
    net = ds.Network("RLC").add(ds.VoltageSource(u, "loop"), ds.Resistor(R, "loop"),
                                ds.Inductor(L, "loop"), ds.Capacitor(C, "loop"))
    te = np.linspace(0, 3, 61)
    res = net.state_space(outputs=["C.v"]).simulate(
        3, x0={"loop": 0.0, "loop_dot": 0.0}, inputs={u: 1.0}, params={R: Rv, L: Lv, C: Cv},
        t_eval=te, rtol=1e-10, atol=1e-12)
    # MNA unknowns: v3 (capacitor) and the inductor current iL; v1 = 1, v2 = v1 - R iL
    # C v3' = iL, L iL' = v2 - v3
    from scipy.integrate import solve_ivp

    def mna(_, y):
        v3, iL = y
        return [iL / Cv, ((1.0 - Rv * iL) - v3) / Lv]

    ref = solve_ivp(mna, (0, 3), [0, 0], t_eval=te, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(res["C.v"], ref.y[0], atol=1e-8)


def test_solenoid_force_comes_from_the_coenergy():
    m, k, R, L0, a0 = ds.parameters("m k R L_0 a")
    u = ds.inputs("u")
    net = ds.Network("actuator").add(
        ds.Mass(m, "x"), ds.Spring(k, "x"), ds.VoltageSource(u, "coil"),
        ds.Resistor(R, "coil"), ds.Solenoid(lambda x: L0 / (1 + x / a0), "x", "coil"))
    x, q = net.coordinate("x"), net.coordinate("coil")
    i = q.diff(t)
    Lx = L0 / (1 + x / a0)
    hand = ds.Newton([
        sp.Eq(m * x.diff(t, 2) + k * x, i**2 / 2 * sp.diff(Lx, x)),  # f = i^2/2 dL/dx
        sp.Eq((Lx * i).diff(t) + R * i, u),                            # d(flux)/dt + R i = u
    ], [x, q]).equations()
    assert net.equations().same_dynamics(hand)
    assert same(net.outputs["solenoid.force"], i**2 / 2 * sp.diff(Lx, x))


def test_mass_measured_relative_to_another_mass():
    M1, M2, K1, K2 = ds.parameters("M1 M2 K1 K2")
    net = ds.Network().add(ds.Mass(M1, "x1"), ds.Spring(K1, "x1"), ds.Mass(M2, "y"),
                           ds.Spring(K2, "y", "x1")).measure("y", relative_to="x1")
    x1, y = net.coordinate("x1"), net.coordinate("y")
    hand = ds.Lagrangian(M1 * x1.diff(t) ** 2 / 2 + M2 * (x1.diff(t) + y.diff(t)) ** 2 / 2,
                         K1 * x1**2 / 2 + K2 * y**2 / 2, coordinates=[x1, y]).equations()
    assert same(net.equations().mass_matrix, hand.mass_matrix)
    assert same(net.equations().forcing, hand.forcing)
    assert same(net.position("y"), x1 + y)


def test_base_excitation_is_an_input_not_a_state():
    M, K, B = ds.parameters("M K B")
    u = ds.inputs("u")
    net = ds.Network().add(ds.Displacement(u, "base"), ds.Mass(M, "x"), ds.Spring(K, "x", "base"),
                           ds.Damper(B, "x", "base"))
    x = net.coordinate("x")
    ss = net.state_space()
    assert ss.state_names == ["x", "x_dot"]
    assert [v.name for v in ss.inputs] == ["u", "u_dot"]
    (eq,) = net.equations().equations
    assert same(eq.lhs - eq.rhs, M * x.diff(t, 2) + B * (x.diff(t) - ss.inputs[1])
                + K * (x - u))


@pytest.mark.parametrize("case", ["quarter car", "dc motor", "hanging mass", "two meshes"])
def test_power_balance_holds_along_simulations(case):
    states = None
    if case == "hanging mass":  # DOMAIN example 4: gravity stores energy too
        M, K, B, g = ds.parameters("M K B g")
        net = ds.Network().add(ds.Mass(M, "x", gravity=g), ds.Spring(K, "x"), ds.Damper(B, "x"))
        params, inputs = {M: 1.0, K: 10.0, B: 0.2, g: 9.81}, {}
        x0 = {"x": 0.0, "x_dot": 0.0}
    elif case == "two meshes":
        R1, R2, L1, L2, C, Mu = ds.parameters("R1 R2 L1 L2 C M")
        u = ds.inputs("u")
        net = ds.Network().add(
            ds.VoltageSource(u, "a"), ds.Resistor(R1, "a"), ds.Inductor(L1, "a"),
            ds.Capacitor(C, "a", "b"), ds.Inductor(L2, "b"), ds.Resistor(R2, "b"),
            ds.MutualInductance("L1", "L2", L12=Mu))
        params = {R1: 1.0, R2: 2.0, L1: 0.1, L2: 0.2, C: 0.05, Mu: 0.05}
        inputs = {u: ds.signals.sine(5.0, frequency=3.0)}
        x0 = {"a": 0.0, "b": 0.0, "a_dot": 0.0, "b_dot": 0.0}
    elif case == "quarter car":
        net, (M1, M2, K1, B1, fa) = quarter_car()
        params = {M1: 1.0, M2: 0.5, K1: 4.0, B1: 0.3}
        inputs = {fa: ds.signals.sine(1.0, frequency=0.7)}
        x0 = {"x1": 0.1, "x1_dot": 0.0, "x2": 0.0, "x2_dot": 0.2}
    else:
        R, L, Km, Kb, J, f = ds.parameters("R L K_m K_b J f")
        u = ds.inputs("u")
        net = ds.Network().add(ds.VoltageSource(u, "a"),
                               ds.DCMachine(R=R, L=L, Km=Km, Kb=Kb, p="a", shaft="w"),
                               ds.Inertia(J, "w"), ds.RotationalDamper(f, "w"))
        params = {R: 1.0, L: 0.01, Km: 0.05, Kb: 0.05, J: 0.01, f: 0.02}
        inputs = {u: ds.signals.step(12.0, at=0.1)}
        states = ["a_dot", "w_dot"]
        x0 = {"a_dot": 0.0, "w_dot": 0.0}
    p = net.power()
    ss = net.state_space(outputs={"E": net.energy(), "Ps": p["supplied"], "Pd": p["dissipated"]},
                         states=states)
    te = np.linspace(0, 2, 40001)  # fine enough for the trapezoidal rule to 1e-6
    res = ss.simulate(2, x0=x0, inputs=inputs, params=params, t_eval=te, rtol=1e-10,
                      atol=1e-12)
    work = cumulative_trapezoid(res["Ps"] - res["Pd"], te, initial=0.0)
    scale = np.max(np.abs(res["E"])) + 1e-12
    assert np.max(np.abs(res["E"] - res["E"][0] - work)) / scale < 1e-5


def test_network_errors_name_the_part_and_node():
    K, M, J = ds.parameters("K M J")
    F = ds.inputs("F")
    with pytest.raises(ds.ModelError, match="K: both ends are node 'x1'"):
        ds.Spring(K, "x1", "x1")
    with pytest.raises(ds.ModelError, match="the string 'x1'; parameter values come first"):
        ds.Spring("x1", K)
    with pytest.raises(ds.ModelError, match="node 'x' is translational for M but rotational"):
        ds.Network().add(ds.Mass(M, "x"), ds.Inertia(J, "x")).equations()
    with pytest.raises(ds.ModelError, match="node 'x2' is connected to nothing.*F"):
        ds.Network().add(ds.Mass(M, "x1"), ds.Spring(K, "x1"), ds.Force(F, "x2")).equations()
    with pytest.raises(ds.ModelError, match="no states"):
        ds.Network().add(ds.TorsionalSpring(K, "ground", "g2"), ds.Gear(2, "ground", "g2"))\
            .equations()
    with pytest.raises(ds.ModelError, match="two parts are named 'K'"):
        ds.Network().add(ds.Spring(K, "x"), ds.Spring(K, "x", "y"))
    with pytest.raises(ds.ModelError, match="mass is the input F"):
        ds.Mass(F, "x")


def test_rotor_winding_with_angle_dependent_mutual_inductance():
    L1, L2, M0, J = ds.parameters("L1 L2 M_0 J")
    u1, u2 = ds.inputs("u1 u2")
    net = ds.Network("rotating winding").add(
        ds.VoltageSource(u1, "s"), ds.Inductor(L1, "s", name="Ls"),
        ds.VoltageSource(u2, "r"), ds.Inductor(L2, "r", name="Lr"),
        ds.Inertia(J, "rotor"),
        ds.MutualInductance("Ls", "Lr", L12=lambda th: M0 * sp.cos(th), node="rotor"))
    th, qs, qr = net.coordinate("rotor"), net.coordinate("s"), net.coordinate("r")
    i1, i2 = qs.diff(t), qr.diff(t)
    Mth = M0 * sp.cos(th)
    hand = ds.Newton([
        sp.Eq(J * th.diff(t, 2), i1 * i2 * sp.diff(Mth, th)),  # torque = i1 i2 dM/dtheta
        sp.Eq((L1 * i1 + Mth * i2).diff(t), u1),                # d(flux_s)/dt = u1
        sp.Eq((L2 * i2 + Mth * i1).diff(t), u2),
    ], [th, qs, qr]).equations()
    assert net.equations().same_dynamics(hand)


def test_exact_lever_nonlinear_spring_gear_from_teeth_and_massless_junction():
    m, k, d1, d2, c, J1, J2 = ds.parameters("m k d1 d2 c J1 J2")
    lever = ds.Network().add(ds.Mass(m, "b"),
                             ds.Lever(d1, d2, "a", "b", exact=True, name="lever"),
                             ds.Spring(k, "a"))
    th = lever.coordinate("lever.angle")
    (eq,) = lever.equations().equations
    # T = m (d2 cos(th) th')^2 / 2, V = k (d1 sin th)^2 / 2
    hand = ds.Lagrangian(m * (d2 * sp.cos(th) * th.diff(t)) ** 2 / 2,
                         k * (d1 * sp.sin(th)) ** 2 / 2).equations()
    assert same(eq.lhs - eq.rhs, hand.equations[0].lhs - hand.equations[0].rhs)
    duffing = ds.Network().add(ds.Mass(m, "x"), ds.Spring(k, "x", law=lambda d: k * d**3))
    x = duffing.coordinate("x")
    (eq,) = duffing.equations().equations
    assert same(eq.lhs - eq.rhs, m * x.diff(t, 2) + k * x**3)
    gears = ds.Network().add(ds.Inertia(J1, "a"), ds.Gear.from_teeth(10, 40, "a", "b"),
                             ds.Inertia(J2, "b"))
    assert same(gears.position("b"), gears.coordinate("a") / 4)
    # mass -- spring -- massless junction -- damper -- ground: a first-order junction state
    series = ds.Network().add(ds.Mass(m, "x"), ds.Spring(k, "x", "j"), ds.Damper(c, "j"))
    ss = series.state_space()
    assert ss.state_names == ["x", "j", "x_dot"]
    j, xx = series.coordinate("j"), series.coordinate("x")
    assert same(ss.f, sp.Matrix([xx.diff(t), k * (xx - j) / c, -k * (xx - j) / m]))


def test_velocity_and_current_sources_drive_their_node():
    M, K, B = ds.parameters("M K B")
    v = ds.inputs("v")
    net = ds.Network().add(ds.Velocity(v, "end"), ds.Spring(K, "x", "end"), ds.Mass(M, "x"),
                           ds.Damper(B, "x"))
    x, e = net.coordinate("x"), net.coordinate("end")
    ss = net.state_space()
    assert ss.state_names == ["end", "x", "x_dot"]
    assert same(ss.f, sp.Matrix([v, x.diff(t), (-K * (x - e) - B * x.diff(t)) / M]))
    R, C = ds.parameters("R C")
    i = ds.inputs("i_s")
    rc = ds.Network().add(ds.CurrentSource(i, "a"), ds.Capacitor(C, "a", "b"),
                          ds.Resistor(R, "b"))
    qa, qb = rc.coordinate("a"), rc.coordinate("b")
    ss = rc.state_space()
    # the capacitor's voltage drives the resistor loop: R qb' = (qa - qb)/C
    assert same(ss.f, sp.Matrix([i, (qa - qb) / (R * C)]))


def test_current_source_reports_its_voltage_and_the_power_balance_closes():
    R, C, Rs = ds.parameters("R C R_s")
    i = ds.inputs("i_s")
    net = ds.Network().add(ds.CurrentSource(i, "a", name="I"), ds.Resistor(Rs, "a"),
                           ds.Capacitor(C, "a", "b"), ds.Resistor(R, "b"))
    qa, qb = net.coordinate("a"), net.coordinate("b")
    # the source's voltage is what its loop needs: Rs i_a + (q_a - q_b)/C
    assert same(net.outputs["I.v"], Rs * qa.diff(t) + (qa - qb) / C)
    p = net.power()
    ss = net.state_space(outputs={"E": net.energy(), "Ps": p["supplied"], "Pd": p["dissipated"]})
    te = np.linspace(0, 2, 40001)
    res = ss.simulate(2, x0={"a": 0.0, "b": 0.0}, inputs={i: ds.signals.sine(1.0, 1.5)},
                      params={R: 2.0, C: 0.3, Rs: 0.5}, t_eval=te, rtol=1e-10, atol=1e-12)
    work = cumulative_trapezoid(res["Ps"] - res["Pd"], te, initial=0.0)
    assert np.max(np.abs(res["E"] - res["E"][0] - work)) / np.max(np.abs(res["E"])) < 1e-5
