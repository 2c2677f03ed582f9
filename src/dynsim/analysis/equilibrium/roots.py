"""Exact real roots: one rational equation in one unknown by real-root isolation, and a
rational system with rational coefficients completely, by saturation of its poles, a lex
Groebner basis and back-substitution at 80 digits (exact where the roots are)."""

from __future__ import annotations

import sympy as sp

from ...core.errors import EquilibriumError
from ...core.printing import text
from .checks import _same_number, _verified

#: working precision (decimal digits) of the numeric back-substitution, and the relative
#: size below which a residual, an imaginary part or a root's distance counts as zero
_DIGITS = 80
_ZERO = sp.Float("1e-30", _DIGITS)
#: the rounding of a coefficient evaluated at a partial solution's Floats, in digits
#: relative to the size of its terms: 20 digits below the working precision
_ROUNDING_DIGITS = _DIGITS - 20


def _rational_parts(eqs, unknowns):
    """(numerators, denominators) as polynomials in the unknowns with rational
    coefficients, or None when an equation is not of that kind (a symbol, a function)."""
    us = set(unknowns)
    nums, dens = [], []
    for e in eqs:
        if e.free_symbols - us or not e.is_rational_function(*unknowns):
            return None
        n, d = sp.fraction(sp.cancel(sp.together(e)))
        try:
            pn, pd = sp.Poly(n, *unknowns), sp.Poly(d, *unknowns)
        except sp.PolynomialError:
            return None
        if not all(q.domain.is_QQ or q.domain.is_ZZ for q in (pn, pd)):
            return None
        nums.append(pn)
        dens.append(pd)
    return nums, dens


def _polynomial_real_solutions(eqs, unknowns):
    """Every real solution of a rational system with rational coefficients, or None.

    Denominators cleared, f = 0 is n_k(x) = 0 for all k with d(x) = prod d_k(x) != 0. The
    points with d = 0 are removed exactly by saturation (Rabinowitsch: w d(x) - 1 = 0 with
    a new unknown w), so a root of a numerator on a pole (1/L(x) = 0 where L has one) is
    never a candidate. A Groebner basis of that ideal decides: {1}, no solution; not
    zero-dimensional, a family (None: the general path names it); else, in lex order
    (fglm), a triangular basis whose last polynomial is univariate. Its real roots are
    isolated exactly (sympy.real_roots: all of them), and each is extended variable by
    variable: every partial solution of a zero-dimensional lex basis extends over C (the
    basis holds, for each variable, a polynomial whose leading coefficient in it is a
    constant), so the roots of one polynomial of the next level, at 80 digits, hold every
    extension, and each is kept when it is real (imaginary part below 1e-30 relative; a
    real solution of a real system has a real partial solution, so none is lost) and the
    other polynomials of its level vanish there. Values are 30-digit Floats.
    """
    parts = _rational_parts(eqs, unknowns)
    if parts is None or not unknowns:
        return None
    nums, dens = parts
    gens = list(unknowns)
    polys = [n.as_expr() for n in nums if not n.is_zero]
    if not polys:
        return None
    poles = [d.as_expr() for d in dens if d.total_degree() > 0]
    w = sp.Dummy("w")
    if poles:
        polys.append(sp.expand(w * sp.Mul(*poles)) - 1)
        gens = [w, *gens]
    try:
        basis = sp.groebner(polys, *gens, order="grevlex")
        if list(basis.exprs) == [1]:
            return []
        if not basis.is_zero_dimensional:
            return None
        lex = [g for g in basis.fglm("lex").exprs if not g.has(w)]
    except (sp.PolynomialError, NotImplementedError, sp.polys.polyerrors.CoercionFailed):
        return None
    import mpmath

    with mpmath.workdps(_DIGITS):
        found = _back_substitute(lex, list(unknowns), mpmath)
    out = []
    for sol in found:
        point = {u: sp.Float(sp.re(v), 30) if not v.is_Integer else v for u, v in sol.items()}
        if point not in out:
            out.append(point)
    return _verified(out, eqs, unknowns)


