"""Equations in angles: sin and cos of integer multiples of the states as a polynomial system
in s_q = sin q, c_q = cos q with s_q^2 + c_q^2 = 1; one angle exactly in tau = tan(q/2), with
q = pi tested on its own, several by a Groebner-basis solve. Each angle is listed once, as
q = atan2(s_q, c_q) in (-pi, pi]. (SymPy's solve in q itself loses q = pi:
sin(q) (1 + cos(q)) = 0 would give q = 0 only.)"""

from __future__ import annotations

import sympy as sp

from .budget import _remaining, _solve_with_budget
from .checks import _is_real_solution, _verified
from .roots import _real_roots_1d

_TRIG = (sp.sin, sp.cos, sp.tan, sp.cot, sp.sec, sp.csc)


def _has_trig_of(eqs, unknowns) -> bool:
    """Whether a trigonometric function of an unknown occurs in the equations."""
    us = set(unknowns)
    return any(node.args[0].free_symbols & us for e in eqs for node in sp.preorder_traversal(e)
               if isinstance(node, _TRIG))


def _trig_polynomial_form(eqs, unknowns):
    """The equations as a polynomial system in s_q = sin q, c_q = cos q, or None.

    An unknown q qualifies when it occurs only inside sin, cos, tan, cot, sec, csc of sums of
    integer multiples of the unknowns plus terms free of them (sin(2 q), cos(q - r + a)):
    tan = sin/cos and the like are rewritten, expand_trig turns multiple angles into
    polynomials in sin q and cos q, and these become new unknowns s_q, c_q with
    s_q^2 + c_q^2 = 1. Returns (numerators, denominators, new unknowns, {q: (s_q, c_q)}),
    or None when some q also occurs outside such functions (q sin q, sin(q^2), sin(q/2))
    or the result is not rational in the new unknowns.
    """
    us = set(unknowns)
    angles = {u for e in eqs for node in sp.preorder_traversal(e) if isinstance(node, _TRIG)
              for u in node.args[0].free_symbols & us}
    if not angles:
        return None
    recip = {sp.tan: lambda a: sp.sin(a) / sp.cos(a), sp.cot: lambda a: sp.cos(a) / sp.sin(a),
             sp.sec: lambda a: 1 / sp.cos(a), sp.csc: lambda a: 1 / sp.sin(a)}
    pairs = {q: (sp.Dummy(f"s_{q.name}", real=True), sp.Dummy(f"c_{q.name}", real=True))
             for q in sorted(angles, key=str)}
    new_unknowns = [u for u in unknowns if u not in angles]
    for sq, cq in pairs.values():
        new_unknowns += [sq, cq]
    nums, dens = [], []
    for e in eqs:
        for f, r in recip.items():
            e = e.replace(lambda n, f=f: isinstance(n, f) and bool(n.args[0].free_symbols & us),
                          lambda n, r=r: r(n.args[0]))
        for node in sp.preorder_traversal(e):
            if isinstance(node, sp.sin | sp.cos) and node.args[0].free_symbols & us:
                arg = sp.expand(node.args[0])
                coeffs = [arg.coeff(q) for q in angles]
                if any(not c.is_integer for c in coeffs) or \
                        (arg - sum(c * q for c, q in zip(coeffs, angles, strict=True))
                         ).free_symbols & us:
                    return None  # sin(q/2), sin(q^2), sin(q*r): not a multiple angle
        e = sp.expand_trig(e)
        e = e.xreplace({sp.sin(q): sq for q, (sq, _) in pairs.items()})
        e = e.xreplace({sp.cos(q): cq for q, (_, cq) in pairs.items()})
        if e.free_symbols & angles:
            return None  # q also outside sin and cos (q sin q): no polynomial system
        num, den = sp.fraction(sp.together(e))
        if not (num.is_polynomial(*new_unknowns) and den.is_polynomial(*new_unknowns)):
            return None
        nums.append(sp.expand(num))
        dens.append(den)
    nums += [sq**2 + cq**2 - 1 for sq, cq in pairs.values()]
    return nums, dens, new_unknowns, pairs


def _angle(sv, cv):
    """The angle q in (-pi, pi] with sin q = sv, cos q = cv (sv^2 + cv^2 = 1), in its
    simplest exact form: atan2 where it evaluates (atan2(0, -1) = pi), else +-acos(cv)
    when sv is +-sqrt(1 - cv^2), asin(sv) when cv is +sqrt(1 - sv^2) (cos q >= 0), else
    atan2(sv, cv)."""
    a = sp.atan2(sv, cv)
    if not a.has(sp.atan2):
        return a
    root = sp.sqrt(1 - cv**2)
    for sign in (1, -1):
        if sp.simplify(sv - sign * root) == 0:
            return sign * sp.acos(cv)
    if sp.simplify(cv - sp.sqrt(1 - sv**2)) == 0:
        return sp.asin(sv)
    return a


