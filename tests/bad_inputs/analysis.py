"""Catalogue rows of the analyses (equilibria, trim, linearize) and of the SymPy/SymEngine
boundary: values, symbols and functions on their way into the algebra backend.

Rows A39-A47 and C06-C20 are the reliability review's cases; rows S21-S62 are the seeds
review's findings (its row numbers) written as cases.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from dynsim.examples import pendulum
from tests.bad_inputs import Case

t = ds.t
PEND = {"m": 1.0, "l": 0.5, "g": 9.81, "c": 0.2}


@cache
def pend():
    """The damped pendulum of dynsim.examples: (state space, theta, (m, l, g, c), tau)."""
    ex = pendulum()
    return ex.model.equations().state_space(), ex.theta, (ex.m, ex.l, ex.g, ex.c), ex.tau


def _pend_linearize(**params):
    ss, th, _, _ = pend()
    return ss.linearize(x0={th: 0}, params={**PEND, **params})


def _pend_trim(guess=0.1, tol=1e-9, **params):
    ss, th, _, tau = pend()
    return ss.trim(fixed={tau: 0}, guess={th: guess}, params={**PEND, **params}, tol=tol)


# -- A39: a parameter declared negative keeps its sign through the backend -----------------
def _a39():
    x = ds.coordinates("x")
    k = ds.parameters("k", negative=True)
    V = sp.sqrt(k**2) * x**2 / 2          # = -k x^2/2: a spring of stiffness -k = 1
    ss = ds.Lagrangian(x.diff(t) ** 2 / 2, V).equations().state_space()
    r = ss.simulate(3.0, x0={x: 1.0, "x_dot": 0.0}, params={"k": -1.0}, t_eval=[3.0],
                    rtol=1e-10, atol=1e-12)
    return ss, k, r["x"][-1]


def _a39_check(out):
    ss, k, x3 = out
    assert ss.parameters == [k] and ss.parameters[0].is_negative   # the user's own symbol
    assert x3 == pytest.approx(np.cos(3.0), abs=1e-8)               # x = cos t


# -- A41, C06: equations without closed-form roots -----------------------------------------
def _a41():
    x = sp.Symbol("x", real=True)
    return ds.StateSpace([x - sp.cos(x)], [x]).equilibria()


def _c06():
    """x' = -J0(x): SymEngine keeps besselj opaque, so the model is built on SymPy."""
    x = sp.Symbol("x", real=True)
    ss = ds.StateSpace([-sp.besselj(0, x)], [x])
    op = ss.trim(guess={x: 2.4})
    return op.x0[x], ss.linearize(op).A[0, 0], ss.linearize(x0={x: 1}, affine=True)


def _c06_check(out):
    x0, a, lin1 = out
    assert x0 == pytest.approx(2.404825557695773, abs=1e-12)        # first zero of J0
    assert float(a) == pytest.approx(float(sp.besselj(1, x0)), rel=1e-12)   # -J0' = J1
    assert float(lin1.A[0, 0]) == pytest.approx(float(sp.besselj(1, 1)), rel=1e-12)
    assert float(lin1.f0[0]) == pytest.approx(-float(sp.besselj(0, 1)), rel=1e-12)


# -- C09, C14, C17-C20: functions SymEngine cannot hold, deep nesting, SymPy-only V ----------
def _c09():
    x, y = sp.symbols("x y", real=True)
    ss = ds.StateSpace([sp.atan2(y, x) + sp.sec(x) * 0.001, sp.floor(x) - sp.Mod(y, 3)],
                       [x, y])
    r = ss.simulate(0.5, x0={x: 1.0, y: 1.0}, t_eval=[0.5], rtol=1e-10, atol=1e-12)
    return r["x"][-1], r["y"][-1]


