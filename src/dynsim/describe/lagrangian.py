"""A system described by its energies: Lagrange's equations with dissipation and constraints.

For generalized coordinates q_i with kinetic energy T(q, q', t), potential V(q, t), Rayleigh
dissipation D(q', q, t) and generalized (non-conservative, applied) forces Q_i,

    d/dt(dL/dq_i') - dL/dq_i + dD/dq_i' = Q_i + sum_k lambda_k dphi_k/dq_i,    L = T - V,

where phi_k(q, t) = 0 are holonomic constraints enforced by multipliers lambda_k. Expanding the
total time derivative of the momentum p_i = dL/dq_i',

    d/dt p_i = sum_j (dp_i/dq_j') q_j'' + sum_j (dp_i/dq_j) q_j' + dp_i/dt,

gives the mass-matrix form M(q, q', t) q'' = F(q, q', u, t) + Phi^T lambda with
M_ij = d^2 L / dq_i' dq_j' and F_i = Q_i + dL/dq_i - dD/dq_i' - sum_j (dp_i/dq_j) q_j' - dp_i/dt.
Reference: Goldstein, Classical Mechanics, ch. 1-2; Greenwood, Advanced Dynamics, ch. 2.
"""

from __future__ import annotations

import warnings
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from types import MappingProxyType

import numpy as np
import symengine as se
import sympy as sp
from sympy.core.function import AppliedUndef

from ..core.algebra import NeedsSymPy, SymbolTable, display_name, on_best_backend, user_expression
from ..core.errors import ModelError, ModelWarning
from ..core.printing import Printable, derivation_latex, derivation_text, latex, latex_name, text
from ..core.progress import stage
from ..core.random_checks import check_inertia, evaluate, random_point
from ..core.sparse import SparseRows, nonzero
from ..core.symbols import Multiplier, is_coordinate, t
from ..form.equations import Constraints, EquationsOfMotion
from .bodies import (
    Particle,
    RigidBody,
    _is_mechanics,
    energies,
    from_mechanics,
    quaternion_hint,
)
from .hamiltonian import Hamiltonian, legendre
from .noether import conserved_quantities
from .nonholonomic import NonholonomicEquations, constraint_rows


@dataclass(frozen=True)
class DerivationStep:
    """Lagrange's equation for one coordinate, term by term, as a student writes it."""

    coordinate: sp.Expr
    dL_dqdot: sp.Expr
    ddt_dL_dqdot: sp.Expr
    dL_dq: sp.Expr
    dD_dqdot: sp.Expr
    Q: sp.Expr
    equation: sp.Eq


class Derivation(Printable, tuple):
    """The steps of a Lagrangian derivation, one :class:`DerivationStep` per coordinate."""

    def __new__(cls, lagrangian: sp.Expr, steps):
        obj = super().__new__(cls, steps)
        obj.lagrangian = lagrangian
        return obj

    def __str__(self) -> str:
        return derivation_text(self.lagrangian, self)

    def _repr_latex_(self) -> str:
        return derivation_latex(self.lagrangian, self)


