"""Nonholonomic constraints: constraints linear in the velocities that are not the time
derivative of any position constraint (rolling without slipping, a knife edge).

With m constraints A(q, t) q' + b(q, t) = 0 on n coordinates, Lagrange's equations take
multipliers, M(q) q'' = F(q, q', t) + A^T lambda, and the motion keeps A q' + b = 0. The
state is reduced to n - m independent speeds u (a subset of the velocities whose columns of
A leave a nonsingular block A_d for the others): the dependent velocities are
q'_d = -A_d^-1 (A_i u + b), so q' = T(q, t) u + c(q, t) with T = [I; -A_d^-1 A_i] and
c = [0; -A_d^-1 b]. Projecting the equations on T (T^T A^T = 0 removes the multipliers,
the d'Alembert-Lagrange principle) gives the reduced equations

    (T^T M T) u' = T^T (F - M (T' u + c')),

with T' and c' their derivatives along the motion, and the multipliers (the constraint
forces) from A^T lambda = M q'' - F, lambda = (A A^T)^-1 A (M q'' - F) (Neimark & Fufaev,
*Dynamics of Nonholonomic Systems*, ch. III; Kane & Levinson ch. 4). The states are the
coordinates and the independent velocities; the state space is a descriptor model, solved
numerically (A_d is inverted symbolically: it is m x m, the number of constraints).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import symengine as se
import sympy as sp
from sympy.core.function import AppliedUndef

from ..algebra import display_name
from ..errors import ModelError
from ..printing import Printable, latex, text
from ..sampling import RANDOM_TRIES
from ..statespace import StateSpace
from ..symbols import t


def constraint_rows(constraints: Sequence, coordinates: Sequence):
    """(A, b) of constraints A q' + b = 0, each checked linear in the velocities."""
    vel = [q.diff(t) for q in coordinates]
    acc = {q.diff(t, 2) for q in coordinates}
    V = sp.symbols(f"_nv0:{len(vel)}")  # (d/dv of a symbol: SymPy's diff by a Derivative
    to_v, from_v = dict(zip(vel, V)), dict(zip(V, vel))  # is far slower)
    rows, rhs = [], []
    for c in constraints:
        c = sp.sympify(c.lhs - c.rhs if isinstance(c, sp.Equality) else c)
        if c.atoms(sp.Derivative) & acc:
            raise ModelError(f"the nonholonomic constraint {text(c)} = 0 holds accelerations")
        cv = c.xreplace(to_v)
        if cv.atoms(sp.Derivative):
            raise ModelError(f"the nonholonomic constraint {text(c)} = 0 holds velocities of "
                             "something that is not a coordinate")
        # SymEngine's diff (a rolling condition is a long expression), over plain symbols
        # that come back to the user's coordinates and parameters by name
        Qs = sp.symbols(f"_nc0:{len(coordinates)}")
        cq = cv.xreplace(dict(zip(coordinates, Qs)))
        if cq.atoms(AppliedUndef):
            raise ModelError(f"the nonholonomic constraint {text(c)} = 0 holds a function of "
                             "time that is not a coordinate")
        back = {sp.Symbol(x.name): x for x in cq.free_symbols}
        back.update({sp.Symbol(x.name): q for x, q in zip(Qs, coordinates)})
        ce = se.sympify(cq)
        row = [sp.sympify(se.diff(ce, se.Symbol(v.name))).xreplace(back) for v in V]
        if any(r.free_symbols & set(V) for r in row):
            raise ModelError(f"the nonholonomic constraint {text(c)} = 0 is not linear in the "
                             "velocities: a nonholonomic constraint is A(q, t) q' + b(q, t) = 0")
        if all(r == 0 for r in row):
            raise ModelError(f"the nonholonomic constraint {text(c)} = 0 holds no velocity: "
                             "a position constraint goes to constraints=")
        b = cv.xreplace(dict.fromkeys(V, 0))
        rows.append([r.xreplace(from_v) for r in row])
        rhs.append(b)
    return sp.Matrix(rows), sp.Matrix(rhs)


def _numeric_rank(A: sp.Matrix, seed: int) -> np.ndarray | None:
    rng = np.random.default_rng(seed)
    sub = {s: rng.uniform(0.3, 1.7) for s in A.free_symbols}
    funcs = {f: rng.uniform(-1, 1) for f in A.atoms(sp.Function)
             if isinstance(f, sp.core.function.AppliedUndef)}
    try:
        return np.array(A.xreplace(funcs).xreplace(sub).evalf(), dtype=float)
    except (TypeError, ValueError):
        return None


