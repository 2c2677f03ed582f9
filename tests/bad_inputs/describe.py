"""Catalogue rows of the describing layer: names, energies, equations, networks, linear models.

Cases A01-A38, A48-A52 and B40-B65 of the reliability review
(../shared/reviews/reliability/REPORT.md), written anew, and A45/A46 for LinearModel.subs
under ids of their own. Silently wrong results (B50, B51,
B65) come first, then the unclear errors that are now clear ones, then rows that pin the
good behaviour.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

import dynsim as ds
from tests.bad_inputs import Case

t = ds.t
ME, PE = ds.ModelError, ds.ParameterError


# -- small models --------------------------------------------------------------------------
def osc():
    """m x'' + c x' + k x = F, by energies."""
    x = ds.coordinates("x")
    m, k, c = ds.parameters("m k c")
    F = ds.inputs("F")
    L = ds.Lagrangian(m * x.diff(t) ** 2 / 2, k * x**2 / 2, c * x.diff(t) ** 2 / 2, {x: F})
    return L.equations().state_space(), x, F


def pend():
    th = ds.coordinates("theta")
    m, l, g, c = ds.parameters("m l g c")
    tau = ds.inputs("tau")
    w = th.diff(t)
    L = ds.Lagrangian(m * l**2 * w**2 / 2, -m * g * l * sp.cos(th), c * w**2 / 2, {th: tau})
    return L.equations().state_space(), th, tau


PEND = {"m": 1.0, "l": 0.5, "g": 9.81, "c": 0.2}


def close(a, b, tol=1e-7):
    assert abs(float(a) - float(b)) <= tol * (1 + abs(float(b))), (a, b)


# -- class 3 first: names that silently changed the model -----------------------------------
def b50():
    M1, M2, K1, K2 = ds.parameters("M1 M2 K1 K2")
    return ds.Network("n").add(ds.Mass(M1, "x1"), ds.Spring(K1, "x1", "ground"),
                               ds.Mass(M2, "x1.v"), ds.Spring(K2, "x1.v", "ground"))


def b51():
    R, L = ds.parameters("R L")
    u = ds.inputs("u")
    net = ds.Network("c").add(ds.VoltageSource(u, "x1"), ds.Resistor(R, "x1", name="x1"),
                              ds.Inductor(L, "x1"))
    return net.state_space(outputs=["x1.v"])


def b65():
    M, K = ds.parameters("M K")
    return ds.Network("n").add(ds.Mass(M, "x1"), ds.Spring(K, "x1", "Ground")).state_space()


ROWS = [
    Case("B50", "a node named 'x1.v' beside node 'x1' (x1's velocity variable)", b50,
         ME, r"'x1\.v'.*contains '\.'"),
    Case("B51", "a Resistor named 'x1' on loop 'x1': 'x1.v' would be both", b51,
         ME, r"part 'x1' has the name of a node"),
    Case("B65", "'Ground' (capitalised) as the spring's fixed end", b65,
         ME, r"'Ground'.*spelled 'ground'"),
]


# -- class 2 that are now clear ---------------------------------------------------------------
def a12():
    return ds.Lagrangian(T=None)


def a17():
    x = ds.coordinates("x")
    k = ds.parameters("k")
    return ds.Lagrangian(sp.nan * x.diff(t) ** 2 / 2, k * x**2 / 2).equations()


def a18():
    x = ds.coordinates("x")
    k = ds.parameters("k")
    return ds.Lagrangian(sp.oo * x.diff(t) ** 2 / 2, k * x**2 / 2).equations()


def a19():
    x = ds.coordinates("x")
    k = ds.parameters("k")
    F = ds.inputs("F")
    return ds.Lagrangian(0, k * x**2 / 2, forces={x: F}).equations().state_space()


def a20():
    x, y = ds.coordinates("x y")
    m = ds.parameters("m")
    L = ds.Lagrangian(m * (x.diff(t) ** 2 + y.diff(t) ** 2) / 2, constraints=[x - 1, x - 2])
    return L.equations().state_space()


def a29():
    x = ds.coordinates("x")
    m = ds.parameters("m")
    return ds.Newton([sp.Eq(m * x.diff(t, 2), -x + 1 / (x - x))], [x])


def a30():
    x = ds.coordinates("x")
    return ds.Newton([sp.Eq(x.diff(t, 2), x.diff(t, 2))], [x])


