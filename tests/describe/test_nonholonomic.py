"""Nonholonomic constraints (dynsim/describe/nonholonomic.py): a knife-edge sled follows its
closed-form circle with the centripetal contact force as its multiplier; a rolling disc has
KanesMethod's accelerations (with dependent speeds) at random points; a velocity constraint
given as holonomic, a nonlinear one and redundant ones are named."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from dynsim.core.errors import ModelError, ModelWarning
from tests.references.kane import rolling_disc

t = ds.t


@pytest.fixture(scope="module")
def sled():
    x, y, th = ds.coordinates("x y theta")
    m, J = ds.parameters("m J")
    T = m * (x.diff(t)**2 + y.diff(t)**2) / 2 + J * th.diff(t)**2 / 2
    knife = -sp.sin(th) * x.diff(t) + sp.cos(th) * y.diff(t)  # no sideways slip
    return ds.Lagrangian(T, coordinates=[th, x, y], nonholonomic=[knife]), (x, y, th), (m, J)


def test_a_knife_edge_sled_follows_its_circle_for_laps(sled):
    """With forward speed v and yaw rate w as the speeds: theta' = w, x' = v cos(theta),
    y' = v sin(theta), w' = v' = 0; the path is the circle of radius v/w, and the contact
    force is m v w (centripetal)."""
    L, (x, y, th), (m, J) = sled
    ss = L.equations().state_space(speeds={"w": th.diff(t),
                                           "v": sp.cos(th) * x.diff(t) + sp.sin(th) * y.diff(t)})
    E, phi = ss.implicit
    w, v = sp.symbols("w v", real=True)
    assert sp.simplify(E - sp.diag(1, 1, 1, J, m)) == sp.zeros(5, 5)
    assert [sp.simplify(e) for e in phi] == [w, v * sp.cos(th), v * sp.sin(th), 0, 0]
    assert sp.simplify(ss.outputs["lambda_0"] - m * v * w) == 0
    te = np.linspace(0, 30, 301)  # two laps of 4 pi s
    res = ss.simulate(30.0, x0={th: 0, x: 0, y: 0, "w": 0.5, "v": 2.0},
                      params={m: 1.0, J: 0.3}, t_eval=te, rtol=1e-12, atol=1e-12)
    R = 2.0 / 0.5
    np.testing.assert_allclose(res["x"], R * np.sin(0.5 * te), atol=1e-9)
    np.testing.assert_allclose(res["y"], R * (1 - np.cos(0.5 * te)), atol=1e-9)
    np.testing.assert_allclose(res["lambda_0"], 1.0, atol=1e-9)


def test_the_velocities_as_speeds_give_the_same_motion_where_they_are_independent(sled):
    """Independent x' (y' = x' tan(theta)) is valid while |theta| < pi/2."""
    L, (x, y, th), (m, J) = sled
    ss = L.equations().state_space(independent=[th, x])
    te = np.linspace(0, 2.5, 26)
    res = ss.simulate(2.5, x0={th: 0, x: 0, y: 0, "theta_dot": 0.5, "x_dot": 2.0},
                      params={m: 1.0, J: 0.3}, t_eval=te, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(res["y"], 4.0 * (1 - np.cos(0.5 * te)), atol=1e-9)


@pytest.mark.slow
def test_a_rolling_disc_has_kanes_accelerations():
    from dynsim.examples import rolling_disc as disc
    ex = disc()
    m, g, r = ex.params
    q1, q2, q3, x, y = ex.q
    E, phi = ex.model.equations().state_space(independent=[q1, q2, q3],
                                              multipliers=False).implicit
    KM, Q, U, vc = rolling_disc(m, g, r)
    rng = np.random.default_rng(1)
    for _ in range(3):
        vals = {m: rng.uniform(0.5, 2), g: 9.81, r: rng.uniform(0.5, 2)}
        qv, ui = rng.uniform(-1, 1, 5), rng.uniform(-1, 1, 3)
        sub = {**vals, **dict(zip([q1, q2, q3, x, y], qv)),
               **{a.diff(t): b for a, b in zip([q1, q2, q3], ui)}}
        ours = np.linalg.solve(np.array(E.subs(sub).evalf(), dtype=float),
                               np.array(phi.subs(sub).evalf(), dtype=float).ravel())
        point = {**vals, **dict(zip(Q, qv)), **dict(zip(U[:3], ui))}
        point.update(sp.solve([c.subs(point) for c in vc], U[3:]))
        kane = np.linalg.solve(np.array(KM.mass_matrix_full.subs(point).evalf(), dtype=float),
                               np.array(KM.forcing_full.subs(point).evalf(),
                                        dtype=float).ravel())
        assert np.abs(ours - kane[:8]).max() <= 1e-12 * (1 + np.abs(kane).max())


@pytest.mark.slow
def test_a_rolling_coin_precesses_steadily_at_the_closed_form_rate():
    """Steady precession of a thin disc (lean theta, yaw rate Omega): with w_y = q3' +
    Omega sin(theta) its spin about the axle, Euler's equation about the centre with the
    contact force m a_C + m g gives the condition (r/4) Omega^2 sin cos - (3 r/2) Omega w_y
    cos = g sin (the classical tan(theta) = 3 v^2 / (2 g R) for a small coin, v = r w_y,
    R = v / Omega). Exactly: the reduced equations give u' = 0 there. Numerically: the lean
    stays at theta, the yaw turns at Omega, and the centre runs round a circle of radius
    |r w_y / Omega|."""
    from dynsim.examples import rolling_disc as disc
    ex = disc()
    m, g, r = ex.params
    q1, q2, q3, x, y = ex.q
    ss = ex.model.equations().state_space(independent=[q1, q2, q3], multipliers=False)
    th, Om = sp.symbols("theta Omega", real=True)
    wy = (r / 4 * Om**2 * sp.sin(th) * sp.cos(th) - g * sp.sin(th)) / (
        sp.Rational(3, 2) * r * Om * sp.cos(th))
    steady = {q1.diff(t): Om, q2.diff(t): 0, q3.diff(t): wy - Om * sp.sin(th), q2: th}
    _, phi = ss.implicit
    assert [sp.simplify(e.subs(steady)) for e in phi[5:]] == [0, 0, 0]
    values = {m: 1.0, g: 9.81, r: 0.5}
    lean, rate = 0.3, 2.0
    spin = float((wy - Om * sp.sin(th)).subs({**values, th: lean, Om: rate}))
    te = np.linspace(0, 10, 201)
    res = ss.simulate(10.0, x0={q1: 0, q2: lean, q3: 0, x: 0, y: 0, "q1_dot": rate,
                                "q2_dot": 0, "q3_dot": spin},
                      params=values, t_eval=te, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(res["q2"], lean, atol=1e-10)
    np.testing.assert_allclose(res["q1"], rate * te, atol=1e-10)
    # the centre C = contact + r L.z, L.z = (sin q1 sin q2, -cos q1 sin q2, cos q2)
    cx = res["x"] + 0.5 * np.sin(res["q1"]) * np.sin(res["q2"])
    cy = res["y"] - 0.5 * np.cos(res["q1"]) * np.sin(res["q2"])
    D, E, F = np.linalg.lstsq(np.column_stack([cx, cy, np.ones_like(cx)]),
                              -(cx**2 + cy**2), rcond=None)[0]
    radius = np.sqrt(D**2 / 4 + E**2 / 4 - F)
    w_y = spin + rate * np.sin(lean)
    assert radius == pytest.approx(abs(0.5 * w_y / rate), rel=1e-9)
    assert np.ptp(np.hypot(cx + D / 2, cy + E / 2)) < 1e-9


@pytest.mark.slow
def test_holonomic_and_nonholonomic_constraints_reduce_together():
    """A sled carrying a slider s held to x (s - x = 0, mass m2 moving along N.x only) moves
    as the sled of mass m + m2 along x and m along y; the holonomic multiplier is the
    slider's force m2 x''; a start off s = x is refused."""
    x, y, th, s = ds.coordinates("x y theta s")
    m, m2, J = ds.parameters("m m2 J")
    knife = -sp.sin(th) * x.diff(t) + sp.cos(th) * y.diff(t)
    speeds = {"w": th.diff(t), "v": sp.cos(th) * x.diff(t) + sp.sin(th) * y.diff(t)}
    T = m * (x.diff(t)**2 + y.diff(t)**2) / 2 + J * th.diff(t)**2 / 2 + m2 * s.diff(t)**2 / 2
    ss = ds.Lagrangian(T, coordinates=[th, x, y, s], constraints=[s - x],
                       nonholonomic=[knife]).equations().state_space(speeds=speeds)
    assert ss.output_names[-2:] == ["lambda1", "lambda_0"]
    T_ref = (m + m2) * x.diff(t)**2 / 2 + m * y.diff(t)**2 / 2 + J * th.diff(t)**2 / 2
    ref = ds.Lagrangian(T_ref, coordinates=[th, x, y],
                        nonholonomic=[knife]).equations().state_space(speeds=speeds)
    te = np.linspace(0, 5, 5001)
    vals = {m: 1.0, m2: 0.5, J: 0.3}
    start = {th: 0.2, x: 0.1, y: 0, "w": 0.5, "v": 2.0}
    opts = dict(params=vals, t_eval=te, rtol=1e-12, atol=1e-12)
    a = ss.simulate(5.0, x0={**start, s: 0.1}, **opts)
    b = ref.simulate(5.0, x0=start, **opts)
    for name in ("theta", "x", "y", "w", "v"):
        np.testing.assert_allclose(a[name], b[name], atol=1e-9)
    np.testing.assert_array_equal(a["s"], a["x"])
    xdd = np.gradient(a["v"] * np.cos(a["theta"]), te, edge_order=2)
    np.testing.assert_allclose(a["lambda1"], 0.5 * xdd, atol=1e-6)
    with pytest.raises(ModelError, match="the constraint s - x = 0 is 0.2"):
        ss.simulate(1.0, x0={**start, s: 0.3}, params=vals)


@pytest.mark.slow
def test_a_holonomic_model_reduces_to_a_speed():
    """A pendulum in Cartesian coordinates (x, y, x^2 + y^2 = l^2) reduced to the speed
    w = (x y' - y x') / l^2 moves as m l^2 theta'' = -m g l sin(theta) with x = l sin,
    y = -l cos; the multiplier is the rod's force; a model without constraints refuses
    speeds=."""
    x, y = ds.coordinates("x y")
    m, g, l = ds.parameters("m g l")
    L = ds.Lagrangian(m * (x.diff(t)**2 + y.diff(t)**2) / 2, m * g * y, coordinates=[x, y],
                      constraints=[x**2 + y**2 - l**2])
    ss = L.equations().state_space(speeds={"w": (x * y.diff(t) - y * x.diff(t)) / l**2})
    th = ds.coordinates("theta")
    ref = ds.Lagrangian(m * l**2 * th.diff(t)**2 / 2, -m * g * l * sp.cos(th)).equations() \
        .state_space()
    te = np.linspace(0, 5, 501)
    vals = {m: 1.0, g: 9.81, l: 0.7}
    a = ss.simulate(5.0, x0={x: 0.7 * np.sin(1.0), y: -0.7 * np.cos(1.0), "w": 0.5},
                    params=vals, t_eval=te, rtol=1e-12, atol=1e-12)
    b = ref.simulate(5.0, x0={th: 1.0, "theta_dot": 0.5}, params=vals, t_eval=te,
                     rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(a["x"], 0.7 * np.sin(b["theta"]), atol=1e-9)
    np.testing.assert_allclose(a["w"], b["theta_dot"], atol=1e-9)
    # m x'' = 2 x lambda1: the rod's pull, lambda1 = -m (l w^2 + g cos(theta)) / (2 l)
    tension = -(0.7 * b["theta_dot"]**2 + 9.81 * np.cos(b["theta"])) / (2 * 0.7)
    np.testing.assert_allclose(a["lambda1"], tension, atol=1e-8)
    free = ds.Lagrangian(m * x.diff(t)**2 / 2, coordinates=[x]).equations()
    with pytest.raises(ModelError, match="has no constraints"):
        free.state_space(speeds={"w": x.diff(t)})


def test_a_constraint_substituted_into_T_is_warned_about():
    """The sled with the knife edge substituted into T (y' = x' tan(theta)) and also given
    as nonholonomic: T holds no y', which the constraint involves; the warning says why
    that model is wrong and what to write instead."""
    x, y, th = ds.coordinates("x y theta")
    m, J, g = ds.parameters("m J g")
    T = m * x.diff(t)**2 * (1 + sp.tan(th)**2) / 2 + J * th.diff(t)**2 / 2
    knife = -sp.sin(th) * x.diff(t) + sp.cos(th) * y.diff(t)
    with pytest.warns(ModelWarning, match="T holds no velocity of y.*substituted"):
        ds.Lagrangian(T, V=m * g * y, coordinates=[th, x, y], nonholonomic=[knife])


def test_the_rolling_discs_default_model_leaves_out_multipliers_too_large_to_compile():
    """A new user's first call, state_space() with no options: the disc's contact forces
    hold its accelerations solved symbolically (876,000 operations), so they are left out
    with a warning that says so and how to get them, and the model is the reduced one."""
    from dynsim.examples import rolling_disc as disc
    ex = disc()
    with pytest.warns(ModelWarning, match="lambda_0 grows to .* left out"):
        ss = ex.model.equations().state_space()
    assert ss.output_names == ss.state_names and len(ss.state_names) == 8


@pytest.mark.slow
def test_a_sled_on_the_sympy_backend_moves_as_on_symengine():
    """A potential SymEngine cannot hold (sinc) sends the derivation to SymPy, while the
    constraint rows were formed on SymEngine: the rows move through the user's objects and
    the contact force's output holds no private symbol; the motion and the force equal
    those of the same sled with sin(theta)/theta written out, derived on SymEngine."""
    x, y, th = ds.coordinates("x y theta")
    m, J, k = ds.parameters("m J k")
    T = m * (x.diff(t)**2 + y.diff(t)**2) / 2 + J * th.diff(t)**2 / 2
    knife = -sp.sin(th) * x.diff(t) + sp.cos(th) * y.diff(t)
    runs = []
    for V in (k * sp.sinc(th), k * sp.sin(th) / th):
        eq = ds.Lagrangian(T, V, coordinates=[th, x, y], nonholonomic=[knife]).equations()
        runs.append(eq.state_space(independent=[th, x]).simulate(
            1.0, x0={th: 0.1, x: 0, y: 0, "theta_dot": 0.5, "x_dot": 1.0},
            params={m: 1, J: 0.3, k: 0.2}, t_eval=np.linspace(0, 1, 21), rtol=1e-12,
            atol=1e-12))
        runs[-1].backend = eq.table.backend
    assert [r.backend for r in runs] == ["sympy", "symengine"]
    for name in ("theta", "y", "lambda_0"):
        np.testing.assert_allclose(runs[0][name], runs[1][name], rtol=1e-10, atol=1e-12)


def test_bad_nonholonomic_constraints_are_named(sled):
    L, (x, y, th), (m, J) = sled
    T = m * (x.diff(t)**2 + y.diff(t)**2) / 2 + J * th.diff(t)**2 / 2
    knife = -sp.sin(th) * x.diff(t) + sp.cos(th) * y.diff(t)
    with pytest.raises(ModelError, match="goes to nonholonomic="):
        ds.Lagrangian(T, coordinates=[th, x, y], constraints=[knife])
    with pytest.raises(ModelError, match="not linear in the velocities"):
        ds.Lagrangian(T, coordinates=[th, x, y], nonholonomic=[x.diff(t)**2 - y.diff(t)])
    with pytest.raises(ModelError, match="redundant"):
        ds.Lagrangian(T, coordinates=[th, x, y],
                      nonholonomic=[knife, 2 * knife]).equations().state_space()
    with pytest.raises(ModelError, match=r"\[A; W\] is singular"):
        L.equations().state_space(speeds={"a": th.diff(t), "b": knife})
    with pytest.raises(ModelError, match="leave 2 independent speeds"):
        L.equations().state_space(independent=[th])


def test_noether_is_refused_with_nonholonomic_constraints(sled):
    """The free sled conserves m x' by Noether; the knife edge's force does not: refused."""
    L, _, _ = sled
    with pytest.raises(ModelError, match="nonholonomic constraints' forces"):
        L.conserved_quantities()


def test_the_derivation_shows_the_constraint_forces(sled):
    """Each coordinate's equation carries sum_k A_ki lambda_k: the sled's x equation is
    m x'' = -sin(theta) lambda_0."""
    L, (x, y, th), (m, J) = sled
    steps = L.derivation()
    lam = sp.Symbol("lambda_0")
    eq_x = [s.equation for s in steps if s.coordinate == x][0]
    assert sp.simplify(eq_x.lhs - eq_x.rhs - (m * x.diff(t, 2) + sp.sin(th) * lam)) == 0