class NonholonomicEquations(Printable):
    """M q'' = F + A^T lambda with A q' + b = 0 (see the module docstring): ``mass_matrix``,
    ``forcing`` (of the unconstrained system), ``constraint_matrix`` A, ``constraint_rhs``
    b; ``state_space()`` reduces to independent speeds."""

    def __init__(self, M, F, A, b, coordinates, eom):
        self.mass_matrix, self.forcing = M, F
        self.constraint_matrix, self.constraint_rhs = A, b
        self.coordinates = list(coordinates)
        self.unconstrained = eom

    def _dependent(self, independent) -> list[int]:
        n, m = len(self.coordinates), self.constraint_matrix.rows
        A = self.constraint_matrix
        if independent is not None:
            names = [display_name(q) if not isinstance(q, str) else q for q in independent]
            known = [display_name(q) for q in self.coordinates]
            bad = [x for x in names if x not in known]
            if bad:
                raise ModelError(f"independent names {bad[0]!r}, not a coordinate; the "
                                 f"coordinates are {', '.join(known)}")
            if len(names) != n - m:
                raise ModelError(f"independent: {m} nonholonomic constraints on {n} "
                                 f"coordinates leave {n - m} independent speeds, not "
                                 f"{len(names)}")
            dep = [k for k, q in enumerate(known) if q not in names]
            block = A[:, dep]
            for seed in range(RANDOM_TRIES):
                num = _numeric_rank(block, seed)
                if num is not None and abs(np.linalg.det(num)) > 1e-9:
                    return dep
            raise ModelError("the constraints do not determine the velocities of "
                             f"{', '.join(known[k] for k in dep)} from the others: choose "
                             "other independent speeds")
        # the last coordinates first (contact points, listed after the angles, are the
        # usual dependent ones), greedily, by the rank at a random point
        num = None
        for seed in range(RANDOM_TRIES):
            num = _numeric_rank(A, seed)
            if num is not None:
                break
        if num is None:
            raise ModelError("the constraint matrix could not be evaluated at any point")
        if np.linalg.matrix_rank(num) < m:
            raise ModelError("the nonholonomic constraints are redundant (their matrix A has "
                             "rank below their number): remove the dependent ones")
        dep: list[int] = []
        for k in reversed(range(n)):
            if np.linalg.matrix_rank(num[:, [*dep, k]]) == len(dep) + 1:
                dep.append(k)
            if len(dep) == m:
                break
        return sorted(dep)

    def state_space(self, independent: Sequence | None = None, speeds=None, outputs=None,
                    multipliers: bool = True) -> StateSpace:
        """The reduced model, states the coordinates and n - m speeds.

        independent: the coordinates whose velocities are the speeds (default: chosen from
        the last coordinates back, nonsingular at a random point). speeds: instead, a dict
        name -> expression linear in the velocities (Kane's generalized speeds, u = W q' +
        w), for when no subset of the velocities is independent along the whole motion (a
        sled's forward speed: its x' alone fails where it moves along y); then [A; W] must
        be nonsingular. ``multipliers`` adds the constraint forces lambda_k as outputs
        (after ``outputs``, or after the states when none are given)."""
        qs = self.coordinates
        n = len(qs)
        A, M, F = self.constraint_matrix, self.mass_matrix, self.forcing
        m = A.rows
        vel = [q.diff(t) for q in qs]
        if speeds is not None:
            if independent is not None:
                raise ModelError("give independent= or speeds=, not both")
            Tm, c, u = self._by_speeds(dict(speeds))
        else:
            Tm, c, u = self._by_subset(self._dependent(independent))
        qdot = Tm * sp.Matrix(u) + c
        on = dict(zip(vel, qdot))
        E_u, phi_u, Tdot_u_cdot = _reduce(Tm, c, u, M.xreplace(on), F.xreplace(on), qs)
        k = n - m
        Fon, Mon = F.xreplace(on), M.xreplace(on)
        states = [*qs, *u]
        E = sp.zeros(n + k, n + k)
        for i in range(n):
            E[i, i] = 1
        E[n:, n:] = E_u
        phi = [*qdot, *phi_u]
        ss = StateSpace.from_implicit(E, phi, states, outputs=outputs)
        if not multipliers:
            return ss
        # A^T lambda = M q'' - F with q'' = T u' + T' u + c'
        if speeds is None:
            udot = sp.Matrix([v.diff(t) for v in u])  # (the model's own rates, in outputs)
        else:
            udot = E_u.LUsolve(phi_u)  # (a symbol state's rate: k x k, k the speeds)
        qdd = Tm * udot + Tdot_u_cdot
        lam = (A * A.T).inv() * A * (Mon * qdd - Fon)
        kept = {name: ss.outputs[name] for name in ss.output_names}
        return StateSpace.from_implicit(
            E, phi, states, outputs={**kept, **{f"lambda_{j}": lam[j] for j in range(m)}})

    def _by_subset(self, dep):
        qs, A, b = self.coordinates, self.constraint_matrix, self.constraint_rhs
        n, m = len(qs), A.rows
        ind = [k for k in range(n) if k not in dep]
        Adinv = A[:, dep].inv()  # (m x m: the number of constraints)
        # cancel, not simplify: a rational function of the angles' sines and cosines
        # (simplify's trigonometric search costs seconds on a rolling disc)
        Td = -(Adinv * A[:, ind]).applyfunc(sp.cancel)
        cd = -(Adinv * b).applyfunc(sp.cancel)
        Tm, c = sp.zeros(n, n - m), sp.zeros(n, 1)
        for j, k in enumerate(ind):
            Tm[k, j] = 1
        for r, k in enumerate(dep):
            Tm[k, :] = Td[r, :]
            c[k] = cd[r]
        return Tm, c, [qs[k].diff(t) for k in ind]

    def _by_speeds(self, speeds: dict):
        qs, A, b = self.coordinates, self.constraint_matrix, self.constraint_rhs
        n, m = len(qs), A.rows
        if len(speeds) != n - m:
            raise ModelError(f"speeds: {m} nonholonomic constraints on {n} coordinates leave "
                             f"{n - m} speeds, not {len(speeds)}")
        W, w = constraint_rows(list(speeds.values()), qs)
        S = A.col_join(W)
        for seed in range(RANDOM_TRIES):
            num = _numeric_rank(S, seed)
            if num is not None:
                if abs(np.linalg.det(num)) < 1e-9:
                    raise ModelError("speeds: the constraints and the speeds do not "
                                     "determine the velocities ([A; W] is singular): choose "
                                     "speeds independent of the constraints")
                break
        u = [sp.Symbol(str(name), real=True) for name in speeds]
        Sinv = S.inv()  # (n x n: small systems; the generalized speeds are the user's)
        sol = Sinv * (-b).col_join(sp.Matrix(u) - w)
        sol = sol.applyfunc(lambda e: sp.simplify(sp.expand(e)))
        Tm = sp.Matrix(n, n - m, lambda i, j: sp.diff(sol[i], u[j]))
        c = sol - Tm * sp.Matrix(u)
        return Tm.applyfunc(sp.simplify), c.applyfunc(sp.simplify), u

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


