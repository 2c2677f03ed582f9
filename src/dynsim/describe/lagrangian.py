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

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property

import sympy as sp

from ..algebra import SymbolTable, display_name, on_best_backend
from ..equations import Constraints, EquationsOfMotion, check_inertia
from ..errors import ModelError
from ..printing import Printable, derivation_latex, derivation_text, text
from ..symbols import Multiplier, is_coordinate, t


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
    ):
        self.T, self.V, self.D = (sp.sympify(e) for e in (T, V, D))
        forces = dict(forces or {})
        constraints = [_as_expression(c) for c in (constraints or [])]
        if coordinates is None:
            coordinates = _read_coordinates(self.T, self.V, self.D)
            if not coordinates:
                raise ModelError(
                    "no coordinates could be read off T, V or D: write the energies in "
                    "coordinates made by ds.coordinates(...), or pass coordinates=[...]"
                )
        self.coordinates = _check_coordinates(coordinates)
        for key in forces:
            if key not in self.coordinates:
                raise ModelError(
                    f"forces has a key {key!r}, which is not one of the coordinates "
                    f"({', '.join(map(display_name, self.coordinates))}); a generalized force "
                    "is keyed by the coordinate it acts along: project a physical force F "
                    "onto q_i by virtual work, Q_i = F . dr/dq_i"
                )
        self.forces = {q: sp.sympify(forces.get(q, 0)) for q in self.coordinates}
        self.constraints = constraints
        self._check_each_coordinate_appears()

    def _check_each_coordinate_appears(self) -> None:
        energies = self.T + self.V + self.D
        for q in self.coordinates:
            if not energies.has(q):
                raise ModelError(
                    f"coordinate {display_name(q)} appears in none of T, V or D, so it has no "
                    "inertia, stiffness or damping and its motion is undetermined; remove it "
                    "from coordinates or add the energy it stores"
                )

    @cached_property
    def _derived(self):
        return on_best_backend(self._derive)

    def _derive(self, backend: str):
        coords = self.coordinates
        table = SymbolTable(coords, backend=backend)
        T = table.to_backend(self.T, "the kinetic energy T")
        V = table.to_backend(self.V, "the potential energy V")
        D = table.to_backend(self.D, "the dissipation function D")
        for name, e in (("T", T), ("V", V), ("D", D)):
            for i, a in enumerate(table.a):
                if e.has(a):
                    raise ModelError(
                        f"{name} depends on the acceleration of {display_name(coords[i])}; "
                        "energies may hold only coordinates and velocities"
                    )
        for i, v in enumerate(table.v):
            if V.has(v):
                raise ModelError(
                    f"the potential energy V depends on the velocity of "
                    f"{display_name(coords[i])}; velocity-dependent terms belong in T "
                    "(or in the generalized forces)"
                )
        Q = []
        for q in coords:
            Qi = table.to_backend(self.forces[q], f"the generalized force on {display_name(q)}")
            if any(Qi.has(a) for a in table.a):
                raise ModelError(
                    f"the generalized force on {display_name(q)} depends on an acceleration; "
                    "move inertial terms into the kinetic energy T"
                )
            Q.append(Qi)
        constraints = _constraints(table, self.constraints, coords)

        x, v, a, time = table.x, table.v, table.a, table.time
        n = len(coords)
        L = T - V
        M, F, lhs, steps = [], [], [], []
        inputs = [table.backend_of(u) for u in table.inputs]
        for i in range(n):
            p = table.diff(L, v[i])
            moving = [u for u in inputs if p.has(u)]
            if moving:
                raise ModelError(
                    f"the momentum dL/d{display_name(coords[i])}' depends on input "
                    f"{table.user_of(moving[0])}, so d/dt of it needs the input's derivative, "
                    "which is not known: measure that coordinate from an inertial frame, or "
                    "make the prescribed motion a coordinate"
                )
            Mi = [table.diff(p, v[j]) for j in range(n)]
            convective = sum((table.diff(p, x[j]) * v[j] for j in range(n)), table.sympify(0))
            convective += table.diff(p, time)
            dLdq = table.diff(L, x[i])
            dDdv = table.diff(D, v[i])
            M.append(Mi)
            F.append(Q[i] + dLdq - dDdv - convective)
            dpdt = sum((Mi[j] * a[j] for j in range(n)), table.sympify(0)) + convective
            lhs.append(dpdt - dLdq + dDdv)
            steps.append((p, dpdt, dLdq, dDdv))
        check_inertia(table, M, coords)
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

    def equations(self) -> EquationsOfMotion:
        """The equations of motion M q'' = F (+ Phi^T lambda), derived once and cached."""
        return self._derived[0]

    def conserved_quantities(self) -> dict[str, sp.Expr]:
        """Momenta of cyclic coordinates and the energy function h, where they are
        conserved (Noether); see :func:`conserved_quantities`."""
        return conserved_quantities(self)

    def derivation(self) -> Derivation:
        """Every intermediate step, per coordinate, to check a hand derivation against."""
        eom, steps = self._derived
        table = eom.table
        out = []
        for i, q in enumerate(self.coordinates):
            p, dpdt, dLdq, dDdv = (table.to_sympy(e) for e in steps[i])
            out.append(
                DerivationStep(
                    coordinate=q,
                    dL_dqdot=p,
                    ddt_dL_dqdot=dpdt,
                    dL_dq=dLdq,
                    dD_dqdot=dDdv,
                    Q=self.forces[q],
                    equation=eom.equations[i],
                )
            )
        return Derivation(self.T - self.V, out)


