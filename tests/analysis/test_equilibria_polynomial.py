"""Equilibria of rational systems: complete, and every point a root of f (seed 001's solenoid
transducer, reviews seeds finding 1 and usability S1)."""

import time

import numpy as np
import pytest
import sympy as sp
from hypothesis import example, given, settings
from hypothesis import strategies as st

import dynsim as ds
from dynsim.analysis import equilibrium as eqmod
from dynsim.analysis.equilibrium import cases

_C = 100**2 * 1000 * 4e-7 * np.pi * 1e-8  # N^2 mu_f mu0 A_f A_g of seed 001 Ex. 2.3.7


def _transducer(u=5.0, r=5.0, a=2.1e-4, b=0.1, C=_C, k1=1000.0, k2=1e4, m=0.01, B=20.0):
    """The transducer as a 3-state StateSpace: L(x) = C/(a + b x), current i through
    i' = (u - r i)/L(x), and the magnetic force i^2/2 dL/dx."""
    x, i, v = sp.symbols("x i v", real=True)
    uu = ds.inputs("u")
    L = C / (a + b * x)
    f = [(uu - r * i) / L, v, (-(k1 * x + k2 * x**2) + i**2 / 2 * sp.diff(L, x) - B * v) / m]
    return ds.StateSpace(f, [i, x, v], inputs=[uu]), (i, x, v), uu, f


def _reference_roots(u, r, a, b, C, k1, k2):
    """Real roots in x of (k1 x + k2 x^2)(a + b x)^2 + i^2 C b / 2 = 0, i = u/r, exactly:
    sympy.real_roots of the polynomial in the exact rationals of the (decimal) values, none
    on the pole x = -a/b of L(x). Not numpy.roots: with k2 = 1.2e-143 (k1 = 100, a = 2.1e-4,
    C = 1.4e-5, u = 1) its leading coefficient is 1e-143 of the others, and numpy gave four
    real roots (-8.5e144, -4.15e-3 and 0 twice) where there are exactly two (-8.5e144,
    -4.584e-3)."""
    x = sp.Symbol("x")
    q = {n: sp.Rational(repr(float(v))) for n, v in dict(u=u, r=r, a=a, b=b, C=C, k1=k1,
                                                         k2=k2).items()}
    i0 = q["u"] / q["r"]
    p = sp.Poly((q["k1"] * x + q["k2"] * x**2) * (q["a"] + q["b"] * x)**2
                + q["C"] * q["b"] * i0**2 / 2, x)
    pole = -q["a"] / q["b"]
    roots = {rt for rt in sp.real_roots(p) if rt != pole}
    return np.sort(np.array([float(sp.N(rt, 30)) for rt in roots], dtype=float))


def _residuals(f, syms, uu, u, point):
    fn = sp.lambdify([*syms, uu], f, "numpy")
    return np.array(fn(*(float(point[s]) for s in syms), u), dtype=float)


def test_the_transducer_has_its_four_equilibria_and_none_on_the_pole_of_L():
    """f = 0 has four real roots (exactly); the two points on the pole x = -a/b of L(x), where
    1/L = 0 makes the current's row vanish but the force row is not zero, are not listed."""
    ss, (i, x, v), uu, f = _transducer()
    eq = ss.equilibria(inputs={uu: 5.0}, timeout=60)
    ref = _reference_roots(5.0, 5.0, 2.1e-4, 0.1, _C, 1000.0, 1e4)
    assert len(ref) == 4
    got = np.sort([float(e[x]) for e in eq])
    np.testing.assert_allclose(got, ref, rtol=1e-9)
    for e in eq:
        assert float(e[i]) == pytest.approx(1.0) and float(e[v]) == 0.0
        assert np.all(np.abs(_residuals(f, (i, x, v), uu, 5.0, e)) <= 1e-6)
    assert all(abs(float(e[x]) + 2.1e-3) > 1e-6 for e in eq)


def test_the_network_transducer_lists_all_four_including_the_physical_one():
    """Review seeds row 23: with the current as a state (entering through 1/L(x)) the
    netlist model gave 1 of 4; trim's physical point x = -1.6875e-4 must be among them."""
    N, mu0, muf, Af, Ag, lf, d, r, m, Bv, ks1, ks2 = ds.parameters(
        "N mu0 mu_f A_f A_g l_f d r m B_v k_s1 k_s2")
    ua = ds.inputs("u_a")
    X = sp.Symbol("X", real=True)
    Lx = N**2 * muf * mu0 * Af * Ag / (Ag * lf + muf * Af * (X + 2 * d))
    net = ds.Network("transducer").add(
        ds.VoltageSource(ua, "a"), ds.Resistor(r, "a", "b"),
        ds.Solenoid(Lx, "x", "b", variable=X, name="sol"), ds.Mass(m, "x"), ds.Damper(Bv, "x"),
        ds.Spring(ks1, "x", law=lambda s: ks1 * s + ks2 * s**2))
    ss = net.state_space()
    pv = {N: 100, mu0: 4e-7 * np.pi, muf: 1000, Af: 1e-4, Ag: 1e-4, lf: 0.1, d: 1e-3, r: 5.0,
          m: 0.01, Bv: 20.0, ks1: 1000.0, ks2: 1e4}
    eq = ss.equilibria(inputs={ua: 5}, params=pv)
    named = [{n: e[q] for n, q in zip(ss.state_names, ss.states, strict=True)} for e in eq]
    xs = np.sort([float(e["x"]) for e in named])
    np.testing.assert_allclose(xs, _reference_roots(5.0, 5.0, 2.1e-4, 0.1, _C, 1000.0, 1e4),
                               rtol=1e-9)
    assert min(abs(xs + 1.6874650124e-4)) < 1e-12
    assert all(float(e["sol.i"]) == pytest.approx(1.0) for e in named)


