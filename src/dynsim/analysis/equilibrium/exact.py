"""The exact solve of smooth equations: the exact paths first (one unknown, angles, rational
systems), SymPy's solve within the budget otherwise, and the evidence of completeness (real
roots counted by the discriminant, and complete counts at sampled parameter values)."""

from __future__ import annotations

import time

import numpy as np
import sympy as sp

from .angles import _has_trig_of, _solve_trig
from .budget import _limit, _remaining, _solve_with_budget, _Timeout
from .checks import _same_number, _verified
from .roots import _polynomial_real_solutions, _real_roots_1d, _substitute_linear
from .surfaces import _split_nodes


def _solve_exact(eqs, unknowns, deadline, notes=None) -> list[dict]:
    """Every solution of smooth equations, or NotImplementedError when SymPy cannot say.

    ``notes`` (a set) receives "trig-incomplete" when the equations hold trigonometric
    functions of an unknown and were not solved as a polynomial system in their sines and
    cosines (:func:`_solve_trig`): SymPy's own solve then may miss roots (it loses
    theta = pi of sin(theta) + sin(theta) cos(theta) = 0), so the list is not claimed
    complete.

    A system rational in the unknowns with rational coefficients and nothing else (numeric
    params=) is solved completely by :func:`_polynomial_real_solutions`; SymPy's solve of
    such a system can lose real roots (the transducer of seed 001 lost three of four once
    its current, which enters through 1/L(x), was a state). Every solution from any path
    is checked against the equations at the end (:func:`_verified`): one where a
    denominator vanishes (a pole of L(x)) or f is not zero is not an equilibrium.
    """
    # one rational equation in one unknown, and one angle, are solved exactly (real-root
    # isolation of the cancelled numerator, where the denominator is not zero): their
    # roots need no check
    sols = _real_roots_1d(eqs, unknowns)
    if sols is None:
        sols = _solve_trig(eqs, unknowns, deadline)
        if sols is not None:
            return sols
        if notes is not None and _has_trig_of(eqs, unknowns):
            notes.add("trig-incomplete")
        complete = _polynomial_real_solutions(eqs, unknowns)
        if complete is not None:
            if notes is not None and "floats" in notes:
                return complete  # given as floats, the answer is floats: no exact forms
            return _with_exact_forms(complete, eqs, unknowns, deadline)
        sols = _solve_with_budget(eqs, unknowns, _remaining(deadline))
        if not sols and not _proven_unsolvable(eqs, unknowns, _remaining(deadline)):
            # sympy.solve also answers [] when it cannot express the roots (a quintic
            # with symbolic coefficients): that is no proof that there are none
            raise NotImplementedError("SymPy's solve returned no solution, which does "
                                      "not prove that there is none")
        sols = _verified(sols, eqs, unknowns)
        if notes is not None and _missed_at_samples(eqs, unknowns, sols):
            notes.add("incomplete")
    return sols


def _missed_at_samples(eqs, unknowns, sols, tries: int = 3) -> bool:
    """Whether SymPy's solutions of a rational system in symbolic parameters miss real
    roots: at random rational values of the parameters (within their assumptions) the
    complete count (:func:`_polynomial_real_solutions`) exceeds the number of distinct real
    points the solutions give there. Evidence of a loss, which the caller reports; False
    when no sample can be judged."""
    syms = sorted(set().union(*(e.free_symbols for e in eqs)) - set(unknowns), key=str)
    if not syms or not all(e.is_rational_function(*unknowns) for e in eqs):
        return False
    rng = np.random.default_rng(11)
    for _ in range(tries):
        vals = {}
        for s_ in syms:
            mag = sp.Rational(int(rng.integers(1, 60)), int(rng.integers(1, 12)))
            vals[s_] = -mag if (s_.is_negative or s_.is_nonpositive) else (
                mag if (s_.is_positive or s_.is_nonnegative or rng.random() < 0.5) else -mag)
        ref = _polynomial_real_solutions([e.xreplace(vals) for e in eqs], unknowns)
        if ref is None:
            continue
        seen = []
        for sol in sols:
            if any(u not in sol for u in unknowns):
                return False  # a family: not comparable with points
            try:
                point = [complex(sp.N(sol[u].xreplace(vals), 30)) for u in unknowns]
            except (TypeError, ValueError, ZeroDivisionError):
                continue
            if not all(np.isfinite(z.real) and abs(z.imag) <= 1e-12 * max(1.0, abs(z.real))
                       for z in point):
                continue
            if not any(np.allclose([z.real for z in point], q, rtol=1e-9, atol=1e-12)
                       for q in seen):
                seen.append([z.real for z in point])
        return len(seen) < len(ref)
    return False