def a34():
    x = sp.Symbol("x", real=True)
    return ds.StateSpace([-x, -2 * x], [x, x])


def a38():
    x = sp.Symbol("x", real=True)
    return ds.StateSpace([[-x]], [x])


def a45_subs(what):
    def run():
        ss, th, _ = pend()
        lin = ss.linearize(x0={th: 0}).subs({**PEND, "c": float("nan")})
        return getattr(lin, what)()
    return run


def a46_subs():
    ss, th, _ = pend()
    return ss.linearize(x0={th: 0}).subs({**PEND, "m": sp.oo}).stability()


def a50():
    ss, x, F = osc()
    lin = ss.linearize(x0={x: 0}, params={"m": 1, "k": 1, "c": 0})
    return lin.frequency_response([0.5, 1.0, 2.0], input=F, output="x")


def a51():
    ss, x, F = osc()
    lin = ss.linearize(x0={x: 0}, params={"m": 1, "k": 1, "c": 0.1})
    return lin.frequency_response([float("nan")], input=F, output="x")


def b45(value):
    def run():
        return ds.Network("n").add(ds.Mass(1, "x1", name="M"), ds.Spring(value, "x1"))
    return run


def b47():
    M1, M2, K1, K2 = ds.parameters("M1 M2 K1 K2")
    net = ds.Network("n").add(ds.Mass(M1, "x-1"), ds.Spring(K1, "x-1", "ground"),
                              ds.Mass(M2, "x_1"), ds.Spring(K2, "x_1", "x-1"))
    return net.state_space()


def b48():
    M, K = ds.parameters("M K")
    net = ds.Network("n").add(ds.Mass(M, "x1"), ds.Spring(K, "x1", "GROUND"))
    return net.state_space().linearize(params={"M": 1, "K": 1})


def b58():
    C = ds.parameters("C")
    u = ds.inputs("u")
    return ds.Network("c").add(ds.VoltageSource(u, "i1"), ds.Capacitor(C, "i1")).state_space()


def b60():
    M, K = ds.parameters("M K")
    return ds.Network("n").add(ds.Mass(M, "a"), ds.Spring(K, "b", "ground"),
                               ds.Lever(0, 1, "a", "b", name="lev"))


def b61():
    J1, J2, K = ds.parameters("J1 J2 K")
    return ds.Network("g").add(ds.Inertia(J1, "a"), ds.Inertia(J2, "b"),
                               ds.TorsionalSpring(K, "b", "ground"), ds.Gear(0, "a", "b", name="G"))


ROWS += [
    Case("A03", "parameters(123): not a string of names", lambda: ds.parameters(123),
         ValueError, r"names must be a string.*not 123"),
    Case("A12", "Lagrangian(T=None)", a12, ME, r"kinetic energy T is None"),
    Case("A17", "sp.nan as a coefficient of T", a17, ME, r"kinetic energy T.*NaN"),
    Case("A18", "an infinite mass sp.oo in T", a18, ME, r"kinetic energy T.*infinity"),
    Case("A19", "T = 0: no inertia and no damping", a19, ME,
         r"coordinate x have neither inertia.*nor damping"),
    Case("A20", "contradictory constraints x - 1 = 0 and x - 2 = 0", a20, ME,
         r"contradict each other: x - 1 = 0, x - 2 = 0"),
    Case("A29", "Newton equation holding 1/(x - x) = zoo", a29, ME,
         r"equation 1 became False.*infinite or NaN"),
    Case("A30", "Newton identity Eq(x'', x'')", a30, ME, r"equation 1 became True.*identical"),
    Case("A34", "StateSpace with state x listed twice", a34, ME, r"state x is listed twice"),
    Case("A38", "StateSpace f entry a nested list", a38, ME,
         r"f\[0\] is \[-x\], not an expression"),
    Case("A45s", "stability() after .subs(c=NaN)", a45_subs("stability"), PE,
         r"parameter c = nan is not finite"),
    Case("A46s", "stability() after .subs(m=oo)", a46_subs, PE, r"parameter m = oo is not finite"),
    Case("A50", "frequency_response at the undamped resonance", a50, ME,
         r"infinite at omega = 1 rad/s.*eigenvalue of A"),
    Case("A51", "frequency_response at omega = NaN", a51, ME, r"omega holds nan"),
    Case("B45", "a NaN spring stiffness", b45(float("nan")), ME,
         r"Spring: stiffness = nan is not a finite number"),
    Case("B45neg", "a negative spring stiffness", b45(-2.0), ME,
         r"Spring: stiffness = -2\.0+ is negative"),
    Case("B47", "nodes 'x-1' and 'x_1' (one identifier)", b47, ME,
         r"node names 'x-1' \(used by M1\) and 'x_1' \(used by M2\) both become.*x_1"),
    Case("B48", "'GROUND' as a reference node", b48, ME, r"'GROUND'.*spelled 'ground'"),
    Case("B58", "an ideal voltage source across a capacitor only", b58, ME,
         r"u, C form a loop of capacitors and voltage sources"),
    Case("B60", "a lever with arm d1 = 0", b60, ME, r"lev: arm d1 = 0.*nonzero"),
    Case("B61", "a gear of ratio 0", b61, ME, r"G: ratio = 0.*nonzero"),
]