@settings(max_examples=6, deadline=None)
@example(u=1.0, k1=100.0, k2=1.1706410389208482e-143, a=0.00020759164186839977,
         C=1.4423564193112824e-05)  # a root at -8.5e144 the solver dropped
@example(u=6.549124656932683, k1=532.5, k2=9.981555668466192e-77, a=0.0006961883546824775,
         C=0.00017427266524161473)  # a root at -5.3e78 whose check overflowed a double
@example(u=0.5, k1=830.3707121173608, k2=5e-324, a=0.00048800102751787953,
         C=1.0804060030621286e-05)  # a root at -1.7e326, beyond the range of a double
@example(u=1.0, k1=100.0, k2=1.60492775626904e-234, a=0.000941139199799851,
         C=0.1 / 2275.59982988279)  # a root near -6e235: the test's own x^2 overflowed
@given(u=st.floats(0.5, 20.0), k1=st.floats(100.0, 5000.0), k2=st.floats(0.0, 1e5),
       a=st.floats(5e-5, 1e-3), C=st.floats(1e-6, 2e-4))
@pytest.mark.slow
def test_every_transducer_equilibrium_is_a_root_and_none_is_missing(u, k1, k2, a, C):
    """Over the transducer's parameters: the count equals the number of real roots of the
    reference polynomial (exact), and f = 0 at every point listed. A k2 near 0 puts a real
    root near -k1/k2 (-8.5e144 at k2 = 1.2e-143): far from physical, but a root of f, and
    the complete solver must list it (it dropped the monic lex polynomial's leading 1 as
    below 1e-30 of its 8.5e144 coefficient; at k2 = 1e-76 the root x = -5.3e78 was found
    but judged not a root: the force row's terms there are 1e364, and its residual,
    converted to a complex, was inf)."""
    ss, (i, x, v), uu, f = _transducer(u=u, a=a, C=C, k1=k1, k2=k2)
    ref = _reference_roots(u, 5.0, a, 0.1, C, k1, k2)
    eq = ss.equilibria(inputs={uu: u}, timeout=60)
    assert len(eq) == len(ref)
    np.testing.assert_allclose(np.sort([float(e[x]) for e in eq]), ref, rtol=1e-7, atol=1e-14)
    for e in eq:
        if abs(float(e[x])) < 1e150:  # (its square still a double)
            res = _residuals(f, (i, x, v), uu, u, e)
            scale = 1.0 + abs(k1 * float(e[x])) / 0.01
            assert np.all(np.abs(res) <= 1e-7 * scale)
        else:  # x^2 beyond a double (x = -6e235 at k2 = 1.6e-234, x = -1.1e326 at k2 =
            # 5e-324): the residual in SymPy
            at = {i: e[i], x: e[x], v: e[v], uu: u}
            scale = 1 + abs(k1 * e[x]) / sp.Rational(1, 100)
            assert all(abs(sp.N(fk.xreplace(at), 30)) <= 1e-7 * scale for fk in f)


def test_roots_and_residuals_beyond_the_range_of_doubles_are_judged_and_listed():
    """A residual is judged without doubles (the transducer's 1e364 terms at x = -5.3e78
    overflowed to inf, and a real root was dropped): x^2 - y^2 = 0 at x = y = 1e400, not
    x^2 - 2 y^2; and x (x/K + 1) + y - 1 = 0, (x - 1) y = 0 with K = 1e400 has its three
    real points, -1e400 among them, and 1 - 1e-400 (y = 0) beside 1 (y = -1e-400)."""
    x, y = sp.symbols("x y", real=True)
    big = sp.Float("1e400", 30)
    assert eqmod._vanishes(x**2 - y**2, {x: big, y: big}) is True
    assert eqmod._vanishes(x**2 - 2 * y**2, {x: big, y: big}) is False
    assert eqmod._vanishes(x**2 - y, {x: 1 / big, y: 1 / big**2}) is True
    K = sp.Integer(10)**400
    eq = ds.StateSpace([x * (x / K + 1) + y - 1, (x - 1) * y], [x, y]).equilibria()
    pts = sorted((sp.N(e[x], 30), sp.N(e[y], 30)) for e in eq)
    assert len(pts) == 3
    assert abs(pts[0][0] / K + 1) < 1e-20 and pts[0][1] == 0
    assert sorted(float(py * K) for _, py in pts[1:]) == [-1.0, 0.0]


