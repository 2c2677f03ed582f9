"""Linearization of E(x) x' = phi(x, u, t), y = g(x, u, t) about an operating point.

With f = E^{-1} phi and x0' = f(x0, u0),

    A = df/dx = E0^{-1} (dphi/dx - sum_k dE/dx_k x0' e_k^T),   B = E0^{-1} (dphi/du),
    C = dg/dx,  D = dg/du,

all evaluated at (x0, u0), in deviation variables dx = x - x0, du = u - u0, dy = y - y0.
At an equilibrium x0' = 0 and the dE/dx term vanishes; away from one the affine model
dx' = f0 + A dx + B du is returned only when asked for. E0 is solved numerically when the
parameters are numbers and exactly (over the field of rational functions) when they are
symbols: the symbolic mass matrix M(q) is never inverted.

Non-smooth terms (sign, Abs, Heaviside, Min/Max, Piecewise, floor, ceiling) are replaced,
before differentiation, by the smooth expression they equal near the point: sign(z) by the
constant sign of z there, |z| by +-z, a Piecewise by its active branch. On a switching
surface z = 0 itself the two sides give different linear models; the caller chooses one
with ``at_kink`` (the side a small step of the named states or inputs reaches).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import sympy as sp
from sympy.polys.matrices import DomainMatrix

from ..contract.invariants import TOL as _INVARIANT_TOL
from ..contract.invariants import as_float, check_point, on_manifold
from ..contract.model import contract_of, holding_events, refuse_sampled
from ..core.algebra import terms_of
from ..core.errors import EquilibriumError, ModelError
from ..core.printing import text
from ..core.sparse import SparseRows
from .equilibrium import (
    NEAR_SURFACE,
    OperatingPoint,
    check_tolerance,
    constant_value,
    contacts_of,
    fractional_power_hint,
    real_to_50_digits,
    residual_scale,
    sampled_never_real,
    surface_scale,
)
from .kinks import _directions, _localize_model
from .linear import LinearModel


def linearize(model, x0: Mapping | OperatingPoint | None = None, u0: Mapping | None = None,
              params: Mapping | None = None, affine: bool = False, t0=None,
              at_kink: Mapping | None = None, tol: float = 1e-9) -> LinearModel:
    """The linear model of ``model`` about (x0, u0).

    x0 and u0 are partial dicts (missing entries are 0) keyed by state, coordinate, velocity,
    state name or input; values are numbers or expressions in the parameters (``M*g/K``,
    the dicts of :meth:`equilibria`); an :class:`OperatingPoint` from ``trim`` may be passed
    as x0. A model with explicit time dependence is linearized at the instant ``t0``.

    (x0, u0) is an equilibrium when every row of phi(x0, u0) vanishes: exactly, when the
    point or the parameters are symbolic; numerically, when |phi_i| <= tol * S_i with S_i
    the scale of row i (see :func:`dynsim.analysis.equilibrium.residual_scale`, the rule
    ``trim`` uses too). Elsewhere linearizing is an error that shows f(x0, u0), unless
    ``affine``: then the affine model dx' = f0 + A dx + B du is returned. An exact residual
    that simplify leaves is proven zero coefficient by coefficient (see :func:`_is_zero`:
    the minimal polynomial for algebraic numbers, 50 digits for transcendental ones). The
    point must be constant (no t) and real: a value SymPy proves non-real, a number with an
    imaginary part, or an expression complex at every sampled value of its parameters is
    refused.

    Non-smooth terms are linearized on the side of their switching surface where the point
    lies (d|z| = sign(z) dz, d sign(z) = 0). A point *on* a surface (sign(v) at v = 0, the
    corner u = 1 of a saturation Min(u, 1)) has no linearization: it is an error that names
    the term and the surface, unless ``at_kink`` picks a side. ``at_kink`` maps states or
    inputs to ``"+"`` or ``"-"`` (or +1, -1): the linear model is the one valid just beside
    the point, where those variables are slightly larger ("+") or smaller ("-"); e.g.
    ``at_kink={u: "-"}`` linearizes Min(u, 1) at u = 1 on its unsaturated side (B = 1).
    A numeric point within rounding of a surface (|s| <= max(tol, sqrt(eps)) times its
    scale, the rule of ``trim``: v = -6e-33) is on it, not beside it.

    Unilateral contacts (``ds.Stop``, ``ds.Cable``, a gear's backlash, a slack pulley),
    each with its gap g(q) >= 0 and its force lambda >= 0 doing virtual work lambda dg
    (Signorini: lambda g = 0). Where every gap is open (g > 0 at the point) the force is 0
    and lambda = 0 is substituted: the linear model is the free motion's (valid while the
    gaps stay open). Where a gap is closed (g = 0, within rounding as for a surface), the
    motion is constrained (resting contact: a mass on a stop, a taut cable) and its force
    is whatever holds g = 0: that is an error naming the contact, unless ``params`` gives
    the contact's force explicitly (``params={"floor_lower": m*g}``, >= 0); then the result
    is the free-flight linearization with that constant force, which describes the motion
    only while the contact stays about to open (it ignores the constraint g = 0). A point
    with g < 0 (penetration) is an error naming the contact, and so is a symbolic gap whose
    sign the parameters' assumptions do not decide.
    """
    model = contract_of(model)
    refuse_sampled(model, "linearize")
    check_tolerance(tol, "linearize")
    x0, u0 = _given_point(x0, u0)
    xv, uv, vals, pt = _point_values(model, x0, u0, params, t0)
    _contacts_at(model, pt, vals, tol)
    _refuse_joined(model, pt)
    table = model.table
    X, U = model.x, model.u
    n, m = len(X), len(U)
    directions = _directions(model, at_kink)

    phi_m, E_m, g_m = model.phi, model.E, dict(model.outputs)
    if table.nonsmooth or table.piecewise:
        phi_m, E_m, g_m = _localize_model(model, pt, directions, tol)
    at = _AtPoint(table, pt)
    E_m = SparseRows.from_dense(E_m, at.zero)  # (a localized model's E is a dense list)
    E0 = E_m.map(at)
    phi0 = [at(p) for p in phi_m]
    Jx = at.jacobian(phi_m, X)
    Ju = at.jacobian(phi_m, U)
    _check_derivatives(table, [list(Jx.values()), list(Ju.values())],
                       "the Jacobian of the dynamics")
    numeric = _in_numbers(table, E0, Jx, Ju, phi0)
    if numeric:
        A, B, f0, off = _numeric_dynamics(model, at, E_m, (E0, phi0, Jx, Ju), phi_m, tol,
                                          affine)
        A_s, B_s = _float_matrix(A), _float_matrix(B.reshape(n, m))
    else:
        A_s, B_s, f0, off = _exact_dynamics(model, at, E_m, (E0, phi0, Jx, Ju), affine)

    C, D, y0, Cb, Db = _outputs_at(table, at, g_m, X, U)
    for what, M in (("A", A_s), ("B", B_s), ("C", C), ("D", D)):
        if M.has(sp.nan, sp.zoo, sp.oo, -sp.oo):
            raise ModelError(
                f"linearize: {what} is not finite at (x0, u0) (it holds {M}); the model is "
                "singular there (a division by zero?): choose another operating point"
            )
    keep = list(range(n))
    arrays = None
    if numeric and not model.invariants and all(_is_number(e) for e in
                                                [*Cb.values(), *Db.values()]):
        arrays = tuple(_read_only(M) for M in (A, B.reshape(n, m), _array(Cb, len(g_m), n),
                                                _array(Db, len(g_m), m)))
    if model.invariants:  # the linearization on the constraint manifold, in its coordinates
        A_s, B_s, C, D, keep, f0_red = on_manifold(model, pt, numeric, A_s, B_s, C, D, off,
                                                   f0)
        f0 = f0_red if off else f0
    return LinearModel(
        A=A_s, B=B_s, C=C, D=D,
        state_names=tuple(model.state_names[k] for k in keep),
        input_names=tuple(u.name for u in model.inputs),
        output_names=tuple(model.output_names),
        x0={model.state_names[k]: sp.sympify(xv[k]) for k in keep},
        u0={u.name: sp.sympify(v) for u, v in zip(model.inputs, uv, strict=True)},
        y0=y0,
        f0=f0,
        source_parameters=tuple(model.parameters),
        numeric_arrays=arrays,
    )


def _given_point(x0, u0) -> tuple:
    """(x0, u0) as given, an OperatingPoint unpacked; a band of rest points is refused."""
    if isinstance(x0, OperatingPoint):
        u0 = x0.u0 if u0 is None else u0
        x0 = x0.x0
    for key, v in dict(x0 or {}).items():
        if isinstance(v, sp.Set):  # a band of equilibria (stuck friction) from equilibria()
            raise ModelError(
                f"linearize: x0 of {text(key)} is the set {text(v)}, a band of rest points "
                "held by a stuck contact (see .equilibria()): give one point of it; on the "
                "stuck surface the model has no linearization (at_kink= takes a side)")
    return x0, u0


def _point_values(model, x0, u0, params, t0) -> tuple:
    """(state values, input values, parameter values, the point): the point maps every
    parameter, state, input and the time to its backend value; it is checked against the
    model's invariants and to be real."""
    table = model.table
    n_x = len(model.x)
    xv, uv = model.point(x0, u0)
    vals = model.resolve_params(params)
    pt = dict(vals)
    for x, v, name in zip(model.x, xv, model.state_names, strict=True):
        pt[x] = constant_value(table, v, f"linearize: x0 of state {name}")
    for u, v, user in zip(model.u, uv, model.inputs, strict=True):
        pt[u] = constant_value(table, v, f"linearize: u0 of input {user.name}")
    pt[table.time] = model.time_value(t0, "linearize")
    if model.invariants:  # constraints of a multiplier model: the point must satisfy them
        check_point(model, pt, "linearize", _INVARIANT_TOL)
    for k, sym in enumerate([*model.x, *model.u]):
        what = (f"x0 of state {model.state_names[k]}" if k < n_x
                else f"u0 of input {model.inputs[k - n_x].name}")
        _check_real(table.to_sympy(pt[sym].subs(vals)), what)
    return xv, uv, vals, pt


