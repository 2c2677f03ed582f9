"""Review findings on equilibria, trim and linearize (round 2).

Each test states the mathematical fact it checks and checks it against an independent
reference: numpy.roots, a closed form, or an exact symbolic identity.
"""

import numpy as np
import pytest
import sympy as sp

import dynsim as ds

t = ds.t


def _cubic_spring():
    x = ds.coordinates("x")
    v = x.diff(t)
    M, K, g, c, a = ds.parameters("M K g c a")
    F = ds.inputs("F")
    ss = ds.Newton([sp.Eq(M * x.diff(t, 2), F - K * x - a * x**3 - c * v)],
                   [x]).equations().state_space()
    return ss, x, (M, K, g, c, a), F


def test_a_hardening_spring_has_exactly_one_equilibrium():
    # K x + a x^3 = M g with K, a > 0 is strictly increasing in x: one real root, and the
    # discriminant -a (4 K^3 + 27 a (M g)^2) < 0 proves it; the two complex roots go
    ss, x, (M, K, g, c, a), F = _cubic_spring()
    eq = ss.equilibria(inputs={F: M * g})
    assert len(eq) == 1
    assert "only for some values" not in eq.reason
    vals = {M: 2.0, K: 3.0, g: 9.81, a: 0.7}
    roots = np.roots([vals[a], 0.0, vals[K], -vals[M] * vals[g]])
    real = roots[np.abs(roots.imag) < 1e-12].real
    assert len(real) == 1
    assert float(eq[0][x].subs(vals)) == pytest.approx(real[0], rel=1e-12)


def test_a_quadratic_with_positive_discriminant_keeps_both_roots_as_certain():
    # K - a y^2 = 0 with K, a > 0: D = 4 K a > 0, two real roots +-sqrt(K/a)
    K, a = ds.parameters("K a")
    y = sp.Symbol("y", real=True)
    eq = ds.StateSpace([K - a * y**2], [y]).equilibria()
    assert sorted(sp.simplify(e[y]**2 - K / a) for e in eq) == [0, 0]
    assert "only for some values" not in eq.reason


def test_linearize_refuses_a_complex_root_of_the_cubic():
    # sp.solve's other two roots of K x + a x^3 = M g are complex for every positive value
    ss, x, (M, K, g, c, a), F = _cubic_spring()
    xs = sp.Symbol("xs", real=True)
    roots = sp.solve(M * g - K * xs - a * xs**3, xs)
    complex_roots = [r for r in roots if r.is_real is not True]
    assert len(complex_roots) == 2
    for r in complex_roots:
        with pytest.raises(ds.ModelError, match="x0 of state x .*must be real"):
            ss.linearize(x0={x: r}, u0={F: M * g})
    real_root = next(r for r in roots if r.is_real)
    A = ss.linearize(x0={x: real_root}, u0={F: M * g}).A
    assert not A.has(sp.I)


def test_a_time_varying_input_has_no_equilibrium():
    # f(x, u(t)) = 0 with u = sin(t) is no fixed point: x = sin(t)/K is not constant
    ss, x, (M, K, g, c, a), F = _cubic_spring()
    with pytest.raises(ds.ModelError, match=r"input F is sin\(t\), which depends on time"):
        ss.equilibria(inputs={F: sp.sin(t)})
    with pytest.raises(ds.ModelError, match=r"u0 of input F is sin\(t\), which depends"):
        ss.linearize(x0={x: 0}, u0={F: sp.sin(t)})


def _coulomb():
    q = ds.coordinates("q")
    v = q.diff(t)
    m, k, B, F0 = ds.parameters("m k B F0")
    F = ds.inputs("F")
    ss = ds.Newton([sp.Eq(m * q.diff(t, 2), F - B * v - k * sp.sign(v) - F0 * q)],
                   [q]).equations().state_space()
    return ss, q, v, F, {m: 1.0, k: 0.5, B: 0.2, F0: 1.0}


@pytest.mark.parametrize("guess", [(0.9, 0.0), (0.999, 0.0), (1.0, 0.0), (0.9, -0.3),
                                   (0.9, 0.01)])
