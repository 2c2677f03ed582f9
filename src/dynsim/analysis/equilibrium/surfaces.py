"""Non-smooth terms and their switching surfaces: the regions of sign, Abs and Piecewise,
their values on a surface z = 0 (sign(z) = mu, |z| = 0, the branch that holds with equality),
and whether a numeric point lies on a surface within rounding."""

from __future__ import annotations

import numpy as np
import sympy as sp
from sympy.core.function import AppliedUndef

from ...core.algebra import terms_of
from ...core.errors import EquilibriumError
from ...core.printing import text


def _as_sign(term):
    """A mode's term as sign(z): sign(z) itself, or 2 Heaviside(z) - 1."""
    return 2 * term - 1 if isinstance(term, sp.Heaviside) else term


def _mass_matrix_signs(model, syms) -> list:
    """The surfaces of the sign and Heaviside modes that the mass matrix E holds, in the
    solve's symbols."""
    out = []
    if not (model.table.nonsmooth or model.table.piecewise):
        return out
    for e in model.E.values():
        if not e.is_Number:
            user = model.table.to_sympy(e)
            out += [z.xreplace(syms) for n in user.atoms(sp.sign, sp.Piecewise)
                    if (z := _mode_surface(n)) is not None]
    return out


def _on_surface(e, z, mu):
    """e on the surface z = 0 with sign(z) = mu (sign(-z) = -mu), Heaviside(+-z) =
    (1 +- mu)/2 (Filippov: the convex hull of the values on the two sides), |z| = 0 and
    the other relations of z at their values there (:func:`on_surfaces_sympy`)."""
    def side(w):
        w = sp.expand(w)
        return 1 if sp.expand(w - z) == 0 else -1 if sp.expand(w + z) == 0 else 0

    e = e.replace(lambda n: isinstance(n, sp.sign) and side(n.args[0]) != 0,
                  lambda n: side(n.args[0]) * mu)
    e = e.replace(lambda n: isinstance(n, sp.Piecewise) and _is_heaviside(n)
                  and side(_mode_surface(n)) != 0,
                  lambda n: (1 + side(_mode_surface(n)) * mu) / 2)
    return on_surfaces_sympy(e, [z])


def _mode_surface(node):
    """z of a mode sign(z) or Heaviside(z) (as the Piecewise((0, z < 0), (1, z > 0),
    (H0, True)) that the model holds), else None."""
    if isinstance(node, sp.sign):
        return node.args[0]
    if not isinstance(node, sp.Piecewise) or len(node.args) != 3:
        return None
    (a, r1), (b, r2), (_, last) = node.args
    if (a, b) != (0, 1) or last != sp.true:
        return None

    def below(r):  # d with r <=> d < 0
        if isinstance(r, sp.StrictLessThan):
            return r.lhs - r.rhs
        if isinstance(r, sp.StrictGreaterThan):
            return r.rhs - r.lhs
        return None

    z, w = below(r1), below(r2)
    if z is None or w is None or sp.expand(z + w) != 0:
        return None
    return z


def _is_heaviside(node) -> bool:
    return not isinstance(node, sp.sign) and _mode_surface(node) is not None


def _split_nodes(eqs, unknowns) -> list:
    us = set(unknowns)
    nodes = []
    for e in eqs:
        for node in sp.preorder_traversal(e):
            if isinstance(node, sp.sign | sp.Abs | sp.Piecewise) and node.free_symbols & us \
                    and node not in nodes:
                nodes.append(node)
    return nodes


def _cases(node):
    """(value, region conditions, extra equations) for each region of a non-smooth node."""
    if isinstance(node, sp.sign):
        z = node.args[0]
        return [(sp.S.One, [z > 0], []), (sp.S.NegativeOne, [z < 0], []), (sp.S.Zero, [], [z])]
    if isinstance(node, sp.Abs):
        z = node.args[0]
        return [(z, [z >= 0], []), (-z, [z < 0], [])]
    out, before = [], []
    for value, cond in node.args:
        out.append((value, [cond, *[sp.Not(c) for c in before]], []))
        before.append(cond)
    return out


def velocities_only(z) -> bool:
    """Whether z (in the user's terms) holds velocities x'(t) and no other state: a
    relative velocity, whose surface z = 0 is a friction contact at rest."""
    ders = z.atoms(sp.Derivative)
    rest = z.xreplace({d: sp.Dummy() for d in ders})
    return bool(ders) and not rest.atoms(AppliedUndef)