class Lagrangian:
    """A system stated by its energies: T, V, Rayleigh dissipation D and generalized forces.

    Parameters
    ----------
    T : kinetic energy, a SymPy expression in coordinates q(t) and velocities q(t).diff(t).
    V : potential energy V(q, t).
    D : Rayleigh dissipation function, e.g. ``c*x.diff(t)**2/2``.
    forces : generalized forces Q_i keyed by coordinate; they may depend on q, q', inputs, t.
    coordinates : the generalized coordinates; read off T, V and D (sorted by name) if omitted.
    constraints : holonomic constraints phi(q, t) = 0 (expressions meaning phi = 0).
    """

    def __init__(
        self,
        T,
        V=0,
        D=0,
        forces: Mapping | None = None,
        coordinates: Sequence | None = None,
        constraints: Sequence | None = None,
        nonholonomic: Sequence | None = None,
    ):
        T, V, D = (_energy(e, what) for e, what in
                   ((T, "the kinetic energy T"), (V, "the potential energy V"),
                    (D, "the dissipation function D")))
        forces = dict(forces or {})
        constraints = tuple(_as_expression(c) for c in (constraints or []))
        for k, c in enumerate(constraints):
            moving = sorted({display_name(d.expr) for d in c.atoms(sp.Derivative)})
            if moving:
                raise ModelError(
                    f"constraint {k + 1} ({text(c)} = 0) depends on the velocity of "
                    f"{', '.join(moving)}: constraints= takes holonomic constraints "
                    "phi(q, t) = 0 (integrate it to a relation between positions if it is "
                    "integrable); a constraint on the velocities (rolling without slipping, "
                    "a knife edge) goes to nonholonomic=[...]")
        if coordinates is None:
            coordinates = _read_coordinates(T, V, D)
            if not coordinates:
                raise ModelError(
                    "no coordinates could be read off T, V or D: write the energies in "
                    "coordinates made by ds.coordinates(...), or pass coordinates=[...]"
                )
        coordinates = tuple(_check_coordinates(coordinates))
        is_coordinate = set(coordinates)
        for key in forces:
            if key not in is_coordinate:
                raise ModelError(
                    f"forces has a key {key!r}, which is not one of the coordinates "
                    f"({', '.join(map(display_name, coordinates))}); a generalized force "
                    "is keyed by the coordinate it acts along: project a physical force F "
                    "onto q_i by virtual work, Q_i = F . dr/dq_i"
                )
        forces = {q: _energy(forces.get(q, 0), f"the generalized force on {display_name(q)}")
                  for q in coordinates}
        # The description is fixed here: the derivation is cached, so a later change
        # would leave stale equations (see __setattr__).
        object.__setattr__(self, "_description", (T, V, D, forces,
                                                  coordinates, constraints))
        nonholonomic = tuple(_as_expression(c) for c in (nonholonomic or []))
        if nonholonomic:
            # checked here, where given, in the table the derivation then uses (_derive)
            def checked(backend):
                table = SymbolTable(coordinates, backend=backend)
                return constraint_rows(nonholonomic, table), table

            rows, table = on_best_backend(checked)
            object.__setattr__(self, "_checking_table", table)
            _refuse_dependent_rows(rows[0], table)
            if len(nonholonomic) + len(constraints) >= len(coordinates):
                raise ModelError(f"{len(nonholonomic)} nonholonomic and {len(constraints)} "
                                 f"holonomic constraints on {len(coordinates)} coordinates "
                                 "leave no motion")
            _warn_substituted(T, rows[0], coordinates)
        object.__setattr__(self, "_nonholonomic", nonholonomic)
        if nonholonomic:
            object.__setattr__(self, "_nonholonomic_rows", rows)
        self._check_each_coordinate_appears()

    @classmethod
    def from_bodies(cls, bodies: Sequence, gravity=None, loads: Sequence = (),
                    coordinates: Sequence | None = None, D=0, frame=None,
                    constraints: Sequence | None = None,
                    nonholonomic: Sequence | None = None, origin=None) -> Lagrangian:
        """The Lagrangian of particles and rigid bodies in 3D (:mod:`dynsim.describe.
        bodies`): T their kinetic energies in the inertial frame (the root of their frame
        tree, or ``frame``), V from ``gravity`` (a vector, e.g. -g * N.z), the generalized
        forces of ``loads`` ((point, force) or (frame, torque) pairs), and D as given.
        sympy.physics.mechanics Particles and RigidBodies are accepted too, with its
        ReferenceFrame as ``frame`` and a fixed point as ``origin`` for gravity; their
        dynamicsymbols become dynsim coordinates of the same names, in the bodies and in
        ``constraints=``, ``nonholonomic=`` and ``D`` alike."""
        bodies = list(bodies)
        if not bodies:
            raise ModelError("from_bodies: give at least one ds.Particle or ds.RigidBody")
        if frame is None:
            first = bodies[0]
            frame = (first.frame if isinstance(first, RigidBody) else
                     first.point.position.root if isinstance(first, Particle)
                     and first.point.position is not None else None)
            if frame is None:
                raise ModelError("from_bodies: give frame=, the inertial frame")
            frame = frame.root
        T, V, _ = energies(bodies, frame, gravity, origin=origin)
        if coordinates is None:
            coordinates = _read_coordinates(T, V, D)
        else:
            coordinates = [from_mechanics(q) for q in coordinates]
        _, _, forces = energies(bodies[:0] if not _is_mechanics(frame) else bodies, frame,
                                None, loads, coordinates, origin=origin)
        if _is_mechanics(frame):
            # the constraints and D are written in the same dynamicsymbols as the bodies
            constraints = _from_mechanics_rows(constraints)
            nonholonomic = _from_mechanics_rows(nonholonomic)
            D = from_mechanics(D)
        return cls(T, V, D, forces={q: Q for q, Q in forces.items() if Q != 0},
                   coordinates=coordinates, constraints=constraints,
                   nonholonomic=nonholonomic)

    def _user(self, k: int):
        """Entry k of the description as SymPy: energies from bodies arrive as SymEngine
        expressions (see :meth:`from_bodies`) and are converted once, when read."""
        held = self.__dict__.setdefault("_as_user", {})
        if k not in held:
            e = self._description[k]
            memo: dict = {}
            if k == 3:
                held[k] = MappingProxyType({q: user_expression(f, memo) if
                                            isinstance(f, se.Basic) else f
                                            for q, f in e.items()})
            else:
                held[k] = user_expression(e, memo) if isinstance(e, se.Basic) else e
        return held[k]

    T = property(lambda self: self._user(0), doc="Kinetic energy T(q, q', t).")
    V = property(lambda self: self._user(1), doc="Potential energy V(q, t).")
    D = property(lambda self: self._user(2), doc="Rayleigh dissipation D(q', q, t).")
    forces = property(lambda self: self._user(3),
                      doc="Generalized forces Q_i by coordinate (a read-only mapping).")
    coordinates = property(lambda self: list(self._description[4]),
                           doc="The generalized coordinates (a copy).")
    constraints = property(lambda self: list(self._description[5]),
                           doc="Holonomic constraints phi(q, t) = 0 (a copy).")

    # -- presentation ---------------------------------------------------------------------
    def _rows(self, fmt) -> list[tuple[str, str]]:
        rows = [("T", fmt(self.T)), ("V", fmt(self.V))]
        if self.D != 0:
            rows.append(("D", fmt(self.D)))
        rows += [(f"Q_{display_name(q)}", fmt(Q)) for q, Q in self.forces.items() if Q != 0]
        rows += [("constraint", fmt(c) + " = 0") for c in self.constraints]
        return rows

    def __str__(self) -> str:
        return "\n".join(f"{k} = {v}" if k != "constraint" else f"{k}: {v}"
                          for k, v in self._rows(text))

    def __repr__(self) -> str:
        return (f"<Lagrangian in {', '.join(map(display_name, self.coordinates))}>\n"
                f"{self}")

    def _repr_latex_(self) -> str:
        """The energies, dissipation, generalized forces and constraints, aligned."""
        rows = []
        for k, v in self._rows(latex):
            if k == "constraint":
                rows.append(r"& " + v)
            elif k.startswith("Q_"):
                rows.append(r"Q_{" + latex_name(k[2:]) + "} &= " + v)
            else:
                rows.append(f"{k} &= {v}")
        return r"$\begin{aligned}" + r" \\ ".join(rows) + r"\end{aligned}$"

    def __setattr__(self, name, value):
        if name in _DESCRIPTION:
            raise AttributeError(
                f"Lagrangian.{name} cannot be changed: the equations are derived from the "
                "description once and cached; build a new ds.Lagrangian(T, V, D, ...) "
                "with the changed energies"
            )
        object.__setattr__(self, name, value)

    def _check_each_coordinate_appears(self) -> None:
        # one traversal per energy (not one per coordinate): the functions of time in them
        present = set()
        for e in self._description[:3]:
            present |= _functions_of_time(e)
        for q in self.coordinates:
            if q not in present:
                raise ModelError(
                    f"coordinate {display_name(q)} appears in none of T, V or D, so it has no "
                    "inertia, stiffness or damping and its motion is undetermined; remove it "
                    "from coordinates or add the energy it stores"
                )

    @cached_property
    def _derived(self):
        with stage(f"derivation of the equations of {len(self.coordinates)} coordinates"):
            return on_best_backend(self._derive)

    def _derive(self, backend: str):
        coords = self.coordinates
        table = self.__dict__.get("_checking_table")
        if table is not None and table.backend == "sympy" and backend == "symengine":
            # the nonholonomic constraints needed SymPy: so does the whole model
            raise NeedsSymPy("the nonholonomic constraints")
        if table is None or table.backend != backend:
            table = SymbolTable(coords, backend=backend)
        T, V, D, forces = self._description[:4]
        T = _to_table(table, T, "the kinetic energy T")
        V = _to_table(table, V, "the potential energy V")
        D = _to_table(table, D, "the dissipation function D")
        _refuse_rates_in_energies(table, coords, T, V, D)
        Q = _generalized_forces(table, coords, forces)
        constraints = _constraints(table, self.constraints, coords)

        x, v, a, time = table.x, table.v, table.a, table.time
        n = len(coords)
        L = T - V
        M, F, lhs, steps = [], [], [], []
        inputs = [table.backend_of(u) for u in table.inputs]
        dL, dD = _TermIndex(table, L), _TermIndex(table, D)
        index_v = {s: j for j, s in enumerate(v)}
        index_x = {s: j for j, s in enumerate(x)}
        zero = table.sympify(0)
        for i in range(n):
            p = dL.diff(v[i])
            moving = [u for u in inputs if p.has(u)]
            if moving:
                raise ModelError(
                    f"the momentum dL/d{display_name(coords[i])}' depends on input "
                    f"{table.user_of(moving[0])}, so d/dt of it needs the input's derivative, "
                    "which is not known: measure that coordinate from an inertial frame, or "
                    "make the prescribed motion a coordinate"
                )
            # the momentum holds few coordinates (energies are sums of local terms):
            # differentiate only by those it holds, O(terms) rather than O(n) per row
            held = p.free_symbols
            vj = sorted(index_v[s] for s in held if s in index_v)
            xj = sorted(index_x[s] for s in held if s in index_x)
            Mi = {j: table.diff(p, v[j]) for j in vj}
            convective = sum((table.diff(p, x[j]) * v[j] for j in xj), zero)
            convective += table.diff(p, time)
            dLdq = dL.diff(x[i])
            dDdv = dD.diff(v[i])
            M.append(Mi)  # row i of the mass matrix by its entries
            F.append(Q[i] + dLdq - dDdv - convective)
            dpdt = sum((Mi[j] * a[j] for j in vj), zero) + convective
            lhs.append(dpdt - dLdq + dDdv)
            steps.append((p, dpdt, dLdq, dDdv))
        M = SparseRows(M, n, zero)
        check_inertia(table, M, coords,
                      constraint_rows=constraints.Phi if constraints else None,
                      hint="" if constraints else quaternion_hint(coords))
        eom = EquationsOfMotion(
            table=table,
            coordinates=coords,
            M=M,
            F=F,
            lhs=lhs,
            rhs=Q,
            constraints=constraints,
            energies=(T, V),
            method="Lagrange",
        )
        return eom, steps

    nonholonomic = property(lambda self: list(self._nonholonomic),
                            doc="Nonholonomic constraints A(q, t) q' + b = 0 (a copy).")

    def equations(self) -> EquationsOfMotion | NonholonomicEquations:
        """The equations of motion M q'' = F (+ Phi^T lambda), derived once and cached;
        with nonholonomic constraints, M q'' = F + A^T lambda with A q' + b = 0
        (:class:`~dynsim.describe.nonholonomic.NonholonomicEquations`)."""
        eom = self._derived[0]
        if not self._nonholonomic:
            return eom
        held = self.__dict__.get("_nonholonomic_equations")
        if held is None:
            held = NonholonomicEquations(eom, self._nonholonomic_rows,
                                         self._checking_table)
            object.__setattr__(self, "_nonholonomic_equations", held)
        return held

    def conserved_quantities(self) -> dict[str, sp.Expr]:
        """Momenta of cyclic coordinates and the energy function h, where they are
        conserved (Noether); see :func:`conserved_quantities`."""
        if self._nonholonomic:
            raise ModelError("conserved_quantities: the nonholonomic constraints' forces do "
                             "work against the momenta Noether's theorem finds for the free "
                             "Lagrangian (a sled's x momentum is not conserved); check a "
                             "candidate along a simulated run instead")
        return conserved_quantities(self)

    def hamiltonian(self, momenta: Sequence | None = None) -> Hamiltonian:
        """The Hamiltonian by the Legendre transform: momenta p_i = dL/dq_i' (named
        p_<q> unless ``momenta`` gives their functions), H(q, p, t) = p . q' - L, and the
        dissipation and forces as generalized forces in (q, p); see
        :mod:`dynsim.describe.hamiltonian`."""
        if self.constraints or self._nonholonomic:
            raise ModelError("hamiltonian: the Lagrangian has constraints; state it in "
                             "independent coordinates (eliminate the constraints) first")
        return legendre(self.T, self.V, self.D, self.forces, self.coordinates, momenta)

    def action(self, path: Mapping, t_span, params: Mapping | None = None):
        """Hamilton's action S = int_{t0}^{t1} L(q, q', t) dt along ``path``.

        ``path`` maps each coordinate to an expression of t (then S is exact, by SymPy,
        unless params are given) or is a Trajectory holding the coordinates and their
        velocities (then S is Simpson's rule over its times, with the parameters'
        values from ``params``). Hamilton's principle: the motion makes S stationary
        among paths with the same end points."""
        t0, t1 = (0, t_span) if not isinstance(t_span, Sequence) else t_span
        L = self.T - self.V
        if isinstance(path, Mapping):
            missing = [display_name(q) for q in self.coordinates if q not in path]
            if missing:
                raise ModelError(f"action: the path gives no {', '.join(missing)}")
            rep = {}
            for q in self.coordinates:
                e = sp.sympify(path[q])
                rep[q.diff(t)] = sp.diff(e, t)
                rep[q] = e
            along = L.xreplace(rep).subs(dict(params or {}))
            if along.atoms(AppliedUndef):
                raise ModelError("action: the path leaves a coordinate unset")
            if params is None:
                return sp.integrate(along, (t, t0, t1))
            left = along.free_symbols - {t}
            if left:
                raise ModelError(f"action: give params for "
                                 f"{', '.join(sorted(map(str, left)))}")
            from scipy.integrate import quad  # (scipy.integrate on first use: import time)
            f = sp.lambdify(t, along, "math")
            return quad(f, float(t0), float(t1), epsabs=1e-13, epsrel=1e-13, limit=200)[0]
        return _action_of_trajectory(self, L, path, params)

    def derivation(self) -> Derivation:
        """Every intermediate step, per coordinate, to check a hand derivation against."""
        eom, steps = self._derived
        table = eom.table
        out = []
        A = self.equations().constraint_matrix if self._nonholonomic else None
        lam = sp.symbols(f"lambda_0:{A.rows}") if A is not None else ()
        for i, q in enumerate(self.coordinates):
            p, dpdt, dLdq, dDdv = (table.to_sympy(e) for e in steps[i])
            equation = eom.equations[i]
            if A is not None:  # the constraint forces of A q' + b = 0 on this coordinate
                equation = sp.Eq(equation.lhs, equation.rhs + sum(
                    (A[k, i] * lam[k] for k in range(A.rows)), sp.S.Zero))
            out.append(
                DerivationStep(
                    coordinate=q,
                    dL_dqdot=p,
                    ddt_dL_dqdot=dpdt,
                    dL_dq=dLdq,
                    dD_dqdot=dDdv,
                    Q=self.forces[q],
                    equation=equation,
                )
            )
        return Derivation(self.T - self.V, out)