# -- class 1: clear errors, pinned --------------------------------------------------------
def _x():
    return ds.coordinates("x")


def a13():
    m = ds.parameters("m")
    return ds.Lagrangian(m * sp.Symbol("x") ** 2, coordinates=[sp.Symbol("x")])


def a14():
    x = _x()
    return ds.Lagrangian(ds.parameters("m") * x.diff(t) ** 2 / 2, forces={"x": ds.inputs("F")})


def a15():
    x = _x()
    m = ds.parameters("m")
    return ds.Lagrangian(m * x.diff(t) ** 2 / 2 + m * x * x.diff(t, 2)).equations()


def a16():
    x, y = ds.coordinates("x y")
    m, k = ds.parameters("m k")
    return ds.Lagrangian(m * (x.diff(t) + y.diff(t)) ** 2 / 2, k * (x**2 + y**2) / 2).equations()


def a21():
    x = _x()
    m, k = ds.parameters("m k")
    return ds.Lagrangian(m * x.diff(t) ** 2 / 2, constraints=[k - 1]).equations()


def a22():
    x = _x()
    return ds.Lagrangian(ds.parameters("m") * (x.diff(t) + ds.inputs("u")) ** 2 / 2).equations()


def a23():
    x = _x()
    y = sp.Function("y")(t)
    return ds.Lagrangian(x.diff(t) ** 2 / 2, ds.parameters("k") * (x - y) ** 2 / 2,
                         coordinates=[x]).equations()


def newton(*eqs, coords=None):
    def run():
        x = _x()
        m, k = ds.parameters("m k")
        built = [e(x, m, k) for e in eqs]
        return ds.Newton(built, [x] if coords is None else coords(x)).equations()
    return run


def a28():
    x, y = ds.coordinates("x y")
    k = ds.parameters("k")
    acc = x.diff(t, 2) + y.diff(t, 2)
    return ds.Newton([sp.Eq(acc, -k * x), sp.Eq(acc, -k * y)], [x, y]).equations().state_space()


def net_of(parts):
    def run():
        return ds.Network("n").add(*parts())
    return run


def b40():
    M, K = ds.parameters("M K")
    net = ds.Network("n").add(ds.Mass(M, "x1"), ds.Spring(K, "x1"), ds.Force(ds.inputs("f"), "x3"))
    return net.equations()


def b55():
    M, K = ds.parameters("M K")
    net = ds.Network("n").add(ds.Mass(M, "x1"), ds.Spring(K, "x1"))
    return net.state_space(outputs=["K9.force"])


def b56():
    M, K = ds.parameters("M K")
    net = ds.Network("n").add(ds.Mass(M, "x1"), ds.Spring(K, "x1"))
    return net.measure("x9", relative_to="x1").equations()


def b57():
    J1, J2 = ds.parameters("J1 J2")
    return ds.Network("g").add(ds.Inertia(J1, "a"), ds.Inertia(J2, "b"),
                               ds.Gear(2, "a", "b", name="G1"),
                               ds.Gear(3, "a", "b", name="G2")).equations()