class _AtPoint:
    """Values, and derivatives only where a variable appears, of expressions at the point."""

    def __init__(self, table, pt: dict):
        self.table = table
        self.pt = pt
        self.zero = table.sympify(0)

    def __call__(self, e):
        if e.is_Number:  # most entries of a large model's matrices
            return e
        # the values of the symbols it holds only (subs with the whole point costs
        # O(model) per entry)
        return e.subs({s: self.pt[s] for s in e.free_symbols if s in self.pt})

    def jacobian(self, exprs, wrt):
        """d exprs / d wrt at the point, differentiating only where a variable appears."""
        index = {w: k for k, w in enumerate(wrt)}
        rows = []
        for e in exprs:
            row = {}
            if not e.is_Number:
                for s in e.free_symbols:
                    k = index.get(s)
                    if k is not None:
                        row[k] = self(self.table.diff(e, s))
            rows.append(row)
        return SparseRows(rows, len(wrt), self.zero)

    def mass_slopes(self, E_m: SparseRows, X) -> dict:
        """State k -> the (i, j, dE_ij/dx_k) that are not zero, at the point."""
        dE = {}
        index = {x: k for k, x in enumerate(X)}
        for i, j, e in E_m.entries():
            if not e.is_Number:
                for s in e.free_symbols:
                    if s in index:
                        dE.setdefault(index[s], []).append((i, j, self(self.table.diff(e, s))))
        return dE