class _TermIndex:
    """The terms of a sum by the symbols they hold: d(sum)/ds is the sum of the terms'
    derivatives that hold s, so n derivatives of an energy of O(n) local terms cost O(n),
    not O(n^2) (each would traverse the whole energy). A term c (t_1 + ... + t_m), a number
    times a sum (L = T - V holds -V so: SymEngine does not distribute the -1), is indexed
    by its own terms: its derivative is c times the sum of theirs (equal to SymEngine's
    derivative of the whole), without traversing all m of them."""

    def __init__(self, table, expr):
        self.table = table
        self.terms: dict = {}   # symbol -> the plain terms holding it
        self.scaled: dict = {}  # symbol -> {group: its inner terms holding it}
        self.coefficient: list = []
        for term in _terms(expr):
            inner = _scaled_sum(term)
            if inner is None:
                for s in term.free_symbols:
                    self.terms.setdefault(s, []).append(term)
                continue
            group = len(self.coefficient)
            self.coefficient.append(inner[0])
            for part in inner[1]:
                for s in part.free_symbols:
                    self.scaled.setdefault(s, {}).setdefault(group, []).append(part)

    def diff(self, s):
        parts = [self.table.diff(term, s) for term in self.terms.get(s, ())]
        for group, held in self.scaled.get(s, {}).items():
            inner = [self.table.diff(part, s) for part in held]
            parts.append(self.coefficient[group] * sum(inner[1:], inner[0]))
        if not parts:
            return self.table.sympify(0)
        return sum(parts[1:], parts[0])  # a few terms per symbol


