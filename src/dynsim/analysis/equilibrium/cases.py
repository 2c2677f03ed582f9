"""Non-smooth equations split into smooth cases: each region of sign, Abs or Piecewise is
solved exactly and keeps the solutions that lie in it; on a surface z = 0, sign(z) is an
unknown mu in [-1, 1] (Filippov's convex hull)."""

from __future__ import annotations

import sympy as sp

from ...core.errors import EquilibriumError
from ...core.printing import text
from .angles import _has_trig_of
from .budget import _remaining
from .checks import _CHECK_DIGITS, _mp_number
from .exact import _solve_exact
from .surfaces import _cases, _mode_surface, _on_surface, _split_nodes

_MAX_SPLITS = 6


def _solve_cases(eqs, unknowns, deadline, notes=None,
                 held=None) -> list[tuple[dict, bool]]:
    """(solution, certain) pairs of f = 0, splitting non-smooth terms into smooth cases.

    sign(z), |z| and Piecewise of the unknowns are replaced, one at a time, by their value
    on each region (sign(z) = 1 where z > 0, -1 where z < 0); each smooth case is solved
    exactly and its solutions are kept only where they lie in the region. ``certain`` is
    False when the region test depends on symbols. SymPy's own solve of such equations
    misses solutions (x + sign(x) = 0 at x = 0). On z = 0 itself, with ``held`` (the
    :class:`_Multipliers` of the solve), sign(z) is the unknown mu of the surface
    (Filippov, see :func:`equilibria`): the solution carries mu as a key (mu -> mu when it
    is left free), and :func:`_bands` turns it into the set. Without ``held``, sign(0) = 0.
    """
    nodes = _split_nodes(eqs, unknowns)
    if not nodes or len(nodes) > _MAX_SPLITS:
        if held is not None and any(_mode_surface(n) is not None for n in nodes):
            shown = ", ".join(text(n.xreplace(held.inverse)) for n in nodes)
            raise EquilibriumError(
                f"equilibria: the equations hold {len(nodes)} non-smooth terms ({shown}), "
                f"more than the {_MAX_SPLITS} that are split into cases; solved whole, the "
                "equilibria held on a surface of sign (stuck friction) would be missed. "
                "Use .trim(guess=...) to find an equilibrium numerically, or give values "
                "(params=, inputs=) that remove some of the terms")
        if nodes and notes is not None and _has_trig_of(eqs, unknowns):
            notes.add("trig-incomplete")  # too many cases: solved whole by SymPy
        return [(sol, True) for sol in _solve_exact(eqs, unknowns, deadline, notes)]
    node = nodes[0]
    out: list[tuple[dict, bool]] = []
    surface = None if held is None else _mode_surface(node)
    if surface is not None:
        out.extend(_stuck_case(eqs, node, surface, unknowns, deadline, notes, held))
    for k, (value, conds, extra) in enumerate(_cases(node)):
        if surface is not None and (extra or k == 2):
            continue  # z = 0 (sign's third case, Heaviside's H0): solved with mu above
        case = [e.xreplace({node: value}) for e in eqs] + extra
        case = [e for e in case if e != 0] or [sp.S.Zero]
        for sol, sure in _solve_cases(case, unknowns, deadline, notes, held):
            _remaining(deadline)
            verdict = _holds(conds, sol)
            if verdict is not False:
                out.append((sol, sure and verdict is True))
    return _each_once(out)


def _each_once(found) -> list[tuple[dict, bool]]:
    """(solution, certain) pairs with each solution once: certain when any case is."""
    unique: list[tuple[dict, bool]] = []
    for sol, sure in found:
        for k, (other, other_sure) in enumerate(unique):
            if other == sol:
                unique[k] = (other, other_sure or sure)
                break
        else:
            unique.append((sol, sure))
    return unique