ROWS += [
    Case("A01", "coordinates('')", lambda: ds.coordinates(""), ValueError, r"no names given"),
    Case("A02", "coordinates('x-y')", lambda: ds.coordinates("x-y"), ValueError,
         r"'x-y' is not a usable name"),
    Case("A04", "inputs(['u', 3])", lambda: ds.inputs(["u", 3]), ValueError,
         r"3 is not a usable name"),
    Case("A11", "Lagrangian T given as a string", lambda: ds.Lagrangian(T="m*v**2/2"), ME,
         r"no coordinates could be read off T"),
    Case("A13", "coordinates=[Symbol('x')]", a13, ME, r"x is not a coordinate"),
    Case("A14", "forces keyed by the name 'x'", a14, ME, r"forces has a key 'x'"),
    Case("A15", "T with an acceleration", a15, ME, r"T depends on the acceleration of x"),
    Case("A16", "T = m (x' + y')^2/2 (singular)", a16, ME,
         r"velocity combination .*x'.*y' carries no inertia"),
    Case("A21", "a constraint that names no coordinate", a21, ME,
         r"constraint 1 \(k - 1 = 0\) does not involve any coordinate"),
    Case("A22", "T depends on an input", a22, ME, r"depends on input u"),
    Case("A23", "an undeclared function of time y(t) in V", a23, ME,
         r"contains y\(t\), a function of time"),
    Case("A24", "Newton equation written with ==", lambda: ds.Newton(
        [ds.parameters("m") * _x().diff(t, 2) == 0], [_x()]), ME,
        r"equation 1 evaluated to False.*sympy\.Eq"),
    Case("A25", "Newton: x''^2", newton(lambda x, m, k: sp.Eq(m * x.diff(t, 2) ** 2, -k * x)),
         ME, r"equation 1 is not linear in the acceleration of x"),
    Case("A26", "Newton: 2 equations for 1 coordinate", newton(
        lambda x, m, k: sp.Eq(m * x.diff(t, 2), -k * x), lambda x, m, k: sp.Eq(x, 0)), ME,
        r"2 equation\(s\) for 1 coordinate\(s\) \(x\)"),
    Case("A27", "Newton: third derivative", newton(
        lambda x, m, k: sp.Eq(m * x.diff(t, 3), -k * x)), ME, r"derivative of order 3"),
    Case("A28", "Newton: the same acceleration combination twice", a28, ME,
         r"do not determine the rates of the states \(x, y, x_dot, y_dot\)"),
    Case("A31", "StateSpace: 1 entry for 2 states", lambda: ds.StateSpace(
        [sp.Symbol("v")], [sp.Symbol("x"), sp.Symbol("v")]), ME, r"f has 1 entries but .* 2"),
    Case("A32", "StateSpace: state given as a string", lambda: ds.StateSpace(["-x"], ["x"]), ME,
         r"state 'x' is neither a coordinate"),
    Case("A33", "StateSpace: f holds x'", lambda: ds.StateSpace([-_x().diff(t)], [_x()]), ME,
         r"f\[0\] contains a derivative of x"),
    Case("A35", "StateSpace: input 'u' as a string", lambda: ds.StateSpace(
        [-sp.Symbol("x")], [sp.Symbol("x")], inputs=["u"]), ME, r"input 'u' is not a symbol"),
    Case("A37", "StateSpace: outputs names no state", lambda: ds.StateSpace(
        [-sp.Symbol("x")], [sp.Symbol("x")], outputs=["z"]), ME,
        r"output key 'z' is not a state"),
    Case("A48", "LinearModel.subs with an unknown name", lambda: pend()[0].linearize(
        x0={"theta": 0}).subs({"mass": 1}), PE, r"'mass', which is not a parameter"),
    Case("A49", "transfer_function to an unknown output", lambda: pend()[0].linearize(
        x0={"theta": 0}, params=PEND).transfer_function(input="tau", output="omega"), ME,
        r"'omega' is not an output"),
    Case("A52", "modes() of a symbolic model", lambda: pend()[0].linearize(
        x0={"theta": 0}).modes(), PE, r"modes\(\) needs numeric values for parameter\(s\)"),
    Case("B40", "a node with only a Force on it", b40, ME,
         r"node 'x3' is connected to nothing that gives it inertia"),
    Case("B42", "two springs both named K", net_of(lambda: [
        ds.Mass(ds.parameters("M"), "x1"), ds.Spring(ds.parameters("K"), "x1"),
        ds.Spring(ds.parameters("K"), "x1", "x2")]), ME, r"two parts are named 'K'"),
    Case("B43", "two numeric masses (default name Mass)", net_of(lambda: [
        ds.Mass(1, "x1"), ds.Mass(2, "x2")]), ME, r"two parts are named 'Mass'"),
    Case("B44", "Spring('x1', 'ground'): nodes first", lambda: ds.Spring("x1", "ground"), ME,
         r"the first argument is the string 'x1'"),
    Case("B46", "a node given as the number 1", lambda: ds.Spring(ds.parameters("K"), 1), ME,
         r"K: port a must be a node name"),
    Case("B52", "an empty network", lambda: ds.Network("empty").equations(), ME,
         r"empty: the network has no parts"),
    Case("B53", "a spring from ground to ground", lambda: ds.Spring(
        ds.parameters("K"), "ground", "ground"), ME, r"K: both ends are node 'ground'"),
    Case("B54", "a Mass and an Inertia on one node", lambda: ds.Network("n").add(
        ds.Mass(ds.parameters("M"), "a"), ds.Inertia(ds.parameters("J"), "a")).equations(), ME,
        r"node 'a' is translational for M but rotational for J"),
    Case("B55", "an output of an unknown part", b55, ME, r"'K9\.force' is not a node or part"),
    Case("B56", "measure() from an unknown node", b56, ME,
         r"measure\('x9'.*node 'x9' is connected to nothing"),
    Case("B57", "an inconsistent gear loop", b57, ME,
         r"loop of ideal transformers with inconsistent ratios.*node 'b'"),
    Case("B62", "DCMachine with missing arguments", lambda: ds.DCMachine(R=1), TypeError,
         r"missing 4 required positional arguments"),
    Case("B63", "two parts named P in different domains", net_of(lambda: [
        ds.Mass(ds.parameters("M"), "x", name="P"), ds.Inertia(ds.parameters("J"), "w",
                                                                name="P")]), ME,
        r"two parts are named 'P'"),
    Case("B64", "add() given a list", lambda: ds.Network("n").add(
        [ds.Mass(ds.parameters("M"), "x1")]), ME, r"is not a part \(ds\.Mass"),
]


