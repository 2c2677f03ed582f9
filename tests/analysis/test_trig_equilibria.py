"""Equilibria of trigonometric models: every angle, once per 2*pi window.

SymPy's solve in theta substitutes tan(theta/2) and loses theta = pi (where it is infinite);
equilibria() solves such a system as a polynomial one in s = sin(theta), c = cos(theta) with
s^2 + c^2 = 1, which is complete. Each test states the roots it expects and checks them
against an independent reference: the roots worked out by hand (exact), or a numeric scan
of [-pi, pi) with SciPy's brentq.
"""

import numpy as np
import pytest
import sympy as sp
from scipy.optimize import brentq

import dynsim as ds

t = ds.t


def _wrap(a: float) -> float:
    """An angle reduced to (-pi, pi]."""
    r = (a + np.pi) % (2 * np.pi) - np.pi
    return np.pi if np.isclose(r, -np.pi, atol=1e-12) else r


def _equilibria(rhs, **kw):
    th = ds.coordinates("theta")
    ss = ds.Newton([sp.Eq(th.diff(t, 2), rhs(th))], [th]).equations().state_space()
    return ss.equilibria(**kw), th


def _same_exact(found, expected) -> bool:
    """Equal as sets of exact angles (each found value equals one expected, exactly)."""
    if len(found) != len(expected):
        return False
    left = list(expected)
    for v in found:
        for k, w in enumerate(left):
            if sp.simplify(v - w) == 0:
                del left[k]
                break
        else:
            return False
    return not left


@pytest.mark.parametrize(("rhs", "roots"), [
    # sin = cos: tan(theta) = 1, theta = pi/4 and pi/4 - pi
    (lambda q: sp.sin(q) - sp.cos(q), [sp.pi / 4, -3 * sp.pi / 4]),
    # sin(theta) (1 + cos(theta)) = 0: sin = 0 gives 0 and pi (cos = -1 adds nothing new)
    (lambda q: sp.sin(q) + sp.sin(q) * sp.cos(q), [0, sp.pi]),
    # sin(2 theta) = 0: theta = k pi/2, four angles in one 2 pi window
    (lambda q: sp.sin(2 * q), [0, sp.pi / 2, sp.pi, -sp.pi / 2]),
    # sin(theta) (cos(theta) - 1/2) = 0: 0, pi and +-pi/3
    (lambda q: sp.sin(2 * q) / 2 - sp.sin(q) / 2, [0, sp.pi, sp.pi / 3, -sp.pi / 3]),
    # 1 - cos(theta) = 0 only at theta = 0 (2 pi is the same angle: listed once)
    (lambda q: 1 - sp.cos(q), [0]),
    # tan(theta) = 0 at 0 and pi; tan has no value at +-pi/2 (cos = 0), no root there
    (lambda q: sp.tan(q), [0, sp.pi]),
])
def test_every_root_of_a_trigonometric_polynomial_is_listed_once(rhs, roots):
    eq, th = _equilibria(rhs)
    assert _same_exact([e[th] for e in eq], roots), [e[th] for e in eq]
    assert all(e[th.diff(t)] == 0 for e in eq)
    assert "may be incomplete" not in eq.reason
    assert "(-pi, pi]" in eq.reason


def _hoop():
    # bead on a hoop of radius l spinning at W about its vertical diameter:
    # m l^2 theta'' = m l^2 W^2 sin cos - m g l sin - c theta', so the equilibria are
    # sin(theta) = 0 (theta = 0, pi) and cos(theta) = g / (l W^2) when l W^2 > g
    th = ds.coordinates("theta")
    m, l, W, g, c = ds.parameters("m l W g c", positive=True)
    T = m * l**2 * (th.diff(t) ** 2 + W**2 * sp.sin(th) ** 2) / 2
    V = -m * g * l * sp.cos(th)
    ss = ds.Lagrangian(T, V, D=c * th.diff(t) ** 2 / 2).equations().state_space()
    return ss, th, (m, l, W, g, c)


def test_bead_on_a_rotating_hoop_has_the_bottom_the_top_and_the_two_side_points():
    ss, th, (m, l, W, g, c) = _hoop()
    eq = ss.equilibria()
    side = sp.acos(g / (l * W**2))
    assert _same_exact([e[th] for e in eq], [0, sp.pi, side, -side])


@pytest.mark.parametrize(("W_value", "n_side"), [(5.0, 2), (1.0, 0)])
def test_bead_on_a_hoop_with_numbers(W_value, n_side):
    # l W^2 = 25 > g: the side points theta = +-acos(g/(l W^2)) exist; l W^2 = 1 < g: not
    ss, th, (m, l, W, g, c) = _hoop()
    vals = {m: 1.0, l: 1.0, W: W_value, g: 9.81, c: 0.1}
    eq = ss.equilibria(params=vals)
    found = sorted(float(e[th]) for e in eq)
    expected = [0.0, np.pi]
    if n_side:
        a = float(np.arccos(9.81 / W_value**2))
        expected += [a, -a]
    assert found == pytest.approx(sorted(expected), abs=1e-12)