def _back_substitute(lex, gens, mpmath) -> list[dict]:
    """The real points of a zero-dimensional lex Groebner basis (see
    :func:`_polynomial_real_solutions`), last variable first, as sympy Floats.

    Each partial solution keeps, beside its Floats, the exact roots (CRootOf, rational) of
    the variables isolated exactly: a coefficient in those alone is evaluated against them
    to the digits its cancellation needs (:func:`_at_exact`), not from 80-digit Floats."""
    n = len(gens)
    last = gens[-1]
    uni = [sp.Poly(g, last) for g in lex if g.free_symbols <= {last} and g.has(last)]
    if not uni:
        return []
    g0 = min(uni, key=lambda q: q.degree())
    partial = [({last: sp.Float(sp.N(r, _DIGITS), _DIGITS)}, {last: r})
               for r in sp.real_roots(sp.Poly(sp.sqf_part(g0.as_expr()), last))]
    for k in range(n - 2, -1, -1):
        var, later = gens[k], set(gens[k + 1:])
        level = [sp.Poly(g, var) for g in lex
                 if g.has(var) and g.free_symbols <= later | {var}]
        grown = []
        for part, exact in partial:
            for r, r_exact in _level_roots(level, part, mpmath, exact):
                grown.append(({**part, var: r},
                              exact if r_exact is None else {**exact, var: r_exact}))
        partial = grown
    return [part for part, _ in partial]


#: the most digits a coefficient is evaluated to at exact roots (:func:`_at_exact`)
_MAX_DIGITS = 3000


def _at_exact(c, exact, mpmath):
    """A polynomial c with rational coefficients at exact real values (CRootOf, radical,
    rational) of its variables, to _DIGITS significant digits of its value, or None when c
    is not of that kind. At x = -8.5e144 the terms of 1.6e-139 x^4 + 1.4e6 x^3 + ... cancel
    from 1e440 to -0.04, far below 80 digits of the terms: the digits grow until the value
    is resolved. Whether c is zero there is decided exactly first (:func:`_zero_at_exact`),
    so a nonzero value is never given as 0 however far its terms cancel: when it is still
    not resolved at _MAX_DIGITS, or the exact test cannot decide (several variables) and
    the terms cancel to that many digits, the solve stops with an
    :class:`EquilibriumError` rather than drop a coefficient."""
    zs = sorted(c.free_symbols, key=str)
    if not zs or any(z not in exact for z in zs):
        return None
    try:
        pc = sp.Poly(c, *zs)
    except sp.PolynomialError:
        return None
    if not (pc.domain.is_QQ or pc.domain.is_ZZ):
        return None
    zero = _zero_at_exact(pc, zs, exact)
    if zero:
        return mpmath.mpf(0)
    terms_of = [(sp.Rational(q), m) for m, q in pc.terms()]
    digits = _DIGITS + 10
    while True:
        with mpmath.workdps(digits):
            xs = [_exact_mp(exact[z], digits, mpmath) for z in zs]
            terms = []
            for q, m in terms_of:
                t = mpmath.mpf(q.p) / q.q
                for xv, e in zip(xs, m, strict=True):
                    t *= xv ** e
                terms.append(t)
            value = mpmath.fsum(terms)
            size = mpmath.fsum(abs(t) for t in terms)
        if size == 0 or abs(value) > size * mpmath.mpf(10) ** (_DIGITS + 5 - digits):
            return value
        if digits >= _MAX_DIGITS:
            shown = ", ".join(f"{z} = {exact[z]}" for z in zs)
            raise EquilibriumError(
                f"equilibria: whether the coefficient {text(c)} of the lex Groebner basis is "
                f"zero at {shown} cannot be decided: its terms cancel to beyond "
                f"{_MAX_DIGITS} digits{'' if zero is None else ' (it is not zero)'}. The "
                "real roots of the next variable depend on it, so none is listed; use "
                ".trim(guess=...) to find the equilibria numerically")
        lost = int(mpmath.log10(size / abs(value))) if value else digits
        digits = min(_MAX_DIGITS, max(digits + 20, lost + _DIGITS + 20))


