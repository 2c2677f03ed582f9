"""The SymPy <-> SymEngine boundary: symbols keep their identity, functions SymEngine keeps
opaque are rewritten or sent to SymPy, and non-smooth functions differentiate correctly."""

from __future__ import annotations

import numpy as np
import pytest
import symengine as se
import sympy as sp

import dynsim as ds
from dynsim.core.algebra import NeedsSymPy, SymbolTable, diff, rewrite_nonsmooth

t = ds.t


def test_a_value_in_the_users_symbols_maps_to_the_models_own_twins():
    # M*g/K given as an operating point must hold the same backend symbols as the model:
    # the spring force K x - M g then cancels exactly at x = M g/K
    x = ds.coordinates("x")
    M, K, g = ds.parameters("M K g")
    table = SymbolTable([x])
    force = table.to_backend(K * x - M * g)
    value = table.sympify(M * g / K)
    assert se.expand(force.subs({table.x[0]: value})) == 0
    back = table.to_sympy(value)
    assert back == M * g / K and all(s.is_positive for s in back.free_symbols)


def test_non_finite_values_are_refused_by_name():
    table = SymbolTable([])
    for bad in (float("nan"), float("inf"), sp.oo, sp.nan, np.float64("nan")):
        with pytest.raises(ds.ModelError, match="the value of k is"):
            table.sympify(bad, "the value of k")
    with pytest.raises(ds.ModelError, match="not a real number"):
        table.sympify(1 + sp.I, "x0 of x")


def test_heaviside_becomes_piecewise_with_its_value_at_zero():
    z = sp.Symbol("z", real=True)
    for h0, at0 in ((None, sp.S.Half), (0, 0), (1, 1)):
        h = sp.Heaviside(z) if h0 is None else sp.Heaviside(z, h0)
        pw = rewrite_nonsmooth(h)
        assert not pw.has(sp.Heaviside)
        assert [pw.subs(z, v) for v in (-2, 0, 3)] == [0, at0, 1]


def test_mod_and_frac_are_written_with_floor():
    z = sp.Symbol("z", real=True)
    for e in (sp.Mod(z, 3), sp.frac(z), sp.Mod(2 * z, sp.Rational(1, 2))):
        r = rewrite_nonsmooth(e)
        assert r.has(sp.floor) and not r.has(sp.Mod, sp.frac)
        for v in (-2.75, -0.5, 0.0, 1.25, 7.9):
            assert float(r.subs(z, v)) == pytest.approx(float(e.subs(z, v)), abs=1e-12)


def test_functions_symengine_keeps_opaque_send_the_model_to_sympy():
    # se.sympify(besselj(0, x)) is an opaque PyFunction: substitution would not reach x
    x = ds.coordinates("x")
    table = SymbolTable([x])
    with pytest.raises(NeedsSymPy, match="besselj"):
        table.to_backend(sp.besselj(0, x))
    m, k = ds.parameters("m k")
    ss = ds.Lagrangian(m * x.diff(t) ** 2 / 2, V=k * sp.besselj(0, x)).equations().state_space()
    assert ss.table.backend == "sympy"
    lin = ss.linearize(x0={x: 0})
    # V = k J0(x) ~ k (1 - x^2/4): a spring of stiffness -k/2, so x'' = k x/(2 m)
    assert lin.A == sp.Matrix([[0, 1], [k / (2 * m), 0]])


def test_an_opaque_function_in_an_output_of_a_symengine_model_is_a_clear_error():
    x = sp.Symbol("x", real=True)
    with pytest.raises(ds.ModelError, match=r"output y contains besselj\(0, x\)"):
        ds.StateSpace([-x], [x], outputs={"y": sp.besselj(0, x)})


