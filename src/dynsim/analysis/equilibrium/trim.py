"""trim: one equilibrium found numerically by least squares, with chosen states and inputs
held fixed (Stevens & Lewis, Aircraft Control and Simulation, sec. 3.6); with unilateral
contacts, the open and closed cases in turn until one meets Signorini's conditions."""

from __future__ import annotations

import itertools
from collections.abc import Mapping

import numpy as np
import sympy as sp

from ...contract.invariants import labels as constraint_labels
from ...contract.model import contract_of, key_name, refuse_sampled
from ...core.algebra import terms_of
from ...core.errors import EquilibriumError, ModelError, ParameterError
from ...core.printing import text
from .contacts import _MAX_CONTACTS, contacts_of, held_modes, refuse_given_forces
from .operating_points import OperatingPoint, _jump_rows, check_tolerance, constant_value
from .surfaces import NEAR_SURFACE, _near
from .trim_point import _lambdify, _trim_point


def _same_input(key, u) -> bool:
    return key == u or (isinstance(key, str) and key == u.name)


def trim(model, fixed: Mapping | None = None, guess: Mapping | None = None,
         params: Mapping | None = None, tol: float = 1e-9, t0=None) -> OperatingPoint:
    """One equilibrium found numerically: minimise |phi(x, u)|^2 over the unknowns.

    ``fixed`` holds states or inputs at given values (keys: state, coordinate, velocity,
    state name or input); every other state and input is solved for, starting from
    ``guess`` (0 where not given). All parameters need numeric values; a time-varying model
    is trimmed at the instant ``t0``.

    The point found is accepted when every row satisfies |phi_i| <= tol * S_i, with the
    scale S_i of :func:`residual_scale` taken at the point itself (never at the guess);
    otherwise trim raises :class:`EquilibriumError` with the smallest residual it reached.
    Non-smooth terms are differentiated as in :func:`dynsim.core.algebra.diff` (one-sided on a
    switching surface). A point within rounding of a switching surface s (|s| <=
    max(tol, sqrt(eps)) times its scale, :func:`surface_scale`) is judged on the surface
    itself: the surface becomes an equation and the rows take the functions' values on it
    (sign and Heaviside held, below; |0| = 0; the Piecewise branch whose condition holds
    with equality), since v = -6e-33 balancing with sign(v) = -1 off the surface is an
    artefact of rounding. The same on-surface solve is tried from a guess that lies on a
    surface (the smooth solve cannot move along a kink). Fixed values and guesses may be
    expressions in the parameters (F = M*g), evaluated at ``params``.

    On a surface z = 0 of sign(z) the point is judged as a Filippov equilibrium (see
    :func:`equilibria`): sign(z) there is an unknown mu in [-1, 1] (Heaviside(z) =
    (1 + mu)/2 in [0, 1]), solved with the point (bounded least squares), so friction at
    rest sticks. A guess on such a surface is tried
    there first: m x'' = F - k x - Fs sign(x') at rest holds every x with |F - k x| <= Fs,
    and a guess inside that band is returned as it is (the smooth solve, with sign(0) = 0,
    would move it to x = F/k); from outside it the point found lies in the band, at its
    edge. The point's ``stuck`` maps each sign(z) held so to its value mu (the friction as
    a fraction of its limit; |mu| = 1 at break-away). Rows not affine in the held signs
    (sign(v)^2) have no such form: EquilibriumError.

    Unilateral contacts (gap g >= 0, force lambda: see :func:`equilibria`) need no value
    in params= (a value is refused): each is open (lambda = 0) or closed (g = 0 a further
    row, lambda a further unknown). All open is tried first, then the cases with closed
    contacts, by their number (see :func:`_trim_contacts`); the first point with every
    open gap >= 0 and every closed force >= 0 (within rounding) is returned, its forces in
    ``OperatingPoint.contacts``. A point that penetrates a contact or pulls on it is never
    returned: when no case gives an admissible one, EquilibriumError says what each met.
    """
    model = contract_of(model)
    refuse_sampled(model, "trim")
    check_tolerance(tol, "trim")
    contacts = contacts_of(model)
    refuse_given_forces(model, contacts, params, "trim")
    vals = model.resolve_params(params)
    _require_values(model, params, contacts)
    time_value = model.time_value(t0, "trim")
    nx, nu = len(model.states), len(model.inputs)
    names = list(model.state_names) + [u.name for u in model.inputs]
    fixed = dict(fixed or {})
    guess = dict(guess or {})
    value = np.zeros(nx + nu)
    is_fixed = np.zeros(nx + nu, dtype=bool)
    for key, v in fixed.items():
        k = _unknown_index(model, key)
        value[k] = _number(model, vals, v, f"trim: fixed value of {names[k]}")
        is_fixed[k] = True
    for key, v in guess.items():
        k = _unknown_index(model, key)
        if is_fixed[k]:
            raise ModelError(f"{key} is both fixed and guessed; give it in one of the two")
        value[k] = _number(model, vals, v, f"trim: guess for {names[k]}")
    free = np.flatnonzero(~is_fixed)
    if free.size == 0:
        raise ModelError("trim has nothing to solve for: every state and input is fixed")
    table = model.table
    args = list(model.x) + list(model.u)
    given = {model.u[j]: sp.Float(value[nx + j]) for j in range(nu) if is_fixed[nx + j]}
    jumps = _jump_rows(model, vals, given)  # a closed switch's joined capacitors
    phi = [p.subs(vals).subs({table.time: time_value})  # with a multiplier model's
           for p in (*model.phi, *model.invariants, *jumps)]  # constraints as further rows
    row_names = [*model.state_names, *constraint_labels(model),  # phi's rows, then h's
                 *(f"the joined state {k + 1}" for k in range(len(jumps)))]
    if contacts:
        w, r, held, forces = _trim_contacts(model, contacts, args, value, is_fixed, names,
                                            row_names, phi, vals, time_value, tol)
    else:
        w, r, held = _trim_point(model, args, value, is_fixed, names, row_names, phi, vals,
                                 time_value, tol)
        forces = {}
    x0 = {model.states[k]: float(w[k]) for k in range(nx)}
    u0 = {model.inputs[k]: float(w[nx + k]) for k in range(nu)}
    return OperatingPoint(x0=x0, u0=u0, residual=r, stuck=held, contacts=forces)