def _c09_check(out):
    from scipy.integrate import solve_ivp

    # while 1 <= x < 2: y' = floor(x) - Mod(1, 3) = 0, so y = 1 and x' = atan2(1, x) + ...
    ref = solve_ivp(lambda _t, z: [np.arctan2(1.0, z[0]) + 0.001 / np.cos(z[0])], (0, 0.5),
                    [1.0], rtol=1e-12, atol=1e-14).y[0, -1]
    assert out[0] == pytest.approx(ref, abs=1e-8) and out[1] == pytest.approx(1.0, abs=1e-9)


def _c14():
    x = sp.Symbol("x", real=True)
    e = x
    for _ in range(300):
        e = sp.sin(e)
    ss = ds.StateSpace([-e], [x])
    r = ss.simulate(1.0, x0={x: 1.0}, method="Radau", t_eval=[1.0], rtol=1e-10, atol=1e-12)
    return ss, r["x"][-1]


def _c14_check(out):
    from scipy.integrate import solve_ivp

    ss, x1 = out

    def f(_t, z):
        v = z[0]
        for _ in range(300):
            v = np.sin(v)
        return [-v]

    ref = solve_ivp(f, (0, 1), [1.0], rtol=1e-12, atol=1e-14).y[0, -1]
    assert ss.table.backend == "symengine"        # not sent to SymPy by a RecursionError
    assert x1 == pytest.approx(ref, abs=1e-8)


def _c17():
    x = ds.coordinates("x")
    k = ds.parameters("k")
    s_ = sp.Symbol("s")
    V = sp.Integral(k * s_**3, (s_, 0, x))     # V = k x^4/4
    ss = ds.Lagrangian(x.diff(t) ** 2 / 2, V).equations().state_space()
    return ss.linearize(x0={x: 1}, params={"k": 1}, affine=True)


def _c17_check(lin):
    # d/dx (-k x^3) = -3 k x^2 at x = 1, and x'' = -1 there
    assert np.array(lin.A, dtype=float).tolist() == [[0, 1], [-3, 0]]
    assert np.array(lin.f0, dtype=float).ravel().tolist() == [0, -1]


def _sawtooth(kind):
    """x' = 1 + 0.1 Mod(x, 1) (or frac(x)), from x = 0: one tooth is passed at t1."""
    x = sp.Symbol("x", real=True)
    saw = sp.Mod(x, 1) if kind == "Mod" else sp.frac(x)
    ss = ds.StateSpace([1 + sp.Rational(1, 10) * saw], [x])
    r = ss.simulate(1.0, x0={x: 0.0}, t_eval=[1.0], rtol=1e-10, atol=1e-12)
    lin = ss.linearize(x0={x: sp.Rational(5, 2)}, affine=True)
    return r["x"][-1], lin


def _sawtooth_check(out):
    x1, lin = out
    t1 = 10 * np.log(1.1)                      # 10 (e^{t/10} - 1) reaches 1
    assert x1 == pytest.approx(1 + 10 * (np.exp(0.1 * (1 - t1)) - 1), abs=1e-7)
    assert float(lin.A[0, 0]) == pytest.approx(0.1, abs=1e-15)   # d/dx (x - floor x) = 1
    assert float(lin.f0[0]) == pytest.approx(1.05, abs=1e-15)    # 1 + 0.1 * 0.5


def _c20():
    x = sp.Symbol("x", real=True)
    u = ds.inputs("u")
    ss = ds.StateSpace([-x + sp.Heaviside(u - 0.5)], [x], inputs=[u])
    r = ss.simulate(2.0, x0={x: 0.0}, inputs={u: ds.signals.ramp(1.0)}, t_eval=[2.0],
                    rtol=1e-10, atol=1e-12)
    return r["x"][-1], ss.linearize(x0={x: 1}, u0={u: 1}).B, ss.equilibria(inputs={u: 2})


def _c20_check(out):
    x2, B, eqs = out
    assert x2 == pytest.approx(1 - np.exp(-1.5), abs=1e-8)   # H switches on at t = 0.5
    assert float(B[0, 0]) == 0.0                             # H is flat away from u = 0.5
    assert [e[sp.Symbol("x", real=True)] for e in eqs] == [1]