def test_two_angles_are_solved_together():
    # q1'' = -sin(q1), q2'' = -sin(q2 - q1): sin q1 = 0 and sin(q2 - q1) = 0, so
    # q1 in {0, pi} and q2 - q1 in {0, pi}: four equilibria, each angle in (-pi, pi]
    q1, q2 = ds.coordinates("q1 q2")
    ss = ds.Newton([sp.Eq(q1.diff(t, 2), -sp.sin(q1)), sp.Eq(q2.diff(t, 2), -sp.sin(q2 - q1))],
                   [q1, q2]).equations().state_space()
    eq = ss.equilibria()
    pts = sorted((float(e[q1]), float(e[q2])) for e in eq)
    expected = sorted([(0, 0), (0, np.pi), (np.pi, 0), (np.pi, np.pi)])
    assert np.allclose(pts, expected, rtol=0, atol=1e-12), pts


def test_an_angle_outside_sin_and_cos_is_not_claimed_complete():
    # theta sin(theta) = 0 is no polynomial in sin and cos: the list comes from SymPy's own
    # solve, which is not proven complete, and the reason says so and points to trim
    eq, th = _equilibria(lambda q: -q * sp.sin(q) - q)
    assert "may be incomplete" in eq.reason and "trim" in eq.reason
    assert "(-pi, pi]" not in eq.reason


def _reference_roots(a, b, c):
    """Roots in [-pi, pi) of f = a sin q + b cos q + c sin 2q, by a scan: sign changes of
    f, and double roots as the sign changes of f' where f vanishes too."""
    def f(q):
        return a * np.sin(q) + b * np.cos(q) + c * np.sin(2 * q)

    def df(q):
        return a * np.cos(q) - b * np.sin(q) + 2 * c * np.cos(2 * q)

    grid = np.linspace(-np.pi, np.pi, 4001)
    roots = []
    for fun in (f, df):
        y = fun(grid)
        for k in range(len(grid) - 1):
            if y[k] == 0:
                r = grid[k]
            elif y[k] * y[k + 1] < 0:
                r = brentq(fun, grid[k], grid[k + 1], xtol=1e-15)
            else:
                continue
            if abs(f(r)) <= 1e-9 and not any(abs(_wrap(r - s)) < 1e-6 for s in roots):
                roots.append(r)
    return roots


@pytest.mark.slow
def test_random_trigonometric_polynomials_lose_no_root():
    # f = a sin q + b cos q + c sin 2q with small random integers: every root that a scan
    # of [-pi, pi) finds is an equilibrium, every equilibrium is a root, and no angle is
    # listed twice modulo 2 pi
    rng = np.random.default_rng(2026)
    cases = [tuple(int(v) for v in rng.integers(-3, 4, size=3)) for _ in range(10)]
    cases += [(1, 0, 0), (0, 1, 0), (2, 0, 1), (0, 0, 2)]  # double roots and symmetric ones
    for a, b, c in cases:
        if a == b == c == 0:
            continue
        eq, th = _equilibria(lambda q, a=a, b=b, c=c: a * sp.sin(q) + b * sp.cos(q)
                             + c * sp.sin(2 * q))
        # the radical forms of quartic roots evaluate with a rounding-size imaginary part
        values = [complex(sp.N(e[th], 30)) for e in eq]
        assert all(abs(v.imag) < 1e-20 for v in values), values
        got = [v.real for v in values]
        for v in got:
            assert -np.pi < v <= np.pi + 1e-12
            assert abs(a * np.sin(v) + b * np.cos(v) + c * np.sin(2 * v)) < 1e-9, (a, b, c)
        assert all(abs(_wrap(u - v)) > 1e-9 for i, u in enumerate(got) for v in got[:i])
        for r in _reference_roots(a, b, c):
            assert any(abs(_wrap(r - v)) < 1e-7 for v in got), (a, b, c, r, got)


def test_a_pendulum_held_by_a_torque_has_the_two_angles_of_its_sine():
    # theta'' = -g sin(theta) + u: sin(theta) = u/g, so theta = asin(u/g) (cos >= 0) and
    # pi - asin(u/g) (cos < 0), both in (-pi, pi] when |u| < g
    th = ds.coordinates("theta")
    g = ds.parameters("g", positive=True)
    u = ds.inputs("u")
    ss = ds.Newton([sp.Eq(th.diff(t, 2), -g * sp.sin(th) + u)], [th]).equations().state_space()
    eq = ss.equilibria()
    assert any(sp.simplify(e[th] - sp.asin(u / g)) == 0 for e in eq)
    at = {g: 9.81, u: 0.3}
    got = sorted(float(sp.N(e[th].subs(at))) for e in eq)
    a = float(np.arcsin(0.3 / 9.81))
    assert got == pytest.approx(sorted([a, np.pi - a]), abs=1e-12)


def test_a_multiple_root_is_one_equilibrium():
    # x'' = -x^2 has the double root x = 0: one equilibrium, not two copies of it
    x = ds.coordinates("x")
    ss = ds.Newton([sp.Eq(x.diff(t, 2), -x**2)], [x]).equations().state_space()
    eq = ss.equilibria()
    assert [e[x] for e in eq] == [0]