def test_trim_decides_coulomb_friction_on_the_surface_v_0(guess):
    # on v = 0 the friction sticks (Filippov): k sign(v) is any force in [-k, k], so every
    # q with |F - F0 q| <= k, i.e. the band [(F - k)/F0, (F + k)/F0] = [0.5, 1.5], is at
    # rest, with sign(v) = (F - F0 q)/k; a guess on v = 0 inside the band is kept as it is
    ss, q, v, F, P = _coulomb()
    op = ss.trim(fixed={F: 1.0}, guess={q: guess[0], v: guess[1]}, params=P)
    assert 0.5 - 1e-9 <= op.x0[q] <= 1.5 + 1e-9
    assert op.x0[v] == 0.0
    assert op.residual <= 1e-12
    (mu,) = op.stuck.values()
    assert mu == pytest.approx((1.0 - op.x0[q]) / 0.5, abs=1e-9)
    if guess[1] == 0.0:
        assert op.x0[q] == guess[0]


def test_linearize_takes_a_point_within_rounding_of_a_surface_as_on_it():
    # v = -6e-33 is v = 0 with a rounding error: the model has no derivative there
    ss, q, v, F, P = _coulomb()
    with pytest.raises(ds.ModelError, match=r"sign\(q'\) switches on q' = 0"):
        ss.linearize(x0={q: 1.5, v: -6e-33}, u0={F: 1.0}, params=P)
    # the "-" side asked for: m q'' = F - B v + k - F0 q, A = [[0, 1], [-F0/m, -B/m]]
    lin = ss.linearize(x0={q: 1.5, v: -6e-33}, u0={F: 1.0}, params=P, at_kink={v: "-"})
    assert np.allclose(np.array(lin.A, dtype=float), [[0, 1], [-1.0, -0.2]], atol=1e-15)
    # well off the surface the side is the point's own
    lin = ss.linearize(x0={q: 1.5, v: -1e-3}, u0={F: 1.0}, params=P, affine=True)
    assert np.allclose(np.array(lin.A, dtype=float), [[0, 1], [-1.0, -0.2]], atol=1e-15)


def test_trim_from_a_kink_of_heaviside_uses_its_value_there():
    # x' = 3/4 - x - H(x - 1/2)/2 with H(0) = 1/2: at x = 1/2, 3/4 - 1/2 - 1/4 = 0
    x = sp.Symbol("x", real=True)
    ss = ds.StateSpace([sp.Rational(3, 4) - x - sp.Heaviside(x - sp.Rational(1, 2)) / 2], [x])
    assert ss.trim(guess={x: 0.5}).x0[x] == 0.5


def test_trim_holds_a_jump_through_zero_on_its_surface():
    # x' = (1 - x) - 2 H(x - 1): 1 - x > 0 left of 1, -1 - x + 1 < 0 right of it. On the
    # surface the rate is the convex hull [-1, 0] of the two sides (Filippov), which holds
    # 0: x = 1 is at rest with H = 0 (the left side's value), not the H(0) = 1/2 point
    x = sp.Symbol("x", real=True)
    ss = ds.StateSpace([1 - x - 2 * sp.Heaviside(x - 1)], [x])
    op = ss.trim(guess={x: 0.5})
    assert op.x0[x] == pytest.approx(1.0, abs=1e-12)
    assert op.stuck[sp.Heaviside(x - 1)] == pytest.approx(0.0, abs=1e-12)
    # so is x = -x + 2 - 4 H(x - 1), a relay: 1 - 4 H = 0 at x = 1 gives H = 1/4
    op = ds.StateSpace([2 - x - 4 * sp.Heaviside(x - 1)], [x]).trim(guess={x: 3.0})
    assert op.x0[x] == pytest.approx(1.0, abs=1e-12)
    assert op.stuck[sp.Heaviside(x - 1)] == pytest.approx(0.25, abs=1e-12)


