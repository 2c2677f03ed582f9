"""Built-in example models from the course (../shared/DOMAIN.md, worked examples 1-3).

Each function works with its defaults and returns a namespace holding the model (``model``,
``net`` or ``ss``) and ``values``, parameter values it simulates with. Each is simulated
and checked against a physical fact by tests/test_examples_builtin.py, and each is also a
model file, examples/<function>.toml (tests/test_examples_files.py).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import sympy as sp

from .core.symbols import coordinates, inputs, parameters, t
from .describe import Lagrangian
from .describe.bodies import Frame, Particle, Point, RigidBody
from .describe.hamiltonian import Hamiltonian
from .describe.network import (
    Capacitor,
    Damper,
    Diode,
    Force,
    Inductor,
    Mass,
    Network,
    Resistor,
    Spring,
    Switch,
    VoltageSource,
)
from .form.statespace import StateSpace


def pendulum() -> SimpleNamespace:
    """Damped, torque-driven simple pendulum: m l^2 theta'' + c theta' + m g l sin(theta) = tau.

    A point mass m on a massless rod of length l, angle theta from the downward vertical,
    viscous damping c at the pivot, applied torque tau.
    """
    theta = coordinates("theta")
    m, l, g, c = parameters("m l g c")
    tau = inputs("tau")
    w = theta.diff(t)
    model = Lagrangian(
        T=m * l**2 * w**2 / 2, V=-m * g * l * sp.cos(theta), D=c * w**2 / 2, forces={theta: tau}
    )
    values = {m: 1.0, l: 0.5, g: 9.81, c: 0.2}
    return SimpleNamespace(model=model, theta=theta, m=m, l=l, g=g, c=c, tau=tau, values=values)


def symmetric_top() -> SimpleNamespace:
    """A heavy symmetric top on a fixed tip: ZXZ Euler angles (psi precession, theta
    nutation, phi spin), mass m, centre of mass at l along the symmetry axis, central
    moments (I1, I1, I3), gravity g along -N.z."""
    m, g, l, I1, I3 = parameters("m g l I1 I3")
    psi, th, ph = coordinates("psi theta phi")
    N = Frame("N")
    B = N.rotate("ZXZ", (psi, th, ph), name="B")
    C = Point("O").locate(l * B.z, name="C")
    body = RigidBody(m, C, B, inertia=(I1, I1, I3))
    model = Lagrangian.from_bodies([body], gravity=-g * N.z, coordinates=[psi, th, ph])
    values = {m: 0.5, g: 9.81, l: 0.05, I1: 2e-4, I3: 4e-4}
    return SimpleNamespace(model=model, q=[psi, th, ph], params=[m, g, l, I1, I3], N=N, B=B,
                           body=body, values=values)


def gimbal() -> SimpleNamespace:
    """A gyroscope in a gimbal: the outer gimbal (moment Ia) turns about N.z by a, the inner
    (Ib1, Ib1, Ib3) about the outer's x by b, the rotor (Ic1, Ic1, Ic3, mass mC, centre at
    h along the inner's z) about the inner's z by c; a motor torque T drives the rotor and
    reacts on the inner gimbal; gravity g along -N.z."""
    mA, mB, mC, g, h, Ia, Ib1, Ib3, Ic1, Ic3, T = parameters(
        "mA mB mC g h Ia Ib1 Ib3 Ic1 Ic3 T")
    a, b, c = coordinates("a b c")
    N = Frame("N")
    A = N.rotate_axis("z", a, name="A")
    B = A.rotate_axis("x", b, name="B")
    C = B.rotate_axis("z", c, name="C")
    O = Point("O")
    P = O.locate(h * B.z, name="P")
    bodies = [RigidBody(mA, O, A, inertia=(Ia, Ia, Ia)),
              RigidBody(mB, O, B, inertia=(Ib1, Ib1, Ib3)),
              RigidBody(mC, P, C, inertia=(Ic1, Ic1, Ic3))]
    model = Lagrangian.from_bodies(bodies, gravity=-g * N.z,
                                   loads=[(C, T * B.z), (B, -T * B.z)], coordinates=[a, b, c])
    # mA and mB sit at the fixed centre O: they do not enter the motion
    values = {mC: 0.5, g: 9.81, h: 0.02, Ia: 1e-3, Ib1: 5e-4, Ib3: 8e-4,
              Ic1: 2e-4, Ic3: 4e-4, T: 0.0}
    return SimpleNamespace(model=model, q=[a, b, c],
                           params=[mA, mB, mC, g, h, Ia, Ib1, Ib3, Ic1, Ic3, T], values=values)


def rolling_disc() -> SimpleNamespace:
    """A thin disc (mass m, radius r) rolling without slipping on a plane: yaw q1, lean q2,
    spin q3 and the contact point (x, y); the rolling condition (the disc's material point
    at the contact at rest) is two nonholonomic constraints."""
    m, g, r = parameters("m g r")
    q1, q2, q3, x, y = coordinates("q1 q2 q3 x y")
    N = Frame("N")
    L = N.rotate_axis("z", q1, name="Y").rotate_axis("x", q2, name="L")
    R = L.rotate_axis("y", q3, name="R")
    C = Point("O").locate(x * N.x + y * N.y + r * L.z, name="C")
    disc = RigidBody(m, C, R, inertia=(m * r**2 / 4, m * r**2 / 2, m * r**2 / 4))
    slip = C.velocity(N) - R.angular_velocity.cross(r * L.z)
    model = Lagrangian.from_bodies([disc], gravity=-g * N.z, coordinates=[q1, q2, q3, x, y],
                                   nonholonomic=[slip.dot(N.x), slip.dot(N.y)])
    return SimpleNamespace(model=model, q=[q1, q2, q3, x, y], params=[m, g, r],
                           values={m: 1.0, g: 9.81, r: 0.1})


def cart_chain_3d() -> SimpleNamespace:
    """A cart (mass M) on N.x carrying three point masses m on massless links of length l:
    the first turns about N.y, the second about the first link's x, the third about the
    second's y (a chain that leaves the plane); gravity g along -N.z."""
    M, m, l, g = parameters("M m l g")
    x, a, b, c = coordinates("x a b c")
    N = Frame("N")
    A = N.rotate_axis("y", a, name="A")
    B = A.rotate_axis("x", b, name="B")
    C = B.rotate_axis("y", c, name="C")
    P0 = Point("O").locate(x * N.x, name="P0")
    P1 = P0.locate(-l * A.z, name="P1")
    P2 = P1.locate(-l * B.z, name="P2")
    P3 = P2.locate(-l * C.z, name="P3")
    parts = [Particle(M, P0)] + [Particle(m, P) for P in (P1, P2, P3)]
    model = Lagrangian.from_bodies(parts, gravity=-g * N.z, coordinates=[x, a, b, c])
    return SimpleNamespace(model=model, q=[x, a, b, c], params=[M, m, l, g],
                           values={M: 1.0, m: 0.1, l: 0.3, g: 9.81})


