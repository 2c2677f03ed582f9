"""First integrals by Noether's theorem: a combination of momenta P = c . dL/dq' is
conserved when L, D, the forces and the constraints are invariant under the translation
q -> q + eps c, and the energy function h = q' . dL/dq' - L when nothing does work or depends
on t; each found is checked constant along the equations of motion.
"""

from __future__ import annotations

import numpy as np
import sympy as sp
from sympy.polys.matrices import DomainMatrix

from ..core.algebra import display_name
from ..core.printing import text
from ..core.random_checks import evaluate, random_point


def conserved_quantities(lagrangian) -> dict[str, sp.Expr]:
    """First integrals by Noether's theorem: conserved momenta and the energy function, of
    a :class:`~dynsim.describe.lagrangian.Lagrangian`.

    Along the motion d/dt p_i = g_i with p_i = dL/dq_i' and
    g_i = dL/dq_i - dD/dq_i' + Q_i + sum_k lambda_k dphi_k/dq_i. A constant combination
    P = sum_i c_i p_i is therefore conserved when sum_i c_i g_i = 0 identically: L, D and
    the forces are invariant under the translation q -> q + eps c (c . dL/dq = 0,
    c . dD/dq' = 0, c . Q = 0) and the constraints allow it (Phi c = 0). A cyclic
    coordinate (c a unit vector) is the simplest case; two free masses joined by a damper
    conserve only m1 x' + m2 y'. The vectors c are the null space of the coefficients of
    c . g, found exactly: the coefficients (in the parameters) of each monomial in the
    states, inputs and t, so c may depend on parameters.

    The energy function h = sum q' dL/dq' - L (T + V when T is quadratic in the
    velocities) obeys dh/dt = -dL/dt|explicit - q' . dD/dq' + q' . Q + lambda . Phi q',
    so it is conserved when D = 0, there are no forces, nothing depends on t explicitly,
    and the constraints do not move (Phi q' = d(phi)/dt = 0 along them).

    Every quantity found is then checked along the equations (see :func:`_constant_along`).
    Goldstein, Classical Mechanics, sec. 2.6-2.7, 13.7.
    """
    eom = lagrangian.equations()
    table = eom.table
    coords = lagrangian.coordinates
    n = len(coords)
    x, v, time = table.x, table.v, table.time
    T, V = (table.to_backend(e) for e in (lagrangian.T, lagrangian.V))
    D = table.to_backend(lagrangian.D)
    Q = [table.to_backend(lagrangian.forces[q]) for q in coords]
    phis = [table.to_backend(c) for c in lagrangian.constraints]
    L = T - V
    p = [table.diff(L, v[i]) for i in range(n)]
    g = [table.diff(L, x[i]) - table.diff(D, v[i]) + Q[i] for i in range(n)]
    rows = [g] + [[table.diff(phi, x[j]) for j in range(n)] for phi in phis]
    found: dict[str, tuple] = {}
    for c in _translation_symmetries(table, rows, n):
        cb = [table.to_backend(ci) for ci in c]
        P = sum((cb[i] * p[i] for i in range(n)), table.sympify(0)).expand()
        if P != 0:
            found[_momentum_name(c, coords)] = (P, cb)
    explicit_time = any(e.has(time) for e in (L, *phis))
    if all(f == 0 for f in Q) and D == 0 and not explicit_time:
        h = sum((v[i] * p[i] for i in range(n)), table.sympify(0)) - L
        found["h"] = (h.expand(), list(v))
    return {name: sp.expand(table.to_sympy(P)) for name, (P, w) in found.items()
            if _constant_along(P, w, eom)}


