"""The checks of a candidate equilibrium: f = 0 to 1e-20 of the size of its terms (exactly
where the terms are rational at the point, else each term at 50 digits in mpmath, never
through doubles), no pole, and realness (proven, to 50 digits, or sampled as evidence)."""

from __future__ import annotations

import numpy as np
import sympy as sp

from ...core.errors import EquilibriumError
from ...core.printing import text


def _verified(sols, eqs, unknowns, strict: bool = True) -> list[dict]:
    """The solutions at which every equation holds: f = 0 with every denominator nonzero.

    A solution that fixes every symbol is judged by :func:`_vanishes`: an equation whose
    value is not finite (a pole) or whose residual exceeds 1e-20 of the size of its terms
    there is no solution (a root of a numerator where the denominator vanishes as well, as
    clearing denominators makes). One with symbols left (parameters, a family) is dropped
    when a denominator vanishes identically there. A point at which an equation cannot be
    evaluated to a number is not dropped unseen: with ``strict`` it raises
    :class:`EquilibriumError`; without (a candidate that only offers an exact form of a
    point found otherwise) it is left out.
    """
    out = []
    parts = [sp.fraction(sp.together(e)) for e in eqs]
    for sol in sols:
        # each value once at 60 digits (sin(2 atan(radical)) evaluated per term is slow)
        at = {k: v if v.free_symbols or isinstance(v, sp.Set) else sp.N(v, 60)
              for k, v in sol.items()}
        ok = True
        for num, den in parts:
            n_at, d_at = num.xreplace(sol), den.xreplace(sol)
            if d_at.free_symbols:
                ok = sp.cancel(d_at) != 0
            else:
                zero = _vanishes(den, at)
                ok = None if zero is None else not zero
            if ok and n_at != 0 and not n_at.free_symbols:
                ok = _vanishes(num, at)
            if ok is None:
                if not strict:
                    break
                shown = ", ".join(f"{text(k)} = {text(v)}" for k, v in sol.items())
                raise EquilibriumError(
                    f"equilibria: whether {text(num)} = 0 (or its denominator {text(den)} "
                    f"is zero) at the candidate {shown} cannot be decided: it does not "
                    "evaluate to a number there. It is neither listed nor dropped unseen; "
                    "use .trim(guess=...) near it to check it numerically")
            if not ok:
                break
        if ok:
            out.append(sol)
    return out


#: significant digits of each term of an equation when its residual is judged numerically
#: (:func:`_vanishes`): the sum is then known to ~1e-49 of the size of the terms, far below
#: the 1e-20 it is judged against, whatever their magnitude (mpmath has no exponent range)
_CHECK_DIGITS = 50
_CHECK_ZERO = sp.Rational(1, 10**20)


def _vanishes(e, sol) -> bool | None:
    """Whether an expression is zero at a point, to 1e-20 of the size of its terms (the
    sum of their absolute values there); None when it cannot be evaluated to a number.

    Never through doubles, whose range ends at 1.8e308 (the transducer's root at
    x = -5.3e78, with k2 = 1e-76, has terms of 1e364 in its force row, whose 50-digit sum
    became inf as a complex, so a real root was judged a nonzero residual and dropped):
    when every term is a rational number at the point (a Float is an exact binary
    rational), the residual and the size are exact rationals and the comparison is exact;
    else each term is evaluated to 50 significant digits and they are summed in mpmath
    (no exponent limit), which gives the residual to ~1e-49 of the size of the terms,
    whatever their magnitude. A term that is not finite (a pole) is no zero.
    """
    at = e.xreplace(sol)
    if at == 0:
        return True  # exactly (K - a y^2 at y = sqrt(K/a))
    terms = sp.Add.make_args(sp.expand(e))
    exact = {k: v.xreplace({f: sp.Rational(f) for f in v.atoms(sp.Float)})
             if isinstance(v, sp.Expr) else v for k, v in sol.items()}
    rational = [q.xreplace(exact) for q in terms]
    if all(q.is_Rational for q in rational):
        value = sp.Add(*rational)
        size = sp.Add(*(abs(q) for q in rational))
        return bool(abs(value) <= _CHECK_ZERO * size) if size else True
    at_terms = [q.xreplace(sol) for q in terms]
    if any(q.free_symbols for q in at_terms):
        at_terms = [at]  # terms in symbols that cancel in the whole: judged against 1
        unit = True
    else:
        unit = False
    import mpmath

    with mpmath.workdps(_CHECK_DIGITS + 10):
        vals = []
        for q in at_terms:
            w = _mp_number(q, mpmath)
            if w is None:
                return None
            if not mpmath.isfinite(w):
                return False  # a pole
            vals.append(w)
        value = mpmath.fsum(vals)
        size = mpmath.mpf(1) if unit else mpmath.fsum(abs(w) for w in vals)
        return bool(abs(value) <= mpmath.mpf(10) ** -20 * size) if size else True