def _exact_mp(r, digits, mpmath):
    """An exact real value (rational, CRootOf, radical) as an mpmath number to ``digits``
    digits. A CRootOf beyond the working precision by Newton's method on its polynomial,
    from SymPy's value at _DIGITS + 10 digits, taken only when it converges inside SymPy's
    isolating interval of the root (which holds no other root): SymPy's own refinement to
    the thousand digits a root near -1e326 needs (k2 = 5e-324) took minutes."""
    if r.is_Rational:
        return mpmath.mpf(r.p) / r.q
    if isinstance(r, sp.CRootOf) and digits > _DIGITS + 10:
        start = sp.N(r, _DIGITS + 10)  # (refines SymPy's isolating interval as well)
        iv = r._get_interval()
        cs = [sp.Rational(c) for c in r.poly.all_coeffs()]
        with mpmath.workdps(digits + 20):
            p = [mpmath.mpf(c.p) / c.q for c in cs]
            dp = [c * (len(p) - 1 - k) for k, c in enumerate(p[:-1])]
            x = mpmath.mpmathify(start)
            for _ in range(60):
                slope = mpmath.polyval(dp, x)
                if slope == 0:
                    break
                step = mpmath.polyval(p, x) / slope
                x -= step
                if abs(step) <= mpmath.mpf(10) ** -(digits + 10) * abs(x):
                    lo, hi = (mpmath.mpf(int(e.numerator)) / int(e.denominator)
                              for e in (iv.a, iv.b))
                    if lo <= x <= hi:
                        return x
                    break
    return mpmath.mpmathify(sp.N(r, digits))


def _zero_at_exact(pc, zs, exact) -> bool | None:
    """Whether the polynomial pc (rational coefficients) is zero at the exact real values
    of its variables zs: exactly, by division by each value's minimal polynomial (the
    irreducible poly of a CRootOf, z - q of a rational q, SymPy's minimal_polynomial of a
    radical). With one variable that decides (True/False); with several, a remainder of
    zero proves it zero, and any other is None (undecided: the remainder may still
    vanish at that combination of conjugates)."""
    try:
        q = pc
        for z in zs:
            r = exact[z]
            if r.is_Rational:
                m = sp.Poly(z - r, z)
            elif isinstance(r, sp.CRootOf):
                m = sp.Poly(r.poly.as_expr(r.poly.gen).xreplace({r.poly.gen: z}), z)
            else:
                m = sp.Poly(sp.minimal_polynomial(r, z), z)
            q = sp.Poly(sp.rem(q.as_expr(), m.as_expr(), z), *zs)
    except (sp.PolynomialError, NotImplementedError, ValueError, TypeError):
        return None
    if q.is_zero:
        return True
    return False if len(zs) == 1 else None


def _level_roots(level, part, mpmath, exact=None) -> list:
    """The real roots in one variable common to the polynomials ``level`` (in that variable,
    with coefficients in the variables ``part`` fixes), as (Float at the working precision,
    exact root or None). ``exact``: exact values of some of those variables; a coefficient
    in them alone is evaluated to the digits it needs (:func:`_at_exact`)."""
    numeric, rational = _level_coefficients(level, part, mpmath, exact or {})
    if not numeric:
        return []
    pick = min(numeric, key=len)
    if len(pick) < 2:
        return []  # a nonzero constant: this partial solution does not extend
    rational = [q for q in rational
                if q.degree() >= 1 and (q.domain.is_QQ or q.domain.is_ZZ)]
    if rational:
        return _isolated_level_roots(rational, numeric, mpmath)
    return _real_clustered_roots(_numeric_roots(pick, level, part, mpmath), numeric, mpmath)


def _coefficient_at(c, part, exact, mpmath):
    """(value, rounding) of a coefficient c at the partial solution ``part``: rounding 0
    when c is exact or was evaluated at exact roots; else c is evaluated at the partial
    solution's Floats, and its rounding is 1e-60 of the size of its terms there (20 digits
    below the working precision)."""
    if not (c.free_symbols & set(part)):
        return mpmath.mpmathify(sp.N(c, _DIGITS)), 0
    value = _at_exact(c, exact, mpmath)
    if value is not None:
        return value, 0
    size = sum(abs(mpmath.mpmathify(sp.N(t.xreplace(part), _DIGITS)))
               for t in sp.Add.make_args(sp.expand(c)))
    rounding = mpmath.mpf(10) ** -_ROUNDING_DIGITS * size
    return mpmath.mpmathify(sp.N(c.xreplace(part), _DIGITS)), rounding


