"""Networks of parts give exactly the equations derived by hand (Newton, Kirchhoff)."""

from __future__ import annotations

import pytest
import sympy as sp

import dynsim as ds
from tests.helpers import assert_power_balance, same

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


@pytest.mark.parametrize("case", ["quarter car", "hanging mass"])
def test_power_balance_holds_along_simulations(case):
    if case == "hanging mass":  # DOMAIN example 4: gravity stores energy too
        M, K, B, g = ds.parameters("M K B g")
        net = ds.Network().add(ds.Mass(M, "x", gravity=g), ds.Spring(K, "x"), ds.Damper(B, "x"))
        params, inputs = {M: 1.0, K: 10.0, B: 0.2, g: 9.81}, {}
        x0 = {"x": 0.0, "x_dot": 0.0}
    else:
        net, (M1, M2, K1, B1, fa) = quarter_car()
        params = {M1: 1.0, M2: 0.5, K1: 4.0, B1: 0.3}
        inputs = {fa: ds.signals.sine(1.0, frequency=0.7)}
        x0 = {"x1": 0.1, "x1_dot": 0.0, "x2": 0.0, "x2_dot": 0.2}
    assert_power_balance(net, x0, inputs, params)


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


def test_a_velocity_source_drives_its_node():
    M, K, B = ds.parameters("M K B")
    v = ds.inputs("v")
    net = ds.Network().add(ds.Velocity(v, "end"), ds.Spring(K, "x", "end"), ds.Mass(M, "x"),
                           ds.Damper(B, "x"))
    x, e = net.coordinate("x"), net.coordinate("end")
    ss = net.state_space()
    assert ss.state_names == ["end", "x", "x_dot"]
    assert same(ss.f, sp.Matrix([v, x.diff(t), (-K * (x - e) - B * x.diff(t)) / M]))