def _solve_one_angle(form, unknowns):
    """Every solution, exactly, of a system in one angle q with rational coefficients, or None.

    With tau = tan(q/2) (sin q = 2 tau / (1 + tau^2), cos q = (1 - tau^2) / (1 + tau^2)),
    f = 0 becomes rational in tau, and its real roots are isolated exactly
    (:func:`_real_roots_1d`); each gives q = 2 atan(tau) in (-pi, pi). The one angle the
    substitution cannot reach, q = pi (tau infinite), is tested on its own with
    sin q = 0, cos q = -1. None when the system is not of that kind (symbols other than
    the unknowns, another angle): the Groebner path of :func:`_solve_trig` solves it.
    """
    nums, dens, _, pairs = form
    if len(pairs) != 1:
        return None
    ((q, (sq, cq)),) = pairs.items()
    rows = [n / d for n, d in zip(nums, dens, strict=False)]  # the last num is s^2 + c^2 - 1
    tau = sp.Dummy("tau", real=True)
    half = {sq: 2 * tau / (1 + tau**2), cq: (1 - tau**2) / (1 + tau**2)}
    others = [u for u in unknowns if u != q]
    inner = _real_roots_1d([sp.cancel(r.xreplace(half)) for r in rows], [*others, tau])
    if inner is None or any(tau not in sol for sol in inner):
        return None
    out = [{**{u: sol[u] for u in others if u in sol}, q: 2 * sp.atan(sol[tau])}
           for sol in inner]
    if any(d.xreplace({sq: 0, cq: -1}) == 0 for d in dens):
        return out  # an equation has no value at q = pi (tan q has; 1/sin q has not)
    at_pi = [sp.cancel(r.xreplace({sq: 0, cq: -1})) for r in rows]
    at_pi = [r for r in at_pi if r != 0]
    if not at_pi:
        found = [{}] if not others else None  # the other unknowns left free: a family
    else:
        found = _real_roots_1d(at_pi, others) if others else (
            [] if all(r.is_zero is False for r in at_pi) else None)
    if found is None:
        return None
    return out + [{**sol, q: sp.pi} for sol in found]


def _solve_trig(eqs, unknowns, deadline):
    """Every solution of a system polynomial in the sines and cosines of its angles, or None.

    With s_q = sin q, c_q = cos q (:func:`_trig_polynomial_form`), f = 0 becomes a
    polynomial system with s_q^2 + c_q^2 = 1, whose solutions SymPy's solve finds by
    Groebner bases: all of them, where each angle is then the one q = atan2(s_q, c_q) in
    (-pi, pi]. (Solving in q directly, SymPy substitutes tan(q/2) and loses q = pi, where
    it is infinite.) Solutions with s_q or c_q provably not real, or with a denominator of
    the equations that vanishes, are dropped. None when the system is not of that form or
    the solve leaves a family in s_q, c_q (the general path handles those).
    """
    form = _trig_polynomial_form(eqs, unknowns)
    if form is None:
        return None
    exact = _solve_one_angle(form, unknowns)
    if exact is not None:
        return exact  # exact: no check needed (see _solve_exact)
    nums, dens, new_unknowns, pairs = form
    if any(n == 0 for n in nums):
        nums = [n for n in nums if n != 0]
    try:
        sols = _solve_with_budget(nums, new_unknowns, _remaining(deadline))
    except (NotImplementedError, sp.PolynomialError):
        return None
    if not sols:
        # an empty answer is a proof only as a Groebner basis {1}: no complex solution
        try:
            if list(sp.groebner(nums, *new_unknowns)) == [1]:
                return []
        except (sp.PolynomialError, NotImplementedError):
            pass
        return None
    trig_syms = {x for pair in pairs.values() for x in pair}
    out = []
    for sol in sols:
        if any(x not in sol for x in new_unknowns) or any(
                v.free_symbols & set(new_unknowns) for v in sol.values()):
            return None  # a family: the general path names it
        if _is_real_solution({x: sol[x] for x in trig_syms}, list(trig_syms)) is False:
            continue
        if any(sp.simplify(d.xreplace(sol)) == 0 for d in dens):
            continue  # a root of a numerator where the equation is not defined
        mapped = {u: sol[u] for u in unknowns if u in sol}
        for q, (sq, cq) in pairs.items():
            mapped[q] = _angle(sol[sq], sol[cq])
        if mapped not in out:
            out.append(mapped)
    return _verified(out, eqs, unknowns)
