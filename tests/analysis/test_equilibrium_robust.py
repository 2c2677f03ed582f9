"""Equilibria keep exactly the real solutions, stop within a time budget, and never take an
empty solve for a proof; trim accepts a point by a rule that does not depend on the guess."""

from __future__ import annotations

import threading

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dynsim as ds
from dynsim.analysis.equilibrium import residual_scale

z = sp.Symbol("z", real=True)


def test_complex_roots_are_dropped_and_float_roots_are_kept():
    # -z^3 - z - 1/10 has one real root and two complex ones (0.0495 +- 1.0037i)
    (eq,) = ds.StateSpace([-z**3 - z - sp.Rational(1, 10)], [z]).equilibria()
    assert eq[z].is_real and float(eq[z]) == pytest.approx(-0.0990288524054573, abs=1e-14)
    # with a float coefficient the same three real roots as with an exact one
    exact = ds.StateSpace([-z - sp.Rational(1, 10) / (z + 1) ** 2], [z]).equilibria()
    floats = ds.StateSpace([-z - 0.1 / (z + 1) ** 2], [z]).equilibria()
    assert len(exact) == len(floats) == 3
    assert sorted(float(e[z]) for e in exact) == pytest.approx(
        sorted(float(e[z]) for e in floats), abs=1e-14)
    assert all(isinstance(e[z], sp.Float) for e in floats)   # floats in, floats out


def test_a_root_of_a_denominator_is_no_equilibrium():
    # (z - 1)(z - 2)/(z - 1) = 0 only at z = 2: at z = 1 the rate is undefined
    (eq,) = ds.StateSpace([(z - 1) * (z - 2) / (z - 1)], [z]).equilibria()
    assert eq[z] == 2


def test_an_unsolved_system_is_not_reported_as_having_no_equilibrium():
    # sympy.solve returns [] for a quintic with symbolic coefficients: no proof of absence
    x, y = sp.symbols("x y", real=True)
    a, b, c = ds.parameters("a b c")
    ss = ds.StateSpace([x**5 + a * x + b * y - 1, y**5 + b * y * x - c], [x, y])
    with pytest.raises(ds.EquilibriumError, match="trim"):
        ss.equilibria()


def test_proven_absence_is_still_reported_as_no_equilibrium():
    # x^2 + 1/10000 = 0 has only the complex roots +-i/100
    none = ds.StateSpace([z**2 + sp.Rational(1, 10**4)], [z]).equilibria()
    assert none == [] and "no real solution" in none.reason
    # exp(z) + 1 = 0 only at z = i pi (+ 2 k pi i)
    assert ds.StateSpace([sp.exp(z) + 1], [z]).equilibria() == []


def _slow_model():
    """Three cubics in symbolic coefficients: SymPy needs far longer than a second."""
    x, y, w = sp.symbols("x y w", real=True)
    a, b, c = ds.parameters("a b c")
    return ds.StateSpace([a * x**3 + b * y**2 - c * w + 1, b * y**3 - a * x * w + c,
                          c * w**3 + x * y - a], [x, y, w])


def test_a_solve_beyond_the_time_budget_stops_and_points_to_trim():
    with pytest.raises(ds.EquilibriumError, match=r"within 0.5 s.*trim"):
        _slow_model().equilibria(timeout=0.5)
    with pytest.raises(ds.ModelError, match="timeout"):
        _slow_model().equilibria(timeout=-1)


@pytest.mark.slow
def test_the_budget_holds_off_the_main_thread_too():
    # no SIGALRM outside the main thread: the solve runs in a child process instead
    out = {}

    def work():
        try:
            _slow_model().equilibria(timeout=0.5)
        except ds.EquilibriumError as exc:
            out["slow"] = str(exc)
        out["quick"] = ds.StateSpace([z**2 - 4], [z]).equilibria(timeout=30)

    th = threading.Thread(target=work)
    th.start()
    th.join(120)
    assert "within 0.5 s" in out["slow"]
    assert sorted(e[z] for e in out["quick"]) == [-2, 2]


def test_trim_verdict_does_not_depend_on_the_guess():
    # x' = x^2 + 1e-4 > 0 everywhere: no guess, however far, may turn that into a point
    ss = ds.StateSpace([z**2 + sp.Rational(1, 10**4)], [z])
    for guess in (0.5, 1000.0, -1e6):
        with pytest.raises(ds.EquilibriumError, match="no equilibrium"):
            ss.trim(guess={z: guess})