def kepler(e: float = 0.6) -> SimpleNamespace:
    """A Kepler orbit in canonical form, H = |p|^2/2 - 1/|q| (unit masses and G), from the
    pericenter of the orbit of eccentricity e and semi-major axis 1: energy E = -1/2 and
    period 2 pi. ``energy(res)`` is H along a run."""
    x, y = coordinates("x y")
    px, py = coordinates("p_x p_y")
    ham = Hamiltonian((px**2 + py**2) / 2 - 1 / sp.sqrt(x**2 + y**2), [x, y], [px, py])
    x0 = {x: 1 - e, y: 0.0, px: 0.0, py: math.sqrt((1 + e) / (1 - e))}

    def energy(res):
        return (res["p_x"]**2 + res["p_y"]**2) / 2 - 1 / (res["x"]**2 + res["y"]**2) ** 0.5

    return SimpleNamespace(model=ham.state_space(), hamiltonian=ham, x0=x0, E=-0.5,
                           period=2 * math.pi, energy=energy, values={})


def dc_motor() -> SimpleNamespace:
    """Armature-controlled DC motor, charge q (current i = q') and shaft angle th (w = th').

    L i' + R i + K_b w = u and J w' + f w = K_m i, from T = L q'^2/2 + J th'^2/2,
    D = R q'^2/2 + f th'^2/2 and generalized forces u - K_b w on q, K_m i on th.
    """
    q, th = coordinates("q theta")
    L, R, J, f, Km, Kb = parameters("L R J f K_m K_b")
    u = inputs("u")
    i, w = q.diff(t), th.diff(t)
    model = Lagrangian(
        T=L * i**2 / 2 + J * w**2 / 2,
        D=R * i**2 / 2 + f * w**2 / 2,
        forces={q: u - Kb * w, th: Km * i},
    )
    values = {L: 1e-3, R: 1.0, J: 0.01, f: 0.1, Km: 0.05, Kb: 0.05}
    return SimpleNamespace(model=model, q=q, theta=th, L=L, R=R, J=J, f=f, K_m=Km, K_b=Kb, u=u,
                           values=values)