# -- legitimate inputs: the right answer ----------------------------------------------------
def free_oscillation(name_of_state, build, params, t_end, exact):
    """Simulate a unit oscillation and compare with the exact value at t_end."""
    def run():
        ss = build()
        x0 = {s: 0.0 for s in ss.state_names}
        x0[name_of_state] = 1.0
        r = ss.simulate(t_end, x0=x0, params=params, rtol=1e-10, atol=1e-12, t_eval=[t_end])
        return r[name_of_state][-1]

    def check(value):
        close(value, exact, 1e-7)

    return run, check


def a05_model():
    th = ds.coordinates("θ")
    om = ds.parameters("ω")
    return ds.Lagrangian(th.diff(t) ** 2 / 2, om**2 * th**2 / 2).equations().state_space()


def a06_model():
    x = ds.coordinates("x")
    P = ds.parameters(" ".join(A06_NAMES))
    return ds.Lagrangian(x.diff(t) ** 2 / 2, sum(P) * x**2 / 2).equations().state_space()


def a07_model():
    q = ds.coordinates("int exp sin")
    k = ds.parameters("k")
    T = sum(qi.diff(t) ** 2 for qi in q) / 2
    return ds.Lagrangian(T, k * sum(qi**2 for qi in q) / 2).equations().state_space()


def a08_model():
    q = ds.coordinates("t")
    return ds.Lagrangian(q.diff(t) ** 2 / 2, ds.parameters("k") * q**2 / 2).equations() \
        .state_space()


def a09_model():
    x = ds.coordinates("x")
    return ds.Lagrangian(x.diff(t) ** 2 / 2, ds.parameters("x") * x**2 / 2).equations() \
        .state_space()


# not "t": a parameter named like time would print exactly as t does (row A06t)
A06_NAMES = "int double exp y x0 p u m f J sp main NAN M_PI".split()


def a06t():
    x = ds.coordinates("x")
    k = ds.parameters("t")
    return ds.Lagrangian(x.diff(t) ** 2 / 2, k * x**2 / 2).equations()


def b41():
    M, K, K2 = ds.parameters("M K K2")
    net = ds.Network("n").add(ds.Mass(M, "x1"), ds.Spring(K, "x1"), ds.Spring(K2, "x1", "x2"))
    return net.state_space()


def b41_check(ss):
    # the free spring end carries no force, so x2 follows x1 and only K holds the mass
    assert ss.state_names == ["x1", "x1_dot"], ss.state_names
    M, K = ds.parameters("M K")
    assert sp.simplify(ss.f[1] + K * ss.states[0] / M) == 0, ss.f