# -- seeds rows ----------------------------------------------------------------------------
@cache
def stribeck():
    """m v' = F_a - (k1 - k2 exp(-k3 |v|)) sign(v) - B v (seeds row 21)."""
    m, k1, k2, k3, B = ds.parameters("m k_fr1 k_fr2 k_fr3 B_v")
    Fa = ds.inputs("F_a")
    x = ds.coordinates("x")
    v = x.diff(t)
    Ffr = (k1 - k2 * sp.exp(-k3 * sp.Abs(v))) * sp.sign(v) + B * v
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), Fa - Ffr)], [x]).equations().state_space(
        states=[v])
    return ss, v, Fa, {m: 1.0, k1: 0.5, k2: 0.3, k3: 5.0, B: 0.2}


def _s21():
    ss, v, Fa, pv = stribeck()
    op = ss.trim(fixed={Fa: 1.0}, guess={v: 1.0}, params=pv)
    return op, ss.linearize(op, params=pv)


def _s21_check(out):
    op, lin = out
    (v0,) = op.x0.values()
    # F_fr(v) = 1 at v0 (slip), and A = -dF_fr/dv = -(B + k2 k3 exp(-k3 v0))
    assert 0.5 - 0.3 * np.exp(-5 * v0) + 0.2 * v0 == pytest.approx(1.0, abs=1e-12)
    assert float(lin.A[0, 0]) == pytest.approx(-(0.2 + 1.5 * np.exp(-5 * v0)), rel=1e-12)


def _s21_kink():
    ss, v, Fa, pv = stribeck()
    return ss.linearize(x0={v: 0}, u0={Fa: 0}, params=pv)


@cache
def gap_model():
    """m x'' = -k x - C/(a x + b)^2: a spring against an attracting 1/gap^2 force (row 23)."""
    x = ds.coordinates("x")
    m, k, C, a, b = ds.parameters("m k C a b")
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), -k * x - C / (a * x + b) ** 2)], [x]) \
        .equations().state_space()
    return ss, x, {m: 1.0, k: 1.0, C: 0.1, a: 1.0, b: 1.0}


def _s23():
    ss, x, pv = gap_model()
    return ss.equilibria(params=pv), ss.trim(params=pv, guess={x: -0.1}).x0[x]


def _s23_check(out):
    eqs, x_trim = out
    (x,) = {k for e in eqs for k in e if str(k) == "x(t)"}
    roots = sorted(float(e[x]) for e in eqs)
    # -z (z + 1)^2 = 0.1 has three real roots; trim's is one of them
    assert roots == pytest.approx([-1.27955688985067, -0.587394427745309, -0.133048682404023],
                                  abs=1e-12)
    assert min(abs(r - x_trim) for r in roots) < 1e-9


def _s23_budget():
    """A polynomial system in symbolic parameters that SymPy cannot solve quickly."""
    x, y, z = sp.symbols("x y z", real=True)
    a, b, c = ds.parameters("a b c")
    ss = ds.StateSpace([a * x**3 + b * y**2 - c * z + 1, b * y**3 - a * x * z + c,
                        c * z**3 + x * y - a], [x, y, z])
    return ss.equilibria(timeout=1)


@cache
def hanging_mass():
    M, K, B, g = ds.parameters("M K B g")
    fa = ds.inputs("f_a")
    net = ds.Network("vertical").add(ds.Mass(M, "x", gravity=g), ds.Spring(K, "x"),
                                     ds.Damper(B, "x"), ds.Force(fa, "x"))
    return net.state_space(), net.equations().coordinates[0], (M, K, B, g), fa


def _s48():
    ss, x, (M, K, B, g), fa = hanging_mass()
    (eq,) = ss.equilibria(inputs={fa: 0})
    return ss.linearize(x0={x: M * g / K}), ss.linearize(x0=eq), eq[x], (M, K, B, g)


