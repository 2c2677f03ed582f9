"""EquationsOfMotion: the one output contract of every way of describing a system.

Whatever the description (energies, free-body diagrams, a network of parts), the result is

    M(q, q', t) q'' = F(q, q', u, t) + Phi(q, t)^T lambda,      Phi q'' = -gamma(q, q', t),

with M the mass matrix, F the forcing, and, when holonomic constraints phi(q, t) = 0 are
present, Phi = dphi/dq, gamma the remaining terms of phi'' and lambda the multipliers
(reaction forces). The backend (SymEngine) expressions are kept; SymPy forms are built on
first access.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from itertools import combinations

import numpy as np
import sympy as sp

from ..contract.model import state_name
from ..contract.units import UnitsCheck, check_units
from ..core.algebra import SymbolTable, display_name
from ..core.errors import ModelError
from ..core.printing import Printable, equations_latex, equations_text, text
from ..core.progress import stage
from ..core.random_checks import RANDOM_TRIES, inconclusive, shared_point, surface_points
from ..core.sparse import SparseRows
from ..core.symbols import is_coordinate, t
from .reduction import VelocityReduction
from .statespace import StateSpace


@dataclass(frozen=True)
class Constraints:
    """Holonomic constraints phi = 0 in backend form (see the module docstring)."""

    phi: list
    Phi: list
    gamma: list
    multipliers: list
    backend_multipliers: list


class EquationsOfMotion(Printable):
    """Equations of motion in mass-matrix form, with their provenance.

    Attributes: ``coordinates``; ``mass_matrix`` M and ``forcing`` F (SymPy matrices with
    M q'' = F); ``equations`` (one SymPy Eq per coordinate); ``multipliers`` when constrained.
    """

    def __init__(
        self,
        table: SymbolTable,
        coordinates: Sequence,
        M,
        F,
        lhs=None,
        rhs=None,
        constraints: Constraints | None = None,
        energies=None,
        method: str = "Lagrange",
        user_equations=None,
    ):
        self.table = table
        self.coordinates = list(coordinates)
        # M by its nonzero entries (a network's is mostly zeros; a dense list is converted)
        self._M, self._F = SparseRows.from_dense(M, table.sympify(0)), F
        self._lhs, self._rhs = lhs, rhs
        self._constraints = constraints
        self._energies = energies
        self.method = method
        self._user_equations = user_equations
        self._eliminated: dict = {}  # dependent coordinate -> expression (see state_space)

    # -- the backend forms (for the stages that build on them) ----------------------------
    @property
    def backend_mass(self) -> SparseRows:
        """M of M q'' = F by its nonzero entries (row i: column -> entry), over the backend
        symbols of :attr:`table` (``table.x``, ``table.v``, ``table.a`` for q, q', q''):
        the form the state space, the reduction to independent speeds and a network's
        driven coordinates build on, with no conversion to SymPy."""
        return self._M

    @property
    def backend_forcing(self) -> list:
        """F of M q'' = F, one backend expression per coordinate (see :attr:`backend_mass`)."""
        return list(self._F)

    # -- SymPy forms ----------------------------------------------------------------------
    @cached_property
    def mass_matrix(self) -> sp.Matrix:
        M, n = self._M, len(self._M)
        if all(M[j][i] == e for i, j, e in M.entries()):
            # Symmetric (always, from energies): convert one triangle.
            out = sp.zeros(n, n)
            for i, j, e in M.entries():
                if j >= i:
                    out[i, j] = out[j, i] = self.table.to_sympy(e)
            return out
        return self.table.matrix_to_sympy(M)

    @cached_property
    def forcing(self) -> sp.Matrix:
        return sp.Matrix([self.table.to_sympy(e) for e in self._F])

    @property
    def multipliers(self) -> list:
        return list(self._constraints.multipliers) if self._constraints else []

    @property
    def holonomic(self) -> Constraints | None:
        """The holonomic constraints in backend form (phi, Phi, gamma, multipliers), or
        None: for a describer that extends them (nonholonomic reduction)."""
        return self._constraints

    @cached_property
    def constraint_jacobian(self) -> sp.Matrix:
        """Phi = dphi/dq, one row per constraint (empty when unconstrained)."""
        if not self._constraints:
            return sp.zeros(0, len(self.coordinates))
        return self.table.matrix_to_sympy(self._constraints.Phi)

    @cached_property
    def equations(self) -> list[sp.Eq]:
        if self._user_equations is not None:
            return list(self._user_equations)
        out = []
        for i in range(len(self.coordinates)):
            rhs = self.table.to_sympy(self._rhs[i])
            if self._constraints:
                rhs += sum(
                    lam * self.constraint_jacobian[k, i]
                    for k, lam in enumerate(self.multipliers)
                )
            out.append(sp.Eq(self.table.to_sympy(self._lhs[i]), rhs))
        return out

    @property
    def inputs(self) -> list:
        return self.table.inputs

    @property
    def parameters(self) -> list:
        return self.table.parameters

    # -- derived quantities -------------------------------------------------------------
    def accelerations(self) -> dict:
        """q'' for each coordinate, solving M q'' = F (with the constraints, if any).

        This is a symbolic solve: fine for the handful of coordinates one reads, costly for
        large systems, where the numeric paths (linearize, simulate) never form it.
        """
        a, _ = self._solve_symbolic()
        return Accelerations({q.diff(t, 2): a[i] for i, q in enumerate(self.coordinates)})

    def constraint_forces(self) -> dict:
        """Each multiplier lambda_k as an expression in states and inputs.

        lambda solves [[M, -Phi^T], [Phi, 0]] [q''; lambda] = [F; -gamma]; lambda_k times
        dphi_k/dq_i is the reaction along q_i that Lagrange's equations leave out.
        """
        if not self._constraints:
            raise ModelError("this system has no constraints, so there are no constraint forces")
        _, lam = self._solve_symbolic()
        return dict(zip(self.multipliers, lam, strict=True))

    def _solve_symbolic(self):
        n = len(self.coordinates)
        M, F = self.mass_matrix, self.forcing
        missing = [display_name(self.coordinates[j]) for j in range(n) if not any(M[:, j])]
        if self._constraints:
            Phi = self.constraint_jacobian
            gamma = sp.Matrix([self.table.to_sympy(g) for g in self._constraints.gamma])
            m = Phi.rows
            A = sp.Matrix(sp.BlockMatrix([[M, -Phi.T], [Phi, sp.zeros(m, m)]]))
            b = sp.Matrix.vstack(F, -gamma)
        else:
            if missing:
                raise ModelError(
                    f"coordinate(s) {', '.join(missing)} have no inertia, so they have no "
                    "acceleration of their own; use .state_space(), which makes them "
                    "first-order or algebraic states"
                )
            A, b = M, F
        try:
            sol = A.LUsolve(b)
        except (ValueError, ZeroDivisionError) as exc:
            raise ModelError(f"the equations do not determine the accelerations: {exc}") from exc
        # a common denominator is worth its cost only for the smallest systems
        sol = sol.applyfunc(sp.cancel) if A.rows <= 2 else sol
        return list(sol[:n]), list(sol[n:])

    def energy(self) -> sp.Expr:
        """Total mechanical energy E = T + V (known when the system was stated by energies)."""
        if self._energies is None:
            raise ModelError(
                f"the energy is not known for equations stated by {self.method}'s method: "
                "describe the system with ds.Lagrangian(T, V, ...) to have it"
            )
        T, V = self._energies
        return self.table.to_sympy(T) + self.table.to_sympy(V)

    def same_dynamics(self, other: EquationsOfMotion, points: int = 4, rtol: float = 1e-9) -> bool:
        """True when two sets of equations describe the same motion.

        Equations may differ by scaling and ordering (Newton's per free body, Lagrange's per
        coordinate), so the state derivatives are compared: both are evaluated at random
        numeric points of every parameter, state and input and solved numerically. Analytic
        expressions that agree at random points are identical with probability one.

        A model with non-smooth terms (sign, Abs, Heaviside, Min, Max, Piecewise, floor) is
        not analytic: it may differ only beyond a switching surface that no random point
        reaches (a bump stop k Max(x - 1, 0)^2). Then agreement at random points proves
        nothing, and the answer is decided otherwise: True when the symbolic difference of
        the state derivatives simplifies to zero; False at a point where they differ, the
        random ones or points on both sides of each switching surface (see
        :func:`dynsim.core.random_checks.surface_points`); else the check raises "inconclusive".
        """
        names = sorted(map(display_name, self.coordinates))
        if names != sorted(map(display_name, other.coordinates)):
            return False
        a = self.state_space()
        b = other.state_space()
        if [str(s) for s in a.states] != [str(s) for s in b.states]:
            if sorted(a.state_names) != sorted(b.state_names):
                return False

        def differ(pa, pb):
            """True or False at a point, None when it is no evidence."""
            ra, rb = a._numeric_rates(pa), b._numeric_rates(pb)
            if ra is None and rb is None:  # no evidence at this point: draw another
                return None
            if ra is None or rb is None:  # defined for one model only: not the same
                return True
            ra = dict(zip(a.state_names, ra, strict=True))
            rb = dict(zip(b.state_names, rb, strict=True))
            return any(not np.isclose(ra[k], rb[k], rtol=rtol, atol=rtol) for k in ra)

        surfaces = [m.table.to_sympy(s) for m in (a, b) for s in m.contract.switching_surfaces]
        valid = 0
        for seed in range(RANDOM_TRIES):
            if valid == points and not surfaces:
                break
            verdict = differ(*shared_point([a.table, b.table], seed))
            if verdict is None:
                continue
            if verdict:
                return False
            valid += 1
        if surfaces:
            return _same_nonsmooth(a, b, surfaces, differ)
        if valid < points:
            raise ModelError(
                f"same_dynamics() is inconclusive: the state derivatives of both models "
                f"evaluate to finite real numbers at only {valid} of {RANDOM_TRIES} random "
                f"points, fewer than the {points} needed to call them the same (states in "
                "+-[0.2, 10], parameters in [0.5, 2]); compare them with parameter values "
                "substituted, or check the expressions' domain"
            )
        return True

    # -- next stage -----------------------------------------------------------------------
    def state_space(self, outputs=None, states=None, constraints: str = "eliminate",
                    baumgarte: tuple[float, float] = (0.0, 0.0), speeds=None,
                    independent=None, multipliers: bool | None = None):
        """The first-order form x' = f(x, u, t), y = g(x, u, t); see :class:`StateSpace`.

        Default states are each coordinate and its velocity (positions first); coordinates
        without inertia become first-order or algebraic. Constrained coordinates are
        eliminated by solving the constraints, so the states are independent; where that
        is impossible (a closed chain, a point on a circle in x and y) pass
        ``constraints="multipliers"``: every coordinate stays a state and the accelerations
        come from the augmented system with phi'' = -2 alpha phi' - beta^2 phi
        (Baumgarte's stabilization, ``baumgarte=(alpha, beta)``; (0, 0) keeps phi'' = 0,
        whose drift stays at the integration tolerance over moderate spans). Such a model
        carries phi = 0 and Phi q' + phi_t = 0 as invariants of its contract: equilibria
        and trim solve them with the dynamics, linearize refuses a point off them and
        returns the linear model on the constraint manifold in independent coordinates
        (see :mod:`dynsim.contract.invariants`), and simulate refuses an initial state off them.

        ``speeds={name: expression}`` (Kane's generalized speeds, linear in the velocities)
        or ``independent=[coordinates]`` instead reduce a constrained model to that many
        speeds by projection (:mod:`dynsim.form.reduction`): every coordinate stays a state, the
        constraints' rates hold by construction, phi = 0 is an invariant, and the
        multipliers are outputs. A unit quaternion's four coordinates, say, with
        constraints=[q0**2 + q1**2 + q2**2 + q3**2 - 1], reduce to the body's three
        angular velocities (``speeds={"w1": B.w_own[0], ...}``); ``multipliers`` as in
        :meth:`dynsim.form.reduction.VelocityReduction.state_space` (by default added when
        their expressions are small enough to compile).
        """
        if speeds is not None or independent is not None:
            if not self._constraints:
                raise ModelError("speeds= and independent= reduce a constrained model; this "
                                 "one has no constraints: its velocities are independent")
            if states is not None:
                raise ModelError("with speeds= or independent= the states are the "
                                 "coordinates and the speeds: leave states= out")
            with stage(f"reduction of {len(self.coordinates)} coordinates to speeds"):
                return VelocityReduction(self, [], []).state_space(
                    independent=independent, speeds=speeds, outputs=outputs,
                    multipliers=multipliers)
        with stage(f"state space of {len(self.coordinates)} coordinates"):
            return self._state_space(outputs, states, constraints, baumgarte)

    def _state_space(self, outputs, states, constraints, baumgarte):
        self._check_some_state()
        if not self._constraints:
            return StateSpace.from_equations(self, outputs=outputs, states=states)
        if constraints == "multipliers":
            return StateSpace._from_accelerations(self, self._multiplier_accelerations(baumgarte),
                                                  outputs=outputs, states=states,
                                                  invariants=self._constraint_invariants())
        if constraints != "eliminate":
            raise ModelError(f"constraints={constraints!r}: use 'eliminate' or 'multipliers'")
        reduced = self._eliminate_constraints(states)
        return StateSpace.from_equations(
            reduced, outputs=_rewrite_outputs(outputs, reduced._eliminated, reduced.coordinates),
            states=states
        )

    def _check_some_state(self) -> None:
        """A model whose every coordinate lacks both inertia and damping has no states:
        its equations fix the coordinates algebraically (k x = F)."""
        n = len(self.coordinates)
        if self._constraints or any(True for _ in self._M.values()):
            return
        if any(f.has(v) for f in self._F for v in self.table.v):
            return
        names = ", ".join(display_name(q) for q in self.coordinates)
        raise ModelError(
            f"coordinate{'s' if n > 1 else ''} {names} have neither inertia (T) nor damping "
            "(D), so the equations fix them algebraically and the model has no states; "
            "add the kinetic energy (a mass) or dissipation (a damper) that sets their motion"
        )

    def _constraint_invariants(self) -> list:
        """phi_k(q, t) and phi_k' = sum_j Phi_kj q_j' + dphi_k/dt (backend expressions).

        With multipliers every coordinate is a state and only phi'' (Baumgarte: phi'' +
        2 alpha phi' + beta^2 phi) is imposed, so the states must start on phi = 0, phi' = 0
        and analyses must hold them there: these are the model's invariants."""
        table, c = self.table, self._constraints
        pos = list(c.phi)
        vel = [sum((row[j] * table.v[j] for j in range(len(self.coordinates))),
                   table.sympify(0)) + table.diff(p, table.time)
               for p, row in zip(c.phi, c.Phi, strict=True)]
        return pos + vel

    def _multiplier_accelerations(self, baumgarte) -> list:
        """q'' from [[M, -Phi^T], [Phi, 0]] [q''; lambda] = [F; -gamma - 2 a phi' - b^2 phi]."""
        alpha, beta = (sp.sympify(v) for v in baumgarte)
        c = self._constraints
        n, m = len(self.coordinates), len(c.phi)
        M, F = self.mass_matrix, self.forcing
        Phi = self.constraint_jacobian
        v = sp.Matrix([q.diff(t) for q in self.coordinates])
        phi = sp.Matrix([self.table.to_sympy(p) for p in c.phi])
        phidot = Phi * v + phi.diff(t)
        gamma = sp.Matrix([self.table.to_sympy(g) for g in c.gamma])
        A = sp.Matrix(sp.BlockMatrix([[M, -Phi.T], [Phi, sp.zeros(m, m)]]))
        b = sp.Matrix.vstack(F, -gamma - 2 * alpha * phidot - beta**2 * phi)
        try:
            sol = A.LUsolve(b)
        except (ValueError, ZeroDivisionError) as exc:
            raise ModelError(f"the constraints do not determine the accelerations: {exc}") \
                from exc
        return [sp.cancel(e) if n + m <= 4 else e for e in sol[:n]]

    def _eliminate_constraints(self, states=None) -> EquationsOfMotion:
        """Solve phi(q, t) = 0 for dependent coordinates q_d = h(q_i, t) and project.

        With J = dq/dq_i (identity over the independent rows, dh/dq_i over the dependent
        ones), Phi J = 0, so J^T annihilates the reactions:
        J^T M J q_i'' = J^T (F - M (J' q_i' + h_tt)), written as one substitution
        q_d = h, q_d' = dh/dt, q_d'' = d^2h/dt^2 followed by J^T (M q'' - F) = 0.
        """
        table, c = self.table, self._constraints
        n = len(self.coordinates)
        phis = [table.to_sympy(p) for p in c.phi]
        combo, sol = _dependent_coordinates(self.coordinates, phis, states)
        indep = [j for j in range(n) if j not in combo]
        new_coords = [self.coordinates[j] for j in indep]
        sub = SymbolTable(new_coords, backend=table.backend)
        mapping = _substitution(table, sub, self.coordinates, indep, combo, sol)
        resid = [
            sum((e * table.a[j] for j, e in self._M[i].items()), table.sympify(0)) - self._F[i]
            for i in range(n)
        ]
        M, F, lhs = _projected(table, sub, resid, mapping, len(indep))
        energies = None
        if self._energies is not None:
            energies = tuple(e.subs(mapping) for e in self._energies)
        reduced = EquationsOfMotion(sub, new_coords, M, F, lhs=lhs, rhs=F, energies=energies,
                                    method=self.method)
        reduced._eliminated = _eliminated(self.coordinates, combo, sol)
        return reduced

    def check_units(self, units: Mapping) -> UnitsCheck:
        """Whether every term of every equation has one dimension, given the unit of each
        parameter, coordinate and input (``units``: symbol or name -> "kg", "N*m", ...; see
        :mod:`dynsim.contract.units`). The result is truthy when all agree; its ``problems`` name
        each offending term and the coordinate whose equation holds it."""
        return check_units(self.equations, units, coordinates=self.coordinates)

    # -- presentation ---------------------------------------------------------------------
    def __str__(self) -> str:
        return equations_text(self.equations)

    def _repr_latex_(self) -> str:
        return equations_latex(self.equations)


class Accelerations(dict):
    """q'' by coordinate: keyed by q''(t), and answering for the coordinate q(t) too
    (``acc[x]`` is ``acc[x.diff(t, 2)]``); iteration and ``.subs(acc)`` see only the
    q'' keys, so substituting it into an expression replaces accelerations only."""

    def __missing__(self, key):
        key = sp.sympify(key)
        if is_coordinate(key) and key.diff(t, 2) in self.keys():
            return self[key.diff(t, 2)]
        raise KeyError(key)

    def get(self, key, default=None):
        try:
            return self[key]
        except KeyError:
            return default


def _dependent_coordinates(coordinates, phis, states) -> tuple:
    """(indices of the dependent coordinates, their solution q_d = h(q_i, t)) of the
    constraints phi = 0: the first choice of as many coordinates as constraints, from the
    last, that SymPy solves uniquely, none of them among ``states`` (those kept)."""
    n, m = len(coordinates), len(phis)
    keep_names = None
    if states is not None:
        keep_names = {_base_name(s) for s in states}
    candidates = [
        combo
        for combo in combinations(reversed(range(n)), m)
        if keep_names is None
        or not any(display_name(coordinates[j]) in keep_names for j in combo)
    ]
    solution, tried, none = None, [], 0
    for combo in candidates:
        unknowns = [coordinates[j] for j in combo]
        tried.append(", ".join(display_name(q) for q in unknowns))
        try:
            sols = sp.solve(phis, unknowns, dict=True)
        except (NotImplementedError, ValueError):
            continue
        none += not sols
        if len(sols) == 1 and all(q in sols[0] for q in unknowns):
            solution = (combo, sols[0])
            break
    if solution is None and candidates and none == len(candidates):
        raise ModelError(
            "the constraints contradict each other: "
            + ", ".join(f"{text(p)} = 0" for p in phis)
            + " have no common solution for any choice of dependent coordinates "
            f"(tried {'; '.join(tried)}); remove the constraint that is wrong"
        )
    if solution is None:
        raise ModelError(
            "the constraints could not be solved uniquely for dependent coordinates "
            f"(tried {'; '.join(tried)}): each dependent coordinate needs one explicit "
            "solution q_d = h(q_i, t). Choose independent coordinates (an angle instead "
            "of x and y on a circle), or keep every coordinate with "
            ".state_space(constraints='multipliers')"
        )
    return solution


def _substitution(table: SymbolTable, sub: SymbolTable, coordinates, indep, combo,
                  sol) -> dict:
    """Every backend symbol of the old table in the new one (``sub``, over the independent
    coordinates): the parameters, inputs and t as themselves, an independent coordinate's
    position, velocity and acceleration as its own, a dependent one's as q_d = h,
    q_d' = dh/dt and q_d'' = d^2h/dt^2 by the chain rule."""
    mapping = {}
    for user in table.atoms:
        if user in coordinates or isinstance(user, sp.Derivative) or user == t:
            continue
        mapping[table.backend_of(user)] = sub.register_symbol(user)
    mapping[table.time] = sub.time
    for k, j in enumerate(indep):
        mapping[table.x[j]] = sub.x[k]
        mapping[table.v[j]] = sub.v[k]
        mapping[table.a[j]] = sub.a[k]
    for j in combo:
        q = coordinates[j]
        h = sub.to_backend(sol[q], f"the solution for {display_name(q)}")
        hd = sum((sub.diff(h, sub.x[k]) * sub.v[k] for k in range(len(indep))),
                 sub.sympify(0))
        hd += sub.diff(h, sub.time)
        hdd = sum(
            (sub.diff(hd, sub.x[k]) * sub.v[k] + sub.diff(hd, sub.v[k]) * sub.a[k]
             for k in range(len(indep))),
            sub.sympify(0),
        ) + sub.diff(hd, sub.time)
        mapping[table.x[j]] = h
        mapping[table.v[j]] = hd
        mapping[table.a[j]] = hdd
    return mapping


def _projected(table: SymbolTable, sub: SymbolTable, resid, mapping, m: int) -> tuple:
    """(M, F, M q_i'') of J^T (M q'' - F) = 0 over the m independent coordinates, from the
    residuals M q'' - F of the old table and the substitution q_d = h (J = dq/dq_i)."""
    n = len(resid)
    resid = [r.subs(mapping) for r in resid]
    J = [[sub.diff(mapping[table.x[i]], sub.x[k]) for k in range(m)]
         for i in range(n)]
    reduced = [
        sum((J[i][k] * resid[i] for i in range(n)), sub.sympify(0)) for k in range(m)
    ]
    M = [[sub.diff(r, a) for a in sub.a] for r in reduced]
    zero = {a: 0 for a in sub.a}
    F = [-r.subs(zero) for r in reduced]
    lhs = [sum((M[k][j] * sub.a[j] for j in range(m)), sub.sympify(0))
           for k in range(m)]
    return M, F, lhs


def _eliminated(coordinates, combo, sol) -> dict:
    """The dependent coordinates in the user's terms, for outputs written in them:
    q_d'' and q_d' before q_d (they contain q_d(t))."""
    eliminated = {}
    for j in combo:
        q = coordinates[j]
        h = sol[q]
        eliminated[q.diff(t, 2)] = sp.diff(h, t, 2)
        eliminated[q.diff(t)] = sp.diff(h, t)
    for j in combo:
        eliminated[coordinates[j]] = sol[coordinates[j]]
    return eliminated


def _rewrite_outputs(outputs, eliminated: dict, remaining):
    """Outputs written in coordinates that the constraint elimination removed, rewritten in
    the remaining ones (theta2 = theta1/N: an output theta2' becomes theta1'/N)."""
    if outputs is None or not eliminated:
        return outputs
    by_name = {state_name(k): k for k in eliminated if not _is_acceleration(k)}
    kept = {}
    for q in remaining:
        kept[display_name(q)] = q
        kept[display_name(q) + "_dot"] = q.diff(t)

    def rewrite(e):
        if isinstance(e, str):
            return eliminated[by_name[e]] if e in by_name else e
        e = sp.sympify(e)
        for k, v in eliminated.items():  # accelerations and velocities first
            e = e.subs(k, v)
        return e

    if isinstance(outputs, Mapping):
        return {k: rewrite(v) for k, v in outputs.items()}
    if not any(o in by_name if isinstance(o, str) else sp.sympify(o).has(*by_name.values())
               for o in outputs):
        return outputs
    out = {}
    for o in outputs:  # a name of a state kept stays that state
        name = o if isinstance(o, str) else state_name(sp.sympify(o))
        out[name] = kept.get(o, o) if isinstance(o, str) and o not in by_name else rewrite(o)
    return out


def _is_acceleration(e) -> bool:
    return isinstance(e, sp.Derivative) and sum(c for _, c in e.variable_count) == 2


def _base_name(state) -> str:
    if isinstance(state, str):
        return state.removesuffix("_dot")
    if isinstance(state, sp.Derivative):
        return display_name(state.expr)
    return display_name(state)


def _same_nonsmooth(a: StateSpace, b: StateSpace, surfaces, differ) -> bool:
    """same_dynamics for models with switching surfaces (random points agreed): a proof
    (the symbolic difference of the state derivatives is zero), or a counterexample on
    either side of a surface, or "inconclusive"."""
    fa = dict(zip(a.state_names, a.f, strict=True))
    fb = dict(zip(b.state_names, b.f, strict=True))
    try:
        if all(sp.simplify(fa[k] - fb[k]) == 0 for k in fa):
            return True
    except Exception:  # noqa: BLE001 - simplify gives up on some Piecewise: no proof, go on
        pass
    tried = 0
    for pa, pb in surface_points([a.table, b.table], surfaces):
        tried += 1
        if differ(pa, pb):
            return False
    shown = ", ".join(sorted({str(s) for s in surfaces}))
    raise inconclusive(
        "same_dynamics()", RANDOM_TRIES + tried,
        f"the models have non-smooth terms (switching surfaces {shown} = 0), so agreement at "
        "random points does not prove them the same; their state derivatives agree at every "
        "point tried, on both sides of each surface, but their difference does not simplify "
        "to zero. Compare the expressions by hand, or write them alike")