def _held_rows(table, phi, surfaces):
    """The rows of phi on the surfaces z_j = 0 as rows0 + sum_j mu_j c_j, with mu_j the
    value of sign(z_j) there, free in [-1, 1] (Filippov's convex hull of the two sides);
    |z_j| = 0 and the Piecewise branches of z_j take their values on the surface.

    Returns (rows0, gains c as rows of backend expressions, the sign terms of the mu_j in
    the user's terms). A surface with no sign term gets no mu (the function's own value
    there). Rows not affine in the mu_j (sign(v)^3, sign(v1) sign(v2)) have no such form:
    EquilibriumError, rather than a wrong verdict.
    """
    user = [table.to_sympy(p) for p in phi]
    mus, terms = [], []
    for sf in surfaces:
        z = sp.expand(table.to_sympy(sf))
        found = [(n, w) for p in user for n in p.atoms(sp.sign, sp.Piecewise)
                 if (w := _mode_surface(n)) is not None
                 and (sp.expand(w - z) == 0 or sp.expand(w + z) == 0)]
        found.sort(key=lambda f: not isinstance(f[0], sp.sign))  # a sign names it first
        if found:
            node, w = found[0]
            mu = sp.Dummy(f"mu{len(mus)}", real=True)  # sign(w) on z = 0
            mus.append(mu)
            terms.append(node if isinstance(node, sp.sign) else sp.Heaviside(w))
            user = [_on_surface(p, sp.expand(w), mu) for p in user]
        else:
            user = [on_surfaces_sympy(p, [z]) for p in user]
    for p in user:
        for a in mus:
            for b in mus:
                if sp.simplify(sp.diff(p, a, b)) != 0:
                    names = " and ".join(sorted({text(terms[mus.index(a)]),
                                                 text(terms[mus.index(b)])}))
                    raise EquilibriumError(
                        f"trim: on the switching surface of {names} the equations are not "
                        "affine in the sign, so the set of vector fields there (Filippov's "
                        "convex hull) is not the one trim can search; try a guess= away "
                        "from the surface, or simulate")
    rows = [table.to_backend(p.xreplace(dict.fromkeys(mus, 0)), "trim") for p in user]
    gains = [[table.to_backend(sp.diff(p, mu), "trim") for mu in mus] for p in user]
    return rows, gains, terms


#: a point whose surface value is below this times the surface's scale is on the surface
NEAR_SURFACE = float(np.sqrt(np.finfo(float).eps))


def surface_scale(terms, grad, z) -> float:
    """The scale of a switching surface s at z: sum |terms of s| + sum |ds/dz_k| max(|z_k|, 1)
    (as :func:`residual_scale` for a residual row)."""
    return float(np.sum(np.abs(terms)) + np.abs(np.asarray(grad, dtype=float))
                 @ np.maximum(np.abs(np.asarray(z, dtype=float)), 1.0))


def _surfaces_of(model, vals, time, time_value, args) -> list:
    """The model's switching surfaces at the parameter values and instant, those that
    depend on the unknowns (a surface in t or the parameters only is not crossed by trim)."""
    out = []
    for sf in model.switching_surfaces:
        e = sf.subs(vals).subs({time: time_value})
        if any(e.has(a) for a in args):
            out.append(e)
    return out


def _near(table, args, surfaces, w, tol) -> list[int]:
    """Indices of the surfaces s with |s(w)| <= max(tol, sqrt(eps)) * scale(s, w)."""
    out = []
    subs = dict(zip(args, (float(v) for v in w), strict=True))
    for k, sf in enumerate(surfaces):
        try:
            val = float(sf.subs(subs))
            terms = [float(a.subs(subs)) for a in terms_of(sf)]
            grad = [float(table.diff(sf, a).subs(subs)) for a in args]
        except (TypeError, ValueError, RuntimeError):
            continue  # not evaluable there: not a point on it
        if abs(val) <= max(tol, NEAR_SURFACE) * surface_scale(terms, grad, w):
            out.append(k)
    return out


def _matches(z, surfaces) -> bool:
    return any(sp.expand(z - s) == 0 or sp.expand(z + s) == 0 for s in surfaces)


def on_surfaces_sympy(expr, surfaces):
    """A SymPy expression with its non-smooth terms at their values on the surfaces s = 0:
    sign(s) = 0, |s| = 0, a condition s > 0 or s < 0 false and s >= 0, s <= 0 true (so a
    Piecewise takes the branch that holds with equality: Heaviside's H0)."""
    from sympy.core.relational import Relational

    def rel(e):
        if e.rel_op in ("<=", ">=", "=="):
            return sp.true
        return sp.false

    out = expr.replace(lambda e: isinstance(e, sp.sign | sp.Abs) and _matches(e.args[0],
                                                                             surfaces),
                       lambda e: sp.S.Zero)
    return out.replace(lambda e: isinstance(e, Relational) and _matches(e.lhs - e.rhs,
                                                                       surfaces), rel)


def _snap(w, surfaces, args, free):
    """The point with a surface that is one free unknown (v = 0) set exactly on it."""
    w = w.copy()
    for sf in surfaces:
        for k, a in enumerate(args):
            if k in free and (sf == a or sf == -a):
                w[k] = 0.0
    return w


def _describe_surface(table, phi, sf) -> str:
    """'sign(v) switches on v = 0': the surface and the terms of the equations it switches."""
    z = table.to_sympy(sf)
    terms = []
    for p in phi:
        for node in sp.preorder_traversal(table.to_sympy(p)):
            if isinstance(node, sp.sign | sp.Abs) and _matches(node.args[0], [z]) or \
                    isinstance(node, sp.Piecewise) and any(
                        _matches(r.lhs - r.rhs, [z]) for _, c in node.args
                        for r in c.atoms(sp.core.relational.Relational)):
                if text(node) not in terms:
                    terms.append(text(node))
    return f"{', '.join(terms) or 'a term'} switches on {text(z)} = 0"
