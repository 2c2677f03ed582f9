"""Dry friction as a force term (ds.friction) and as network parts (ds.Friction,
ds.RotationalFriction): the expressions are the friction laws of Olsson et al. (1998) in the
shared non-smooth representation, and every description of one system (Newton, Lagrange,
network) gives exactly the equations derived by hand from its free-body diagram."""

from __future__ import annotations

import pytest
import sympy as sp

import dynsim as ds
from dynsim.describe.friction import stuck
from tests.helpers import same

t = ds.t
ME = ds.ModelError


def laws():
    x, y, th = ds.coordinates("x y theta")
    Fc, Fs, b, vs, m, k = ds.parameters("F_c F_s b v_s m k")
    return x, y, th, Fc, Fs, b, vs, m, k


def stribeck(v, Fc, Fs, b, vs, delta=2):
    """Olsson et al. (1998), eq. (8) with the viscous term: the slip force, written anew."""
    return (Fc + (Fs - Fc) * sp.exp(-(sp.Abs(v) / vs) ** delta)) * sp.sign(v) + b * v


def break_away(v, Fc, Fs, b=0):
    """Static + Coulomb + viscous: Fs at rest (the break-away level), Fc while sliding."""
    return sp.Piecewise((Fs, sp.Eq(v, 0)), (Fc, True)) * sp.sign(v) + b * v


# -- the laws --------------------------------------------------------------------------------
def test_stribeck_law_and_its_limits():
    x, _, _, Fc, Fs, b, vs, _, _ = laws()
    v = x.diff(t)
    fr = ds.friction(v, Fc, Fs, viscous=b, stribeck_velocity=vs)
    assert same(fr, stribeck(v, Fc, Fs, b, vs))
    # the Stribeck curve falls from Fs at the onset of sliding to Fc at high speed
    w = sp.Symbol("w", positive=True)
    slip = fr.subs(v, w)
    assert same(sp.limit(slip, w, 0, "+"), Fs)
    assert same(sp.limit(slip - b * w, w, sp.oo), Fc)
    # it opposes the motion: odd in v, and it never supplies power (F v >= 0 is
    # |v| (Fc + (Fs - Fc) e^...) + b v^2, a sum of non-negative terms)
    assert same(fr.subs(v, -w) + fr.subs(v, w), 0)
    u = sp.Symbol("u", real=True)
    assert same(fr.subs(v, u) * u - (sp.Abs(u) * (Fc + (Fs - Fc) * sp.exp(-(sp.Abs(u) / vs) ** 2))
                                     + b * u**2), 0)


def test_delta_one_is_the_notes_exponential_form():
    """DOMAIN's empirical curve F = (k1 - k2 exp(-k3 |v|)) sgn v: k1 is the high-speed level
    Fc, k1 - k2 the level at the onset of sliding Fs, k3 = 1/vs."""
    x, _, _, Fc, Fs, _, vs, _, _ = laws()
    v = x.diff(t)
    k1, k2, k3 = Fc, Fc - Fs, 1 / vs
    notes = (k1 - k2 * sp.exp(-k3 * sp.Abs(v))) * sp.sign(v)
    assert same(ds.friction(v, Fc, Fs, stribeck_velocity=vs, delta=1), notes)


def test_static_and_plain_coulomb_forms():
    x, _, _, Fc, Fs, b, vs, _, _ = laws()
    vb = ds.inputs("v_b")
    v = x.diff(t) - vb
    assert same(ds.friction(v, Fc, Fs, viscous=b), break_away(v, Fc, Fs, b))
    # the break-away level holds at rest only: at any slip speed the force is Fc + b v
    pw = ds.friction(v, Fc, Fs).subs(x.diff(t), vb + sp.Rational(3, 10))
    assert same(pw, Fc)
    # plain Coulomb: Fs omitted, or equal to Fc (then the Stribeck term is zero too)
    coulomb = Fc * sp.sign(v) + b * v
    for fr in (ds.friction(v, Fc, viscous=b), ds.friction(v, Fc, Fc, viscous=b),
               ds.friction(v, Fc, Fc, viscous=b, stribeck_velocity=vs)):
        assert same(fr, coulomb)
    assert same(ds.friction(x.diff(t), 0, viscous=b), b * x.diff(t))  # viscous only
    assert stuck(v) == sp.Piecewise((1, sp.Eq(v, 0)), (0, True))