def _stuck_case(eqs, node, z, unknowns, deadline, notes, held):
    """The solutions on the surface z = 0 of the mode sign(z) or Heaviside(z) (``node``),
    with sign(z) = mu an unknown in [-1, 1] (so Heaviside(z) = (1 + mu)/2 in [0, 1])."""
    mu, side = held.of(sp.expand(z), node)
    if any(sp.expand(w - z) == 0 or sp.expand(w + z) == 0 for w in held.mass_signs):
        raise EquilibriumError(
            f"equilibria: the mass matrix holds {held.name(mu)}; on its surface "
            f"{text(z.xreplace(held.inverse))} = 0 the set of vector fields (Filippov) is "
            "not phi with sign = mu in [-1, 1], so the equilibria held there cannot be "
            "found this way; use .trim(guess=...) or simulate")
    case = [_on_surface(e, z, side * mu) for e in eqs] + [z]
    mus = [m for m in held.surface if any(e.has(m) for e in case)]
    for e in case:
        for a in mus:
            for b in mus:
                if sp.simplify(sp.diff(e, a, b)) != 0:
                    names = " and ".join(sorted({held.name(a), held.name(b)}))
                    raise EquilibriumError(
                        f"equilibria: on the switching surface of {names} the equations "
                        f"are not affine in the sign ({held.show(e)} = 0); "
                        "the set of vector fields there (Filippov's convex hull) is not the "
                        "one this solve reports. Use .trim(guess=...) or simulate")
    # z = 0 solved for an unknown it holds linearly (x' = vb of the belt's x' - vb) and
    # substituted: the terms of z that SymPy has already rewritten (|z|^2 as z^2) vanish too,
    # and x' = 0 beside it becomes vb = 0, a proof of no solution
    rest, back = [*unknowns], {}
    for u in unknowns:
        try:
            p = sp.Poly(z, u)
        except sp.PolynomialError:
            continue
        if p.degree() == 1 and not p.LC().free_symbols & set(unknowns) \
                and p.LC().is_zero is False:
            back = {u: sp.expand(-p.all_coeffs()[1] / p.LC())}
            case = [sp.expand(e.xreplace(back)) if e.is_polynomial() else e.xreplace(back)
                    for e in case]
            rest.remove(u)
            break
    case = [e for e in case if e != 0] or [sp.S.Zero]
    if any(not e.free_symbols & {*rest, mu} and e.is_zero is not True for e in case):
        # vb = 0 of the belt: no solution (for generic values of the symbols, the rule of
        # the smooth solve; SymPy's solve would pass over an equation free of the unknowns)
        return []
    out = []
    # mu first: SymPy solves for it where it can (mu = (F - k x)/Fs, x left free), the form
    # that :func:`_bands` turns into the band of x, also for a nonlinear spring
    for sol, sure in _solve_cases(case, [mu, *rest], deadline, notes, held):
        sol = dict(sol)
        for u, value in back.items():
            sol[u] = value.xreplace(sol)
        sol.setdefault(mu, mu)  # left free: any value in [-1, 1] (checked by _bands)
        out.append((sol, sure))
    return out


def _holds(conds, sol) -> bool | None:
    """Whether a solution lies in a region: True, False, or None (depends on symbols)."""
    verdict = True
    for c in conds:
        try:
            v = c.subs(sol)
            if v not in (sp.true, sp.false):
                v = _numeric_verdict(v)
            if v not in (sp.true, sp.false):
                v = sp.simplify(v)
        except TypeError:  # a comparison of a non-real value: not in any real region
            return False
        if v == sp.false:
            return False
        if v != sp.true:
            verdict = None
    return verdict


def _numeric_verdict(rel):
    """A comparison of numbers decided at 50 digits when its sides differ by more than
    1e-30 of their size (the real roots of a cubic against a kink: SymPy's simplify of
    such a comparison goes through minpoly and can take minutes); else ``rel`` itself.
    In mpmath, not doubles: sides beyond 1.8e308 (or below 1e-308) are decided too."""
    if not isinstance(rel, sp.core.relational.Relational) or rel.free_symbols:
        return rel
    import mpmath

    with mpmath.workdps(_CHECK_DIGITS + 10):
        try:
            a, b = _mp_number(rel.lhs, mpmath), _mp_number(rel.rhs, mpmath)
            d = _mp_number(rel.lhs - rel.rhs, mpmath)
        except (TypeError, ValueError, ZeroDivisionError):
            return rel
        if a is None or b is None or d is None \
                or not all(mpmath.isfinite(w) for w in (a, b, d)):
            return rel
        size = max(abs(a), abs(b))
        tiny = mpmath.mpf(10) ** -30 * size
        if size == 0 or abs(d.imag) > tiny or abs(d.real) <= tiny:
            return rel
        return sp.true if rel.func(sp.Float(d.real, _CHECK_DIGITS), 0) else sp.false