def _require_values(model, params, contacts) -> None:
    """trim needs a number for every parameter except the contact forces (it finds them)."""
    given = {key_name(k) for k in (params or {})}
    forces = {h.name for h, _ in contacts}
    missing = sorted({p.name for p in model.parameters} - given - forces)
    if missing:
        modes = sorted({h.name for h in held_modes(model)} & set(missing))
        note = (f" ({', '.join(modes)}: the held output of a relay or play operator or an "
                "ideal diode's conduction, its memory; trim holds it at the value you give, "
                "high or low)" if modes else "")
        raise ParameterError(
            f"numeric values are needed for parameter(s) {', '.join(missing)}: pass "
            f"params={{...}} with a value for each{note}")


def _trim_contacts(model, contacts, args, value, is_fixed, names, row_names, phi, vals,
                   time_value, tol):
    """:func:`trim` of a model with unilateral contacts: (point, residual, held signs,
    {contact: force}).

    Each contact is open (force 0, gap g >= 0) or closed (g = 0 as a further row, its
    force lambda a further unknown, lambda >= 0): Signorini's conditions. The cases are
    tried all open first, then by the number of closed contacts (those a rejected point
    penetrated first); the first point that meets every condition, within rounding (a gap
    by the rule of a switching surface, :func:`surface_scale`; a force against the size of
    the rows' terms), is returned. A point that breaks one is never returned: when no case
    gives one, EquilibriumError names what each case ran into.
    """
    table = model.table
    n = len(contacts)
    if n > _MAX_CONTACTS:
        raise EquilibriumError(
            f"trim: the model has {n} unilateral contacts; the {2 ** n} combinations of "
            f"open and closed ones are more than the {2 ** _MAX_CONTACTS} trim tries")
    lams = [table.backend_of(h) for h, _ in contacts]
    gaps = [table.to_backend(sp.sympify(d.gap), f"the gap of {d.part}").subs(vals)
            .subs({table.time: time_value}) for _, d in contacts]
    gap_at = _lambdify(table, args, gaps)
    penetrated: set = set()
    tried: list = []
    cases = [()]
    while cases:
        closed = cases.pop(0)
        rows = [p.subs({lams[j]: 0 for j in range(n) if j not in closed}) for p in phi]
        rows += [gaps[j] for j in closed]
        unknowns = args + [lams[j] for j in closed]
        start = np.concatenate([value, np.zeros(len(closed))])
        fixed = np.concatenate([is_fixed, np.zeros(len(closed), dtype=bool)])
        label = ("every contact open" if not closed else
                 ", ".join(contacts[j][1].part for j in closed) + " closed")
        try:
            w, r, held = _trim_point(
                model, unknowns, start, fixed, names + [contacts[j][0].name for j in closed],
                row_names + [f"the gap of {contacts[j][1].part}" for j in closed], rows,
                vals, time_value, tol)
        except EquilibriumError as exc:
            tried.append(f"{label}: {exc}")
        else:
            point = w[:len(args)]
            forces, why, bad = _contact_conditions(table, contacts, args, gaps, gap_at(point),
                                                   closed, unknowns, rows, w, tol)
            if forces is not None:
                return point, r, held, forces
            tried.append(f"{label}: at the point found, {'; '.join(why)}")
            penetrated |= set(bad)
        if not closed:  # the order of the closed cases, once the free point is known
            cases = _closed_cases(n, penetrated)
    raise EquilibriumError(
        "trim found no equilibrium that meets every contact's conditions (open: force 0, "
        "gap >= 0; closed: gap 0, force >= 0): " + " | ".join(tried)
        + ". Try another guess=, or see .equilibria()")