def _terms(expr) -> list:
    return list(expr.args) if getattr(expr, "is_Add", False) else [expr]


def _scaled_sum(term):
    """(c, terms of the sum) for a term c (t_1 + ... + t_m) with c a number, else None."""
    args = getattr(term, "args", ())
    if (getattr(term, "is_Mul", False) and len(args) == 2 and args[0].is_Number
            and getattr(args[1], "is_Add", False)):
        return args[0], list(args[1].args)
    return None


def _action_of_trajectory(lagrangian: Lagrangian, L, res, params) -> float:
    """S by Simpson's rule over a run's times (L evaluated at its samples)."""
    from scipy.integrate import simpson  # (on first use, as in action)
    qs = lagrangian.coordinates
    names = [display_name(q) for q in qs]
    try:
        columns = [res[n] for n in names] + [res[n + "_dot"] for n in names]
    except (KeyError, ModelError) as exc:
        raise ModelError(f"action: the trajectory must hold the coordinates and their "
                         f"velocities ({', '.join(names)} and their _dot): {exc}") from None
    Xs = sp.symbols(f"_aq0:{len(qs)}")
    Vs = sp.symbols(f"_av0:{len(qs)}")
    rep = {**{q.diff(t): v for q, v in zip(qs, Vs)}, **dict(zip(qs, Xs))}
    Lx = L.xreplace(rep).subs(dict(params or {}))
    left = Lx.free_symbols - set(Xs) - set(Vs) - {t}
    if left:
        raise ModelError(f"action: give params for {', '.join(sorted(map(str, left)))}")
    f = sp.lambdify([t, *Xs, *Vs], Lx, "numpy")
    values = np.broadcast_to(f(res.t, *columns), res.t.shape)
    return float(simpson(values, x=res.t))