def _s48_check(out):
    lin1, lin2, x_e, (M, K, B, g) = out
    expected = sp.Matrix([[0, 1], [-K / M, -B / M]])
    assert lin1.A == expected and lin2.A == expected
    assert x_e == M * g / K
    # the very symbols the user made (positive=True), not look-alikes
    assert all(any(s is p for p in (M, K, B, g)) or s == p
               for s in lin1.A.free_symbols for p in (M, K, B, g) if s.name == p.name)
    assert lin1.A.free_symbols <= {M, K, B}


def _s60():
    z = sp.Symbol("z", real=True)
    cubic = ds.StateSpace([-z**3 - z - sp.Rational(1, 10)], [z]).equilibria()
    floats = ds.StateSpace([-z - 0.1 / (z + 1) ** 2], [z]).equilibria()
    return z, cubic, floats


def _s60_check(out):
    z, cubic, floats = out
    (only,) = cubic                                # one real root; the other two are complex
    assert only[z].is_real and float(only[z]) == pytest.approx(-0.0990288524054573, abs=1e-13)
    assert sorted(float(e[z]) for e in floats) == pytest.approx(
        [-1.27955688985067, -0.587394427745309, -0.133048682404023], abs=1e-12)


def _s61():
    ex = pendulum()
    ss = ex.model.equations().state_space()
    lin = ss.linearize(x0={ex.theta: sp.pi / 6}, u0={ex.tau: ex.m * ex.g * ex.l / 2})
    g = ds.parameters("g")
    m, k, l = ds.parameters("m k l")
    xs, th = ds.coordinates("xs theta")
    spp = ds.Lagrangian(T=m * (xs.diff(t) ** 2 + (l + xs) ** 2 * th.diff(t) ** 2) / 2,
                        V=-m * g * (l + xs) * sp.cos(th) + k * xs**2 / 2).equations() \
        .state_space()
    aff = spp.linearize(x0={xs: m * g / k, th: sp.pi / 6}, affine=True)
    num = aff.subs({m: 1.0, k: 40.0, l: 1.0, g: 9.81})
    return ex, lin, num


def _s61_check(out):
    ex, lin, num = out
    assert sp.simplify(lin.A - sp.Matrix(
        [[0, 1], [-sp.sqrt(3) * ex.g / (2 * ex.l), -ex.c / (ex.m * ex.l**2)]])) == sp.zeros(2)
    assert num.is_numeric                     # .subs reached every parameter of A
    assert float(num.A[3, 3]) == 0.0 and np.isfinite(np.array(num.A, dtype=float)).all()


def _s62():
    m, k1, B = ds.parameters("m k_1 B")
    Fa = ds.inputs("F_a")
    x = ds.coordinates("x")
    v = x.diff(t)
    out = {}
    for label, law in [("sign", k1 * sp.sign(v)), ("Abs", k1 * sp.Abs(v)),
                       ("Heaviside", k1 * sp.Heaviside(v)), ("Max", k1 * sp.Max(v, 0))]:
        ss = ds.Newton([sp.Eq(m * x.diff(t, 2), Fa - B * v - law)], [x]).equations() \
            .state_space(states=[v])
        out[label] = ss.linearize(x0={v: 1}, u0={Fa: 0}, params={m: 1, k1: 0.5, B: 0.2},
                                  affine=True).A[0, 0]
    return out


def _s62_check(out):
    # d/dv of k1 sign(v), k1 |v|, k1 H(v), k1 max(v, 0) at v = 1: 0, k1, 0, k1
    assert {k: float(v) for k, v in out.items()} == pytest.approx(
        {"sign": -0.2, "Abs": -0.7, "Heaviside": -0.2, "Max": -0.7}, abs=1e-15)


def _saturation(**kw):
    u = ds.inputs("u")
    z = sp.Symbol("z", real=True)
    ss = ds.StateSpace([-z + sp.Min(u, 1)], [z], inputs=[u])
    return ss.linearize(x0={z: 1}, u0={u: 1}, **kw).B[0, 0]


def _close(got, want):
    assert [float(v) for v in got] == pytest.approx(list(want), abs=1e-15)


