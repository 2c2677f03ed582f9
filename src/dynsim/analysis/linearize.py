"""Linearization of E(x) x' = phi(x, u, t), y = g(x, u, t) about an operating point.

With f = E^{-1} phi and x0' = f(x0, u0),

    A = df/dx = E0^{-1} (dphi/dx - sum_k dE/dx_k x0' e_k^T),   B = E0^{-1} (dphi/du),
    C = dg/dx,  D = dg/du,

all evaluated at (x0, u0), in deviation variables dx = x - x0, du = u - u0, dy = y - y0.
At an equilibrium x0' = 0 and the dE/dx term vanishes; away from one the affine model
dx' = f0 + A dx + B du is returned only when asked for. E0 is solved numerically when the
parameters are numbers and exactly (over the field of rational functions) when they are
symbols: the symbolic mass matrix M(q) is never inverted.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import sympy as sp
from sympy.polys.matrices import DomainMatrix

from ..errors import EquilibriumError
from ..printing import text
from .equilibrium import OperatingPoint
from .linear import LinearModel


def linearize(model, x0: Mapping | OperatingPoint | None = None, u0: Mapping | None = None,
              params: Mapping | None = None, affine: bool = False, t0=None) -> LinearModel:
    """The linear model of ``model`` about (x0, u0).

    x0 and u0 are partial dicts (missing entries are 0) keyed by state, coordinate, velocity,
    state name or input; an :class:`OperatingPoint` from ``trim`` may be passed as x0.
    Linearizing where f(x0, u0) != 0 is an error that shows f(x0, u0) unless ``affine``.
    A model with explicit time dependence is linearized at the instant ``t0``.
    """
    if isinstance(x0, OperatingPoint):
        u0 = x0.u0 if u0 is None else u0
        x0 = x0.x0
    table = model.table
    xv, uv = model.point(x0, u0)
    vals = model.resolve_params(params)
    pt = dict(vals)
    pt.update({x: table.sympify(v) for x, v in zip(model._x, xv, strict=True)})
    pt.update({u: table.sympify(v) for u, v in zip(model._u, uv, strict=True)})
    pt[table.time] = model._time_value(t0, "linearize")
    X, U = model._x, model._u
    n, m = len(X), len(U)

    def at(e):
        return e.subs(pt)

    E0 = [[at(e) for e in row] for row in model._E]
    phi0 = [at(p) for p in model._phi]
    Jx = [[at(table.diff(p, x)) for x in X] for p in model._phi]
    Ju = [[at(table.diff(p, u)) for u in U] for p in model._phi]
    numeric = all(_is_number(e) for row in (*E0, *Jx, *Ju, [*phi0]) for e in row)

    if numeric:
        E0n = _array(E0, n, n)
        phi0n = np.array([float(p) for p in phi0])
        xdot0 = np.linalg.solve(E0n, phi0n)
        off = np.max(np.abs(xdot0)) > 1e-12 * max(1.0, np.max(np.abs(phi0n)))
    else:
        E0s = table.matrix_to_sympy(E0)
        phi0s = sp.Matrix([table.to_sympy(p) for p in phi0])
        nonzero = [sp.simplify(p) for p in phi0s]
        off = any(p != 0 for p in nonzero)
        xdot0s = _solve(E0s, sp.Matrix(nonzero)) if off else sp.zeros(n, 1)

    if off and not affine:
        f0 = xdot0 if numeric else list(xdot0s)
        shown = ", ".join(
            f"d/dt {name} = {text(v) if not numeric else f'{v:.6g}'}"
            for name, v in zip(model.state_names, f0, strict=True)
        )
        raise EquilibriumError(
            f"(x0, u0) is not an equilibrium: f(x0, u0) = ({shown}), not zero. Linearize at an "
            "equilibrium (see .equilibria() or .trim()), or pass affine=True for the affine "
            "model dx' = f0 + A dx + B du"
        )

    dE = None
    if off:
        dE = [[[at(table.diff(e, x)) for e in row] for row in model._E] for x in X]

    if numeric:
        rhs_x = _array(Jx, n, n)
        if dE is not None:
            for k in range(n):
                rhs_x[:, k] -= _array(dE[k], n, n) @ xdot0
        A = np.linalg.solve(E0n, rhs_x)
        B = np.linalg.solve(E0n, _array(Ju, n, m)) if m else np.zeros((n, 0))
        A_s, B_s = sp.Matrix(A), sp.Matrix(n, m, list(B.ravel()))
        f0 = sp.Matrix(xdot0) if off else None
    else:
        rhs_x = table.matrix_to_sympy(Jx)
        if dE is not None:
            for k in range(n):
                rhs_x[:, k] -= table.matrix_to_sympy(dE[k]) * xdot0s
        rhs = sp.Matrix.hstack(rhs_x, table.matrix_to_sympy(Ju)) if m else rhs_x
        sol = _solve(E0s, rhs)
        A_s, B_s = sol[:, :n], sol[:, n:] if m else sp.zeros(n, 0)
        f0 = xdot0s if off else None

    G = list(model._g.values())
    C = (table.matrix_to_sympy([[at(table.diff(g, x)) for x in X] for g in G]) if G
         else sp.zeros(0, n))
    D = table.matrix_to_sympy([[at(table.diff(g, u)) for u in U] for g in G]) if G and m else \
        sp.zeros(len(G), m)
    y0 = {name: table.to_sympy(at(g)) for name, g in model._g.items()}
    return LinearModel(
        A=A_s, B=B_s, C=C, D=D,
        state_names=tuple(model.state_names),
        input_names=tuple(u.name for u in model.inputs),
        output_names=tuple(model.output_names),
        x0={name: sp.sympify(v) for name, v in zip(model.state_names, xv, strict=True)},
        u0={u.name: sp.sympify(v) for u, v in zip(model.inputs, uv, strict=True)},
        y0=y0,
        f0=f0,
    )


def _is_number(e) -> bool:
    return not e.free_symbols


def _array(rows, n, m) -> np.ndarray:
    return np.array([[float(e) for e in row] for row in rows], dtype=float).reshape(n, m)


def _solve(E: sp.Matrix, rhs: sp.Matrix) -> sp.Matrix:
    """Exact solve of E X = rhs over the field of rational functions of the parameters.

    DomainMatrix keeps entries as polynomial fractions, far faster and smaller than
    LU on general expressions; anything non-rational (sin of a parameter) falls back to
    SymPy's LU solve.
    """
    if E == sp.eye(E.rows):
        return rhs
    both = sp.Matrix.hstack(E, rhs)
    try:
        dm = DomainMatrix.from_Matrix(both).to_field()
        n = E.rows
        sol = dm[:, :n].lu_solve(dm[:, n:])
        return sol.to_Matrix()
    except Exception:  # noqa: BLE001 - domain construction fails on exotic entries
        return E.LUsolve(rhs).applyfunc(sp.cancel)
