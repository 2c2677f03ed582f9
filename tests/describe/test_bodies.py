"""Bodies in 3D (dynsim/describe/bodies.py): frames, points, particles and rigid bodies give
T, V and generalized forces whose Lagrange equations have the accelerations of
sympy.physics.mechanics' KanesMethod at random points; torque-free motion conserves energy
and angular momentum; bad kinematics are named."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from dynsim.core.errors import ModelError, ModelWarning
from tests.references.kane import kane, symmetric_top, symmetric_top_parts

me = pytest.importorskip("sympy.physics.mechanics")
t = ds.t


def ours_at(eom, coords, vals, q, qd):
    sub = {**vals, **{a.diff(t): b for a, b in zip(coords, qd)}, **dict(zip(coords, q))}
    A = np.array(eom.mass_matrix.subs(sub).evalf(), dtype=float)
    b = np.array(eom.forcing.subs(sub).evalf(), dtype=float).ravel()
    return np.linalg.solve(A, b)


def kane_at(KM, qs, us, vals, q, qd):
    sub = {**vals, **dict(zip(qs, q)), **dict(zip(us, qd))}
    M = np.array(KM.mass_matrix_full.subs(sub).evalf(), dtype=float)
    F = np.array(KM.forcing_full.subs(sub).evalf(), dtype=float).ravel()
    return np.linalg.solve(M, F)[len(qs):]


def compare(eom, coords, KM, kq, ku, params, seed=0, points=3):
    rng = np.random.default_rng(seed)
    n = len(coords)
    for _ in range(points):
        vals = dict(zip(params, rng.uniform(0.5, 2.0, len(params))))
        q, qd = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
        a, b = ours_at(eom, coords, vals, q, qd), kane_at(KM, kq, ku, vals, q, qd)
        assert np.abs(a - b).max() <= 1e-12 * (1 + np.abs(b).max())


def test_the_heavy_symmetric_top_has_kanes_accelerations():
    from dynsim.examples import symmetric_top as top
    ex = top()
    KM, kq, us = symmetric_top(*ex.params)
    compare(ex.model.equations(), ex.q, KM, kq, us, ex.params)


def test_a_gyroscope_in_a_gimbal_has_kanes_accelerations():
    """Outer gimbal about N.z (a), inner gimbal about A.x (b), rotor about B.z (c), with a
    motor torque on the rotor and its reaction on the inner gimbal, and gravity on an
    offset rotor (dynsim.examples.gimbal; tests/references/kane.gimbal)."""
    from dynsim.examples import gimbal
    from tests.references.kane import gimbal as kane_gimbal
    ex = gimbal()
    KM, kq, us = kane_gimbal(*ex.params)
    compare(ex.model.equations(), ex.q, KM, kq, us, ex.params)


def test_a_spherical_pendulum_particle_has_kanes_accelerations():
    m, g, l = ds.parameters("m g l")
    a, b = ds.coordinates("alpha beta")
    N = ds.Frame("N")
    B = N.rotate_axis("z", a, name="A").rotate_axis("x", b, name="B")
    P = ds.Point("O").locate(-l * B.z, name="P")
    L = ds.Lagrangian.from_bodies([ds.Particle(m, P)], gravity=-g * N.z, coordinates=[a, b])
    qa, qb = me.dynamicsymbols("alpha beta")
    NN = me.ReferenceFrame("N")
    BB = NN.orientnew("A", "Axis", (qa, NN.z))
    BB = BB.orientnew("B", "Axis", (qb, BB.x))
    O = me.Point("O")
    O.set_vel(NN, 0)
    PP = O.locatenew("P", -l * BB.z)
    PP.set_vel(NN, PP.pos_from(O).dt(NN))
    KM, us = kane(NN, [qa, qb], [me.Particle("P", PP, m)], [(PP, -m * g * NN.z)])
    compare(L.equations(), [a, b], KM, [qa, qb], us, [m, g, l])


def test_a_torque_free_asymmetric_body_conserves_energy_and_angular_momentum():
    """Tait-Bryan ZYX angles, I = (1, 2, 3), 100 s by Gauss-Legendre 6 (step 1e-3): T and
    |H| (H = R I w, in the inertial frame) stay constant to 1e-12 of their size."""
    ps, th, ph = ds.coordinates("yaw pitch roll")
    N = ds.Frame("N")
    B = N.rotate("ZYX", (ps, th, ph), name="B")
    body = ds.RigidBody(1, ds.Point("O"), B, inertia=(1, 2, 3))
    L = ds.Lagrangian.from_bodies([body], coordinates=[ps, th, ph])
    ss = L.equations().state_space()
    te = np.linspace(0, 100, 501)
    res = ss.simulate(100.0, x0={ps: 0.1, th: 0.2, ph: 0.3, "yaw_dot": 0.3, "pitch_dot": 0.5,
                                 "roll_dot": 1.0}, t_eval=te, method="gauss6", step=1e-3)
    w = B.w_own
    Tsym = body.kinetic_energy(N)
    Hvec = B.R * body.inertia * w
    rep_names = ["yaw", "pitch", "roll"]
    Xs = sp.symbols("x0:6")
    rep = {**{q.diff(t): Xs[3 + i] for i, q in enumerate([ps, th, ph])},
           **{q: Xs[i] for i, q in enumerate([ps, th, ph])}}
    fT = sp.lambdify(Xs, Tsym.xreplace(rep))
    fH = sp.lambdify(Xs, list(Hvec.xreplace(rep)))
    cols = [res[n] for n in rep_names] + [res[n + "_dot"] for n in rep_names]
    T_ = np.array([fT(*row) for row in zip(*cols)])
    H_ = np.array([np.linalg.norm(fH(*row)) for row in zip(*cols)])
    assert np.ptp(T_) < 1e-12 * T_[0] and np.ptp(H_) < 1e-12 * H_[0]


def test_bad_kinematics_is_named():
    N = ds.Frame("N")
    m = ds.parameters("m")
    q = ds.coordinates("q")
    B = N.rotate_axis("z", q, name="B")
    O = ds.Point("O")
    P = O.locate(B.x, name="P")
    with pytest.raises(ModelError, match="velocity of P in B cannot be found"):
        P.velocity(B)
    with pytest.raises(ModelError, match="not symmetric"):
        ds.RigidBody(m, P, B, inertia=[[1, 2, 0], [0, 1, 0], [0, 0, 1]])
    with pytest.raises(ModelError, match="not positive definite"):
        ds.RigidBody(m, P, B, inertia=(1, -1, 1))
    with pytest.raises(ModelError, match="triangle inequality"):
        ds.RigidBody(m, P, B, inertia=(1, 1, 5))
    with pytest.raises(ModelError, match="turns twice in a row"):
        N.rotate("ZZX", (q, q, q), name="C")
    with pytest.raises(ModelError, match="axis must be fixed"):
        N.rotate_axis(B.x, q, name="C")
    with pytest.raises(ModelError, match="different trees"):
        N.x + ds.Frame("M").x


def test_sympy_mechanics_objects_left_undefined_are_named():
    """A mechanics frame never oriented relative to the inertial one, and a point whose
    velocity was never set: each named, with what to set (not SymPy's bare ValueError)."""
    q = me.dynamicsymbols("q")
    m = sp.Symbol("m", positive=True)
    N, A = me.ReferenceFrame("N"), me.ReferenceFrame("A")
    O = me.Point("O")
    O.set_vel(N, 0)
    P = O.locatenew("P", A.x)
    body = me.RigidBody("body", P, A, m, (me.inertia(A, 1, 1, 1), P))
    with pytest.raises(ModelError, match=r"body cannot be used in N.*orient A relative to N"):
        ds.Lagrangian.from_bodies([body], frame=N, coordinates=[q])
    lost = me.Particle("p", me.Point("P2"), m)
    with pytest.raises(ModelError, match=r"p cannot be used in N.*set the point's velocity"):
        ds.Lagrangian.from_bodies([lost], frame=N, coordinates=[q])


def test_a_quaternion_frame_is_the_axis_rotation_it_encodes():
    """q = (cos(a/2), 0, 0, sin(a/2)) is the rotation by a about z: the same R, and the
    angular velocity 2 G q' = (0, 0, a')."""
    a = ds.coordinates("a")
    N = ds.Frame("N")
    Q = N.rotate_quaternion((sp.cos(a / 2), 0, 0, sp.sin(a / 2)), name="Q")
    A = N.rotate_axis("z", a, name="A")
    assert sp.simplify(Q.R - A.R) == sp.zeros(3, 3)
    assert sp.simplify(Q.w_own - sp.Matrix([0, 0, a.diff(t)])) == sp.zeros(3, 1)


def test_sympy_mechanics_bodies_are_accepted_and_give_the_same_top():
    """A user's own sympy.physics.mechanics top (ReferenceFrame, Point, RigidBody, a load
    at the centre) gives the equations of dynsim's own kinematics: its dynamicsymbols
    become dynsim coordinates of the same names."""
    from dynsim.examples import symmetric_top as top
    ex = top()
    m, g, l, I1, I3 = ex.params
    F = sp.Symbol("F", real=True)
    q, N, O, C, body = symmetric_top_parts(m, l, I1, I3)
    theirs = ds.Lagrangian.from_bodies([body], gravity=-g * N.z, frame=N, origin=O,
                                       coordinates=q, loads=[(C, F * N.x)])
    assert [str(c) for c in theirs.coordinates] == ["psi(t)", "theta(t)", "phi(t)"]
    mine = ds.Lagrangian.from_bodies([ex.body], gravity=-g * ex.N.z, coordinates=ex.q,
                                     loads=[(ex.body.center, F * ex.N.x)])
    assert sp.simplify(theirs.T - mine.T) == 0 and sp.simplify(theirs.V - mine.V) == 0
    for qi in ex.q:
        assert sp.simplify(theirs.forces[qi] - mine.forces[qi]) == 0
    with pytest.raises(ModelError, match="not a mix"):
        ds.Lagrangian.from_bodies([body, ex.body], frame=N, coordinates=q)


@pytest.mark.slow
def test_a_three_link_chain_on_a_cart_in_3d_has_kanes_accelerations():
    from dynsim.examples import cart_chain_3d
    from tests.references.kane import cart_chain
    ex = cart_chain_3d()
    KM, kq, us = cart_chain(*ex.params)
    compare(ex.model.equations(), ex.q, KM, kq, us, ex.params)


def test_the_intermediate_axis_flip_period_is_the_elliptic_closed_form():
    """Torque-free body I = (1, 2, 3) spun near its intermediate axis, w0 = (0.3, 1, 0.05)
    (L^2 < 2 E I2: the flips go round axis 1): w2 follows sn of period 4 K(k) / lam with
    lam^2 = (I2 - I1)(2E I3 - L^2)/(I1 I2 I3), k^2 = (I3 - I2)(L^2 - 2E I1) /
    ((I2 - I1)(2E I3 - L^2)) (Landau & Lifshitz, Mechanics, section 37, axes 1 and 3
    exchanged). ZXZ angles from theta = pi/2, which stays clear of their singularity."""
    from scipy.special import ellipk
    In = np.array([1.0, 2.0, 3.0])
    w0 = np.array([0.3, 1.0, 0.05])
    L2, E2 = np.sum((In * w0) ** 2), np.sum(In * w0**2)
    lam = np.sqrt((In[1] - In[0]) * (E2 * In[2] - L2) / In.prod())
    k2 = (In[2] - In[1]) * (L2 - E2 * In[0]) / ((In[1] - In[0]) * (E2 * In[2] - L2))
    period = 4 * ellipk(k2) / lam
    psi, th, ph = ds.coordinates("psi theta phi")
    N = ds.Frame("N")
    B = N.rotate("ZXZ", (psi, th, ph), name="B")
    body = ds.RigidBody(1, ds.Point("O"), B, inertia=tuple(In))
    ss = ds.Lagrangian.from_bodies([body], coordinates=[psi, th, ph]).equations().state_space()
    q0 = {psi: 0.0, th: np.pi / 2, ph: 0.0}
    r = sp.symbols("r0:3")
    w_at = B.w_own.xreplace({q.diff(t): ri for q, ri in zip([psi, th, ph], r)}).subs(q0)
    rates = sp.solve([w_at[i] - w0[i] for i in range(3)], r)
    x0 = {**q0, **{f"{n}_dot": float(rates[ri]) for n, ri in zip(("psi", "theta", "phi"), r)}}
    te = np.linspace(0, 60, 60001)
    res = ss.simulate(60.0, x0=x0, t_eval=te, rtol=1e-12, atol=1e-12, method="DOP853")
    X = sp.symbols("x0:6")
    rep = {**{q.diff(t): X[3 + i] for i, q in enumerate([psi, th, ph])},
           **{q: X[i] for i, q in enumerate([psi, th, ph])}}
    w2 = sp.lambdify(X, B.w_own[1].xreplace(rep), "numpy")(
        *[res[n] for n in ("psi", "theta", "phi")],
        *[res[n + "_dot"] for n in ("psi", "theta", "phi")])
    k = np.flatnonzero(np.sign(w2[1:]) != np.sign(w2[:-1]))
    crossings = te[k] - w2[k] * (te[k + 1] - te[k]) / (w2[k + 1] - w2[k])
    assert len(crossings) >= 6
    measured = 2 * np.mean(np.diff(crossings))
    assert measured == pytest.approx(period, rel=1e-6)
    assert np.abs(np.sin(res["theta"])).min() > 0.2


@pytest.mark.slow
def test_a_unit_quaternion_body_reduces_to_eulers_equations_and_flips_on_time():
    """Four quaternion coordinates with |q|^2 = 1 as a holonomic constraint, reduced to the
    body's angular velocity (speeds = w_own): the reduced mass matrix is the inertia
    (1, 2, 3), the rates are Euler's equations (over |q|^2, which is 1 on the constraint),
    the norm holds to 1e-9 and the intermediate-axis flip comes at Landau's 4 K(k) / lam;
    the multipliers, whose expressions grow to millions of operations, are refused by
    name when insisted on, and left out with a warning by default."""
    from scipy.special import ellipk
    e = ds.coordinates("e0 e1 e2 e3")
    N = ds.Frame("N")
    B = N.rotate_quaternion(e, name="B")
    body = ds.RigidBody(1, ds.Point("O"), B, inertia=(1, 2, 3))
    with pytest.raises(ModelError, match=r"e0, e1, e2, e3 are the unit quaternion of frame "
                                         r"B: give their norm as a constraint"):
        ds.Lagrangian.from_bodies([body], coordinates=e).equations()
    eom = ds.Lagrangian.from_bodies([body], coordinates=e,
                                    constraints=[sum(x**2 for x in e) - 1]).equations()
    w = B.w_own
    speeds = {"w1": w[0], "w2": w[1], "w3": w[2]}
    with pytest.raises(ModelError, match="grows to .* multipliers=False"):
        eom.state_space(speeds=speeds, multipliers=True)
    with pytest.warns(ModelWarning, match="multipliers are left out"):
        assert "lambda1" not in eom.state_space(speeds=speeds).output_names
    ss = eom.state_space(speeds=speeds, multipliers=False)
    E, phi = ss.implicit
    assert sp.simplify(E[4:, 4:] - sp.diag(1, 2, 3)) == sp.zeros(3, 3)
    # the rates against Euler's (I2 - I3) w2 w3, (I3 - I1) w3 w1, (I1 - I2) w1 w2 over
    # |q|^2, at random points on and off |q| = 1 (simplify on these 17,000-operation
    # expressions costs a quarter of a minute; their exact content is checked by Kane's
    # accelerations for the other rotations and by the flip period below)
    w1, w2, w3 = sp.symbols("w1 w2 w3", real=True)
    norm = sum(x**2 for x in e)
    euler = [-w2 * w3, 2 * w1 * w3, -w1 * w2]
    rng = np.random.default_rng(3)
    for scale in (1.0, 1.0, 0.7, 1.3):
        qv = rng.normal(size=4)
        at = {**dict(zip(e, scale * qv / np.linalg.norm(qv))),
              **dict(zip((w1, w2, w3), rng.uniform(-2, 2, 3)))}
        ours = [float(p.xreplace(at)) for p in phi[4:]]
        theirs = [float((r / norm).xreplace(at)) for r in euler]
        np.testing.assert_allclose(ours, theirs, rtol=1e-12, atol=1e-12)
    In, w0 = np.array([1.0, 2.0, 3.0]), np.array([0.3, 1.0, 0.05])
    L2, E2 = np.sum((In * w0) ** 2), np.sum(In * w0**2)
    lam = np.sqrt((In[1] - In[0]) * (E2 * In[2] - L2) / In.prod())
    k2 = (In[2] - In[1]) * (L2 - E2 * In[0]) / ((In[1] - In[0]) * (E2 * In[2] - L2))
    te = np.linspace(0, 60, 6001)
    res = ss.simulate(60.0, x0={e[0]: 1, e[1]: 0, e[2]: 0, e[3]: 0, "w1": w0[0],
                                "w2": w0[1], "w3": w0[2]}, t_eval=te, rtol=1e-12, atol=1e-12)
    Q = np.array([res[f"e{i}"] for i in range(4)])
    assert np.abs((Q**2).sum(0) - 1).max() < 1e-9
    y = res["w2"]
    k = np.flatnonzero(np.sign(y[1:]) != np.sign(y[:-1]))
    crossings = te[k] - y[k] * (te[k + 1] - te[k]) / (y[k + 1] - y[k])
    assert len(crossings) >= 6
    assert 2 * np.mean(np.diff(crossings)) == pytest.approx(4 * ellipk(k2) / lam, rel=1e-8)