#: the exact (radical) forms of a polynomial system's roots are sought for this long
_EXACT_FORMS_BUDGET = 2.0


def _with_exact_forms(complete, eqs, unknowns, deadline) -> list[dict]:
    """The complete numeric solutions, each replaced by SymPy's exact form of the same
    point where its solve finds one within a short budget (it may find fewer points: the
    numeric ones are complete)."""
    try:
        with _limit(time.monotonic() + _EXACT_FORMS_BUDGET) as armed:
            if not armed:
                return complete  # no timer here (another thread): no unbounded solve
            exact = sp.solve(eqs, unknowns, dict=True)
    except _Timeout:
        _remaining(deadline)  # the whole budget, not only this one, ran out: stop
        return complete
    except (NotImplementedError, sp.PolynomialError, TypeError, ValueError):
        return complete
    exact = [e for e in _verified(exact, eqs, unknowns, strict=False)
             if all(u in e and not e[u].free_symbols for u in unknowns)]
    # a point takes the exact form that it alone matches and that matches it alone: two
    # roots that agree to 1e-20 (1 and 1 - 1e-400, with y = -1e-400 and 0) are not both
    # made the same exact point (and then listed once)
    matches = [[k for k, e in enumerate(exact)
                if all(_same_number(e[u], point[u]) for u in unknowns)]
               for point in complete]
    uses = [sum(k in m for m in matches) for k in range(len(exact))]
    return [exact[m[0]] if len(m) == 1 and uses[m[0]] == 1 else point
            for point, m in zip(complete, matches, strict=True)]


def _proven_unsolvable(eqs, unknowns, timeout) -> bool:
    """True when f = 0 provably has no real solution (an empty solve alone is no proof).

    Proofs: an equation that is a nonzero constant; a polynomial system whose Groebner
    basis is {1} (no complex solution); or a solve over the complex numbers whose every
    solution is provably not real.
    """
    if any(not (e.free_symbols & set(unknowns)) and e.is_zero is False for e in eqs):
        return True
    nums = [sp.numer(sp.together(e)) for e in eqs]
    if all(n.is_polynomial(*unknowns) for n in nums):
        try:
            if list(sp.groebner(nums, *unknowns)) == [1]:
                return True
        except (sp.PolynomialError, NotImplementedError):
            pass
    plain = {u: sp.Dummy(u.name) for u in unknowns}
    try:
        sols = _solve_with_budget([e.xreplace(plain) for e in eqs], list(plain.values()),
                                  timeout)
    except (NotImplementedError, TypeError, ValueError):  # e.g. x < 0 of a complex x
        return False
    return bool(sols) and all(any(v.is_real is False for v in sol.values()) for sol in sols)


def _counted_verdicts(eqs, unknowns, sols) -> list:
    """Realness proven by counting real roots, or None per solution where it cannot be.

    For a smooth system that reduces (by equations linear in one unknown with constant
    coefficients: v = 0) to one polynomial equation p(z) = 0 of degree 2 or 3 in one
    unknown with coefficients in the parameters, the sign of the discriminant D, when
    SymPy proves it under the parameters' assumptions, gives the number of real roots:
    degree 2: D > 0 two, D < 0 none; degree 3: D > 0 three, D < 0 one (and D != 0 means
    they are distinct). With k real roots among the degree-many distinct candidates,
    when exactly k candidates are proven real (is_real), the others are proven not real;
    k = 0 drops all, k = degree keeps all. (K x + a x^3 = c with K, a > 0 has
    D = -a (4 K^3 + 27 a c^2) < 0: one real root, not three.)
    """
    none = [None] * len(sols)
    if _split_nodes(eqs, unknowns):
        return none
    live, rest, _ = _substitute_linear(eqs, unknowns,
                                       lambda p: p.LC().is_number and p.LC() != 0)
    if len(rest) != 1 or len(live) != 1:
        return none
    z = rest[0]
    try:
        p = sp.Poly(sp.numer(sp.together(live[0])), z)
    except sp.PolynomialError:
        return none
    deg = p.degree()
    if deg not in (2, 3) or any(c.has(*unknowns) for c in p.all_coeffs()) \
            or p.LC().is_zero is not False:
        return none
    disc = sp.factor(sp.discriminant(p))
    if disc.is_positive:
        real = deg
    elif disc.is_negative:
        real = deg - 2
    else:
        return none
    if len(sols) != deg or any(z not in sol for sol in sols):
        return none
    values = [sol[z] for sol in sols]
    if real == 0:
        return [False] * deg
    if real == deg:
        return [True] * deg
    proven = [v.is_real is True for v in values]
    if sum(proven) != real:
        return none
    return [bool(k) for k in proven]
