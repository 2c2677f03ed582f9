"""Reduction of equations of motion to independent speeds under velocity constraints.

With m constraints A(q, t) q' + b(q, t) = 0 on n coordinates (nonholonomic ones, and the
rates Phi q' + dphi/dt = 0 of holonomic ones), Lagrange's equations take multipliers,
M(q) q'' = F(q, q', t) + A^T lambda, and the motion keeps A q' + b = 0. The state is
reduced to n - m speeds u: a subset of the velocities whose columns of A leave a
nonsingular block A_d for the others (q'_d = -A_d^-1 (A_i u + b), so q' = T(q, t) u + c(q, t)
with T = [I; -A_d^-1 A_i] and c = [0; -A_d^-1 b]), or Kane's generalized speeds u = W q' + w
with [A; W] nonsingular. Projecting the equations on T (T^T A^T = 0 removes the
multipliers, the d'Alembert-Lagrange principle) gives the reduced equations

    (T^T M T) u' = T^T (F - M (T' u + c')),

with T' and c' their derivatives along the motion, and the multipliers (the constraint
forces) from A^T lambda = M q'' - F, lambda = (A A^T)^-1 A (M q'' - F) (Neimark & Fufaev,
*Dynamics of Nonholonomic Systems*, ch. III; Kane & Levinson ch. 4). The states are the
coordinates and the speeds; the state space is a descriptor model, solved numerically (A_d
is inverted symbolically: it is m x m, the number of constraints). Holonomic constraints
phi = 0 stay invariants of the reduced model (its flow keeps their rates at zero).

Everything runs in the equations' backend table (SymEngine). Used by the nonholonomic
equations (:mod:`dynsim.describe.nonholonomic`) and by
:meth:`EquationsOfMotion.state_space` with ``speeds=`` or ``independent=`` (a unit
quaternion's four coordinates reduced to the body's angular velocity).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np
import symengine as se
import sympy as sp

from ..contract.model import state_name
from ..core.algebra import SymbolTable, display_name
from ..core.errors import ModelError, ModelWarning
from ..core.printing import text
from ..core.random_checks import RANDOM_TRIES, evaluate, random_point
from ..core.sparse import SparseRows, nonzero
from ..core.symbols import t
from .statespace import StateSpace


def velocity_rows(constraints: Sequence, table: SymbolTable, what: str = "constraint"):
    """(A, b) of velocity constraints A q' + b = 0, given as (user expression, backend
    expression) pairs, as backend rows over the table's coordinates, each checked linear
    in the velocities (``what`` names them in errors)."""
    v, a = table.v, set(table.a)
    velocities = set(v)
    rows, rhs = [], []
    for c, e in constraints:
        held = e.free_symbols
        if held & a:
            raise ModelError(f"the {what} {text(c)} = 0 holds accelerations")
        row = [table.diff(e, vi) if vi in held else table.sympify(0) for vi in v]
        if any(r.free_symbols & velocities for r in row):
            raise ModelError(f"the {what} {text(c)} = 0 is not linear in the velocities: "
                             "a velocity constraint is A(q, t) q' + b(q, t) = 0")
        if not any(nonzero(r) for r in row):
            raise ModelError(f"the {what} {text(c)} = 0 holds no velocity: a position "
                             "constraint goes to constraints=")
        rows.append(row)
        rhs.append(e.subs({vi: 0 for vi in held & velocities}))
    return rows, rhs


class VelocityReduction:
    """Equations of motion ``eom`` (M q'' = F, with their holonomic constraints, if any)
    under the velocity constraints A q' + b = 0 (backend rows in the equations' table):
    ``state_space()`` reduces them to independent speeds (see the module docstring)."""

    def __init__(self, eom, A, b, names: Sequence[str] = ()):
        self.unconstrained = eom
        self.table = table = eom.table
        self.coordinates = list(eom.coordinates)
        self._A_nh, self._b_nh = list(A), list(b)
        # holonomic constraints phi(q, t) = 0 join as their rates Phi q' + phi_t = 0 (the
        # reduction keeps those; phi = 0 itself is an invariant of the reduced model)
        hol = eom.holonomic
        self._invariants = list(hol.phi) if hol else []
        self._A = ([list(row) for row in hol.Phi] if hol else []) + self._A_nh
        self._b = ([table.diff(p, table.time) for p in hol.phi] if hol else []) + self._b_nh
        self._multiplier_names = ([str(lam) for lam in hol.multipliers] if hol else []) + [
            *names]
        # what the errors call the constraints (the user may have given no nonholonomic one)
        self._kind = ("nonholonomic constraints" if not hol else
                      "constraints" if not self._A_nh else
                      "constraints (holonomic and nonholonomic)")

    def _dependent(self, independent) -> list[int]:
        n, m = len(self.coordinates), len(self._A)
        A = self._A
        if independent is not None:
            names = [display_name(q) if not isinstance(q, str) else q for q in independent]
            known = [display_name(q) for q in self.coordinates]
            bad = [x for x in names if x not in known]
            if bad:
                raise ModelError(f"independent names {bad[0]!r}, not a coordinate; the "
                                 f"coordinates are {', '.join(known)}")
            if len(names) != n - m:
                raise ModelError(f"independent: {m} {self._kind} on {n} "
                                 f"coordinates leave {n - m} independent speeds, not "
                                 f"{len(names)}")
            dep = [k for k, q in enumerate(known) if q not in names]
            block = [[row[k] for k in dep] for row in A]
            for seed in range(RANDOM_TRIES):
                num = _numeric(self.table, block, seed)
                if num is not None and abs(np.linalg.det(num)) > 1e-9:
                    return dep
            raise ModelError("the constraints do not determine the velocities of "
                             f"{', '.join(known[k] for k in dep)} from the others: choose "
                             "other independent speeds")
        # the last coordinates first (contact points, listed after the angles, are the
        # usual dependent ones), greedily, by the rank at a random point
        num = None
        for seed in range(RANDOM_TRIES):
            num = _numeric(self.table, A, seed)
            if num is not None:
                break
        if num is None:
            raise ModelError("the constraint matrix could not be evaluated at any point")
        if np.linalg.matrix_rank(num) < m:
            raise ModelError(f"the {self._kind} are redundant (their matrix A has rank "
                             "below their number): remove the dependent ones")
        dep: list[int] = []
        for k in reversed(range(n)):
            if np.linalg.matrix_rank(num[:, [*dep, k]]) == len(dep) + 1:
                dep.append(k)
            if len(dep) == m:
                break
        return sorted(dep)

    def state_space(self, independent: Sequence | None = None, speeds=None, outputs=None,
                    multipliers: bool | None = None) -> StateSpace:
        """The reduced model, states the coordinates and n - m speeds.

        independent: the coordinates whose velocities are the speeds (default: chosen from
        the last coordinates back, nonsingular at a random point). speeds: instead, a dict
        name -> expression linear in the velocities (Kane's generalized speeds, u = W q' +
        w), for when no subset of the velocities is independent along the whole motion (a
        sled's forward speed: its x' alone fails where it moves along y); then [A; W] must
        be nonsingular. ``multipliers`` adds the constraint forces lambda_k as outputs
        (after ``outputs``, or after the states when none are given): the holonomic
        constraints' first, under their own names (lambda1, ...), then lambda_0, ...
        They hold the accelerations solved symbolically, and may grow past what compiles
        (a rolling disc's: 876,000 operations): True insists (and refuses those by name),
        None (the default) adds them when they fit and otherwise leaves them out with a
        :class:`~dynsim.core.errors.ModelWarning`, False leaves them out.

        Holonomic constraints phi(q, t) = 0 of the Lagrangian join the reduction as their
        rates Phi q' + dphi/dt = 0; phi = 0 is then an invariant of the model, which a
        simulation's initial state must satisfy (see :mod:`dynsim.contract.invariants`)."""
        table, qs = self.table, self.coordinates
        n, m = len(qs), len(self._A)
        k = n - m
        zero, one = table.sympify(0), table.sympify(1)
        if speeds is not None:
            if independent is not None:
                raise ModelError("give independent= or speeds=, not both")
            Tm, c, u, u_user = self._by_speeds(dict(speeds))
            u_rates = [None] * k
        else:
            dep = self._dependent(independent)
            Tm, c, ind = self._by_subset(dep)
            u = [table.v[j] for j in ind]
            u_user = [qs[j].diff(t) for j in ind]
            u_rates = [table.a[j] for j in ind]
        qdot = [sum((Tm[i][j] * u[j] for j in range(k) if nonzero(Tm[i][j])), zero) + c[i]
                for i in range(n)]
        E_u, phi_u, Tdot = _reduce(table, Tm, c, u, qdot, self.unconstrained)
        rows = [{i: one} for i in range(n)]
        rows += [{n + j: e for j, e in enumerate(row) if nonzero(e)} for row in E_u]
        E = SparseRows(rows, n + k, zero)
        states = [*qs, *u_user]
        xs, rates = [*table.x, *u], [*table.v, *u_rates]
        phi = [*qdot, *phi_u]
        if multipliers or multipliers is None:
            outputs = self._with_multipliers(outputs, E_u, phi_u, Tdot, Tm, qdot,
                                             states, xs, insist=bool(multipliers))
        # phi = 0 and its velocity form Phi q' + phi_t (0 by construction along q' = T u + c;
        # the invariants' convention is positions, then velocities)
        hol = self.unconstrained.holonomic
        rates_form = [sum((e * qdot[j] for j, e in enumerate(row) if nonzero(e)), zero) + b
                      for row, b in zip(self._A[:len(self._invariants)], self._b)]
        return StateSpace._from_descriptor(table, states, xs, rates, E, phi, outputs,
                                           coordinates=qs,
                                           invariants=[*self._invariants, *rates_form]
                                           if hol else ())

    def _with_multipliers(self, outputs, E_u, phi_u, Tdot, Tm, qdot, states, xs,
                          insist: bool):
        """The outputs asked for (all states when none) and lambda = (A A^T)^-1 A (M q'' -
        F), with q'' = T u' + T' u + c' and u' solved from the reduced equations (k x k,
        k the speeds): backend expressions for the state space to adopt. Multipliers too
        large to compile are refused when ``insist``, else left out with a warning (the
        outputs as asked are returned)."""
        table = self.table
        zero = table.sympify(0)
        n, k = len(self.coordinates), len(E_u)
        if table.backend == "symengine":
            udot = list(se.DenseMatrix(E_u).LUsolve(se.DenseMatrix(k, 1, phi_u)))
        else:
            udot = list(sp.Matrix(E_u).LUsolve(sp.Matrix(phi_u)))
        qdd = [sum((Tm[i][j] * udot[j] for j in range(k) if nonzero(Tm[i][j])), zero)
               + Tdot[i] for i in range(n)]
        on = {table.v[i]: qdot[i] for i in range(n) if qdot[i] != table.v[i]}
        eom = self.unconstrained
        resid = [sum((e.subs(on) * qdd[j] for j, e in eom.backend_mass[i].items()), zero)
                 - eom.backend_forcing[i].subs(on) for i in range(n)]
        A = [[e.subs(on) for e in row] for row in self._A]
        AAt = _product(A, [list(col) for col in zip(*A)], zero)
        lam = _product(_product(_inverse(table, AAt), A, zero), [[r] for r in resid], zero)
        if outputs is None:
            kept = {state_name(s): s for s in states}
        elif isinstance(outputs, dict):
            kept = dict(outputs)
        else:
            raise ModelError("outputs: with multipliers=True give the outputs as a dict "
                             "name -> expression (the multipliers are added to it)")
        for j, name in enumerate(self._multiplier_names):
            size = se.count_ops(lam[j][0]) if table.backend == "symengine" else 0
            if size > _MULTIPLIER_OPS:
                said = (f"the constraint force {name} grows to {size:,} operations (it holds "
                        "the accelerations solved symbolically), too large to compile")
                if insist:
                    raise ModelError(f"{said}: pass multipliers=False, or compute it "
                                     "afterwards from a run as (A A^T)^-1 A (M q'' - F)")
                warnings.warn(f"{said}; the multipliers are left out of the outputs "
                              "(multipliers=False says so without this warning; compute "
                              "them from a run as (A A^T)^-1 A (M q'' - F))",
                              ModelWarning, stacklevel=4)
                return None if outputs is None else kept
        # outputs are read as the user's expressions, or kept as they are when SymEngine's:
        # a SymPy backend's own expressions (plain private symbols) go back to the user's
        if table.backend != "symengine":
            lam = [[table.to_sympy(row[0])] for row in lam]
        return {**kept, **{name: lam[j][0] for j, name in enumerate(self._multiplier_names)}}

    def _by_subset(self, dep):
        """T = [I; -A_d^-1 A_i] and c = [0; -A_d^-1 b] over the rows of the coordinates."""
        table = self.table
        n, m = len(self.coordinates), len(self._A)
        zero, one = table.sympify(0), table.sympify(1)
        ind = [k for k in range(n) if k not in dep]
        Adinv = _inverse(table, [[row[k] for k in dep] for row in self._A])
        Td = _product(Adinv, [[row[k] for k in ind] for row in self._A], zero)
        cd = _product(Adinv, [[e] for e in self._b], zero)
        Tm = [[zero] * (n - m) for _ in range(n)]
        c = [zero] * n
        for j, k in enumerate(ind):
            Tm[k][j] = one
        for r, k in enumerate(dep):
            Tm[k] = [-e for e in Td[r]]
            c[k] = -cd[r][0]
        return Tm, c, ind

    def _by_speeds(self, speeds: dict):
        """T and c of q' = T u + c for Kane's speeds u = W q' + w: [A; W] inverted exactly
        by its adjugate, each entry cancelled and, when short, simplified (:func:`_tidy`)."""
        table, qs = self.table, self.coordinates
        n, m = len(qs), len(self._A)
        if len(speeds) != n - m:
            raise ModelError(f"speeds: {m} {self._kind} on {n} coordinates leave "
                             f"{n - m} speeds, not {len(speeds)}")
        W, w = velocity_rows([(e, table.to_backend(e, f"speed {name}"))
                              for name, e in speeds.items()], table, "speed")
        for seed in range(RANDOM_TRIES):
            num = _numeric(table, self._A + W, seed)
            if num is not None:
                if abs(np.linalg.det(num)) < 1e-9:
                    raise ModelError("speeds: the constraints and the speeds do not "
                                     "determine the velocities ([A; W] is singular): choose "
                                     "speeds independent of the constraints")
                break
        u = [sp.Symbol(str(name), real=True) for name in speeds]
        ub = [table.register_symbol(s) for s in u]
        zero = table.sympify(0)
        # [A; W] q' = [-b; u - w]: q' = S^-1 [-b; u - w] = T u + c, S^-1 by its adjugate
        # in the backend (n x n, n the coordinates: small systems, the speeds are the
        # user's), each entry then cancelled in SymPy and, when short, simplified for the
        # reader (sin^2 + cos^2 of a sled); simplify on long ones costs seconds each
        Sinv = _inverse(table, self._A + W)
        rhs_c = [-e for e in self._b] + [-e for e in w]
        Tm = [[_tidy(table, Sinv[i][m + j]) for j in range(n - m)] for i in range(n)]
        c = [_tidy(table, sum((Sinv[i][r] * rhs_c[r] for r in range(n)
                               if nonzero(rhs_c[r])), zero)) for i in range(n)]
        return Tm, c, ub, u


#: A multiplier output beyond this many operations is refused (its compile would take
#: minutes and gigabytes: a unit quaternion's reaches millions).
_MULTIPLIER_OPS = 200_000

#: Entries up to this many operations (after cancel) are simplified for the reader.
_SIMPLIFY_UP_TO = 40


def _tidy(table: SymbolTable, e):
    """A backend entry of T or c cancelled (a rational function of the coordinates) and,
    when short, simplified; back in the backend."""
    plain = sp.cancel(table.to_sympy(e))
    if sp.count_ops(plain) <= _SIMPLIFY_UP_TO:
        plain = sp.simplify(plain)
    return table.to_backend(plain)


def _numeric(table: SymbolTable, rows, seed: int) -> np.ndarray | None:
    """A matrix of backend rows at a random point of the table, or None."""
    if not rows or not rows[0]:
        return np.zeros((len(rows), 0))
    flat = [e for row in rows for e in row]
    num = evaluate(flat, random_point(table, seed))
    return None if num is None else np.asarray(num, dtype=float).reshape(len(rows), -1)


def _inverse(table: SymbolTable, A):
    """The inverse of a small square backend matrix (m x m, m the number of constraints),
    by the adjugate: adj(A) / det(A), with the identity (a rolling contact's usual block)
    returned as it is."""
    m = len(A)
    zero, one = table.sympify(0), table.sympify(1)
    if all((A[i][j] == one) if i == j else not nonzero(A[i][j])
           for i in range(m) for j in range(m)):
        return [list(row) for row in A]

    def det(rows):
        if len(rows) == 1:
            return rows[0][0]
        return sum(((-1) ** j * rows[0][j] * det([r[:j] + r[j + 1:] for r in rows[1:]])
                    for j in range(len(rows)) if nonzero(rows[0][j])), zero)

    d = det(A)
    if m == 1:
        return [[one / d]]
    return [[(-1) ** (i + j) * det([r[:i] + r[i + 1:] for k, r in enumerate(A) if k != j]) / d
             for j in range(m)] for i in range(m)]


def _product(A, B, zero):
    """A B of backend matrices as lists of rows."""
    return [[sum((A[i][k] * B[k][j] for k in range(len(B)) if nonzero(A[i][k])
                  and nonzero(B[k][j])), zero) for j in range(len(B[0]))]
            for i in range(len(A))]


def _reduce(table: SymbolTable, Tm, c, u, qdot, eom):
    """E_u = T^T M T, phi_u = T^T (F - M (T' u + c')) and T' u + c', with T' and c' the
    rates along q' = T u + c (d/dt e = de/dt + sum_i de/dq_i q_i'), and M, F at q' = T u + c:
    backend rows (SymEngine: the rolling disc's in milliseconds)."""
    n, k = len(Tm), len(u)
    zero = table.sympify(0)
    x, time = table.x, table.time
    on = {table.v[i]: qdot[i] for i in range(n) if qdot[i] != table.v[i]}

    def rate(e):
        held = e.free_symbols
        out = table.diff(e, time) if time in held else zero
        for i, xi in enumerate(x):
            if xi in held:
                out += table.diff(e, xi) * qdot[i]
        return out

    Tdot = [sum((rate(Tm[i][j]) * u[j] for j in range(k) if nonzero(Tm[i][j])), zero)
            + rate(c[i]) for i in range(n)]
    M = [[eom.backend_mass[i][j] for j in range(n)] for i in range(n)]
    if on:
        M = [[e.subs(on) if nonzero(e) else e for e in row] for row in M]
    F = [f.subs(on) if on else f for f in eom.backend_forcing]
    MT = _product(M, Tm, zero)
    E_u = _product([list(col) for col in zip(*Tm)], MT, zero)
    resid = [[F[i] - sum((M[i][j] * Tdot[j] for j in range(n) if nonzero(M[i][j])), zero)]
             for i in range(n)]
    phi_u = [r[0] for r in _product([list(col) for col in zip(*Tm)], resid, zero)]
    return E_u, phi_u, Tdot


__all__ = ["VelocityReduction", "velocity_rows"]
