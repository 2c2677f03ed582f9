"""Catalogue rows of the numeric layer: constants and functions as the C code sees them.

Each compiled model is checked against the exact solution of its equations (x' = -x decays
to exp(-1) at t = 1, x'' = -4 x gives cos(2), ...), so a constant printed wrongly into C, or
a function bound to a C function of the same name but another meaning, shows as a wrong
number; a function C lacks must be refused by name before anything is compiled.
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

import dynsim as ds
from dynsim.core.errors import ModelError
from tests.bad_inputs import Case

t = ds.t
TOL = dict(rtol=1e-10, atol=1e-12)


def _decay(coefficient, params=None, **kw):
    """x' = -coefficient * x from x(0) = 1; returns x(1)."""
    x = sp.Symbol("x", real=True)
    ss = ds.StateSpace([-coefficient * x], [x])
    r = ss.simulate(1.0, x0={x: 1.0}, params=params, t_eval=[1.0], **(kw or TOL))
    return float(r["x"][-1])


def _close(expected, rel=1e-7):
    def check(value):
        assert math.isclose(value, expected, rel_tol=rel), (value, expected)
    return check


def _big_integer(big):
    K = ds.parameters("K")
    return _decay(big / K, params={"K": float(big)})  # x' = -x when K = big


def _avogadro():
    # V = NA k x^2 / 2 with k per mole = 4/NA: x'' = -4 x, so x(1) = cos(2)
    x = ds.coordinates("x")
    k = ds.parameters("k")
    NA = sp.Integer(602214076000000000000000)
    ss = ds.Lagrangian(x.diff(t)**2 / 2, NA * k * x**2 / 2).equations().state_space()
    r = ss.simulate(1.0, x0={x: 1.0, "x_dot": 0.0}, params={"k": 4.0 / 6.02214076e23},
                    t_eval=[1.0], **TOL)
    return float(r["x"][-1])


def _seventeen_digits():
    # x' = (c - a) k x with c = 1 + 2**-52: the rate (c - 1) k = 2.22 for k = 1e16, and 0 if
    # c were printed with 15 significant digits (as 1.0)
    a, k = ds.parameters("a k")
    return _decay(-(1.0000000000000002 - a) * k, params={"a": 1.0, "k": 1e16})


def _pendulum_with(c_value):
    th = ds.coordinates("theta")
    m, l, g, c = ds.parameters("m l g c")
    w = th.diff(t)
    ss = ds.Lagrangian(T=m * l**2 * w**2 / 2, V=-m * g * l * sp.cos(th),
                       D=c * w**2 / 2).equations().state_space()
    ss2 = ss.subs({"c": c_value})
    return ss2.simulate(1, x0={th: 1, "theta_dot": 0}, params={"m": 1, "l": 0.5, "g": 9.81})


def _function_of_state(f, t_end=1.0):
    x = sp.Symbol("x", real=True)
    ss = ds.StateSpace([f(x)], [x])
    return ss.simulate(t_end, x0={x: 0.0}, t_eval=[t_end], **TOL)


def _correct_or_refused(build, name, reference):
    """SymEngine keeps Mod and frac opaque: the symbolic layer may rewrite them (then the
    result must be right) or not (then codegen must refuse them by name)."""
    def run():
        try:
            return build()
        except ModelError as exc:
            return exc

    def check(result):
        if isinstance(result, ModelError):
            assert name in str(result), str(result)
        else:
            assert math.isclose(float(result["x"][-1]), reference, rel_tol=1e-6), result["x"]
    return {"run": run, "check": check}


def _mod_reference():
    # x' = 1 + 0.1 Mod(x, 1) from 0: on [0, 1) x' = 1 + 0.1 x, so x reaches 1 at
    # t1 = 10 ln 1.1 = 0.953; after it x' = 1 + 0.1 (x - 1), x - 1 = 10 (e^{0.1 (t - t1)} - 1)
    t1 = 10 * math.log(1.1)
    return 1 + 10 * (math.exp(0.1 * (1 - t1)) - 1)


def _atan2_sec_floor():
    x, y = sp.symbols("x y", real=True)
    ss = ds.StateSpace([sp.atan2(y, x) + sp.sec(x) * 0.001, sp.floor(x) - y], [x, y])
    r = ss.simulate(0.5, x0={x: 1.0, y: 1.0}, t_eval=[0.5], **TOL)
    return r.states[-1]


def _atan2_sec_floor_reference(states):
    from scipy.integrate import solve_ivp

    def f(_t, s):
        return [math.atan2(s[1], s[0]) + 0.001 / math.cos(s[0]), math.floor(s[0]) - s[1]]
    ref = solve_ivp(f, (0, 0.5), [1.0, 1.0], rtol=1e-11, atol=1e-13, method="DOP853").y[:, -1]
    assert np.allclose(states, ref, rtol=1e-7, atol=1e-9), (states, ref)


def _nested_sin():
    x = sp.Symbol("x", real=True)
    e = x
    for _ in range(300):
        e = sp.sin(e)
    ss = ds.StateSpace([-e], [x])
    return float(ss.simulate(1.0, x0={x: 1.0}, t_eval=[1.0], **TOL)["x"][-1])


def _nested_sin_reference(value):
    from scipy.integrate import solve_ivp

    def f(_t, s):
        v = s[0]
        for _ in range(300):
            v = math.sin(v)
        return [-v]
    ref = solve_ivp(f, (0, 1), [1.0], rtol=1e-11, atol=1e-13, method="DOP853").y[0, -1]
    assert math.isclose(value, ref, rel_tol=1e-7), (value, ref)