def _in_numbers(table, E0, Jx, Ju, phi0) -> bool:
    """Whether to linearize in floats: every entry a number, not all of them exact."""
    # (the zeros, which sparse rows do not hold, are exact numbers: no question)
    entries = [*E0.values(), *Jx.values(), *Ju.values(),
               *(p for p in phi0 if not (p.is_Number and p.is_zero))]
    numeric = all(_is_number(e) for e in entries)
    if numeric and all(_is_exact(table.to_sympy(e)) for e in entries):
        # exact numbers (1/10**6, sqrt(2)) stay exact, so that stability() decides signs
        # exactly: as floats a slow mode beside a fast one is lost in the rounding
        numeric = False
    return numeric


def _numeric_dynamics(model, at, E_m, values, phi_m, tol, affine) -> tuple:
    """(A, B as arrays, f0 or None, off equilibrium) in floats, from the point's values
    (E0, phi0, dphi/dx, dphi/du)."""
    E0, phi0, Jx, Ju = values
    n, m = len(model.x), len(model.u)
    E0n = _array(E0, n, n)
    phi0n = np.array([as_float(p) for p in phi0])
    Jxn, Jun = _array(Jx, n, n), _array(Ju, n, m)
    off, xdot0 = _numeric_rate(model, at, E0n, phi0n, np.hstack([Jxn, Jun]), phi_m, tol)
    if off and not affine:
        _refuse_off_equilibrium(model, xdot0, numeric=True)
    dE = at.mass_slopes(E_m, model.x) if off else None
    rhs_x = Jxn.copy()
    if dE is not None:
        for k, held in dE.items():
            for i, j, d in held:
                rhs_x[i, k] -= as_float(d) * xdot0[j]
    A = _solve_with(E0n, rhs_x)
    B = _solve_with(E0n, Jun) if m else np.zeros((n, 0))
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        raise ModelError(
            "linearize: A or B is not finite at (x0, u0); the model is singular there (a "
            "division by zero?): choose another operating point")
    return A, B, (sp.Matrix(xdot0) if off else None), off


