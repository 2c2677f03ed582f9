"""Unilateral contacts (stops, cables, backlash) at rest: Signorini's complementarity
gap >= 0, force >= 0, gap * force = 0, each contact open or closed, its conditions decided
under the parameters' assumptions and values."""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ...contract.model import key_name
from ...core.errors import EquilibriumError, ModelError
from ...core.printing import text
from ...core.symbols import Held, t
from .checks import _as_float, real_to_50_digits
from .operating_points import constant_value


@dataclass(frozen=True)
class Contact:
    """The state of a unilateral contact (a stop, a cable, a gear's backlash) at an
    equilibrium: Signorini's conditions gap >= 0, force >= 0, gap * force = 0.

    ``part`` names it ("floor (lower)"), ``symbol`` is its force lambda in the model (a
    :class:`dynsim.core.symbols.Held`: virtual work lambda d(gap)); ``closed`` is True when the
    gap is closed (gap = 0) and the contact pushes with ``force`` (>= 0), False when it is
    open (force 0) with ``gap`` (>= 0). ``condition`` is None when the inequality is
    proven (under the parameters' assumptions, or by their values); otherwise the
    inequality ``force >= 0`` or ``gap >= 0`` (a Relational in the symbols) that the
    equilibrium needs: it exists only where that holds.
    """

    part: str
    symbol: sp.Symbol
    closed: bool
    force: sp.Expr
    gap: sp.Expr
    condition: sp.Basic | None = None

    def __str__(self) -> str:
        if self.closed:
            out = f"{self.part} closed, force {text(self.force)}"
        elif self.gap == 0:
            out = f"{self.part} touching, gap 0 and force 0"
        else:
            out = f"{self.part} open, gap {text(self.gap)}"
        if self.condition is not None:
            out += f", if {text(self.condition.lhs)} >= 0"
        return out


#: at most this many contacts are split into their open and closed cases (2^n solves)
_MAX_CONTACTS = 6


def contacts_of(model) -> list:
    """(force symbol lambda, ContactDefinition) of each unilateral contact of the model
    contract: the :class:`dynsim.core.symbols.Held` parameters whose definition is a contact."""
    return [(h, h.held) for h in model.parameters
            if isinstance(h, Held) and getattr(h.held, "kind", None) == "contact"]


def held_modes(model) -> list:
    """The held symbols that are not contact forces (a relay's or play operator's output):
    analyses treat them as parameters, so their results are conditional on them."""
    return [h for h in model.parameters
            if isinstance(h, Held) and getattr(h.held, "kind", None) != "contact"]


def refuse_given_forces(model, contacts, params, what: str) -> None:
    """A contact force is what Signorini's conditions decide: a value for it in params= is
    refused (it would make the answer conditional on a force that may be impossible)."""
    names = {h.name: d for h, d in contacts}
    given = [key_name(k) for k in (params or {}) if key_name(k) in names]
    if given:
        shown = ", ".join(f"{n} (the force of {names[n].part})" for n in given)
        raise ModelError(
            f"{what}: params gives {shown}; a contact force is not a parameter here: each "
            "contact is either open (force 0, gap >= 0) or closed (gap 0, force >= 0), and "
            f"{what} finds which. Remove it from params=")


def _gaps_in_user_terms(model, contacts, inputs, params, syms) -> list:
    """Each contact's gap (>= 0 when admissible) in the solve's symbols, with the values of
    params= and inputs= substituted (the gap may hold a parameter that phi does not: a
    stop's lower)."""
    table = model.table
    vals = {table.user_of(k): table.to_sympy(v)
            for k, v in model.resolve_params(params).items()}
    for key, v in (inputs or {}).items():
        j = model.input_index(key)
        vals[model.inputs[j]] = table.to_sympy(constant_value(
            table, v, f"equilibria: the value of input {model.inputs[j].name}"))
    out = []
    for _, d in contacts:
        gap = sp.sympify(d.gap)
        g = sp.expand(gap.xreplace(vals).xreplace(syms))
        if g.has(t):  # t itself, or a coordinate that is not a state
            raise EquilibriumError(
                f"equilibria: the gap of {d.part} ({text(gap)}) depends on time t beyond "
                "the states; a rest point needs a fixed contact (or find a point at an "
                "instant with trim(t0=))")
        out.append(g)
    return out


def _parameter_conditions(case, unknowns):
    """(equations that hold unknowns, conditions Eq(e, 0) in the symbols alone) of a case,
    or (None, None) when an equation free of the unknowns is proven nonzero.

    SymPy's solve passes over an equation without its unknowns (solve([v, -g*m], [h, v])
    answers {v: 0}), which would report the free fall of a ball as a family of rest
    points; so such an equation is judged here: 0 is dropped, a proven nonzero (-g m with
    positive g, m) means no solution, and anything else is a condition of the solutions.
    """
    us = set(unknowns)
    keep, given = [], []
    for e in case:
        if e.free_symbols & us:
            keep.append(e)
            continue
        zero = sp.simplify(e).is_zero
        if zero is True:
            continue
        if zero is False:
            return None, None
        given.append(sp.Eq(e, 0))
    return keep or [sp.S.Zero], given


def _nonnegative(e) -> bool | None:
    """Whether e >= 0: proven (under the symbols' assumptions, or for a number), disproven,
    or None when it depends on the symbols."""
    if e.is_nonnegative:
        return True
    if e.is_negative:
        return False
    e = sp.simplify(e)
    if e.is_nonnegative:
        return True
    if e.is_negative:
        return False
    if e.is_number:
        if not real_to_50_digits(e):
            return False
        return bool(sp.re(sp.N(e, 50)) >= 0)
    return None


def _contact_records(contacts, forces, gaps, closed, sol, held, inverse, floats):
    """The :class:`Contact` of each contact at the solution ``sol`` of one case, or None
    when a condition is proven false there (an open gap < 0: penetration; a closed
    contact's force < 0: it would pull, which a stop or a cable cannot).

    A condition that depends on a state spanning a band (stuck friction) would cut the
    band, which is not reported: EquilibriumError rather than a band partly inadmissible.
    """
    banded = {k for k, v in sol.items() if isinstance(v, sp.Interval)}
    point = {k: v for k, v in sol.items() if k not in banded}
    out = []
    for (h, d), f, gap, c in zip(contacts, forces, gaps, closed, strict=True):
        value = sol.get(f, f) if c else gap.xreplace(point)
        if isinstance(value, sp.Interval) or value.free_symbols & (banded | set(held.surface)):
            raise EquilibriumError(
                f"equilibria: the condition of {d.part} ({'force' if c else 'gap'} "
                f"{text(value.xreplace(inverse))} >= 0) depends on a state (or is a force) "
                "held in a band by stuck friction; the part of the band that meets it is "
                "not reported. Use .trim(guess=...) for one point")
        verdict = _nonnegative(value)
        if verdict is False:
            return None
        if floats:
            value = _as_float(value)
        user = value.xreplace(inverse)
        cond = None if verdict else sp.GreaterThan(user, 0, evaluate=False)
        out.append(Contact(part=d.part, symbol=h, closed=c,
                           force=user if c else sp.S.Zero, gap=sp.S.Zero if c else user,
                           condition=cond))
    return out