def _same_number(a, b, floor: int = 1) -> bool:
    """Whether two numbers agree to 1e-20 of max(floor, |b|), in mpmath (no double: a root
    beyond 1.8e308 is compared too); False when one does not evaluate."""
    import mpmath

    with mpmath.workdps(_CHECK_DIGITS + 10):
        x, y = _mp_number(a, mpmath), _mp_number(b, mpmath)
        if x is None or y is None or not (mpmath.isfinite(x) and mpmath.isfinite(y)):
            return False
        return bool(abs(x - y) <= mpmath.mpf(10) ** -20 * max(floor, abs(y)))


def _mp_number(q, mpmath):
    """A number (without free symbols) to _CHECK_DIGITS significant digits as an mpmath
    mpc (inf or nan where it is not finite), or None when it does not evaluate to one."""
    try:
        w = sp.N(q, _CHECK_DIGITS)
    except (TypeError, ValueError, ZeroDivisionError, ArithmeticError):
        return None
    if w.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
        return mpmath.mpc(mpmath.inf, 0)
    try:
        re_, im_ = w.as_real_imag()
        return mpmath.mpc(mpmath.mpmathify(sp.Float(re_, _CHECK_DIGITS)),
                          mpmath.mpmathify(sp.Float(im_, _CHECK_DIGITS)))
    except (TypeError, ValueError, AttributeError):
        return None


_SAMPLES = 8


def sampled_never_real(v, n: int = _SAMPLES) -> tuple[bool, int]:
    """(complex at every sample, samples evaluated) for an expression in symbols.

    Each symbol is drawn within its assumptions (positive: 10**U(-1, 1); negative: minus
    that; otherwise real in (-10, 10)); a sample that does not evaluate is skipped. This is
    evidence, not proof (a root may be real on a set the samples miss): it only flags.
    """
    rng = np.random.default_rng(7)
    syms = sorted(v.free_symbols, key=str)
    bad = seen = 0
    for _ in range(n):
        vals = {}
        for s_ in syms:
            mag = 10 ** rng.uniform(-1, 1)
            if s_.is_positive or s_.is_nonnegative:
                vals[s_] = sp.Float(mag)
            elif s_.is_negative or s_.is_nonpositive:
                vals[s_] = sp.Float(-mag)
            else:
                vals[s_] = sp.Float(rng.uniform(-10, 10))
        try:
            w = complex(sp.N(v.xreplace(vals), 30))
        except (TypeError, ValueError, ZeroDivisionError):
            continue
        if not np.isfinite(w.real) or not np.isfinite(w.imag):
            continue
        seen += 1
        bad += abs(w.imag) > 1e-12 * max(1.0, abs(w.real))
    return (seen >= n // 2 and bad == seen), seen


def _is_real_solution(sol: dict, unknowns) -> bool | None:
    """True/False when every/some value is (not) real; None when it depends on symbols."""
    verdict = True
    for sym, v in sol.items():
        if sym not in unknowns:
            continue
        if v.is_real:
            continue
        if v.is_real is False:
            return False
        if v.free_symbols:
            verdict = None  # real for some values of the parameters, inputs or unknowns
            continue
        if not real_to_50_digits(v):
            return False
    return verdict


def real_to_50_digits(v) -> bool:
    """A number SymPy cannot classify (a root written with I) is real when its imaginary
    part vanishes to 50 digits, relative to max(1, |real part|)."""
    w = sp.N(v, 50)
    return bool(abs(sp.im(w)) <= sp.Float("1e-40", 50) * max(1, abs(sp.re(w))))


def _as_float(v):
    """A real solution found from rationals, back in floats (imaginary rounding dropped)."""
    if v.free_symbols:
        return v.evalf()
    w = sp.N(v, 30)
    return sp.Float(sp.re(w), 15)
