"""Nonholonomic constraints: constraints linear in the velocities that are not the time
derivative of any position constraint (rolling without slipping, a knife edge).

``ds.Lagrangian(..., nonholonomic=[...])`` gives :class:`NonholonomicEquations`:
M(q) q'' = F(q, q', t) + A^T lambda with A(q, t) q' + b(q, t) = 0, reduced to independent
speeds by :mod:`dynsim.form.reduction` (the equations, the projection and the multipliers are
stated there). The constraints are read here: a dot product of the kinematics
(:mod:`dynsim.describe.bodies`) enters as the SymEngine expression it was computed as.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property

import sympy as sp

from ..core.algebra import SymbolTable
from ..core.printing import Printable, latex, text
from ..core.symbols import t
from ..form.reduction import VelocityReduction, velocity_rows
from .bodies import given_kinematics


def _backend_constraint(table: SymbolTable, c, what: str):
    """A constraint in the table's backend: the kinematics' own SymEngine expression when
    it is a dot product handed out by :mod:`dynsim.describe.bodies`, else converted."""
    c = sp.sympify(c.lhs - c.rhs if isinstance(c, sp.Equality) else c)
    held = given_kinematics(c)
    return c, (table.adopt(held, what) if held is not None else table.to_backend(c, what))


def constraint_rows(constraints: Sequence, table: SymbolTable):
    """(A, b) of constraints A q' + b = 0 as backend rows over the table's coordinates,
    each checked linear in the velocities."""
    return velocity_rows([_backend_constraint(table, c, f"the nonholonomic constraint {k + 1}")
                          for k, c in enumerate(constraints)], table, "nonholonomic constraint")


class NonholonomicEquations(VelocityReduction, Printable):
    """M q'' = F + A^T lambda with A q' + b = 0 (see the module docstring): ``mass_matrix``,
    ``forcing`` (of the unconstrained system), ``constraint_matrix`` A, ``constraint_rhs``
    b; ``state_space()`` reduces to independent speeds."""

    def __init__(self, eom, rows, rows_table=None):
        """``rows``: (A, b) from :func:`constraint_rows` in ``rows_table`` (a table over
        the same coordinates), as they are when it is the equations' own table, else
        through the user's objects (the derivation fell back to another backend)."""
        table = eom.table
        A, b = rows
        if rows_table is not table:
            def move(e, what):
                return table.to_backend(rows_table.to_sympy(e), what)

            A = [[move(e, "the constraint matrix") for e in row] for row in A]
            b = [move(e, "the constraint rhs") for e in b]
        super().__init__(eom, A, b, [f"lambda_{j}" for j in range(len(A))])

    @property
    def mass_matrix(self) -> sp.Matrix:
        return self.unconstrained.mass_matrix

    @property
    def forcing(self) -> sp.Matrix:
        return self.unconstrained.forcing

    @cached_property
    def constraint_matrix(self) -> sp.Matrix:
        """A of the nonholonomic constraints A q' + b = 0 (the holonomic ones are the
        unconstrained equations' ``constraint_jacobian``)."""
        return self.table.matrix_to_sympy(self._A_nh)

    @cached_property
    def constraint_rhs(self) -> sp.Matrix:
        return sp.Matrix([self.table.to_sympy(e) for e in self._b_nh])

    def __str__(self) -> str:
        q2 = sp.Matrix([q.diff(t, 2) for q in self.coordinates])
        return (f"M q'' = F + A^T lambda, A q' + b = 0\n"
                f"  M q'' = {text(self.mass_matrix * q2)}\n  F = {text(self.forcing)}\n"
                f"  A = {text(self.constraint_matrix)}, b = {text(self.constraint_rhs)}")

    def _repr_latex_(self) -> str:
        q2 = sp.Matrix([q.diff(t, 2) for q in self.coordinates])
        qd = sp.Matrix([q.diff(t) for q in self.coordinates])
        return (r"$\begin{aligned}" + latex(self.mass_matrix * q2) + " &= " +
                latex(self.forcing) + r" + A^T \lambda \\ " +
                latex(self.constraint_matrix * qd + self.constraint_rhs) +
                r" &= 0\end{aligned}$")


__all__ = ["NonholonomicEquations", "constraint_rows"]
