"""Deciding that an expression is identically zero (core/identity.py): identities of
rational functions, of functions and of roots are found; anything nonzero is never called
zero, whether the random point or the algebra shows it."""

from __future__ import annotations

import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from dynsim.core.identity import identically_zero, reduced

x, y, z = sp.symbols("x y z")
p, q = sp.symbols("p q", positive=True)
n = sp.Symbol("n", negative=True)

coef = st.integers(-5, 5)


@settings(max_examples=40, deadline=None)
@given(a=coef, b=coef, c=coef, d=st.integers(1, 4))
def test_a_rational_identity_is_zero_and_a_perturbed_one_is_not(a, b, c, d):
    """(a x + b y + c)/(x + d) written two ways is an identity; adding a nonzero multiple
    of a monomial makes it nonzero, including one that vanishes at x = y."""
    f = (a * x + b * y + c) / (x + d)
    g = sp.apart(f, x) if a else f
    assert identically_zero(f - g)
    assert identically_zero(sp.expand(f * (x + d)) / (x + d) - f)
    assert not identically_zero(f - g + (x - y) ** 2 / 1000)
    assert not identically_zero(f - g + sp.Rational(1, 10**6))


def test_identities_of_functions_and_roots_under_assumptions():
    assert identically_zero(sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1)
    assert identically_zero(sp.sqrt(p * q) - sp.sqrt(p) * sp.sqrt(q))
    assert identically_zero(sp.sqrt(n**2) + n)  # n < 0: |n| = -n
    assert not identically_zero(sp.sqrt(z**2) - z)  # z of unknown sign
    assert identically_zero(sp.Piecewise((x, y > 0), (x, True)) - x)
    assert not identically_zero(sp.sign(x) - 1)
    assert not identically_zero(sp.Max(x, 0) - x)


def test_min_and_max_go_on_to_simplify_as_functions_do(monkeypatch):
    """Min and Max are no sp.Function to SymPy: an expression holding them that cancel
    leaves nonzero is still given to simplify (as before cancel came first)."""
    from dynsim.core import identity

    seen = []
    monkeypatch.setattr(identity.sp, "simplify", lambda e: seen.append(e) or e)
    reduced(sp.Max(x, y) + sp.Min(x, y) - x - y)
    reduced(x / (x + 1) - 1)
    assert len(seen) == 1 and seen[0].has(sp.Max)


def test_functions_of_time_and_their_derivatives_are_points_too():
    t = sp.Symbol("t")
    u = sp.Function("u")(t)
    assert identically_zero(sp.diff(u**2, t) - 2 * u * u.diff(t))
    assert not identically_zero(sp.diff(u**2, t) - u * u.diff(t))


def test_reduced_keeps_a_constant_ratio_as_its_constant():
    N = sp.Symbol("N", positive=True)
    assert reduced((N * x + N * y) / (x + y)) == N
    assert reduced((x - y) / (y - x)) == -1


def test_a_ratio_that_varies_is_told_at_random_points_and_a_constant_is_not():
    from dynsim.core.identity import varies

    N = sp.Symbol("N", positive=True)
    assert varies((x + 1) / (x + 2))
    assert not varies((N * x + N * y) / (x + y), fixed=[N])  # N held: a constant
    assert varies((N * x + N * y) / (x + y))  # N free: it varies with N
    assert not varies(sp.Integer(3))
    assert varies(sp.sin(x) / sp.cos(x))