_NONFINITE = {sp.nan, sp.zoo, sp.oo, -sp.oo}
_DESCRIPTION = ("T", "V", "D", "forces", "coordinates", "constraints", "_description",
                "nonholonomic", "_nonholonomic")


def _energy(value, what: str) -> sp.Expr:
    """A user expression for an energy or force: a SymPy expression, finite (or the
    SymEngine expression of the kinematics, :mod:`dynsim.describe.bodies`, as it is)."""
    if isinstance(value, se.Basic):
        return value
    if value is None:
        raise ModelError(f"{what} is None: give an expression (0 if there is none)")
    try:
        e = sp.sympify(value)
    except (sp.SympifyError, TypeError) as exc:
        raise ModelError(f"{what} = {value!r} is not an expression") from exc
    if not isinstance(e, sp.Expr):
        raise ModelError(f"{what} = {value!r} is not an expression")
    if _NONFINITE & e.atoms(sp.Number):  # one traversal for the four values
        raise ModelError(
            f"{what} = {e} holds NaN or an infinity (a coefficient such as sp.nan or sp.oo); "
            "give finite coefficients or symbols"
        )
    return e


def _as_expression(c) -> sp.Expr:
    if isinstance(c, sp.Equality):
        return c.lhs - c.rhs
    return sp.sympify(c)