def n_link_pendulum(n: int = 2) -> SimpleNamespace:
    """Planar n-link pendulum: point masses m_i on massless rods l_i, angles q_i from the
    downward vertical, T = sum m_i |v_i|^2 / 2 and V = -sum m_i g y_i (y measured down).

    The standard benchmark of multibody derivations (sympy.physics.mechanics' n-pendulum).
    """
    q = coordinates([f"q{i}" for i in range(n)])
    m = parameters([f"m{i}" for i in range(n)])
    l = parameters([f"l{i}" for i in range(n)])
    g = parameters("g")
    y = vx = vy = sp.S.Zero
    T = V = sp.S.Zero
    for i in range(n):
        y += l[i] * sp.cos(q[i])
        vx += l[i] * sp.cos(q[i]) * q[i].diff(t)
        vy += -l[i] * sp.sin(q[i]) * q[i].diff(t)
        T += m[i] * (vx**2 + vy**2) / 2
        V += -m[i] * g * y
    model = Lagrangian(T, V, coordinates=q)
    values = {**{p: 1.0 for p in (*m, *l)}, g: 9.81}
    return SimpleNamespace(model=model, q=list(q), m=list(m), l=list(l), g=g, T=T, V=V,
                           values=values)


def mass_chain(n: int = 2, relative: bool = False) -> SimpleNamespace:
    """A chain of n masses m, each tied to the one before (the first to the ground) by a
    spring k and a damper c, pushed at the free end by the input F: a Network.

    In positions x_1..x_n, M x'' + C x' + K x = F e_n with M = m I, K = k T, C = c T and T
    the fixed-free chain's tridiagonal matrix (2 on the diagonal, 1 in the last place, -1
    beside it), whose eigenvalues are 2 - 2 cos((2j - 1) pi / (2n + 1)), j = 1..n. With
    ``relative``, node x2 is measured relative to x1, which couples their velocities in T.
    The scale benchmarks and tests use it (issue 10).
    """
    m, k, c = parameters("m k c")
    F = inputs("F")
    net = Network(f"chain{n}")
    prev = "ground"
    for i in range(1, n + 1):
        node = f"x{i}"
        net.add(Mass(m, node, name=f"M{i}"), Spring(k, node, prev, name=f"K{i}"),
                Damper(c, node, prev, name=f"C{i}"))
        prev = node
    if relative:
        net.measure("x2", relative_to="x1")
    net.add(Force(F, prev, name="push"))
    return SimpleNamespace(net=net, m=m, k=k, c=c, F=F, values={m: 1.0, k: 100.0, c: 0.5})


