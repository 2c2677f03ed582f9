"""Whether an expression is identically zero, decided cheaply where that is exact.

First a random point: an expression whose value there is a finite number clearly away
from zero (beyond rounding, relative to its terms) is not identically zero, whatever
algebra would say (Schwartz-Zippel; the point respects the symbols' declared signs). Only
an expression that vanishes there (or cannot be evaluated) goes on to algebra: a rational
function of its symbols is zero exactly when :func:`sympy.cancel` (the quotient of two
polynomials with their common factors removed) leaves 0, and :func:`sympy.simplify` is
tried only where other functions or roots appear (sin, Piecewise, sqrt, ...), where cancel
alone can miss an identity such as sin(x)^2 + cos(x)^2 - 1 or sqrt(x y) - sqrt(x) sqrt(y)
for positive x, y. The test fails safe: an expression algebra does not bring to 0 counts
as nonzero.
"""

from __future__ import annotations

import math
import random

import sympy as sp
from sympy.core.function import AppliedUndef

_SEED = 20261225


def reduced(expr) -> sp.Expr:
    """expr as cancel leaves it, simplified further only where functions or roots appear."""
    expr = sp.sympify(expr)
    try:
        out = sp.cancel(expr)
    except (sp.PolynomialError, ValueError, TypeError):
        return sp.simplify(expr)
    return out if _rational(out) else sp.simplify(out)


def identically_zero(expr) -> bool:
    """expr == 0 for every value of its symbols, as far as cancel (and simplify where
    functions appear) can tell; False when a random point or the algebra shows otherwise."""
    expr = sp.sympify(expr)
    if expr == 0:
        return True
    if _nonzero_somewhere(expr):
        return False
    return reduced(expr) == 0


def varies(expr, fixed=()) -> bool:
    """True when expr takes clearly different values at two random points that share the
    values of the symbols ``fixed`` (so it is no function of those alone: not a constant
    when they are its parameters); False when it cannot tell (then algebra must decide)."""
    expr = sp.sympify(expr)
    if not expr.free_symbols and not expr.atoms(sp.Derivative, AppliedUndef):
        return False
    first = _point(expr, _SEED)
    second = {**_point(expr, _SEED + 1), **{s: first[s] for s in fixed if s in first}}
    a, b = _value(expr, first), _value(expr, second)
    if a is None or b is None:
        return False
    return abs(a - b) > 1e-8 * max(1.0, abs(a), abs(b))


def _rational(expr) -> bool:
    """A quotient of polynomials in its symbols: no functions (nor Min or Max, which SymPy
    does not count as functions), no non-integer powers."""
    return (not expr.atoms(sp.Function) and not expr.has(sp.Min, sp.Max)
            and all(p.exp.is_Integer for p in expr.atoms(sp.Pow)))


def _point(expr, seed: int) -> dict:
    """A random point for expr: each symbol, function of time and derivative a number in
    [0.5, 2], negative where the symbol is declared negative."""
    rng = random.Random(seed)
    atoms = expr.atoms(sp.Derivative) | expr.atoms(AppliedUndef)
    point = {a: sp.Float(rng.uniform(0.5, 2.0)) for a in atoms}
    for s in sorted(expr.free_symbols, key=str):
        v = rng.uniform(0.5, 2.0)
        point.setdefault(s, sp.Float(-v if s.is_negative or s.is_nonpositive else v))
    return point


def _terms_at(expr, point: dict) -> list[complex] | None:
    """The values of expr's terms at a point, or None if one is not finite there."""
    try:
        values = [complex(sp.sympify(a).xreplace(point).evalf()) for a in sp.Add.make_args(expr)]
    except (TypeError, ValueError, ZeroDivisionError, OverflowError, AttributeError):
        return None
    if not all(math.isfinite(v.real) and math.isfinite(v.imag) for v in values):
        return None
    return values


def _value(expr, point: dict) -> complex | None:
    values = _terms_at(expr, point)
    return None if values is None else sum(values)


def _nonzero_somewhere(expr) -> bool:
    """True when expr is a finite number clearly away from 0 at a random point (beyond
    rounding relative to its terms); False when it vanishes there or cannot be evaluated."""
    values = _terms_at(expr, _point(expr, _SEED))
    if values is None:
        return False
    scale = max(1.0, *(abs(v) for v in values))
    return abs(sum(values)) > 1e-8 * scale