ROWS = [
    Case("A39", "a parameter with negative=True under sqrt(k**2)", _a39, check=_a39_check),
    Case("A40", "equilibria with an input key the model does not have",
         lambda: pend()[0].equilibria(inputs={"torque": 0}), ds.ModelError, r"'torque'.*tau"),
    Case("A41", "equilibria of x' = x - cos(x), which has no closed form", _a41,
         ds.EquilibriumError, r"trim"),
    Case("A42", "trim with a negative tol", lambda: _pend_trim(tol=-1e-9), ds.ModelError,
         r"tol=-1e-09"),
    Case("A43", "trim with a NaN guess", lambda: _pend_trim(guess=float("nan")), ds.ModelError,
         r"guess for theta is nan"),
    Case("A44", "trim with a NaN parameter", lambda: _pend_trim(g=float("nan")),
         ds.ParameterError, r"parameter g = nan is not finite"),
    Case("A45", "linearize with a NaN parameter", lambda: _pend_linearize(c=float("nan")),
         ds.ParameterError, r"parameter c = nan is not finite"),
    Case("A46", "linearize with an infinite parameter", lambda: _pend_linearize(l=float("inf")),
         ds.ParameterError, r"parameter l = inf is not finite"),
    Case("A47", "linearize with a state key the model does not have",
         lambda: pend()[0].linearize(x0={"phi": 0}), ds.ModelError, r"'phi'.*theta"),
    Case("A53a", "linearize with a parameter value given as the string '9.81'",
         lambda: _pend_linearize(g="9.81").A,
         check=lambda A: _close(list(A), (0, 1, -9.81 / 0.5, -0.2 / 0.25))),
    Case("A53b", "linearize with a parameter value that is no number",
         lambda: _pend_linearize(g="fast!"), ds.ParameterError,
         r"parameter g is 'fast!', which is neither a number nor an expression"),
    Case("C06a", "x' = -besselj(0, x): trim and linearize", _c06, check=_c06_check),
    Case("C09a", "atan2, sec, floor and Mod in one model", _c09, check=_c09_check),
    Case("C14a", "sin(sin(...sin(x))) nested 300 deep", _c14, check=_c14_check),
    Case("C17a", "V written as an unevaluated Integral", _c17, check=_c17_check),
    Case("C18a", "x' = 1 + 0.1 Mod(x, 1)", lambda: _sawtooth("Mod"), check=_sawtooth_check),
    Case("C19a", "x' = 1 + 0.1 frac(x)", lambda: _sawtooth("frac"), check=_sawtooth_check),
    Case("C20a", "Heaviside of an input", _c20, check=_c20_check),
    Case("S21", "trim and linearize a Stribeck friction law with sign and Abs", _s21,
         check=_s21_check),
    Case("S21b", "linearize the Stribeck law on its kink v = 0", _s21_kink, ds.ModelError,
         r"sign\(x'\) switches on x' = 0.*at_kink=\{x_dot: '\+'\}"),
    Case("S23", "equilibria of a spring against a 1/gap^2 force, float parameters", _s23,
         check=_s23_check),
    Case("S23b", "equilibria of a system SymPy cannot solve in its time budget", _s23_budget,
         ds.EquilibriumError, r"within 1 s.*trim"),
    Case("S48", "linearize a hanging mass at its static deflection M g/K", _s48,
         check=_s48_check),
    Case("S60", "equilibria keep exactly the real roots (exact and float coefficients)", _s60,
         check=_s60_check),
    Case("S61", "linearize about a parameter-dependent point, then substitute numbers", _s61,
         check=_s61_check),
    Case("S62", "linearize sign, Abs, Heaviside and Max away from their kinks", _s62,
         check=_s62_check),
    Case("S62b", "linearize a saturation Min(u, 1) at its corner u = 1", _saturation,
         ds.ModelError, r"Min\(1, u\) switches on u - 1 = 0.*at_kink=\{u: '\+'\}"),
    Case("S62c", "the same corner, from below (unsaturated side)",
         lambda: (_saturation(at_kink={"u": "-"}), _saturation(at_kink={"u": "+"})),
         check=lambda b: _close(b, (1.0, 0.0))),
]