def _contact_conditions(table, contacts, args, gaps, g, closed, unknowns, rows, w, tol):
    """({contact: force} at the point ``w`` of one case, or None when a condition breaks
    there; the conditions broken, in words; the open contacts it penetrates).

    An open gap g < 0 is a penetration unless it is within rounding of its surface; a
    closed force below -max(tol, sqrt(eps)) times the size of the rows' terms would pull."""
    n = len(contacts)
    point = w[:len(args)]
    rounding = max(tol, NEAR_SURFACE)
    bad = [j for j in range(n) if j not in closed and g[j] < 0
           and not _near(table, args, [gaps[j]], point, tol)]
    terms = [float(abs(a.subs(dict(zip(unknowns, map(float, w), strict=True)))))
             for p in rows for a in terms_of(p)]
    size = max([1.0, *terms])
    force = dict(zip(closed, w[len(args):], strict=True))
    pulls = [j for j in closed if force[j] < -rounding * size]
    if not bad and not pulls:
        forces = {contacts[j][0]: max(float(force[j]), 0.0) if j in closed
                  else 0.0 for j in range(n)}
        return forces, [], bad
    why = [f"{contacts[j][1].part} is penetrated (gap {g[j]:.6g} < 0)" for j in bad]
    why += [f"{contacts[j][1].part} would pull (force {force[j]:.6g} < 0)"
            for j in pulls]
    return None, why, bad


def _closed_cases(n, penetrated) -> list:
    """The cases with closed contacts, by their number, those that hold the contacts the
    free point penetrated first."""
    subsets = [c for k in range(1, n + 1) for c in itertools.combinations(range(n), k)]
    return sorted(subsets, key=lambda c: (len(c), -len(penetrated & set(c))))


def _number(model, vals, v, what: str) -> float:
    """A fixed value or guess as a float: a number, or a constant expression in the
    parameters (F = M*g), evaluated at their values ``vals`` (as linearize accepts it)."""
    try:
        return _finite(v, what)
    except ModelError:
        if isinstance(v, str) or not isinstance(v, sp.Basic):
            raise
    e = constant_value(model.table, v, what).subs(vals)
    if e.free_symbols:
        left = ", ".join(sorted(text(model.table.to_sympy(s)) for s in e.free_symbols))
        raise ModelError(f"{what} is {v}, which holds {left}: give a number, or an "
                         "expression in the parameters that params= gives values for")
    return _finite(e, what)


def _finite(v, what: str) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise ModelError(f"{what} is {v!r}, not a number") from None
    if not np.isfinite(f):
        raise ModelError(f"{what} is {f}: give a finite number")
    return f


def _unknown_index(model, key) -> int:
    for k, u in enumerate(model.inputs):
        if _same_input(key, u):
            return len(model.states) + k
    return model.state_index(key, "trim")