def _huge_polynomial():
    # (x/2)^(2k)/(k+1) expands to coefficients below 1e-308 for large k: beyond double range
    x = ds.coordinates("x")
    V = sp.Add(*[sp.Rational(1, k + 1) * (x / 2)**(2 * k) for k in range(1, 600)])
    ss = ds.Lagrangian(x.diff(t)**2 / 2, V).equations().state_space()
    return ss.simulate(1.0, x0={x: 0.5, "x_dot": 0.0}, t_eval=[1.0])


def _heaviside_of_input():
    # x' = -x + H(u - 1/2) with u = t: x = 0 until t = 1/2, then 1 - e^{-(t - 1/2)}
    x = sp.Symbol("x", real=True)
    u = ds.inputs("u")
    ss = ds.StateSpace([-x + sp.Heaviside(u - 0.5)], [x], inputs=[u])
    r = ss.simulate(2.0, x0={x: 0.0}, inputs={u: ds.signals.ramp(1.0)}, t_eval=[2.0], **TOL)
    return float(r["x"][-1])


def _complex_symbol():
    x = sp.Symbol("x")  # no assumptions: complex
    ss = ds.StateSpace([-x], [x])
    return float(ss.simulate(1.0, x0={x: 1.0}, t_eval=[1.0], **TOL)["x"][-1])


def _undefined(name, *args):
    k = ds.parameters("k")
    return lambda: _decay(sp.Function(name)(k, *args), params={"k": 1.0})


ROWS = [
    # ---- class 3: silently wrong constants and names ------------------------------------
    Case("C01", "an exact integer coefficient 10**20 beyond 64 bits",
         lambda: _big_integer(sp.Integer(10)**20), check=_close(math.exp(-1))),
    Case("C02", "an exact integer coefficient 2**70",
         lambda: _big_integer(sp.Integer(2)**70), check=_close(math.exp(-1))),
    Case("C03", "Avogadro's number as an exact integer in a Lagrangian",
         _avogadro, check=_close(math.cos(2.0))),
    Case("C04", "a float constant that needs 17 significant digits (1 + 2**-52)",
         _seventeen_digits, check=_close(math.exp(2.220446049250313))),
    Case("G01", "SymPy's spherical Bessel jn(0, 2) as a constant (C's jn is cylindrical)",
         lambda: _decay(sp.jn(0, 2), rtol=1e-12, atol=1e-14),
         check=_close(math.exp(-math.sin(2) / 2))),  # j0(z) = sin(z)/z
    Case("G02", "an undefined Function('erf')(k), named like libm's erf",
         _undefined("erf"), expect=ModelError, match=r"erf\(k\).*undefined function"),
    Case("G02b", "an undefined Function('hypot')(k, 1), named like libm's hypot",
         _undefined("hypot", 1), expect=ModelError, match=r"hypot\(k, 1\).*undefined"),
    # ---- class 4: hang -------------------------------------------------------------------
    Case("C13", "a polynomial V whose expanded coefficients are below 1e-308",
         _huge_polynomial, expect=ModelError, match=r"x_dot'.*beyond the range of double"),
    # ---- class 2: unclear errors ---------------------------------------------------------
    Case("C05", "gamma(x): its Jacobian needs polygamma, which C lacks",
         lambda: _function_of_state(lambda x: sp.gamma(3 + 0 * x) + sp.gamma(x + 3)),
         expect=ModelError, match=r"Jacobian entry d\(x'\)/d\(x\).*polygamma"),
    Case("C06", "besselj(0, x), which C lacks",
         lambda: _function_of_state(lambda x: -sp.besselj(0, x)),
         expect=ModelError, match=r"besselj\(0, x\).*no besselj"),
    Case("C07", "LambertW(x), which C lacks",
         lambda: _function_of_state(lambda x: -sp.LambertW(x)),
         expect=ModelError, match=r"lambertw\(x\).*no LambertW"),
    Case("C08", "an undefined function f(k) of a parameter",
         _undefined("f"), expect=ModelError, match=r"f\(k\), an undefined function"),
    Case("C09", "atan2, sec and floor of states (C has them, or as 1/cos)",
         _atan2_sec_floor, check=_atan2_sec_floor_reference),
    Case("C10", "a damping constant set to nan by subs()",
         lambda: _pendulum_with(sp.nan), expect=ModelError,
         match=r"parameter c = nan is not finite"),
    Case("C11", "a damping constant set to oo by subs()",
         lambda: _pendulum_with(sp.oo), expect=ModelError,
         match=r"parameter c = oo is not finite"),
    Case("C12", "a state made with sympy.Symbol without real=True",
         _complex_symbol, check=_close(math.exp(-1))),
    Case("C14", "a 300-deep nesting sin(sin(...sin(x)))",
         _nested_sin, check=_nested_sin_reference),
    Case("C18", "Mod(x, 1), kept opaque by SymEngine",
         **_correct_or_refused(lambda: _function_of_state(lambda x: 1 + 0.1 * sp.Mod(x, 1)),
                              "Mod", _mod_reference())),
    Case("C19", "frac(x), kept opaque by SymEngine",
         **_correct_or_refused(lambda: _function_of_state(lambda x: 1 + 0.1 * sp.frac(x)),
                              "frac", _mod_reference())),
    Case("C19b", "DiracDelta(x), which has no value a simulation could use",
         lambda: _function_of_state(lambda x: 1 + sp.DiracDelta(x - 0.5)),
         expect=ModelError, match=r"DiracDelta\(-0\.5 \+ x\)|DiracDelta"),
    Case("C20", "Heaviside of an input, H(u - 1/2) with u = t",
         _heaviside_of_input, check=_close(1 - math.exp(-1.5))),
]