def test_tiny_roots_of_one_unknown_keep_their_own_radical_forms():
    """x^2 = 2e-60: the roots +-1.4e-30 agree to 1e-20 of max(1, |x|), and both took the
    first radical form (and one was listed)."""
    x = sp.Symbol("x", real=True)
    eq = ds.StateSpace([x**2 - sp.Rational(2, 10**60)], [x]).equilibria()
    assert sorted(e[x] for e in eq) == [-sp.sqrt(2) / 10**30, sp.sqrt(2) / 10**30]


def test_an_exact_polynomial_system_keeps_its_exact_roots():
    """x^2 + y^2 = 1, x = y: the two points +-sqrt(2)/2, exactly."""
    x, y = sp.symbols("x y", real=True)
    eq = ds.StateSpace([x**2 + y**2 - 1, x - y], [x, y]).equilibria()
    assert sorted(sp.nsimplify(e[x]) for e in eq) == [-sp.sqrt(2) / 2, sp.sqrt(2) / 2]
    assert all(sp.simplify(e[x] - e[y]) == 0 for e in eq)


def test_a_numerator_root_on_a_pole_is_not_an_equilibrium():
    """x' = x/(x (x - 1)) + ... : clearing denominators gives x = 0, where f has a pole."""
    x, y = sp.symbols("x y", real=True)
    f = [(x**2 - x) / x**2 + y, y - x + 1]   # at x = 0 the first row is infinite
    eq = ds.StateSpace(f, [x, y]).equilibria()
    pts = sorted((float(e[x]), float(e[y])) for e in eq)
    for px, py in pts:
        assert px != 0
        assert abs((px**2 - px) / px**2 + py) < 1e-12 and abs(py - px + 1) < 1e-12
    # (x - 1)/x + x - 1 = 0  ->  (x - 1)(1 + x) = 0
    assert pts == [(-1.0, -2.0), (1.0, 0.0)]


def _quarter_car():
    Ms, Mu, ks, k3, kb, gap, cs, kt = ds.parameters("Ms Mu ks k3 kb gap cs kt")
    r = ds.inputs("r")
    net = ds.Network("qc").add(
        ds.Mass(Ms, "xs"), ds.Mass(Mu, "xu"),
        ds.Spring(ks, "xs", "xu", law=lambda s: ks * s + k3 * s**3 + kb * sp.Min(s + gap, 0),
                  name="susp"),
        ds.Damper(cs, "xs", "xu"), ds.Spring(kt, "xu", "road", name="tyre"),
        ds.Displacement(r, "road"))
    vals = {Ms: 300., Mu: 40., ks: 2e4, k3: 5e6, kb: 2e5, gap: 0.05, cs: 1500., kt: 2e5}
    return net.state_space(), r, vals


def test_the_quarter_car_with_a_cubic_and_min_spring_has_its_rest_point():
    """Usability S1: the region tests of the cubic's roots against the bump-stop's kink are
    decided numerically (they sat in minpoly for > 600 s); the answer is xs = xu = 0."""
    ss, r, vals = _quarter_car()
    t0 = time.monotonic()
    eq = ss.equilibria(inputs={r: 0}, params=vals)
    assert time.monotonic() - t0 < 60
    assert len(eq) == 1 and all(float(v) == 0.0 for v in eq[0].values())


@pytest.mark.slow
def test_the_time_budget_covers_every_stage_not_only_the_solve(monkeypatch):
    """A stage after the solve that does not return (the region test, which sat in minpoly
    for > 600 s) is stopped at timeout=2 too, with the pointer to trim and no advice to give
    numeric params (they were given)."""
    monkeypatch.setattr(cases, "_holds", lambda conds, sol: time.sleep(600))
    ss, r, vals = _quarter_car()
    t0 = time.monotonic()
    with pytest.raises(ds.EquilibriumError, match="within 2 s.*trim") as info:
        ss.equilibria(inputs={r: 0}, params=vals, timeout=2)
    assert time.monotonic() - t0 < 30
    assert "numeric params" not in str(info.value)


def test_a_symbolic_solve_that_misses_roots_is_flagged_at_sampled_parameters():
    """The check of SymPy's symbolic solutions: x^2 + y^2 = r^2, x = y has two real points
    for every r > 0; a list holding one of them is caught, the full list is not."""
    x, y = sp.symbols("x y", real=True)
    r = ds.parameters("r", positive=True)
    eqs = [x**2 + y**2 - r**2, x - y]
    both = [{x: r / sp.sqrt(2), y: r / sp.sqrt(2)}, {x: -r / sp.sqrt(2), y: -r / sp.sqrt(2)}]
    assert not eqmod._missed_at_samples(eqs, [x, y], both)
    assert eqmod._missed_at_samples(eqs, [x, y], both[:1])
    eq = ds.StateSpace(eqs, [x, y]).equilibria()
    assert len(eq) == 2 and "incomplete" not in eq.reason