def _level_coefficients(level, part, mpmath, exact):
    """(the coefficient lists of the level's polynomials at the partial solution, leading
    zeros dropped, and those of them whose coefficients are rational, as polynomials)."""
    fixed = set(part)
    numeric, rational = [], []
    for q in level:
        coeffs = q.all_coeffs()
        vals = [_coefficient_at(c, part, exact, mpmath) for c in coeffs]
        cs = [v for v, _ in vals]
        # a leading coefficient is dropped only when it is zero: exactly, or to the
        # precision it was evaluated with (below its rounding), however small it is
        # against the others (monic x^5 + 8.5e144 x^4 + ... of the transducer with
        # k2 = 1e-143 has its root at -8.5e144; a threshold relative to the other
        # coefficients dropped such a leading coefficient, and the root with it)
        while cs and (cs[0] == 0 or abs(cs[0]) <= vals[0][1]):
            cs, coeffs, vals = cs[1:], coeffs[1:], vals[1:]
        if not cs:
            continue  # vanishes identically at this partial solution
        numeric.append(cs)
        if coeffs and not any(c.free_symbols & fixed for c in coeffs):
            rational.append(sp.Poly(coeffs, q.gen))
    return numeric, rational


def _isolated_level_roots(rational, numeric, mpmath) -> list:
    """The common real roots where a polynomial of the level has rational coefficients:
    every real root of the simplest by exact isolation (the numeric roots of a polynomial
    whose coefficients span 1e144 are not reliable), kept where all of them vanish."""
    q = min(rational, key=lambda p: p.degree())
    isolated = sp.real_roots(sp.Poly(sp.sqf_part(q.as_expr()), q.gen))
    out = []
    for r in isolated:
        x = mpmath.mpmathify(sp.N(r, _DIGITS))
        if _common_root(numeric, x, mpmath):
            out.append((sp.Float(x, _DIGITS), r))
    return out


def _numeric_roots(pick, level, part, mpmath) -> list:
    """Every complex root of the coefficient list ``pick``, or EquilibriumError when they do
    not converge.

    The working precision of the root finder grows with the span of the coefficients
    (roots at 1 and -1e400 of 1e-400 x^2 + x - 1 need 1330 bits more than 80 digits to
    converge), and doubles twice more when they still do not."""
    sizes = [abs(c) for c in pick if c != 0]
    extra = 4 * _DIGITS + 2 * int(mpmath.log(max(sizes) / min(sizes), 2))
    for _ in range(3):
        try:
            roots = mpmath.polyroots(pick, maxsteps=400, extraprec=extra)
            break
        except mpmath.libmp.NoConvergence:
            extra *= 2
    else:
        raise EquilibriumError(
            f"equilibria: the roots of a polynomial of degree {len(pick) - 1} in "
            f"{level[0].gen} (a level of the lex Groebner basis, at the partial solution "
            f"{', '.join(f'{k} = {sp.N(v, 15)}' for k, v in part.items())}) did not "
            f"converge at {extra // 2} bits beyond {_DIGITS} digits, so its real roots "
            "cannot all be listed; use .trim(guess=...) to find the equilibria "
            "numerically")
    return list(roots) if isinstance(roots, list | tuple) else [roots]


def _real_clustered_roots(roots, numeric, mpmath) -> list:
    """The real roots among numeric ones, copies of a multiple root merged, kept where every
    polynomial of the level vanishes."""
    clusters: list[list] = []
    for r in roots:
        for cl in clusters:
            if abs(r - cl[0]) <= mpmath.mpf(10) ** -12 * max(1, abs(r)):
                cl.append(r)
                break
        else:
            clusters.append([r])
    out = []
    for cl in clusters:
        r = sum(cl) / len(cl)  # a multiple root: the mean of its copies is the accurate one
        if abs(r.imag) > _ZERO * max(1, abs(r)):
            continue
        x = r.real
        if _common_root(numeric, x, mpmath):
            out.append((sp.Float(x, _DIGITS), None))
    return out


def _common_root(numeric, x, mpmath) -> bool:
    """Whether every polynomial (coefficient lists) vanishes at x, to 1e-20 of its terms."""
    for cs in numeric:
        value = mpmath.polyval(cs, x)
        size = sum(abs(c) * max(1, abs(x)) ** j for j, c in enumerate(reversed(cs)))
        if abs(value) > mpmath.mpf(10) ** -20 * size:
            return False
    return True