def test_trim_accepts_by_the_models_own_scale():
    # the same equilibrium z = 1 at force scales 1e-12 and 1e12 is found at both
    for k in (1e-12, 1.0, 1e12):
        op = ds.StateSpace([-k * (z - 1) * (z + 3)], [z]).trim(guess={z: 2.0})
        assert op.x0[z] == pytest.approx(1.0, abs=1e-12)


def test_residual_scale_counts_the_terms_and_the_slopes():
    # phi = [z^2 + 1e-4] at z = 0: terms 0 and 1e-4, slope 0 -> S = 1e-4
    assert residual_scale(np.array([1e-4]), np.array([[0.0]]), np.array([0.0])) == [1e-4]
    # phi = [-k (z - 1)] at z = 1: terms k and k, slope k at |z| = 1 -> S = 3k
    assert residual_scale(np.array([2.0]), np.array([[-1.0]]), np.array([1.0])) == [3.0]


@pytest.mark.parametrize("tol", [-1e-9, 0.0, float("nan"), "1e-9"])
def test_trim_refuses_a_meaningless_tolerance(tol):
    with pytest.raises(ds.ModelError, match="tol="):
        ds.StateSpace([-z], [z]).trim(tol=tol)


def test_trim_names_a_nan_guess_or_fixed_value():
    u = ds.inputs("u")
    ss = ds.StateSpace([-z + u], [z], inputs=[u])
    with pytest.raises(ds.ModelError, match="guess for z is nan"):
        ss.trim(guess={z: float("nan")})
    with pytest.raises(ds.ModelError, match="fixed value of u is inf"):
        ss.trim(fixed={u: float("inf")})


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(roots=st.lists(st.integers(-6, 6), min_size=1, max_size=3, unique=True),
       pairs=st.lists(st.tuples(st.integers(-3, 3), st.integers(1, 3)), max_size=1),
       lead=st.sampled_from([-2, -1, 1, 3]))
def test_equilibria_and_trim_agree_on_the_real_roots_of_random_polynomials(roots, pairs, lead):
    # p = lead * prod(z - r) * prod((z - a)^2 + b^2): exactly the roots r are real
    p = lead * sp.prod([z - r for r in roots]) * sp.prod([(z - a) ** 2 + b**2 for a, b in pairs])
    ss = ds.StateSpace([sp.expand(p) / 10], [z])
    found = sorted(e[z] for e in ss.equilibria())
    assert found == sorted(roots)
    for r in roots:
        op = ss.trim(guess={z: r + 0.2})
        assert min(abs(op.x0[z] - q) for q in roots) < 1e-9


def test_nonsmooth_equilibria_are_found_region_by_region():
    # x' = u - x - sign(x): x = u - 1 for u > 1, x = u + 1 for u < -1, and for |u| <= 1 the
    # rate jumps over zero at x = 0 (u - 1 <= 0 above, u + 1 >= 0 below): x = 0 is held
    # there, Filippov's equilibrium with sign(x) = u in [-1, 1]. SymPy's own solve finds
    # nothing at all for u = 0
    u = ds.inputs("u")
    ss = ds.StateSpace([u - z - sp.sign(z)], [z], inputs=[u])
    assert [e[z] for e in ss.equilibria(inputs={u: 0})] == [0]
    assert [e[z] for e in ss.equilibria(inputs={u: 3})] == [2]
    assert [e[z] for e in ss.equilibria(inputs={u: -3})] == [-2]
    assert [e[z] for e in ss.equilibria(inputs={u: sp.Rational(1, 2)})] == [0]
    # a one-sided spring: x' = u - x - (x - 1) H(x - 1)
    spring = ds.StateSpace([u - z - (z - 1) * sp.Heaviside(z - 1)], [z], inputs=[u])
    assert [e[z] for e in spring.equilibria(inputs={u: 3})] == [2]
    assert [e[z] for e in spring.equilibria(inputs={u: sp.Rational(1, 2)})] == \
        [sp.Rational(1, 2)]
    # |z| - 1 = 0 on both sides
    assert sorted(e[z] for e in ds.StateSpace([sp.Abs(z) - 1], [z]).equilibria()) == [-1, 1]