def test_relative_velocity_may_have_position_dependent_coefficients():
    """A rolling contact r cos(theta) theta' - x' (affine in the velocities, coefficients in
    the positions) is accepted, and the law acts on exactly that slip."""
    x, _, th, Fc, Fs, b, vs, _, _ = laws()
    r = ds.parameters("r")
    v = r * sp.cos(th) * th.diff(t) - x.diff(t) + t
    assert same(ds.friction(v, Fc, Fs, b, vs), stribeck(v, Fc, Fs, b, vs))


# -- equations of motion ---------------------------------------------------------------------
def mass_spring():
    """m x'' = F - k x - fr(x'): the free body of a block on a spring, pushed by F."""
    x, _, _, Fc, Fs, b, vs, m, k = laws()
    F = ds.inputs("F")
    hand_F = F - k * x - stribeck(x.diff(t), Fc, Fs, b, vs)
    return x, (Fc, Fs, b, vs, m, k, F), sp.Matrix([[m]]), sp.Matrix([hand_F])


def test_newton_lagrange_and_network_give_the_hand_equations():
    x, (Fc, Fs, b, vs, m, k, F), M, hand = mass_spring()
    fr = ds.friction(x.diff(t), Fc, Fs, viscous=b, stribeck_velocity=vs)
    newton = ds.Newton([sp.Eq(m * x.diff(t, 2), F - k * x - fr)], [x]).equations()
    lagrange = ds.Lagrangian(m * x.diff(t) ** 2 / 2, k * x**2 / 2,
                             forces={x: F - fr}).equations()
    net = ds.Network().add(ds.Mass(m, "x"), ds.Spring(k, "x"), ds.Force(F, "x"),
                           ds.Friction(Fc, "x", Fs=Fs, viscous=b, stribeck_velocity=vs,
                                       name="pad"))
    assert net.coordinate("x") == x
    for eom in (newton, lagrange, net.equations()):
        assert same(eom.mass_matrix, M)
        assert same(eom.forcing, hand)
    # the contact's variables: the force on the block is -pad.force; it dissipates F v
    v = x.diff(t)
    assert same(net.outputs["pad.force"], stribeck(v, Fc, Fs, b, vs))
    assert net.outputs["pad.stuck"] == sp.Piecewise((1, sp.Eq(v, 0)), (0, True))
    assert same(net.power()["dissipated"], stribeck(v, Fc, Fs, b, vs) * v)


def test_mass_on_a_moving_belt():
    """A block on a spring, on a belt running at the input speed v_b: the slip is x' - v_b,
    m x'' = -k x - fr(x' - v_b), and the belt (driven, holding no energy) is no state."""
    x, _, _, Fc, Fs, b, _, m, k = laws()
    vb = ds.inputs("v_b")
    slip = x.diff(t) - vb
    hand = -k * x - break_away(slip, Fc, Fs, b)
    newton = ds.Newton([sp.Eq(m * x.diff(t, 2), -k * x - ds.friction(slip, Fc, Fs, b))],
                       [x]).equations()
    net = ds.Network().add(ds.Mass(m, "x"), ds.Spring(k, "x"),
                           ds.Friction(Fc, "x", "belt", Fs=Fs, viscous=b, name="pad"),
                           ds.Velocity(vb, "belt", name="drive"))
    lagrange = ds.Lagrangian(m * x.diff(t) ** 2 / 2, k * x**2 / 2,
                             forces={x: -ds.friction(slip, Fc, Fs, b)}).equations()
    for eom in (newton, lagrange, net.equations()):
        assert same(eom.mass_matrix, sp.Matrix([[m]]))
        assert same(eom.forcing, sp.Matrix([hand]))
    ss = net.state_space(outputs=["pad.force", "pad.stuck", "drive.force", "belt.v"])
    assert ss.state_names == ["x", "x_dot"]
    assert same(ss.f, sp.Matrix([x.diff(t), hand / m]))
    # the belt carries the reaction +fr of the block's friction, so the drive pushes -fr
    assert same(ss.outputs["drive.force"], -break_away(slip, Fc, Fs, b))
    assert ss.outputs["pad.stuck"] == sp.Piecewise((1, sp.Eq(slip, 0)), (0, True))
    assert ss.outputs["belt.v"] == vb
    # energy balance: dE/dt = m x' x'' + k x x' = -fr x' = supplied - dissipated
    p = net.power()
    rate = x.diff(t) * (m * hand / m + k * x)
    assert same(p["supplied"] - p["dissipated"], rate)
    with pytest.raises(ME, match=r"'belt' has no coordinate: it only follows .*drive"):
        net.coordinate("belt")
    # but a source on a node that nothing else touches (a misspelt belt) is still refused
    typo = ds.Network().add(ds.Mass(m, "x"), ds.Spring(k, "x"),
                            ds.Friction(Fc, "x", "belt", name="pad"),
                            ds.Velocity(vb, "blet", name="drive"))
    with pytest.raises(ME, match=r"node 'belt' is connected to nothing .*attached: pad"):
        typo.equations()