def _numeric_rate(model, at, E0n, phi0n, Jn, phi_m, tol) -> tuple:
    """(off equilibrium, x0' = E0^-1 phi0): off when a row's residual exceeds tol times its
    scale (see :func:`dynsim.analysis.equilibrium.residual_scale`); x0' = 0 on one."""
    X, U, pt = model.x, model.u, at.pt
    n = len(X)
    _check_finite(model, E0n, phi0n, Jn, phi_m)
    z = np.array([as_float(p) for p in [*(pt[x] for x in X), *(pt[u] for u in U)]])
    scale = residual_scale(np.zeros(n), Jn, z)
    off = bool(np.any(np.abs(phi0n) > tol * scale))
    if off:  # the terms' part of the scale only when the slopes' part is not enough
        terms = np.array([_term_magnitude(p, at) for p in phi_m])
        off = bool(np.any(np.abs(phi0n) > tol * residual_scale(terms, Jn, z)))
    xdot0 = np.linalg.solve(E0n, phi0n) if off else np.zeros(n)
    return off, xdot0


def _exact_dynamics(model, at, E_m, values, affine) -> tuple:
    """(A, B, f0 or None, off equilibrium) exactly, over the field of rational functions
    of the parameters, from the point's values (E0, phi0, dphi/dx, dphi/du)."""
    E0, phi0, Jx, Ju = values
    table = model.table
    n, m = len(model.x), len(model.u)
    E0s = table.matrix_to_sympy(E0)
    phi0s = sp.Matrix([table.to_sympy(p) for p in phi0])
    nonzero = [sp.S.Zero if _is_zero(p) else sp.simplify(p) for p in phi0s]
    off = any(p != 0 for p in nonzero)
    xdot0s = _solve(E0s, sp.Matrix(nonzero)) if off else sp.zeros(n, 1)
    if off and not affine:
        _refuse_off_equilibrium(model, list(xdot0s), numeric=False)
    dE = at.mass_slopes(E_m, model.x) if off else None
    rhs_x = table.matrix_to_sympy(Jx)
    if dE is not None:
        for k, held in dE.items():
            for i, j, d in held:
                rhs_x[i, k] -= table.to_sympy(d) * xdot0s[j]
    rhs = sp.Matrix.hstack(rhs_x, table.matrix_to_sympy(Ju)) if m else rhs_x
    sol = _solve(E0s, rhs)
    A_s, B_s = sol[:, :n], sol[:, n:] if m else sp.zeros(n, 0)
    return A_s, B_s, (xdot0s if off else None), off