def test_an_exact_identity_between_radicals_is_an_equilibrium():
    # sqrt(5 + 2 sqrt(6)) = sqrt(2) + sqrt(3), so 1 + sqrt(2) + sqrt(3) - sqrt(5 + 2 sqrt(6))
    # is exactly 1 = u/w^2 (its minimal polynomial is X - 1)
    q = ds.coordinates("q")
    w = sp.Symbol("w", positive=True)
    u = ds.inputs("u")
    ss = ds.Newton([sp.Eq(q.diff(t, 2), -w**2 * q - w * q.diff(t) + u)], [q]) \
        .equations().state_space()
    point = 1 + sp.sqrt(2) + sp.sqrt(3) - sp.sqrt(5 + 2 * sp.sqrt(6))
    assert sp.minimal_polynomial(point - 1, sp.Symbol("X")) == sp.Symbol("X")
    A = ss.linearize(x0={q: point}, u0={u: w**2}).A
    assert sp.simplify(A - sp.Matrix([[0, 1], [-w**2, -w]])) == sp.zeros(2, 2)
    # 1 + 10^-30 is not 1: still refused
    with pytest.raises(ds.EquilibriumError, match="not an equilibrium"):
        ss.linearize(x0={q: 1 + sp.Rational(1, 10**30)}, u0={u: w**2})


def test_trim_accepts_a_fixed_value_in_the_parameters():
    # M x'' = F - K x - c x' at rest with F = M: x = M/K = 2/4
    x = ds.coordinates("x")
    v = x.diff(t)
    M, K, c = ds.parameters("M K c")
    F = ds.inputs("F")
    ss = ds.Lagrangian(T=M * v**2 / 2, V=K * x**2 / 2, D=c * v**2 / 2,
                       forces={x: F}).equations().state_space()
    P = {M: 2.0, K: 4.0, c: 0.1}
    assert ss.trim(fixed={F: M}, params=P).x0[x] == pytest.approx(0.5, rel=1e-12)
    g = sp.Symbol("g", positive=True)
    with pytest.raises(ds.ModelError, match="fixed value of F is M\\*g, which holds g"):
        ss.trim(fixed={F: M * g}, params=P)
    with pytest.raises(ds.ModelError, match="x'' is the acceleration of x, which is not a "
                                            "state"):
        ss.linearize(x0={x.diff(t, 2): 0})


def test_a_cube_root_of_a_negative_number_is_named_as_the_principal_root():
    # x**(1/3) is SymPy's principal root, complex for x < 0: no real value at x = -8
    x = sp.Symbol("x", real=True)
    u = ds.inputs("u")
    ss = ds.StateSpace([u - sp.cbrt(x)], [x], inputs=[u])
    assert sp.N((-8) ** sp.Rational(1, 3)).is_real is False
    with pytest.raises(ds.EquilibriumError, match="principal.*real_root"):
        ss.trim(fixed={u: -2.0}, guess={x: -7.0})
    with pytest.raises(ds.ModelError, match="principal.*real_root"):
        ss.linearize(x0={x: -8}, u0={u: -2})
    # the real cube root, as written with real_root: x = (-2)^3 = -8, A = -1/(3 x^(2/3))
    ss2 = ds.StateSpace([u - sp.real_root(x, 3)], [x], inputs=[u])
    assert ss2.trim(fixed={u: -2.0}, guess={x: -7.0}).x0[x] == pytest.approx(-8.0, rel=1e-12)
    assert float(ss2.linearize(x0={x: -8}, u0={u: -2}).A[0, 0]) == pytest.approx(-1 / 12)


def test_roots_complex_at_every_sample_are_flagged_but_kept():
    # x^4 + a x^2 + b with a, b > 0: x^2 solves z^2 + a z + b = 0, whose roots are negative
    # or complex, so x is never real; no discriminant count covers degree 4, so the roots
    # are kept, and the reason says that every sample found them complex
    a, b = ds.parameters("a b")
    y = sp.Symbol("y", real=True)
    eq = ds.StateSpace([-(y**4 + a * y**2 + b)], [y]).equilibria()
    assert len(eq) == 4
    assert "complex at every one of 8 random values" in eq.reason
    rng = np.random.default_rng(1)
    for _ in range(5):
        av, bv = rng.uniform(0.1, 10, 2)
        assert np.all(np.abs(np.roots([1, 0, av, 0, bv]).imag) > 1e-9)