def _warn_substituted(T, A, coordinates) -> None:
    """Warn when T holds no velocity of a coordinate whose velocity the nonholonomic
    constraints A q' + b = 0 involve: the sign of a constraint substituted into T before
    deriving (a rolling disc's contact velocities replaced by the rolling condition). That
    model is O(1) wrong: the substitution drops the terms d/dt(dT/dq_d') of the dependent
    velocities, which the multipliers must balance (Neimark & Fufaev ch. III; sympy's
    test_lagrange.py rolling disc)."""
    held = {u.expr for u in _velocities_in(T)}
    involved = [q for j, q in enumerate(coordinates)
                if any(nonzero(row[j]) for row in A)]
    missing = [display_name(q) for q in involved if q not in held]
    if missing:
        warnings.warn(
            f"T holds no velocity of {', '.join(missing)}, which the nonholonomic "
            "constraints involve: if T was written with a constraint substituted into it "
            "(a contact velocity replaced by the rolling condition), the equations are "
            "wrong; write T in every coordinate's velocity and give the constraints as "
            "nonholonomic=[...], which the derivation applies after Lagrange's equations",
            ModelWarning, stacklevel=3)


def _velocities_in(e) -> set:
    """The velocities q'(t) a SymPy or kinematic SymEngine expression holds."""
    if not isinstance(e, se.Basic):
        return {d for d in e.atoms(sp.Derivative) if isinstance(d.expr, AppliedUndef)}
    return {u for s in e.free_symbols
            if isinstance(u := getattr(s, "user", None), sp.Derivative)}