def _substitute_linear(eqs, unknowns, accept, only_unknowns=False, tidy=lambda q: q):
    """Solve and substitute, one at a time, the equations linear in a single unknown whose
    polynomial in it ``accept`` takes (v = 0, r i - u = 0). Returns (the nonzero equations
    left, the unknowns left, the values found), or None when ``only_unknowns`` and an
    equation holds a symbol that is not an unknown. ``tidy`` simplifies each substituted
    equation."""
    live = [e for e in eqs if e != 0]
    rest, fixed = list(unknowns), {}
    changed = True
    while changed:
        changed = False
        for e in live:
            mine = e.free_symbols & set(rest)
            if only_unknowns and e.free_symbols - mine:
                return None
            if len(mine) != 1:
                continue
            (u,) = mine
            try:
                p = sp.Poly(e, u)
            except sp.PolynomialError:
                continue
            if p.degree() != 1 or not accept(p):
                continue
            a, b = p.all_coeffs()
            fixed[u] = -b / a
            live = [tidy(q.xreplace({u: fixed[u]})) for q in live if q is not e]
            live = [q for q in live if q != 0]
            rest.remove(u)
            changed = True
            break
    return live, rest, fixed


def _real_roots_1d(eqs, unknowns):
    """The real solutions, by exact isolation, of a system that reduces to one rational
    equation in one unknown, with rational coefficients.

    Equations linear in a single unknown (v = 0, r i - u = 0) are solved and substituted
    first, so a mechanical model with one coordinate qualifies. None when the system is
    not of that kind. The roots are given in the real radical form sympy.solve finds where
    one matches, else as CRootOf (exact either way).
    """
    reduced = _substitute_linear(eqs, unknowns,
                                 lambda p: p.domain.is_QQ or p.domain.is_ZZ,
                                 only_unknowns=True, tidy=sp.cancel)
    if reduced is None:
        return None  # symbols other than the unknowns: the general solve
    live, rest, fixed = reduced
    if any(not (q.free_symbols & set(rest)) for q in live):
        # an equation left without unknowns: a nonzero number proves there is no solution
        return [] if all(q.is_zero is False for q in live if not q.free_symbols) else None
    if not live:
        return [fixed] if not rest else None  # a family: the general path names it
    if len(rest) != 1 or len(live) != 1:
        return None
    z = rest[0]
    num, den = sp.fraction(sp.cancel(sp.together(live[0])))
    try:
        pn = sp.Poly(num, z)
        pd = sp.Poly(den, z)
    except sp.PolynomialError:
        return None
    if not (pn.domain.is_QQ or pn.domain.is_ZZ) or pn.degree() < 1:
        return None
    roots = _distinct_real_roots(pn, pd)
    return [{**fixed, z: r} for r in _in_radical_form(roots, num, pn, z)]


def _distinct_real_roots(pn, pd) -> list:
    """The real roots of the numerator pn, each once, where the denominator pd is not 0."""
    roots = []
    for r in sp.real_roots(pn):
        if r in roots:
            continue  # a multiple root (1 - cos q = 0: tau^2 = 0) is one equilibrium
        if pd.eval(r) == 0:  # cancel() removed common factors: cannot happen, fail closed
            continue
        roots.append(r)
    return roots


def _in_radical_form(roots, num, pn, z) -> list:
    """The exact roots, each in the real radical form sympy.solve gives where one matches
    it alone (degree 4 at most), else as it is (CRootOf)."""
    nice = []
    if pn.degree() <= 4 and not all(r.is_Rational for r in roots):
        try:
            nice = sp.solve(num, z)
        except NotImplementedError:
            nice = []
    # a root takes the radical form that agrees with it to 1e-20 of its own size (not of
    # max(1, |r|): the roots +-1e-30 of x^2 = 1e-60 would both take the first form, and
    # be listed once); a form with I (casus irreducibilis) reads worse than CRootOf: not
    # taken
    nice = [c for c in nice if not c.has(sp.I)]
    matches = [[k for k, c in enumerate(nice) if _same_number(c, r, floor=0)] for r in roots]
    uses = [sum(k in m for m in matches) for k in range(len(nice))]
    return [nice[m[0]] if len(m) == 1 and uses[m[0]] == 1 else r
            for r, m in zip(roots, matches, strict=True)]
