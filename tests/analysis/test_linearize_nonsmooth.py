"""Linearization of non-smooth models beside and on their switching surfaces, of points
given in the parameters, and of random linear systems (which must come back unchanged)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dynsim as ds

t = ds.t
x, y = sp.symbols("x y", real=True)


def _float(M):
    return np.array(M, dtype=float)


@pytest.mark.parametrize("law, slope", [
    (sp.sign(x), 0), (sp.Abs(x), -1), (sp.Heaviside(x), 0), (sp.Max(x, 0), 0),
    (sp.Min(x, 0), 1), (sp.Piecewise((x**2, x > 0), (0, True)), 0), (sp.floor(x), 0)])
def test_nonsmooth_terms_linearize_on_the_side_where_the_point_lies(law, slope):
    # x' = -2 x + law(x) + u at x = -1.5 (left of every kink): A = -2 + d law/dx there
    u = ds.inputs("u")
    ss = ds.StateSpace([-2 * x + law + u], [x], inputs=[u])
    lin = ss.linearize(x0={x: -1.5}, affine=True)
    assert float(lin.A[0, 0]) == -2 + slope and float(lin.B[0, 0]) == 1


@pytest.mark.parametrize("name, v0, a", [
    ("sign", 2.5, -0.2), ("Abs", 1 / 0.7, -0.7), ("Heaviside", 2.5, -0.2),
    ("Max", 1 / 0.7, -0.7), ("Piecewise", 2.5, -0.2)])
def test_every_nonsmooth_function_of_the_readme_simulates_trims_and_linearizes(name, v0, a):
    # m v' = F - B v - F_fr(v) with F = 1, B = 0.2, k = 0.5 (m = 1): the slip speed v0
    # balances the forces, and A = -B - dF_fr/dv there
    m, k, B = ds.parameters("m k B")
    F = ds.inputs("F")
    q = ds.coordinates("q")
    v = q.diff(t)
    law = {"sign": k * sp.sign(v), "Abs": k * sp.Abs(v), "Heaviside": k * sp.Heaviside(v),
           "Max": k * sp.Max(v, 0), "Piecewise": sp.Piecewise((k, v > 0), (-k, True))}[name]
    ss = ds.Newton([sp.Eq(m * q.diff(t, 2), F - B * v - law)], [q]).equations() \
        .state_space(states=[v])
    pv = {m: 1.0, k: 0.5, B: 0.2}
    op = ss.trim(fixed={F: 1.0}, guess={v: 1.0}, params=pv)
    assert op.x0[v] == pytest.approx(v0, rel=1e-12)
    assert float(ss.linearize(op, params=pv).A[0, 0]) == pytest.approx(a, rel=1e-12)
    r = ss.simulate(100.0, x0={v: 0.0}, inputs={F: 1.0}, params=pv, t_eval=[100.0],
                    rtol=1e-10, atol=1e-12)
    assert r["q_dot"][-1] == pytest.approx(v0, abs=1e-6)   # settled: e^{-100 |a|}


def test_abs_on_the_right_side_and_in_an_output():
    u = ds.inputs("u")
    ss = ds.StateSpace([-sp.Abs(x) + u], [x], inputs=[u], outputs={"s": sp.sign(x) * x**2})
    lin = ss.linearize(x0={x: 2}, u0={u: 2})
    assert float(lin.A[0, 0]) == -1                 # d|x|/dx = sign(2) = 1
    assert float(lin.C[0, 0]) == 4                  # d(sign(x) x^2)/dx = 2|x| = 4


def test_a_point_on_a_kink_is_an_error_that_names_term_and_surface():
    u = ds.inputs("u")
    ss = ds.StateSpace([-x + sp.Abs(u - 1)], [x], inputs=[u])
    with pytest.raises(ds.ModelError, match=r"Abs\(u - 1\) switches on u - 1 = 0.*at_kink"):
        ss.linearize(u0={u: 1})
    # either side on request: |u - 1| ~ +-(u - 1)
    assert float(ss.linearize(u0={u: 1}, at_kink={u: "+"}).B[0, 0]) == 1
    assert float(ss.linearize(u0={u: 1}, at_kink={"u": -1}).B[0, 0]) == -1
    with pytest.raises(ds.ModelError, match=r"at_kink\[u\] is 'up'"):
        ss.linearize(u0={u: 1}, at_kink={u: "up"})
    with pytest.raises(ds.ModelError, match="does not leave it"):
        ss.linearize(u0={u: 1}, at_kink={x: "+"})


def test_the_side_of_a_surface_may_follow_from_the_parameter_assumptions():
    # |x| at x = M g/K with positive parameters is +x there, decided symbolically
    M, K, g = ds.parameters("M K g")
    ss = ds.StateSpace([-K * x + M * g + sp.Abs(x) - x], [x])
    lin = ss.linearize(x0={x: M * g / K})
    assert lin.A[0, 0] == -K
    a = ds.parameters("a", positive=False, real=True)
    odd = ds.StateSpace([-x + sp.Abs(x - a)], [x])
    with pytest.raises(ds.ModelError, match="cannot decide on which side"):
        odd.linearize(x0={x: 0}, affine=True)


def test_a_non_finite_parameter_or_point_is_refused_by_name():
    k = ds.parameters("k")
    ss = ds.StateSpace([-k * x], [x])
    with pytest.raises(ds.ParameterError, match="parameter k = nan is not finite"):
        ss.linearize(params={k: float("nan")})
    with pytest.raises(ds.ModelError, match="x0 of state x is inf"):
        ss.linearize(x0={x: float("inf")}, params={k: 1})
    with pytest.raises(ds.ModelError, match="tol="):
        ss.linearize(params={k: 1}, tol=-1)


def test_a_point_where_the_model_is_singular_is_refused():
    ss = ds.StateSpace([1 - 1 / x], [x])
    with pytest.raises(ds.ModelError, match="not finite"):
        ss.linearize(x0={x: 0})


def test_equilibrium_check_is_relative_to_the_models_size():
    # a point found in floats with residual ~1e-16 of forces ~1e6 is an equilibrium
    ss = ds.StateSpace([1e6 * (x - 0.1) * (x + 2)], [x])
    lin = ss.linearize(x0={x: 0.1 + 1e-17})
    assert float(lin.A[0, 0]) == pytest.approx(1e6 * 2.1)
    with pytest.raises(ds.EquilibriumError, match="not an equilibrium"):
        ss.linearize(x0={x: 0.1 + 1e-6})


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(1, 3), m=st.integers(0, 2), data=st.data())
def test_linearize_returns_a_random_linear_system_unchanged(n, m, data):
    ints = st.integers(-5, 5)
    A = sp.Matrix(n, n, data.draw(st.lists(ints, min_size=n * n, max_size=n * n)))
    B = sp.Matrix(n, m, data.draw(st.lists(ints, min_size=n * m, max_size=n * m)))
    c = sp.Matrix(n, 1, data.draw(st.lists(ints, min_size=n, max_size=n)))
    xs = sp.symbols(f"q0:{n}", real=True)
    us = [ds.inputs(f"w{j}") for j in range(m)]
    f = A * sp.Matrix(xs) + (B * sp.Matrix(us) if m else sp.zeros(n, 1)) + c
    ss = ds.StateSpace(list(f), list(xs), inputs=us)
    x0 = data.draw(st.lists(st.integers(-3, 3), min_size=n, max_size=n))
    lin = ss.linearize(x0=dict(zip(xs, x0, strict=True)), affine=True)
    assert (_float(lin.A) == _float(A)).all()
    assert _float(lin.B).shape == (n, m) and (_float(lin.B) == _float(B)).all()
    f0 = A * sp.Matrix(x0) + c
    if any(f0):
        assert (_float(lin.f0) == _float(f0)).all()
    else:
        assert lin.f0 is None