def _refuse_off_equilibrium(model, f0, numeric: bool) -> None:
    """The error for a point that is not an equilibrium, showing f(x0, u0)."""
    shown = ", ".join(
        f"d/dt {name} = {text(v) if not numeric else f'{v:.6g}'}"
        for name, v in zip(model.state_names, f0, strict=True)
    )
    complex_rate = any(sp.sympify(v).is_real is False for v in f0)
    raise EquilibriumError(
        f"(x0, u0) is not an equilibrium: f(x0, u0) = ({shown}), not zero. Linearize at an "
        "equilibrium (see .equilibria() or .trim()), or pass affine=True for the affine "
        "model dx' = f0 + A dx + B du"
        + (fractional_power_hint(model.table, model.phi) if complex_rate else "")
    )


def _outputs_at(table, at, g_m: dict, X, U) -> tuple:
    """(C = dg/dx, D = dg/du, y0 = g, and C, D as sparse rows) at the point."""
    n, m = len(X), len(U)
    G = list(g_m.values())
    Cb = at.jacobian(G, X)
    Db = at.jacobian(G, U)
    _check_derivatives(table, [list(Cb.values()), list(Db.values())],
                       "the Jacobian of the outputs")
    C = table.matrix_to_sympy(Cb) if G else sp.zeros(0, n)
    D = table.matrix_to_sympy(Db) if G and m else sp.zeros(len(G), m)
    y0 = {name: table.to_sympy(at(g)) for name, g in g_m.items()}
    return C, D, y0, Cb, Db


def _refuse_joined(model, pt: dict) -> None:
    """Refuse a point where one of the model's own events holds (its function > 0: a switch
    closed): the joined law keeps its capacitors' voltages apart by what they were when
    it closed (d/dt (v2 - v1) = 0), a direction the jump at its closing removes, so the
    linear model would show a neutral mode the circuit does not have."""
    held = holding_events(model, pt, "linearize")
    if held:
        raise ModelError(
            f"linearize: the model's own event {held[0].label} holds at this point (where "
            f"{text(held[0].expression)} > 0), so the states it joins are one: linearize "
            "that mode's own model (net.in_mode(...).state_space()), whose states are "
            "independent")