def test_friction_between_two_bodies_acts_and_reacts():
    """Two blocks rubbing on each other: fr(x1' - x2') slows x1 and drags x2 equally."""
    x1, x2 = ds.coordinates("x1 x2")
    m1, m2, k, Fc = ds.parameters("m1 m2 k F_c")
    net = ds.Network().add(ds.Mass(m1, "x1"), ds.Mass(m2, "x2"), ds.Spring(k, "x1"),
                           ds.Friction(Fc, "x1", "x2", name="pad"))
    fr = Fc * sp.sign(x1.diff(t) - x2.diff(t))
    eom = net.equations()
    assert same(eom.mass_matrix, sp.diag(m1, m2))
    assert same(eom.forcing, sp.Matrix([-k * x1 - fr, fr]))


def test_rotational_friction_through_a_gear():
    """Motor inertia J_m driving a load J_l through theta_m = N theta_l, with a friction
    torque T(w_l) on the load shaft: (J_m + J_l/N^2) theta_m'' = tau - T(theta_m'/N)/N."""
    Jm, Jl, N, Tc, Ts, b = ds.parameters("J_m J_l N T_c T_s b")
    tau = ds.inputs("tau")
    net = ds.Network().add(ds.Inertia(Jm, "motor"), ds.Torque(tau, "motor"),
                           ds.Gear(N, "motor", "load"), ds.Inertia(Jl, "load"),
                           ds.RotationalFriction(Tc, "load", Ts=Ts, viscous=b, name="brake"))
    th = net.coordinate("motor")
    assert same(net.position("load"), th / N)
    w = th.diff(t) / N
    hand_T = break_away(w, Tc, Ts, b)
    eom = net.equations()
    assert same(eom.mass_matrix, sp.Matrix([[Jm + Jl / N**2]]))
    assert same(eom.forcing, sp.Matrix([tau - hand_T / N]))
    assert same(net.outputs["brake.torque"], hand_T)
    assert same(net.outputs["brake.force"], hand_T)
    assert net.outputs["brake.stuck"] == sp.Piecewise((1, sp.Eq(w, 0)), (0, True))


def test_symbolic_levels_are_accepted_and_decidable_ones_checked():
    x, _, _, Fc, Fs, _, _, _, _ = laws()
    v = x.diff(t)
    assert same(ds.friction(v, Fc, Fs), break_away(v, Fc, Fs))  # Fs >= Fc undecidable here
    with pytest.raises(ME, match=r"Fs = F_c/2 is below the Coulomb level Fc = F_c"):
        ds.friction(v, Fc, Fc / 2)


# -- errors ----------------------------------------------------------------------------------
def _bad_velocities():
    x, y, _, _, _, _, _, _, _ = laws()
    xd, yd = x.diff(t), y.diff(t)
    return [
        (xd**2, r"x'\*\*2 is not linear in the velocities .*respect to x'"),
        (xd * yd, r"x'\*y' is not linear in the velocities .*respect to x' and y'"),
        (sp.Abs(xd), r"Abs\(x'\) is not linear in the velocities"),
        (x, r"relative velocity x holds no velocity"),
        (x.diff(t, 2), r"holds the acceleration x''"),
        ((sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1) * xd + y,
         r"does not depend on any velocity"),
        ("x'", r"relative velocity is the string"),
        (sp.I * xd, r"is not real"),
    ]