def star_network(n: int = 3, name: str = "star") -> SimpleNamespace:
    """A hub mass M pushed by F and tied by a spring k and a damper c to each of n masses m,
    spoke i also grounded by its own spring k (1 + i/n): no narrow band in any order of the
    states (the hub couples every mass), but an arrow pattern, which a minimum-degree order
    factors with no fill. ``values`` make it stiff (k = 1e4, m = 1e-3). The sparse-LU
    benchmark and tests use it (issue 10)."""
    m, k, c, M = parameters("m k c M")
    F = inputs("F")
    net = Network(f"{name}{n}").add(Mass(M, "hub", name="H"), Force(F, "hub", name="push"))
    for i in range(1, n + 1):
        net.add(Mass(m, f"x{i}", name=f"M{i}"), Spring(k, f"x{i}", "hub", name=f"K{i}"),
                Damper(c, f"x{i}", "hub", name=f"C{i}"),
                Spring(k * (1 + sp.Rational(i, n)), f"x{i}", name=f"G{i}"))
    return SimpleNamespace(net=net, m=m, k=k, c=c, M=M, F=F,
                           values={m: 1e-3, k: 1e4, c: 1.0, M: 1e-2})


def position_servo(name: str = "plant") -> SimpleNamespace:
    """J theta'' + b theta' = tau: a motor's shaft angle with viscous friction, from its
    energies, named ``name`` for interconnection; ``values`` J = 0.01, b = 0.1 (issue 11's
    loops: PID, state feedback, sampled control)."""
    th = coordinates("theta")
    J, b = parameters("J b")
    tau = inputs("tau")
    L = Lagrangian(J * th.diff(t) ** 2 / 2, 0, b * th.diff(t) ** 2 / 2, coordinates=[th],
                   forces={th: tau})
    return SimpleNamespace(ss=L.equations().state_space().named(name), J=J, b=b, tau=tau,
                           values={J: 0.01, b: 0.1})


def rc_ladder(n: int = 3) -> SimpleNamespace:
    """An RC ladder of n sections (a lumped transmission line) as a junction netlist: the
    source u at node n0, resistor R from node k-1 to k and capacitor C from k to ground.

    In the capacitor voltages, C v_k' = (v_{k-1} - 2 v_k + v_{k+1}) / R with v_0 = u and
    the last C v_n' = (v_{n-1} - v_n) / R: A = -T / (R C) with the fixed-free chain's T.
    """
    R, C = parameters("R C")
    u = inputs("u")
    net = Network(f"ladder{n}").add(VoltageSource(u, "n0", name="V"))
    for i in range(1, n + 1):
        net.add(Resistor(R, f"n{i - 1}", f"n{i}", name=f"R{i}"),
                Capacitor(C, f"n{i}", name=f"C{i}"))
    return SimpleNamespace(net=net, R=R, C=C, u=u, values={R: 1e3, C: 1e-6})


def dc_motor_current_speed(stiff: bool = True) -> SimpleNamespace:
    """The DC motor written by hand in its current i and speed w (DOMAIN example 3):
    i' = (u - R i - K_b w)/L, w' = (K_m i - f w)/J. ``values`` make it stiff
    (L/R = 1e-6 s beside J/f = 1 s) or, with ``stiff=False``, a small servomotor."""
    i, w = sp.symbols("i w", real=True)
    L, R, J, f, Km, Kb = parameters("L R J f K_m K_b")
    u = inputs("u")
    model = StateSpace([(u - R * i - Kb * w) / L, (Km * i - f * w) / J], [i, w], inputs=[u])
    values = ({L: 1e-6, R: 1.0, J: 1.0, f: 1.0, Km: 0.1, Kb: 0.1} if stiff else
              {L: 1e-3, R: 1.0, J: 0.01, f: 0.1, Km: 0.05, Kb: 0.05})
    return SimpleNamespace(model=model, i=i, w=w, u=u, L=L, R=R, J=J, f=f, K_m=Km, K_b=Kb,
                           values=values)


# -- power converters as netlists (issue 9): ideal switches and diodes by default (Ron = 0,
# Roff = inf); finite values make them resistive
def _converter(name: str, parts, values: dict, control) -> SimpleNamespace:
    net = Network(name).add(*parts)
    return SimpleNamespace(net=net, values=values, s=control)


