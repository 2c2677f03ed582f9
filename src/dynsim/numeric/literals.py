"""Numbers and functions in the form C evaluates exactly as SymPy means them.

A number C would misread (an integer beyond 2**31, a rational of 16 digits or more, any
float, pi and the other named constants) becomes a symbol named by its correctly rounded
double literal; a function reaches the C printer only if its class is one of C99's maths
library, with the same mathematical definition.
"""

from __future__ import annotations

import math
import re
from fractions import Fraction

import symengine as se
import sympy as sp

from ..core.errors import ModelError

# The functions that reach the C printer, by SymEngine class: each prints as the C99/libm
# function with the same mathematical definition (sec -> 1/cos, gamma -> tgamma, ceiling ->
# ceil, Abs -> fabs, Max -> fmax, ...). Matching is by class, never by name, so an undefined
# sympy.Function('erf') or SymPy's spherical Bessel jn is never bound to a C function that
# only shares its name. Everything else is refused before any C is written.
_C_FUNCTIONS = frozenset({
    "sin", "cos", "tan", "sec", "csc", "cot", "asin", "acos", "atan", "asec", "acsc", "acot",
    "atan2", "sinh", "cosh", "tanh", "csch", "sech", "coth", "asinh", "acosh", "atanh",
    "acsch", "asech", "acoth", "log", "gamma", "erf", "erfc", "floor", "ceiling", "Abs",
    "sign", "Max", "Min", "Piecewise",
})
_PRINTED_EXACTLY = 10**15  # SymEngine's C printer writes 15 significant digits
_C_INT = 2**31          # integer literals up to this are int in C on every platform
_LITERAL = re.compile(r"^-?[0-9]")  # names of the literal symbols below (no C name starts so)


def _is_heaviside(f) -> bool:
    """SymPy's Heaviside(z, h) with a number h: the prelude defines it in C (outputs and
    events keep it; in the dynamics it has become a mode already)."""
    if type(f).__name__ != "PyFunction" or f.get_name() != "Heaviside":
        return False
    s = sp.sympify(f)
    return isinstance(s, sp.Heaviside) and len(s.args) == 2 and s.args[1].is_Number


def _constant_value(f) -> float | None:
    """The value of a function of numbers alone (jn(0, 2)), or None if it is not real."""
    try:
        value = sp.sympify(f).evalf(30)
    except Exception:  # SymPy cannot evaluate it: the caller refuses the function
        return None
    if not (value.is_Number and value.is_real and value.is_finite):
        return None
    return float(value)


def _to_float(exact, n, what) -> float:
    """The correctly rounded double of an exact int or Fraction; beyond double range raises."""
    try:
        v = float(exact)
    except OverflowError:
        v = math.inf
    if math.isinf(v) or (v == 0.0 and exact != 0):
        raise ModelError(
            f"{what} contains the exact number {_short(exact)}, which is beyond the range "
            "of double precision (about 1e-308 to 1e308): rescale the model (choose other "
            "units) or make it a parameter"
        )
    return v


def _short(exact) -> str:
    """An exact number as written, or its order of magnitude when that is very long."""
    text = str(exact)
    if len(text) <= 60:
        return text
    q = Fraction(exact)
    mag = math.log10(abs(q.numerator)) - math.log10(q.denominator)
    sign = "-" if q < 0 else ""
    return f"of about {sign}1e{math.floor(mag)} (written with {len(text)} digits)"


_THIRD = se.Symbol(repr(1.0 / 3.0))  # a literal: pow(z, 0.3333333333333333), not cbrt(z)

#: C's NAN (math.h): the value of a law where a model deliberately has none
_NO_LAW = se.Symbol("NAN")


def _literal(value: float, shown: str, what: str):
    """A symbol printed as the C double literal of ``value`` (repr: round-trips exactly)."""
    if not math.isfinite(value):
        raise ModelError(
            f"{what} contains the number {shown}, which is not a finite double: rescale the "
            "model or make it a parameter"
        )
    if value < 0:
        return -se.Symbol(repr(-value))
    return se.Symbol(repr(value))