def b49():
    M, K = ds.parameters("M K")
    net = ds.Network("n").add(ds.Mass(M, "χ₁", name="Masse"),
                              ds.Spring(K, "χ₁", "ground", name="Feder"))
    return net.state_space(outputs=["Feder.force", "χ₁"])


def b59():
    K, B = ds.parameters("K B")
    net = ds.Network("n").add(ds.Mass(0, "x1", name="M"), ds.Spring(K, "x1"), ds.Damper(B, "x1"))
    return net.state_space()


def b59_check(ss):
    # a massless node between a spring and a damper relaxes at first order: B x' = -K x
    K, B = ds.parameters("K B")
    assert ss.state_names == ["x1"], ss.state_names
    assert sp.simplify(ss.f[0] + K * ss.states[0] / B) == 0, ss.f


def a36():
    x = sp.Symbol("x", real=True)
    a = ds.parameters("a")
    ss = ds.StateSpace([-a * x], [x], outputs={"y": sp.Symbol("xx")})
    return ss.simulate(1.0, x0={"x": 1.0}, params={"a": 1.0})


def a10():
    x = ds.coordinates("x")
    up, ui = ds.parameters("u"), ds.inputs("u")
    ss = ds.Lagrangian(x.diff(t) ** 2 / 2, up * x**2 / 2, forces={x: ui}).equations().state_space()
    r = ss.simulate(1.0, x0={"x": 0.0, "x_dot": 0.0}, params={"u": 4.0}, inputs={"u": 1.0},
                    rtol=1e-10, atol=1e-12, t_eval=[1.0])
    return r["x"][-1]


def b49_run():
    ss = b49()
    r = ss.simulate(1.0, x0={ss.state_names[0]: 1, ss.state_names[1]: 0},
                    params={"M": 1, "K": 4}, t_eval=[1.0], rtol=1e-10, atol=1e-12)
    return r["Feder.force"][-1]


_a05 = free_oscillation("θ", a05_model, {"ω": 3.0}, 2.0, np.cos(6.0))
_a06 = free_oscillation("x", a06_model, {n: 1 / len(A06_NAMES) for n in A06_NAMES}, 3.0,
                        np.cos(3.0))
_a07 = free_oscillation("exp", a07_model, {"k": 1.0}, 1.0, np.cos(1.0))
_a08 = free_oscillation("t", a08_model, {"k": 4.0}, 1.0, np.cos(2.0))
_a09 = free_oscillation("x", a09_model, {"x": 4.0}, 1.0, np.cos(2.0))

ROWS += [
    Case("A05", "Unicode names θ, ω: theta'' = -omega^2 theta", _a05[0], check=_a05[1]),
    Case("A06", "parameters named like C keywords and libm functions", _a06[0], check=_a06[1]),
    Case("A07", "coordinates named int, exp, sin", _a07[0], check=_a07[1]),
    Case("A08", "a coordinate named t", _a08[0], check=_a08[1]),
    Case("A09", "a parameter named like the coordinate x", _a09[0], check=_a09[1]),
    # two different symbols that print alike make the printed equations ambiguous (and
    # name-keyed values could reach the wrong one): refused, naming both
    Case("A06t", "a parameter named t beside time t", a06t, ME,
         r"symbol t that is not the model's t"),
    Case("A10", "a parameter and an input both named u", a10, ME,
         r"symbol u that is not the model's u"),
    Case("A36", "an output holding an undeclared symbol xx: it is a parameter", a36, PE,
         r"numeric values are needed for parameter\(s\) xx"),
    Case("B41", "a spring end that floats", b41, check=b41_check),
    Case("B49", "Unicode node and part names: Feder.force = K x", b49_run,
         check=lambda v: close(v, 4 * np.cos(2.0))),
    Case("B59", "Mass(0) between a spring and a damper", b59, check=b59_check),
]


# -- issue 8: friction (the errors the issue lists) ------------------------------------------
def h8_friction_nonlinear_slip():
    x = ds.coordinates("x")
    return ds.friction(x.diff(t) ** 2, 1.0)


ROWS += [
    Case("H8fr1", "a friction velocity that is not linear in the velocities",
         h8_friction_nonlinear_slip, ME, r"x'\*\*2 is not linear in the velocities"),
    Case("H8fr2", "a friction part whose static level is below its Coulomb level",
         lambda: ds.Friction(2.0, "x", Fs=1.0, name="pad"), ME,
         r"pad: .*Fs = 1\.0 is below the Coulomb level Fc = 2\.0"),
]
