"""sympy.physics.mechanics models with constraints through from_bodies (references review
F1), and refusals by name of constraints and bodies that cannot be (reliability NH02, BD01)."""

import pytest
import sympy as sp
import sympy.physics.mechanics as me

import dynsim as ds
from dynsim.core.symbols import t


def _incline(constraint):
    """SymPy's test_lagrange.py::test_disc_on_an_incline_plane: a disc rolling down a plane
    at alpha, centre y along it, spin theta, y = R theta."""
    y, theta = me.dynamicsymbols("y theta")
    m, g, R, alpha = sp.symbols("m g R alpha", positive=True)
    N = me.ReferenceFrame("N")
    A = N.orientnew("A", "Axis", [sp.pi / 2 - alpha, N.z])
    B = A.orientnew("B", "Axis", [-theta, A.z])
    O = me.Point("O")
    O.set_vel(N, 0)
    Do = O.locatenew("Do", y * A.x)
    Do.set_vel(N, y.diff(me.dynamicsymbols._t) * A.x)
    D = me.RigidBody("D", Do, B, m, (m * R**2 / 2 * (B.z | B.z), Do))
    lg = ds.Lagrangian.from_bodies([D], gravity=g * N.x, frame=N, origin=O,
                                   coordinates=[y, theta], constraints=constraint(y, theta, R))
    return lg, (m, g, R, alpha)


def test_a_holonomic_constraint_in_mechanics_symbols_rolls_the_disc_at_two_thirds_g():
    """y'' = 2 g sin(alpha)/3 exactly, as SymPy asserts, with y - R theta = 0 written in
    mechanics' dynamicsymbols; the same as with the constraint in dynsim's coordinates."""
    lg, (m, g, R, alpha) = _incline(lambda y, th, R: [y - R * th])
    E, phi = lg.equations().state_space().implicit
    rates = list(E.LUsolve(phi))
    assert sp.simplify(rates[-1] - 2 * g * sp.sin(alpha) / 3) == 0
    yq, thq = ds.coordinates("y theta")
    ref, _ = _incline(lambda y, th, R: [yq - R * thq])
    E2, phi2 = ref.equations().state_space().implicit
    assert sp.simplify(sp.Matrix(rates) - E2.LUsolve(phi2)) == sp.zeros(len(rates), 1)


def test_a_nonholonomic_constraint_in_mechanics_symbols_is_the_same_as_dynsims():
    """A knife edge (Chaplygin's sleigh without offset) from a mechanics particle and body:
    -sin(th) x' + cos(th) y' = 0 in mechanics' symbols gives dynsim's own equations."""
    x, y, th = me.dynamicsymbols("x y theta")
    m, J = sp.symbols("m J", positive=True)
    N = me.ReferenceFrame("N")
    B = N.orientnew("B", "Axis", [th, N.z])
    O = me.Point("O")
    O.set_vel(N, 0)
    P = O.locatenew("P", x * N.x + y * N.y)
    P.set_vel(N, P.pos_from(O).dt(N))
    body = me.RigidBody("B", P, B, m, (me.inertia(B, 0, 0, J), P))
    tm = me.dynamicsymbols._t
    nh = [-sp.sin(th) * x.diff(tm) + sp.cos(th) * y.diff(tm)]
    lg = ds.Lagrangian.from_bodies([body], frame=N, origin=O, coordinates=[x, y, th],
                                   nonholonomic=nh)
    got = lg.equations().state_space(independent=[th, x], multipliers=False)
    xq, yq, tq = ds.coordinates("x y theta")
    mine = ds.Lagrangian(m * (xq.diff(t)**2 + yq.diff(t)**2) / 2 + J * tq.diff(t)**2 / 2, 0,
                         coordinates=[xq, yq, tq],
                         nonholonomic=[-sp.sin(tq) * xq.diff(t) + sp.cos(tq) * yq.diff(t)])
    ref = mine.equations().state_space(independent=[tq, xq], multipliers=False)
    assert got.state_names == ref.state_names
    (E1, f1), (E2, f2) = got.implicit, ref.implicit
    assert sp.simplify(E1.LUsolve(f1) - E2.LUsolve(f2)) == sp.zeros(len(f1), 1)


def test_dependent_nonholonomic_constraints_are_named():
    """x' - y' = 0 and 2 x' - 2 y' = 0 remove one motion, not two: refused by number."""
    x, y = ds.coordinates("x y")
    m = ds.parameters("m")
    with pytest.raises(ds.ModelError, match="constraints 1 and 2 are dependent"):
        ds.Lagrangian(m * (x.diff(t)**2 + y.diff(t)**2) / 2, 0,
                      nonholonomic=[x.diff(t) - y.diff(t), 2 * x.diff(t) - 2 * y.diff(t)])
    z = ds.coordinates("z")
    with pytest.raises(ds.ModelError, match="constraints 1, 2 and 3 are dependent"):
        ds.Lagrangian(m * (x.diff(t)**2 + y.diff(t)**2 + z.diff(t)**2) / 2, 0,
                      nonholonomic=[x.diff(t) - y.diff(t), y.diff(t) - z.diff(t),
                                    x.diff(t) - z.diff(t)])


def test_independent_nonholonomic_constraints_still_pass():
    """Two independent rows on three coordinates leave one motion."""
    x, y, z = ds.coordinates("x y z")
    m = ds.parameters("m")
    lg = ds.Lagrangian(m * (x.diff(t)**2 + y.diff(t)**2 + z.diff(t)**2) / 2, 0,
                       nonholonomic=[x.diff(t) - y.diff(t), y.diff(t) - sp.cos(x) * z.diff(t)])
    assert lg.equations().state_space(independent=[x], multipliers=False).state_names


def test_a_body_of_negative_mass_is_refused_by_name():
    th = ds.coordinates("theta")
    N = ds.Frame("N")
    B = N.rotate_axis("z", th, name="B")
    C = ds.Point("O").locate(B.x, name="C")
    with pytest.raises(ds.ModelError, match="rigid body B has mass -1.*must not be negative"):
        ds.RigidBody(-1.0, C, B, inertia=(1, 1, 1))
    with pytest.raises(ds.ModelError, match="particle P has mass -2"):
        ds.Particle(-2, C, name="P")
    k = ds.parameters("k", negative=True)
    with pytest.raises(ds.ModelError, match="must not be negative"):
        ds.Particle(k, C)
    assert ds.Particle(0, C).mass == 0  # a massless point stays allowed