def _functions_of_time(e) -> set:
    """The functions of time q(t) a SymPy expression holds, or a SymEngine one of the
    kinematics (through its atoms' user objects: q(t), or q'(t) for a velocity)."""
    if not isinstance(e, se.Basic):
        return e.atoms(AppliedUndef)
    out = set()
    for s in e.free_symbols:
        user = getattr(s, "user", None)
        if isinstance(user, sp.Derivative):
            user = user.expr
        if isinstance(user, AppliedUndef):
            out.add(user)
    return out


def _refuse_rates_in_energies(table: SymbolTable, coords, T, V, D) -> None:
    """Refuse an energy that holds an acceleration, or a potential that holds a velocity."""
    # by the symbols each holds: O(terms), not a traversal per coordinate
    for name, e in (("T", T), ("V", V), ("D", D)):
        held = e.free_symbols
        for i, a in enumerate(table.a):
            if a in held:
                raise ModelError(
                    f"{name} depends on the acceleration of {display_name(coords[i])}; "
                    "energies may hold only coordinates and velocities"
                )
    in_V = V.free_symbols
    for i, v in enumerate(table.v):
        if v in in_V:
            raise ModelError(
                f"the potential energy V depends on the velocity of "
                f"{display_name(coords[i])}; velocity-dependent terms belong in T "
                "(or in the generalized forces)"
            )


def _generalized_forces(table: SymbolTable, coords, forces) -> list:
    """The generalized force on each coordinate in the table; none may hold an
    acceleration."""
    Q, accelerations = [], set(table.a)
    for q in coords:
        Qi = _to_table(table, forces[q], f"the generalized force on {display_name(q)}")
        if Qi.free_symbols & accelerations:
            raise ModelError(
                f"the generalized force on {display_name(q)} depends on an acceleration; "
                "move inertial terms into the kinetic energy T"
            )
        Q.append(Qi)
    return Q


def _to_table(table: SymbolTable, e, what: str):
    """An energy or force in the table's backend: adopted when it is the kinematics'
    SymEngine expression, converted (term by term for a long sum) when it is SymPy."""
    if isinstance(e, se.Basic):
        return table.adopt(e, what)
    return table.sum_to_backend(e, what)


def _read_coordinates(*exprs) -> list:
    found = set()
    for e in exprs:
        found |= {f for f in _functions_of_time(e) if is_coordinate(f)}
    return sorted(found, key=display_name)


def _check_coordinates(coordinates) -> list:
    coords = list(coordinates)
    for q in coords:
        if not is_coordinate(q):
            raise ModelError(
                f"{q!r} is not a coordinate: make coordinates with ds.coordinates('x theta'), "
                "which gives functions of time x(t), theta(t)"
            )
    names = Counter(display_name(q) for q in coords)
    dup = {n for n, k in names.items() if k > 1}
    if dup:
        raise ModelError(f"coordinate {sorted(dup)[0]} is listed twice")
    return coords