@pytest.mark.parametrize("k", range(8))
def test_bad_relative_velocity_is_named(k):
    v, words = _bad_velocities()[k]
    with pytest.raises(ME, match=r"^friction: .*" + words):
        ds.friction(v, 1)


@pytest.mark.parametrize("kwargs, words", [
    ({"Fc": 2, "Fs": 1}, r"static \(break-away\) level Fs = 1 is below the Coulomb level Fc = 2"),
    ({"Fc": -1}, r"Coulomb level Fc = -1 is negative"),
    ({"Fc": 1, "viscous": -0.5}, r"viscous = -0.5 is negative"),
    ({"Fc": 1, "Fs": 2, "stribeck_velocity": 0}, r"stribeck_velocity = 0 must be positive"),
    ({"Fc": 1, "Fs": 2, "stribeck_velocity": -1}, r"stribeck_velocity = -1 must be positive"),
    ({"Fc": 1, "Fs": 2, "stribeck_velocity": 1, "delta": 0}, r"delta = 0 must be positive"),
    ({"Fc": float("nan")}, r"Fc = nan is not a finite number"),
    ({"Fc": 1, "viscous": float("inf")}, r"viscous = oo is not a finite number"),
    ({"Fc": "F_c"}, r"Coulomb level Fc is the string 'F_c'"),
    ({"Fc": 1, "stribeck_velocity": 1}, r"stribeck_velocity is given but the static level Fs"),
    ({"Fc": ds.coordinates("x").diff(t)}, r"Fc = x' depends on a velocity"),
    ({"Fc": 1, "Fs": 1 + 2 * sp.I}, r"Fs = 1 \+ 2\*I is not real"),
])
def test_bad_levels_are_named(kwargs, words):
    x = ds.coordinates("x")
    with pytest.raises(ME, match=r"^friction: .*" + words):
        ds.friction(x.diff(t), **kwargs)


def test_bad_parts_are_named():
    with pytest.raises(ME, match=r"pad: the static \(break-away\) level Fs = 1 is below the "
                                 r"Coulomb level Fc = 2"):
        ds.Friction(2, "x", Fs=1, name="pad")
    with pytest.raises(ME, match=r"brake: the static \(break-away\) level Ts = 1 is below the "
                                 r"Coulomb level Tc = 2"):
        ds.RotationalFriction(2, "w", Ts=1, name="brake")
    with pytest.raises(ME, match=r"pad: Coulomb level Fc = -1 is negative"):
        ds.Friction(-1, "x", name="pad")
    with pytest.raises(ME, match=r"pad: viscous = -1 is negative"):
        ds.Friction(1, "x", viscous=-1, name="pad")
    with pytest.raises(ME, match=r"pad: stribeck_velocity = 0 must be positive"):
        ds.Friction(1, "x", Fs=2, stribeck_velocity=0, name="pad")
    with pytest.raises(ME, match=r"pad: both ends are node 'x'"):
        ds.Friction(1, "x", "x", name="pad")
    # between two nodes whose motion is prescribed there is no velocity to oppose
    u, w = ds.inputs("u w")
    net = ds.Network().add(ds.Displacement(u, "a"), ds.Displacement(w, "b"),
                           ds.Friction(1, "a", "b", name="pad"), ds.Mass(1, "c"),
                           ds.Spring(1, "c"))
    with pytest.raises(ME, match=r"pad \(relative velocity of 'a' and 'b'\): .* holds no "
                                 r"velocity"):
        net.equations()


def test_friction_on_a_node_without_mass_is_refused_by_part_and_node():
    """Reliability FR16: a spring, a force and dry friction on node x with no mass leave
    x' undetermined; the refusal names the friction part and the node."""
    k = ds.parameters("k")
    F = ds.inputs("F")
    net = ds.Network("n").add(ds.Spring(k, "x", "ground"), ds.Force(F, "x"),
                              ds.Friction(1.0, "x", name="fr"))
    with pytest.raises(ds.ModelError, match=r"fr: the friction acts on node 'x', which has no "
                                            r"mass.*add a ds.Mass at 'x'"):
        net.state_space()
    m = ds.parameters("m")
    ok = ds.Network("n").add(ds.Mass(m, "x"), ds.Spring(k, "x", "ground"), ds.Force(F, "x"),
                             ds.Friction(1.0, "x", name="fr"))
    assert "x" in ok.state_space().state_names