def boost(Ron: float = 0.0, Roff: float = math.inf, Vf: float = 0.0) -> SimpleNamespace:
    """The notes' boost converter (example 2.3.13): Vin -- L -- node sw; the switch from sw
    to ground, the diode from sw to the output, C and the load R at the output. In
    continuous conduction the output averages Vin/(1 - D) for duty D."""
    L, C, R, Vin = parameters("L C R V_in")
    s = inputs("s")
    parts = [VoltageSource(Vin, "in", name="Vin"), Inductor(L, "in", "sw"),
             Switch(s, "sw", "ground", Ron=Ron, Roff=Roff, name="S"),
             Diode("sw", "out", Vf=Vf, Ron=Ron, Roff=Roff, name="D"),
             Capacitor(C, "out"), Resistor(R, "out")]
    return _converter("boost", parts, {L: 1e-3, C: 1e-4, R: 10.0, Vin: 12.0}, s)


def buck(Ron: float = 0.0, Roff: float = math.inf, Vf: float = 0.0) -> SimpleNamespace:
    """Buck converter: the switch from Vin to node sw, the freewheeling diode from ground
    to sw, L from sw to the output, C and R there; the output averages D Vin."""
    L, C, R, Vin = parameters("L C R V_in")
    s = inputs("s")
    parts = [VoltageSource(Vin, "in", name="Vin"),
             Switch(s, "in", "sw", Ron=Ron, Roff=Roff, name="S"),
             Diode("ground", "sw", Vf=Vf, Ron=Ron, Roff=Roff, name="D"),
             Inductor(L, "sw", "out"), Capacitor(C, "out"), Resistor(R, "out")]
    return _converter("buck", parts, {L: 1e-3, C: 1e-4, R: 10.0, Vin: 12.0}, s)


def buck_boost(Ron: float = 0.0, Roff: float = math.inf, Vf: float = 0.0) -> SimpleNamespace:
    """Inverting buck-boost: the switch from Vin to node sw, L from sw to ground, the diode
    from the output to sw, C and R at the output; the output averages -D/(1 - D) Vin."""
    L, C, R, Vin = parameters("L C R V_in")
    s = inputs("s")
    parts = [VoltageSource(Vin, "in", name="Vin"),
             Switch(s, "in", "sw", Ron=Ron, Roff=Roff, name="S"), Inductor(L, "sw"),
             Diode("out", "sw", Vf=Vf, Ron=Ron, Roff=Roff, name="D"),
             Capacitor(C, "out"), Resistor(R, "out")]
    return _converter("buck-boost", parts, {L: 1e-3, C: 1e-4, R: 10.0, Vin: 12.0}, s)


def half_wave_rectifier(capacitor: bool = True, Ron: float = 0.0, Roff: float = math.inf,
                        Vf: float = 0.0) -> SimpleNamespace:
    """A half-wave rectifier: a source v_in (an input), the diode from it to the output,
    the load R (and a smoothing capacitor C) at the output."""
    C, R = parameters("C R")
    v = inputs("v_in")
    parts = [VoltageSource(v, "in", name="Vs"),
             Diode("in", "out", Vf=Vf, Ron=Ron, Roff=Roff, name="D"), Resistor(R, "out")]
    values = {R: 100.0}
    if capacitor:
        parts.append(Capacitor(C, "out"))
        values[C] = 1e-3
    return _converter("half-wave rectifier", parts, values, v)


def switched_capacitor() -> SimpleNamespace:
    """A switched-capacitor stage: S1 (input s1) charges C1 from V_in, S2 (input s2, on
    the other phase of the clock) joins it to C2, loaded by R. Each closing moves charge
    in no time, shared by the capacitances (C1 v1 + C2 v2)/(C1 + C2); at a clock of
    period T the stage passes about V_in C1 / T to the load, a resistor T / C1."""
    V, C1, C2, R = parameters("V_in C1 C2 R")
    s1, s2 = inputs("s1 s2")
    parts = [VoltageSource(V, "in", name="Vin"), Switch(s1, "in", "a", name="S1"),
             Capacitor(C1, "a", name="C1"), Switch(s2, "a", "out", name="S2"),
             Capacitor(C2, "out", name="C2"), Resistor(R, "out", name="R")]
    return _converter("switched capacitor", parts,
                      {V: 5.0, C1: 1e-6, C2: 1e-5, R: 100.0}, (s1, s2))