def _constraints(table: SymbolTable, exprs, coords) -> Constraints | None:
    """Holonomic constraints phi(q, t) = 0 and their second time derivative.

    phi'' = Phi q'' + gamma with Phi = dphi/dq and gamma = d(phi')/dq q' + d(phi')/dt, so the
    accelerations obey Phi q'' = -gamma.
    """
    if not exprs:
        return None
    x, v, time = table.x, table.v, table.time
    n = len(coords)
    Phi, gamma, phis = [], [], []
    for k, c in enumerate(exprs):
        phi = table.to_backend(c, f"constraint {k + 1}")
        moving = [display_name(coords[i]) for i in range(n)
                  if phi.has(v[i]) or phi.has(table.a[i])]
        if moving:
            raise ModelError(
                f"constraint {k + 1} ({text(c)} = 0) depends on the velocity of "
                f"{', '.join(moving)}; constraints= takes holonomic constraints phi(q, t) "
                "= 0 (integrate it if it is integrable); a constraint on the velocities goes "
                "to nonholonomic=[...]"
            )
        row = [table.diff(phi, x[j]) for j in range(n)]
        if all(e == 0 for e in row):
            raise ModelError(
                f"constraint {k + 1} ({c} = 0) does not involve any coordinate"
            )
        phidot = sum((row[j] * v[j] for j in range(n)), table.sympify(0)) + table.diff(phi, time)
        g = sum((table.diff(phidot, x[j]) * v[j] for j in range(n)), table.sympify(0))
        g += table.diff(phidot, time)
        phis.append(phi)
        Phi.append(row)
        gamma.append(g)
    lambdas = [Multiplier(f"lambda{k + 1}") for k in range(len(exprs))]
    backend_lambdas = [table.register_symbol(lam) for lam in lambdas]
    return Constraints(phi=phis, Phi=Phi, gamma=gamma, multipliers=lambdas,
                       backend_multipliers=backend_lambdas)


__all__ = ["Lagrangian", "Derivation", "DerivationStep"]


def _from_mechanics_rows(rows):
    """Constraint rows written in sympy.physics.mechanics' dynamicsymbols, in dynsim's
    coordinates (each row an expression, or an Eq between two)."""
    if rows is None:
        return None
    return [from_mechanics(r) if isinstance(r, sp.Basic | int | float) else r
            for r in rows]


def _refuse_dependent_rows(A, table) -> None:
    """Refuse nonholonomic constraints A q' + b = 0 whose rows are linearly dependent at
    two random points (so for all q but a thin set): one is a combination of the others,
    and the reduction would count a constraint that removes no motion."""
    if len(A) < 2:
        return
    n = len(A[0])
    found = []
    for seed in range(6):
        vals = evaluate([e for row in A for e in row], random_point(table, seed))
        if vals is None:
            continue
        M = np.asarray(vals, dtype=float).reshape(len(A), n)
        scale = max(float(np.abs(M).max(initial=0.0)), 1e-300)
        kept, dependent = [], None
        for k in range(len(A)):
            trial = M[[*kept, k]]
            if np.linalg.matrix_rank(trial, tol=1e-9 * scale) == len(kept) + 1:
                kept.append(k)
            else:
                c = np.linalg.lstsq(M[kept].T, M[k], rcond=None)[0] if kept else []
                dependent = (k, [j for j, cj in zip(kept, c, strict=True)
                                 if abs(cj) > 1e-9])
                break
        if dependent is None:
            return  # independent at a point: independent
        found.append(dependent)
        if len(found) == 2:
            break
    if len(found) < 2 or found[0] != found[1]:
        return
    k, others = found[0]
    rest = [j + 1 for j in others]
    named = " and ".join([", ".join(map(str, rest)), str(k + 1)]) if rest else str(k + 1)
    combo = (f"constraint {k + 1} is a combination of constraint"
             f"{'s' if len(rest) > 1 else ''} {', '.join(map(str, rest))}" if rest
             else f"constraint {k + 1} has no velocity in it")
    raise ModelError(
        f"nonholonomic constraints {named} are dependent: {combo} (their rows of velocity "
        "coefficients are linearly dependent: redundant), so together they remove fewer "
        f"motions than they count; give independent constraints only (drop constraint "
        f"{k + 1})")