def conserved_quantities(lagrangian: Lagrangian) -> dict[str, sp.Expr]:
    """First integrals by Noether's theorem, for an unconstrained system.

    A cyclic coordinate q_i (L, D and every Q free of q_i, and Q_i = 0) conserves its
    momentum p_i = dL/dq_i'; a Lagrangian without explicit time and with no dissipation
    or applied forces conserves the energy function h = sum q' dL/dq' - L (T + V when
    T is quadratic in the velocities). Goldstein, Classical Mechanics, sec. 2.6-2.7.
    """
    L = lagrangian.T - lagrangian.V
    out = {}
    forces = lagrangian.forces
    free_of_forces = all(f == 0 for f in forces.values())
    for q in lagrangian.coordinates:
        if lagrangian.constraints:
            break
        others = L + lagrangian.D + sum(forces.values(), sp.S.Zero)
        if not others.subs(q.diff(t), sp.Dummy()).has(q) and forces[q] == 0:
            out[f"p_{display_name(q)}"] = sp.diff(L, q.diff(t))
    frozen = {}
    for q in lagrangian.coordinates:  # derivatives first: they contain q(t)
        frozen[q.diff(t)] = sp.Dummy()
        frozen[q] = sp.Dummy()
    explicit_time = L.xreplace(frozen).has(t)
    if free_of_forces and lagrangian.D == 0 and not explicit_time and not lagrangian.constraints:
        h = sum((q.diff(t) * sp.diff(L, q.diff(t)) for q in lagrangian.coordinates), sp.S.Zero)
        out["h"] = sp.expand(h - L)
    return out


def _as_expression(c) -> sp.Expr:
    if isinstance(c, sp.Equality):
        return c.lhs - c.rhs
    return sp.sympify(c)


def _read_coordinates(*exprs) -> list:
    found = set()
    for e in exprs:
        found |= {f for f in e.atoms(sp.Function) if is_coordinate(f)}
    return sorted(found, key=display_name)


def _check_coordinates(coordinates) -> list:
    coords = list(coordinates)
    for q in coords:
        if not is_coordinate(q):
            raise ModelError(
                f"{q!r} is not a coordinate: make coordinates with ds.coordinates('x theta'), "
                "which gives functions of time x(t), theta(t)"
            )
    names = [display_name(q) for q in coords]
    dup = {n for n in names if names.count(n) > 1}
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
                f"{', '.join(moving)}; only holonomic constraints phi(q, t) = 0 are "
                "supported: integrate it to a relation between positions if it is integrable"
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
