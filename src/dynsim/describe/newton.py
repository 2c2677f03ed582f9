"""A system described by Newton's (or D'Alembert's) equations, one per free body.

Each equation is written from a free-body diagram, e.g. ``Eq(m*x.diff(t, 2), F - k*x)`` or an
expression meaning ``expr = 0``. The accelerations must enter linearly, so that the equations
read M(q, q', t) q'' = F(q, q', u, t) with M_ij = d(lhs_i - rhs_i)/dq_j'' and
F_i = -(lhs_i - rhs_i) at q'' = 0. Equations without accelerations are allowed: their
coordinates become first-order (a damper sets the velocity) or algebraic states.
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from ..core.algebra import SymbolTable, display_name, on_best_backend, refuse_nonfinite
from ..core.errors import ModelError
from ..form.equations import EquationsOfMotion
from .lagrangian import _check_coordinates


class Newton:
    """Second-order equations of motion written by hand, one per coordinate."""

    def __init__(self, equations: Sequence, coordinates: Sequence):
        eqs = []
        for k, e in enumerate(equations):
            if isinstance(e, sp.Equality):
                eqs.append(e)
            elif isinstance(e, bool):
                raise ModelError(
                    f"equation {k + 1} evaluated to {e}: write it as sympy.Eq(lhs, rhs) "
                    "rather than with ==, which compares the two sides at once"
                )
            elif isinstance(e, sp.logic.boolalg.BooleanAtom):
                # sympy.Eq decided at construction: its two sides were identical, or could
                # never be equal (a term such as 1/(x - x) = zoo)
                why = ("its two sides are identical (0 = 0), so it says nothing about the "
                       "motion" if e else "its two sides can never be equal (a term that is "
                       "infinite or NaN, such as 1/(x - x), makes it false)")
                raise ModelError(f"equation {k + 1} became {e} when it was built: {why}; "
                                 "write the equation of motion of one coordinate")
            else:
                eqs.append(sp.Eq(sp.sympify(e), 0))
        for k, e in enumerate(eqs):
            refuse_nonfinite(e.lhs - e.rhs, f"equation {k + 1}")
        self.coordinates = _check_coordinates(coordinates)
        if len(eqs) != len(self.coordinates):
            raise ModelError(
                f"{len(eqs)} equation(s) for {len(self.coordinates)} coordinate(s) "
                f"({', '.join(map(display_name, self.coordinates))}): give one equation per "
                "coordinate"
            )
        self.user_equations = eqs
        every = sum((e.lhs - e.rhs for e in eqs), sp.S.Zero)
        for q in self.coordinates:
            if not every.has(q):
                raise ModelError(
                    f"coordinate {display_name(q)} appears in none of the equations"
                )

    def equations(self) -> EquationsOfMotion:
        return on_best_backend(self._derive)

    def _derive(self, backend: str) -> EquationsOfMotion:
        coords = self.coordinates
        exprs = [e.lhs - e.rhs for e in self.user_equations]
        table = SymbolTable(coords, backend=backend)
        n = len(coords)
        M, F = [], []
        for k, ex in enumerate(exprs):
            r = table.to_backend(ex, f"equation {k + 1}")
            row = [table.diff(r, a) for a in table.a]
            for j, e in enumerate(row):
                if any(e.has(a) for a in table.a):
                    raise ModelError(
                        f"equation {k + 1} is not linear in the acceleration of "
                        f"{display_name(coords[j])}; equations of motion must be linear in "
                        "the accelerations"
                    )
            M.append(row)
            F.append(-r.subs({a: 0 for a in table.a}))
        lhs = [sum((M[i][j] * table.a[j] for j in range(n)), table.sympify(0)) for i in range(n)]
        return EquationsOfMotion(table, coords, M, F, lhs=lhs, rhs=F, method="Newton",
                                 user_equations=self.user_equations)


__all__ = ["Newton"]