def test_derivatives_of_sign_abs_and_floor_away_from_their_jumps():
    # d|z| = sign(z) dz and d sign(z) = d floor(z) = 0, in both backends
    x, y = sp.symbols("x y", real=True)
    e = sp.Abs(x * y) + x * sp.sign(y - x) + sp.floor(x) * y + sp.Abs(sp.sign(x) * x)
    want = sp.sign(x * y) * y + sp.sign(y - x) + sp.floor(y) * 0 + sp.sign(sp.sign(x) * x) \
        * sp.sign(x)
    for backend in ("symengine", "sympy"):
        table = SymbolTable([], backend=backend)
        eb = table.to_backend(e)
        xb = table.backend_of(x)
        d = table.to_sympy(diff(eb, xb))
        assert not d.has(sp.Derivative, sp.DiracDelta)
        for xv, yv in ((0.7, -1.3), (-2.1, 0.4), (1.5, 2.5)):
            got = float(d.subs({x: xv, y: yv}))
            assert got == pytest.approx(float(want.subs({x: xv, y: yv})) + np.floor(xv) * 0)


def test_heaviside_in_an_output_and_in_newton_dynamics_simulates():
    # Coulomb-like drag F_c H(v) on a spring-mass: from x = 1 at rest the mass moves left
    # (v < 0), where H(v) = 0, so x = cos t until v changes sign at t = pi
    x = ds.coordinates("x")
    M, K, Fc = ds.parameters("M K F_c")
    v = x.diff(t)
    ss = ds.Newton([M * x.diff(t, 2) + K * x + Fc * sp.Heaviside(v)], [x]).equations() \
        .state_space(outputs={"h": sp.Heaviside(-v)})
    r = ss.simulate(2.0, x0={x: 1.0, v: 0.0}, params={M: 1, K: 1, Fc: 0.1}, t_eval=[1.0, 2.0],
                    rtol=1e-10, atol=1e-12)
    assert r["x"] == pytest.approx(np.cos([1.0, 2.0]), abs=1e-7)
    assert list(r["h"]) == [1.0, 1.0]


def test_deep_nesting_stays_on_symengine():
    # 300 nested sines exceed Python's default recursion limit inside SymEngine's
    # converter; that is no reason to fall back to SymPy (whose printers would fail next)
    x = sp.Symbol("x", real=True)
    e = x
    for _ in range(300):
        e = sp.sin(e)
    ss = ds.StateSpace([-e], [x])
    assert ss.table.backend == "symengine"
    value = 0.5
    for _ in range(300):
        value = np.sin(value)
    assert float(ss._phi[0].subs({ss._x[0]: 0.5})) == pytest.approx(-value, rel=1e-14)


def test_two_different_symbols_of_one_name_are_refused():
    # Symbol('M') and Symbol('M', positive=True) print alike but never cancel: the
    # hanging-mass residual (K*M*g - K*M*g)/(K*M) of the seeds review came from this
    x = sp.Symbol("x", real=True)
    M, g = ds.parameters("M g")
    ss = ds.StateSpace([-x + M * g], [x])
    with pytest.raises(ds.ModelError, match=r"symbol M that is not the model's M.*"
                                            r"Symbol\('M'\) beside Symbol\('M', positive=True"):
        ss.linearize(x0={x: sp.Symbol("M") * g})
    # a plain Symbol('t') is not time: the model would have a parameter named t
    with pytest.raises(ds.ModelError, match="symbol t that is not the model's t"):
        ds.StateSpace([-x + sp.sin(sp.Symbol("t"))], [x])


def test_compact_leaves_alone_an_expression_whose_expansion_would_not_fit_in_memory():
    """A product of twelve sums of five terms expands to 5^12 = 244 million terms: compact
    keeps it as it is (a quaternion body's symbolically solved multipliers reached 22 GB
    in se.expand), while a short product still expands when that makes it shorter."""
    import symengine as se

    from dynsim.core.algebra import _expanded_terms, compact
    xs = se.symbols("x0:60")
    big = se.Mul(*[se.Add(*xs[5 * k:5 * k + 5]) for k in range(12)])
    assert _expanded_terms(big, {}) > 200_000
    assert compact(big) is big
    a, b = se.symbols("a b")
    assert compact((a + b) * (a - b) - a**2) == -b**2