def _reduce(Tm, c, u, M, F, qs):
    """E_u = T^T M T, phi_u = T^T (F - M (T' u + c')) and T' u + c', with T' and c' along
    q' = T u + c. The products and derivatives run in SymEngine (the rolling disc's in
    tens of milliseconds instead of SymPy's seconds), over plain symbols, and come back to
    the user's objects by name."""
    n, k = Tm.rows, Tm.cols
    Xq = sp.symbols(f"_rq0:{n}")
    Vu = sp.symbols(f"_ru0:{k}")
    plain = {**dict(zip(u, Vu)), **dict(zip(qs, Xq))}
    originals = {}
    for e in (Tm, c, M, F):
        for sym in e.free_symbols:
            originals[sym.name] = sym

    def to_se(mat):
        return se.Matrix(mat.rows, mat.cols, [se.sympify(x.xreplace(plain)) for x in mat])

    T_, c_, M_, F_ = to_se(Tm), to_se(c), to_se(M), to_se(F)
    X_ = [se.Symbol(x.name) for x in Xq]
    V_ = se.Matrix(k, 1, [se.Symbol(v.name) for v in Vu])
    t_ = se.Symbol(t.name)
    qdot = T_ * V_ + c_

    def rate(e):
        out = se.diff(e, t_)
        for i, x in enumerate(X_):
            d = se.diff(e, x)
            if d != 0:
                out += d * qdot[i]
        return out

    Tdot = se.Matrix(n, 1, [sum((rate(T_[i, j]) * V_[j] for j in range(k)), se.Integer(0))
                            + rate(c_[i]) for i in range(n)])
    E_u = T_.T * M_ * T_
    phi_u = T_.T * (F_ - M_ * Tdot)
    back = {**{sp.Symbol(v.name): ui for v, ui in zip(Vu, u)},
            **{sp.Symbol(x.name): q for x, q in zip(Xq, qs)},
            **{sp.Symbol(name): sym for name, sym in originals.items()},
            sp.Symbol(t.name): t}

    def to_sp(mat):
        return sp.Matrix(mat.rows, mat.cols,
                         [sp.sympify(mat[i, j]).xreplace(back) for i in range(mat.rows)
                          for j in range(mat.cols)])

    return to_sp(E_u), to_sp(phi_u), to_sp(Tdot)


__all__ = ["NonholonomicEquations", "constraint_rows"]