def _read_only(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


def _solve_with(E: np.ndarray, R: np.ndarray) -> np.ndarray:
    """E^-1 R: by division when E is diagonal with no zero (unit rows and masses, the usual
    case: O(n^2) instead of an O(n^3) LU at 2000 states), else LU."""
    d = np.diagonal(E)
    if np.all(d != 0) and not np.any(E - np.diag(d)):
        return R / d[:, None]
    return np.linalg.solve(E, R)


def _float_matrix(a: np.ndarray) -> sp.Matrix:
    """A SymPy matrix of an array of floats, its zeros as the exact 0 (a large sparse
    model's A is mostly zeros: SymPy's own conversion makes a Float of every entry)."""
    rows, cols = a.shape
    if rows * cols <= 10_000:
        return sp.Matrix(rows, cols, [sp.Float(v) if v else sp.S.Zero
                                      for v in a.ravel().tolist()])
    # large: the nonzero entries set into a zero matrix (its sparse representation), O(nnz)
    # instead of a SymPy object and a domain check per entry (2 s for 2000 states)
    out = sp.zeros(rows, cols)
    for i, j in zip(*np.nonzero(a), strict=True):
        out[int(i), int(j)] = sp.Float(float(a[i, j]))
    return out


def _contacts_at(model, pt: dict, vals: dict, tol: float) -> None:
    """Decide each unilateral contact at the point (see :func:`linearize`): an open gap
    (g > 0) gets lambda = 0 in ``pt``; a closed one (g = 0) needs its force in params=;
    g < 0, or a sign that cannot be decided, is an error naming the contact."""
    table = model.table
    contacts = contacts_of(model)
    if not contacts:
        return
    user_pt = {table.user_of(k): table.to_sympy(v) for k, v in pt.items()
               if table.user_of(k) is not None}
    states = [table.user_of(x) for x in model.x]
    for h, d in contacts:
        lam = table.backend_of(h)
        gap = sp.sympify(d.gap)
        g0 = gap.xreplace(user_pt)
        state, given = _gap_state(gap, g0, user_pt, states, tol), lam in vals
        if given:
            f = table.to_sympy(vals[lam])
            if f.is_negative or (f.is_number and not f.free_symbols and bool(f < 0)):
                raise ModelError(
                    f"linearize: params gives the force of {d.part} as {text(f)}, which "
                    "pulls; a contact only pushes (force >= 0)")
        if state == "penetrating":
            raise ModelError(
                f"linearize: at (x0, u0) the gap of {d.part} is {text(sp.simplify(g0))}, "
                f"below 0 ({text(gap)} >= 0 is violated: the contact is penetrated); choose "
                "a point where it is open (gap > 0) or closed (gap = 0)")
        if state is None:
            raise ModelError(
                f"linearize: whether {d.part} is open at (x0, u0) depends on the symbols: its "
                f"gap {text(gap)} is {text(sp.simplify(g0))} there, which their assumptions "
                "do not decide to be positive, zero or negative; give numeric params=")
        if given:
            continue  # the user's constant force, open or closed: free flight with it
        if state == "open":
            pt[lam] = table.to_backend(sp.S.Zero, "a contact force")
            continue
        raise ModelError(
            f"linearize: {d.part} is closed at (x0, u0) (its gap {text(gap)} is 0): the "
            "motion is constrained there (resting contact, with the force "
            f"{h.name} >= 0 that holds the gap closed), and the free motion's linear model "
            "does not describe it. Linearize where the gap is open, or pass "
            f"params={{'{h.name}': value}} (the force, e.g. from .equilibria()) for the "
            "free-flight linearization with that constant force")


def _gap_state(gap, g0, user_pt, states, tol) -> str | None:
    """'open', 'closed' or 'penetrating' for the gap value g0 at the point, None when
    undecided; a numeric g0 within rounding of 0 (the rule of a switching surface) is
    closed."""
    g0 = sp.simplify(g0)
    if g0.is_zero:
        return "closed"
    if g0.free_symbols or not g0.is_number:
        if g0.is_positive:
            return "open"
        if g0.is_negative:
            return "penetrating"
        return None
    v = as_float(g0)
    terms = [as_float(a.xreplace(user_pt)) for a in sp.Add.make_args(sp.expand(gap))]
    grad = [as_float(sp.diff(gap, q).xreplace(user_pt)) for q in states
            if q is not None]
    at = [as_float(q.xreplace(user_pt)) for q in states if q is not None]
    if abs(v) <= max(tol, NEAR_SURFACE) * surface_scale(terms, grad, at):
        return "closed"
    return "open" if v > 0 else "penetrating"


def _check_real(v, what: str) -> None:
    """Refuse an operating point that is not real (a complex root of a cubic, say).

    Refused when SymPy proves v not real, when v is a number whose imaginary part is not 0
    at 50 digits, or when v (in the parameters) is complex at every sampled value of them
    (see :func:`dynsim.analysis.equilibrium.sampled_never_real`): evidence enough to stop,
    since the linear model of a complex point would hold I. Undecided otherwise: accepted.
    """
    if v.is_real:
        return
    why = None
    if v.is_real is False:
        why = "it is not real"
    elif v.is_number:
        if not real_to_50_digits(v):
            why = f"it is {complex(sp.N(v, 50)):.6g}, not a real number"
    elif v.has(sp.I):
        never, seen = sampled_never_real(v)
        if never:
            why = (f"it is complex at each of {seen} random values of "
                   f"{', '.join(sorted(map(str, v.free_symbols)))} within their assumptions")
    if why:
        raise ModelError(
            f"linearize: {what} is {text(v)}: {why}. An operating point must be real; take a "
            "real equilibrium (or give numeric params= to decide which roots are real)"
        )


def _is_zero(p) -> bool:
    """True when the exact residual p (in the parameters) is identically zero.

    simplify misses identities between radicals (1 + sqrt(2) + sqrt(3) - sqrt(5 + 2 sqrt(6))
    is 0). The numerator of p is taken as a polynomial in its symbols; p = 0 exactly when
    every coefficient c (a number) is 0. An algebraic c is proven 0 by its minimal
    polynomial (which is X exactly for 0). A transcendental c (pi, exp(1) inside) has no
    such proof: it is taken as 0 when, at 50 digits, |c| <= 1e-45 sum_j |c_j| over its
    terms c_j (the numeric rule for floats, at 50 digits instead of 16). Anything else
    (a coefficient that holds no number, a non-polynomial dependence) is not zero.
    """
    if p == 0 or sp.simplify(p) == 0:
        return True
    num = sp.numer(sp.together(p))
    syms = sorted(num.free_symbols, key=str)
    try:
        coeffs = sp.Poly(num, *syms).coeffs() if syms else [num]
    except sp.PolynomialError:
        return False
    X = sp.Dummy("X")
    for c in coeffs:
        if not c.is_number:
            return False
        if c.is_zero:
            continue
        if c.is_zero is False:
            return False
        if c.is_algebraic:
            try:
                if sp.minimal_polynomial(c, X) != X:
                    return False
                continue
            except (NotImplementedError, sp.PolynomialError):
                pass
        value = abs(sp.N(c, 50))
        size = sum(abs(sp.N(a, 50)) for a in sp.Add.make_args(sp.expand(c)))
        if not (value.is_number and value <= sp.Float("1e-45", 50) * size):
            return False
    return True


def _is_number(e) -> bool:
    return not e.free_symbols


def _is_exact(e) -> bool:
    """An exact algebraic number (an integer, a rational, sqrt(2)): no float, no pi."""
    return not e.has(sp.Float) and e.is_algebraic is True


def _array(rows: SparseRows, n, m) -> np.ndarray:
    return rows.scatter([as_float(e) for e in rows.values()]).reshape(n, m)


def _term_magnitude(p, at) -> float:
    """sum_j |term_j| of phi_i = sum_j term_j at the point (the scale of its rounding)."""
    terms = terms_of(p)
    return float(sum(abs(complex(at(a))) for a in terms))


def _check_finite(model, E0n, phi0n, Jn, phi) -> None:
    bad = [name for k, name in enumerate(model.state_names)
           if not (np.all(np.isfinite(E0n[k])) and np.isfinite(phi0n[k])
                   and np.all(np.isfinite(Jn[k])))]
    if bad:
        raise ModelError(
            f"linearize: the equation of {', '.join(bad)} is not finite at (x0, u0) (NaN or "
            "inf); the model is singular there (a division by zero?): choose another point"
            + fractional_power_hint(model.table, phi)
        )


def _check_derivatives(table, rows, what: str) -> None:
    """Fail closed on derivatives the backend could not take (they would print as symbols)."""
    import symengine as se

    left = set()
    for row in rows:
        for e in row:
            if e.is_Number:
                continue
            left |= set(e.atoms(sp.Derivative if isinstance(e, sp.Basic) else se.Derivative))
    if left:
        shown = ", ".join(sorted(text(table.to_sympy(d)) for d in left))
        raise ModelError(
            f"linearize: {what} holds {shown}, a derivative no rule is known for; write the "
            "function with elementary functions, or linearize by hand"
        )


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