def _translation_symmetries(table, rows, n) -> list[list[sp.Expr]]:
    """A basis of constant vectors c with row . c = 0 identically for every row.

    Each row's entries are expanded into terms; a term's factors that hold only parameters
    form its coefficient, the rest (states, inputs, t and functions of them) its monomial.
    c . row = 0 for all motions when, for every monomial, the coefficients combine to 0.
    Terms that are equal only through an identity (sin^2 + cos^2 = 1) are kept apart,
    which can only miss a symmetry, never invent one.
    """
    params = {table.backend_of(s) for s in table.parameters}
    coeff_rows = []
    for row in rows:
        terms: dict = {}
        for i, e in enumerate(row):
            e = e.expand()
            if e == 0:
                continue
            for term in (e.args if e.is_Add else (e,)):
                coeff, rest = table.sympify(1), table.sympify(1)
                for f in (term.args if term.is_Mul else (term,)):
                    if f.free_symbols <= params:
                        coeff *= f
                    else:
                        rest *= f
                terms.setdefault(rest, [sp.S.Zero] * n)[i] += table.to_sympy(coeff)
        coeff_rows.extend(terms.values())
    unique = list({tuple(r): None for r in coeff_rows if any(e != 0 for e in r)})
    if not unique:
        return [[sp.S.One if i == j else sp.S.Zero for i in range(n)] for j in range(n)]
    A = sp.Matrix(unique)
    # cheap first: the rank at random parameter values is the generic rank (with
    # probability one); full rank, the usual case, means no symmetry at all
    syms = sorted(A.free_symbols, key=str)
    rng = np.random.default_rng(7)
    values = {x: sp.Float(rng.uniform(0.5, 2.0)) for x in syms}
    try:
        num = np.array(A.xreplace(values).evalf(), dtype=float)
        if np.linalg.matrix_rank(num) == n:
            return []
    except (TypeError, ValueError):
        pass  # not numeric: decide exactly below
    try:
        dm = DomainMatrix.from_Matrix(A).to_field()
        basis = [b.to_Matrix() for b in _rows(dm.nullspace(divide_last=True))]
    except Exception:  # noqa: BLE001 - exotic coefficients: SymPy's general nullspace
        basis = A.nullspace(simplify=True)
    return [[sp.simplify(e) for e in b] for b in basis]


def _rows(dm):
    """The rows of a DomainMatrix, one DomainMatrix each."""
    return [dm[i:i + 1, :] for i in range(dm.shape[0])]


def _momentum_name(c, coords) -> str:
    nonzero = [(ci, q) for ci, q in zip(c, coords, strict=True) if ci != 0]
    if len(nonzero) == 1:
        return f"p_{display_name(nonzero[0][1])}"
    parts = []
    for ci, q in nonzero:
        name = f"p_{display_name(q)}"
        parts.append(name if ci == 1 else f"{text(ci)}*{name}")
    return " + ".join(parts)


def _constant_along(P, w, eom) -> bool:
    """dP/dt = 0 along M q'' = F (+ Phi^T lambda), checked without solving for q''.

    dP/dt = (dP/dq') q'' + (dP/dq) q' + dP/dt|explicit. With dP/dq' = w^T M (w = c for a
    momentum combination, w = q' for the energy function), M q'' = F + Phi^T lambda gives
    dP/dt = w^T F + (dP/dq) q' + dP/dt|explicit + lambda . Phi w, and Phi w vanishes
    along the constraints (ensured when the quantity was found). So both
    dP/dq' - w^T M and w^T F + (dP/dq) q' + dP/dt|explicit must vanish identically:
    checked by expansion, and where expansion leaves terms that cancel only through an
    identity (sin^2 + cos^2 = 1), at random points (see :func:`_zero_at_random_points`).
    """
    table = eom.table
    x, v, time = table.x, table.v, table.time
    n = len(x)
    M, F = eom.backend_mass, eom.backend_forcing
    zero = table.sympify(0)
    checks = []
    for j in range(n):
        parts = [table.diff(P, v[j])] + [-w[i] * M[i][j] for i in range(n)]
        checks.append(parts)
    checks.append([w[i] * F[i] for i in range(n)]
                  + [table.diff(P, x[i]) * v[i] for i in range(n)] + [table.diff(P, time)])
    for parts in checks:
        total = sum(parts, zero).expand()
        if total != 0 and not _zero_at_random_points(total, parts, table):
            return False
    return True


def _zero_at_random_points(e, parts, table, points: int = 6) -> bool:
    """e = sum(parts) vanishes at random states, inputs and parameters, relative to the
    size of its parts (an analytic expression that vanishes at random points is zero with
    probability one). A point where it does not evaluate is no evidence: at least three
    must evaluate, else the check fails closed."""
    good = 0
    for seed in range(points):
        num = evaluate([e, *parts], random_point(table, seed))
        if num is None:
            continue
        if abs(num[0]) > 1e-9 * (1 + float(np.max(np.abs(num[1:])))):
            return False
        good += 1
    return good >= 3
