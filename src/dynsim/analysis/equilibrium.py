"""Equilibria and trim: operating points (x_e, u_e) with f(x_e, u_e) = 0.

Because a model is stored as E(x) x' = phi(x, u, t) with E nonsingular, f = 0 exactly where
phi = 0, so equilibria are found without ever inverting the mass matrix. Equilibria are
solved symbolically (all of them, including parametrised families); trim solves numerically
by least squares, with chosen states and inputs held fixed (Stevens & Lewis, Aircraft Control
and Simulation, sec. 3.6).
"""

from __future__ import annotations

import itertools
import time
import warnings
from collections.abc import Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np
import sympy as sp
from sympy.core.function import AppliedUndef

from ..contract.invariants import labels as constraint_labels
from ..contract.model import contract_of, holding_events, key_name, refuse_sampled
from ..core.algebra import terms_of
from ..core.errors import EquilibriumError, ModelError, ParameterError
from ..core.printing import latex, latex_text, text
from ..core.symbols import Held, t


@dataclass(frozen=True)
class Stuck:
    """A switching surface z = 0 on which an equilibrium is held (Filippov): sign(z) there is
    not 0 but the value ``value`` in [-1, 1] that balances the equations (Heaviside(z):
    not H0 but a value in [0, 1]).

    ``surface`` is z and ``term`` the sign(z) or Heaviside(z) of the model, in the user's
    terms; ``value`` is the term's value at the equilibrium: a number or an expression (in
    the parameters, or in the state whose band it spans), or ``Interval(-1, 1)``
    (``Interval(0, 1)``) when any value balances. ``friction`` is True when z holds only
    velocities (a friction contact at rest: "stuck").
    """

    surface: sp.Expr
    term: sp.Expr
    value: sp.Basic
    friction: bool

    def __str__(self) -> str:
        span = "[0, 1]" if isinstance(self.term, sp.Heaviside) else "[-1, 1]"
        value = (f"in {span}" if isinstance(self.value, sp.Interval)
                 else f"= {text(self.value)}, in {span}")
        if self.friction:
            return f"friction stuck: {text(self.surface)} = 0, {text(self.term)} {value}"
        return (f"on the switching surface {text(self.surface)} = 0: {text(self.term)} "
                f"{value}")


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


class Equilibria(list):
    """A list of equilibria, each a dict state -> value.

    ``reason`` explains an empty list; ``free`` lists, per equilibrium, the states left free
    (a parametrised family: such a state maps to itself). A state whose value is a
    ``sympy.Interval`` spans a band: every value in it is an equilibrium (friction stuck,
    see :func:`equilibria`); ``stuck`` lists, per equilibrium, the :class:`Stuck` surfaces
    that hold it (empty for an equilibrium off every switching surface). ``contacts``
    lists, per equilibrium, a :class:`Contact` for each unilateral contact of the model
    (open or closed, its force, and the condition it needs when that is not proven);
    ``conditions`` lists, per equilibrium, equations in the symbols alone (Eq(F - m*g, 0))
    that it needs and that could not be decided.
    """

    def __init__(self, items=(), reason: str = "", free=None, stuck=None, contacts=None,
                 conditions=None):
        super().__init__(items)
        self.reason = reason
        self.free = list(free) if free is not None else [[] for _ in items]
        self.stuck = list(stuck) if stuck is not None else [[] for _ in items]
        self.contacts = list(contacts) if contacts is not None else [[] for _ in items]
        self.conditions = (list(conditions) if conditions is not None
                           else [[] for _ in items])

    def __str__(self) -> str:
        if not self:
            return "no equilibria: " + self.reason
        lines = []
        for k, eq in enumerate(self):
            body = ", ".join(
                f"{text(s)} in [{text(v.start)}, {text(v.end)}]" if isinstance(v, sp.Interval)
                else f"{text(s)} = {text(v)}" for s, v in eq.items())
            fam = ""
            if self.free[k]:
                fam = f"   (a family: {', '.join(map(text, self.free[k]))} free)"
            held = ""
            notes = [*map(str, self.stuck[k]), *map(str, self.contacts[k]),
                     *(f"if {text(c.lhs)} = {text(c.rhs)}" for c in self.conditions[k])]
            if notes:
                held = "   (" + "; ".join(notes) + ")"
            lines.append(f"{k + 1}. {body}{fam}{held}")
        if self.reason:
            lines.append(self.reason)
        return "\n".join(lines)

    def _repr_latex_(self) -> str:
        if not self:
            # the reason is a sentence: as text, not as a symbol (whose spaces LaTeX drops)
            return r"$\text{no equilibria: " + latex_text(self.reason) + "}$"
        rows = []
        for k, eq in enumerate(self):
            row = ", ".join(f"{latex(s)} \\in {latex(v)}" if isinstance(v, sp.Interval)
                            else f"{latex(s)} = {latex(v)}" for s, v in eq.items())
            # the family, the stuck contacts and any condition, as words, as in the printout
            notes = [*map(str, self.stuck[k]), *map(str, self.contacts[k]),
                     *(f"if {text(c.lhs)} = {text(c.rhs)}" for c in self.conditions[k])]
            if self.free[k]:
                row += (r"\quad\text{(a family: }" + ", ".join(map(latex, self.free[k]))
                        + r"\text{ free)}")
            if notes:
                row += r"\quad\text{(" + latex_text("; ".join(notes)) + ")}"
            rows.append(f"{k + 1}.\\; " + row)
        if self.reason:
            rows.append(r"\text{" + latex_text(self.reason) + "}")
        return r"$\begin{aligned}" + r" \\ ".join(rows) + r"\end{aligned}$"


def equilibria(model, inputs: Mapping | None = None, params: Mapping | None = None,
               timeout: float | None = 10.0) -> Equilibria:
    """All equilibria of ``model``: real solutions x_e of f(x_e, u) = 0.

    Inputs not given stay symbolic, so the equilibria come out as functions of them
    (x' = x^2 + u gives x_e = -sqrt(-u), +sqrt(-u)). A multiple root is listed once.

    Angles: when every state that occurs in sin, cos, tan, cot, sec or csc occurs only there,
    with integer multiples (sin(2 q), cos(q - r)), the system is a polynomial one in
    s_q = sin q, c_q = cos q with s_q^2 + c_q^2 = 1, and is solved as such: each angle once,
    q = atan2(s_q, c_q) in (-pi, pi] (its copies q + 2 k pi are not listed). One angle with
    rational coefficients is solved by exact root isolation in tau = tan(q/2), with q = pi
    (tau infinite) tested on its own; otherwise by a Groebner-basis solve. (SymPy's solve
    in q itself loses q = pi: sin(q) (1 + cos(q)) = 0 would give q = 0 only.) Where trig
    functions of a state occur in another form (q sin q, sin(q^2), sin(q/2)), SymPy's solve
    is used as it is, which can miss roots, and ``reason`` says that the list may be
    incomplete.

    Exactly the real solutions are kept. Floats in the equations are first made exact
    rationals (0.1 -> 1/10), so that roots are neither lost nor invented by rounding, and
    the solutions are given back as floats. One polynomial equation in one unknown is
    solved by real-root isolation (sympy.real_roots: exact). A system of several, rational
    in the states with numbers for coefficients (numeric params= and inputs=), is solved
    completely: denominators cleared with their zeros removed by saturation, a Groebner
    basis, exact real roots of its univariate polynomial and back-substitution at 80
    digits (:func:`_polynomial_real_solutions`; the solenoid transducer of seed 001, whose
    current enters through 1/L(x), has its four). Otherwise a numeric solution
    is real when SymPy proves it, or when its imaginary part vanishes to 50 digits; where
    the coefficients are symbols, SymPy's solve is checked at random values of them
    against the complete count, and ``reason`` says when it gave fewer (the list may then
    be incomplete). Every solution is checked against f at the end: one at which an
    equation has a pole (a root of a cleared numerator where 1/L(x) = 0) or a nonzero
    residual (beyond 1e-20 of the size of its terms: exactly where the terms are rational
    at the point, else each term at 50 digits in mpmath, whatever their magnitude) is not
    listed; a candidate at which f cannot be evaluated raises :class:`EquilibriumError`. A
    solution in symbolic parameters or inputs is dropped when it is not real for any of
    their values (under their assumptions) and kept when it may be; ``reason`` then says
    so. For one polynomial of degree 2 or 3 in one unknown (after equations such as v = 0),
    the real roots are counted by the sign of the discriminant when SymPy proves it under
    the assumptions (K x + a x^3 = c with K, a > 0: D < 0, one real root), which proves the
    other candidates complex. A kept solution that is complex at every one of a few random
    values of its symbols is flagged in ``reason`` (evidence, not proof: it is kept).
    Input values must be constant (numbers or expressions in the parameters, not in t).
    As with any symbolic solve, solutions are those of generic parameter values: one
    that exists only on a special set (x = 0 of x' = u - x - sign(x), only at u = 0) is
    found when the values are given.

    Non-smooth terms of the states (sign, Abs, Piecewise, and so Heaviside, Min, Max) are
    split into their smooth regions (sign(z) = 1 where z > 0, -1 where z < 0); each region
    is solved and keeps the solutions that lie in it.

    On a surface z = 0 of sign(z) the equilibria are Filippov's: x is an equilibrium when
    0 lies in the convex hull of the vector fields beside it, i.e. phi(x, mu) = 0 for some
    mu in [-1, 1], with sign(z) replaced by mu, z = 0 added as an equation, and the other
    terms taking their values on the surface (|z| = 0; a Piecewise branch Eq(z, 0) holds)
    (A. F. Filippov, Differential Equations with Discontinuous Righthand Sides, 1988,
    sec. 2.4; the simulator holds such a surface the same way). So friction at rest sticks:
    m x'' = F - k x - friction(x') with friction sign(x') (Fc + (Fs - Fc) exp(-(|x'|/vs)^2))
    + b x' (or sign(x') Piecewise((Fs, Eq(x', 0)), (Fc, True)) + b x') takes any value in
    [-Fs, Fs] at x' = 0, and every x with x' = 0 and -Fs <= F - k x <= Fs is an
    equilibrium: the band x in [(F - Fs)/k, (F + Fs)/k], reported as the value
    ``sympy.Interval((F - Fs)/k, (F + Fs)/k)`` of x and printed as
    "x in [(F - Fs)/k, (F + Fs)/k], x' = 0   (friction stuck: x' = 0, ...)" (SymPy's
    sign(0) = 0 would give the one point x = F/k). ``Equilibria.stuck`` names the surfaces
    that hold each equilibrium and the value of sign(z) there (:class:`Stuck`). A relay
    x' = -x + 2 sign(1 - x) holds x = 1 (sign = 1/2) in the same way, and Heaviside(z)
    on z = 0 is any value in [0, 1] (not H0). Other Piecewise switches take the branch
    that holds on the surface (no convex hull: Piecewise((Fs, Eq(v, 0)), (Fc, True)) is
    Fs there, as agreed), so write a switch whose rest point lies on its surface with sign
    or Heaviside. The set is reported
    when it is a box: each free mu moves one state only (that state spans an interval, the
    others that follow it are given in terms of it), and each mu that the equations fix is
    a function of one free state (an interval for that state), or of the parameters (then
    |mu| <= 1 decides whether the equilibrium exists, and ``reason`` says when that depends
    on the symbols). Anything else (two stuck contacts coupled by a spring give a
    parallelogram; sign(z) entering phi non-linearly, or the mass matrix) raises
    :class:`EquilibriumError` rather than report a wrong set.

    Unilateral contacts (``ds.Stop``, ``ds.Cable``, a gear's ``backlash=``, a slack
    ``ds.Pulley``) keep a gap g(q) >= 0, and their force lambda (a held symbol, virtual work
    lambda dg) is decided at rest by Signorini's complementarity conditions
    g >= 0, lambda >= 0, lambda g = 0 (B. Brogliato, Nonsmooth Mechanics, 3rd ed., 2016;
    Moreau's contact law): each contact is either open (lambda = 0 substituted, needing
    g >= 0 at the solution) or closed (g = 0 added as an equation and lambda solved for,
    needing lambda >= 0). All 2^n combinations of n contacts are solved (at most
    2^6; more is an :class:`EquilibriumError`) and a solution is kept when its conditions
    hold. An inequality is decided exactly, under the parameters' assumptions and values
    (params=); a proven violation (penetration, or a force that would pull) drops the
    solution; one that depends on the symbols keeps it, with the inequality in its
    :class:`Contact` (``condition``) and in the printout ("if g*m + k*lo >= 0"). Each
    equilibrium lists its contacts in ``Equilibria.contacts``: a mass hanging on a spring
    above a stop at lo prints "x = lo, x' = 0   (stop (lower) closed, force g*m + k*lo,
    if g*m + k*lo >= 0)". A point where a contact is both open and closed (gap 0, force
    0: touching) is listed once. An equation left free of the unknowns (-m g = 0 of a
    ball with its floor open) is judged rather than passed over: proven nonzero, the case
    has no solution; undecided (F - m g = 0 for a symbolic F), it is a condition in
    ``Equilibria.conditions``. A contact force given in params= is refused (it is what
    the conditions decide). A condition on a state that stuck friction spreads into a band
    is not cut into the band: EquilibriumError. The output of a relay (or play operator)
    is a held memory too, but it is not decided here: equilibria are conditional on it,
    as on a parameter, and ``reason`` says so.

    SymPy's solve can run for minutes on systems without a closed form, and so can its
    simplify and minpoly in the region and realness tests after it: after ``timeout``
    seconds (None: no limit) the search stops, at whatever stage, with an
    :class:`EquilibriumError` that points to :func:`trim`. On the main thread the limit is
    a SIGALRM timer over the whole search (comparisons of numbers with a kink are decided
    at 50 digits first, so they rarely need SymPy's simplify); elsewhere (another thread,
    or a timer already in use) each solve runs in a fresh Python process that is ended at
    the limit (about a second more for its start-up), and the other stages check the
    budget between steps.
    """
    if timeout is not None and not (isinstance(timeout, int | float) and timeout > 0):
        raise ModelError(f"equilibria: timeout={timeout!r}; give a positive number of "
                         "seconds, or None for no limit")
    model = contract_of(model)
    refuse_sampled(model, "equilibria")
    model.time_value(None, "equilibria")
    contacts = contacts_of(model)
    if len(contacts) > _MAX_CONTACTS:
        raise EquilibriumError(
            f"equilibria: the model has {len(contacts)} unilateral contacts "
            f"({', '.join(d.part for _, d in contacts)}); each is open or closed at an "
            f"equilibrium, and the {2 ** len(contacts)} combinations are more than the "
            f"{2 ** _MAX_CONTACTS} this solve tries. Use .trim(guess=...) to find one "
            "equilibrium numerically")
    refuse_given_forces(model, contacts, params, "equilibria")
    inputs = _with_constant_rates(model, inputs)
    eqs, syms = _equations_in_user_terms(model, inputs, params)
    gaps = _gaps_in_user_terms(model, contacts, inputs, params, syms)
    had_floats = any(e.has(sp.Float) for e in [*eqs, *gaps])
    if had_floats:
        eqs = [sp.nsimplify(e, rational=True) for e in eqs]
        gaps = [sp.nsimplify(e, rational=True) for e in gaps]
    unknowns = list(syms.values())
    # each contact force lambda as an unknown of its own (a Dummy: no clash with a state)
    forces = [sp.Dummy(h.name, real=True) for h, _ in contacts]
    eqs = [e.xreplace({h: f for (h, _), f in zip(contacts, forces, strict=True)})
           for e in eqs]
    deadline = None if timeout is None else time.monotonic() + timeout
    inverse = {v: k for k, v in syms.items()}
    inverse.update({f: h for (h, _), f in zip(contacts, forces, strict=True)})
    held = _Multipliers(inverse, _mass_matrix_signs(model, syms))
    out, free, stuck, touching, conditions = [], [], [], [], []
    maybe = indeterminate = False
    flagged = []
    notes: set = {"floats"} if had_floats else set()
    # every stage (the solves, and the region and realness tests after them, whose
    # simplify and minpoly can run for minutes too) is inside the one time budget
    symbolic = any(e.free_symbols - set(unknowns) - set(forces) for e in [*eqs, *gaps])
    try:
        with _limit(deadline):
            # Signorini's conditions, contact by contact: open (lambda = 0, gap >= 0) or closed
            # (gap = 0, lambda >= 0); every combination is solved as a smooth(er) system
            for closed in itertools.product((False, True), repeat=len(contacts)):
                case = [e.xreplace({f: 0 for f, c in zip(forces, closed, strict=True) if not c})
                        for e in eqs]
                case += [g for g, c in zip(gaps, closed, strict=True) if c]
                case_unknowns = unknowns + [f for f, c in zip(forces, closed, strict=True) if c]
                case, given = _parameter_conditions(case, case_unknowns)
                if case is None:
                    continue  # an equation without unknowns that is proven nonzero (-m g = 0)
                found = _solve_cases(case, case_unknowns, deadline, notes, held)
                counted = _counted_verdicts(case, case_unknowns, [sol for sol, _ in found])
                for (sol, sure), known in zip(found, counted, strict=True):
                    _remaining(deadline)  # (off the main thread, no timer: checked here)
                    verdict = _is_real_solution(sol, case_unknowns) if known is None else known
                    if verdict is False:
                        continue
                    banded = _bands(sol, case_unknowns, held)
                    if banded is None:
                        continue  # a stuck surface that needs |sign| > 1: no equilibrium there
                    sol, on, inside = banded
                    records = _contact_records(contacts, forces, gaps, closed, sol, held,
                                               inverse, had_floats)
                    if records is None:
                        continue  # a contact condition proven false: penetration or a pull
                    sure = sure and inside is True
                    maybe = maybe or verdict is None or not sure
                    eq = {}
                    fr = []
                    for state, sym in syms.items():
                        if sym in sol:
                            value = sol[sym]
                            if had_floats:
                                value = (sp.Interval(_as_float(value.start), _as_float(value.end))
                                         if isinstance(value, sp.Interval) else _as_float(value))
                            eq[state] = value.xreplace(inverse)
                        else:
                            eq[state] = state
                            fr.append(state)
                    loose = any(r.force.has(*(h for h, _ in contacts)) for r in records)
                    indeterminate = indeterminate or loose
                    if eq in out:
                        # touching: open with gap 0 and closed with force 0 coincide; or closed
                        # contacts whose forces the point leaves free (statically indeterminate),
                        # whose general form replaces the one with a force set to 0
                        if loose:
                            touching[out.index(eq)] = records
                        continue
                    if verdict is None and all(
                            sampled_never_real(v)[0] for k, v in sol.items() if k in case_unknowns
                            and not v.is_real) and any(not v.is_real for v in sol.values()):
                        flagged.append(len(out) + 1)
                    out.append(eq)
                    free.append(fr)
                    stuck.append([held.record(mu, sol[mu], had_floats) for mu in on])
                    touching.append(records)
                    conditions.append([c.xreplace(inverse) for c in given])
    except _Timeout:
        hint = "give numeric params= (and inputs=), or " if symbolic else ""
        raise EquilibriumError(
            f"equilibria: no closed-form solution of f(x, u) = 0 was found within "
            f"{timeout:g} s; use .trim(guess=...) to find an equilibrium numerically (or "
            f"{hint}a longer timeout=)"
        ) from None
    except (NotImplementedError, sp.PolynomialError) as exc:
        raise EquilibriumError(
            f"f(x, u) = 0 has no closed-form solution that SymPy can find ({exc}); "
            "use .trim(guess=...) to find an equilibrium numerically"
        ) from exc
    reasons = []
    if not out:
        shown = ", ".join(f"{text(e.xreplace(inverse))} = 0" for e in eqs if e != 0)
        if contacts:
            reasons.append(
                "f(x, u) = 0 has no real solution with every contact open (force 0, gap "
                ">= 0) or closed (gap 0, force >= 0), in each of the "
                f"{2 ** len(contacts)} combinations of "
                f"{', '.join(d.part for _, d in contacts)}: {shown}")
        else:
            reasons.append(f"f(x, u) = 0 has no real solution: {shown}")
    else:
        if maybe:
            reasons.append("(some equilibria are real, or lie in the region of their "
                           "branch, only for some values of the symbols they hold)")
        if any(r.condition is not None and not r.condition.has(*(h for h, _ in contacts))
               for rs in touching for r in rs) or any(conditions):
            reasons.append("(an equilibrium whose contact or equation condition is shown "
                           "with 'if' exists only for the values of the symbols that meet "
                           "it; give numeric params= (and inputs=) to decide)")
        if indeterminate:
            reasons.append("(a contact force given in terms of another contact's force is "
                           "statically indeterminate: any value that meets the conditions "
                           "holds the point)")
        if flagged:
            reasons.append(
                f"(equilibria {', '.join(map(str, flagged))} are complex at every one of "
                f"{_SAMPLES} random values of the symbols they hold, within their "
                "assumptions: probably never real, which no sample can prove)")
        if _has_trig_of(eqs, unknowns) and "trig-incomplete" not in notes:
            reasons.append("(angles are listed once, in (-pi, pi]; each repeats every 2*pi)")
    if "incomplete" in notes:
        reasons.append(
            "(at sampled values of the parameters SymPy's solve gave fewer real equilibria "
            "than the equations have, so this list may be incomplete: give numeric params= "
            "(and inputs=), with which a rational system is solved completely, or check "
            "with .trim(guess=...))")
    if "trig-incomplete" in notes:
        reasons.append(
            "(the equations hold trigonometric functions of the states in a form that is "
            "not a polynomial in sin and cos of integer multiples of them; SymPy's solve of "
            "such equations can miss roots, so this list may be incomplete: check with "
            ".trim(guess=...) from other starting points)")
    modes = held_modes(model)
    if modes:
        reasons.append(
            f"(conditional on {', '.join(text(h) for h in modes)}: the output of a relay or "
            "play operator or an ideal diode's conduction, a memory the simulator holds; "
            "equilibria treat it as a parameter: give its value, high or low (1 or 0 for a "
            "diode), in params=)")
    return Equilibria(out, reason=" ".join(reasons), free=free, stuck=stuck,
                      contacts=touching, conditions=conditions)


# -- unilateral contacts (stops, cables, backlash): Signorini's complementarity -------------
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


class _Timeout(BaseException):
    """The time budget ran out. A BaseException, so that no ``except Exception`` inside
    SymPy swallows it and carries on past the budget."""


#: the deadlines (time.monotonic) of the limits now armed on the main thread, outermost first
_ARMED: list[float] = []
#: after a deadline, SIGALRM rings again this often until the limit is left, in case some
#: code caught the first _Timeout and went on
_RING_AGAIN = 0.25


def _ring(signum, frame):
    raise _Timeout


def _arm(deadline: float) -> None:
    import signal

    signal.setitimer(signal.ITIMER_REAL, max(deadline - time.monotonic(), 1e-3), _RING_AGAIN)


@contextmanager
def _limit(deadline: float | None):
    """Raise :class:`_Timeout` in the block at ``deadline``, whatever code it is in.

    On the main thread this is a SIGALRM timer; limits nest (the nearest deadline rings).
    Yields True when armed, False when no timer can be used here (another thread, or the
    process's own SIGALRM timer in use): then only :func:`_solve_with_budget` keeps the
    budget, by solving in a child process, and the other stages check it between steps.
    """
    import signal
    import threading

    if deadline is None:
        yield bool(_ARMED)
        return
    outermost = not _ARMED
    usable = (hasattr(signal, "setitimer")
              and threading.current_thread() is threading.main_thread()
              and (not outermost or signal.getitimer(signal.ITIMER_REAL)[0] == 0))
    if not usable:
        yield False
        return
    previous = signal.signal(signal.SIGALRM, _ring) if outermost else None
    _ARMED.append(deadline)
    try:
        _arm(min(_ARMED))
        yield True
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        _ARMED.pop()
        if outermost:
            signal.signal(signal.SIGALRM, previous)
        else:
            _arm(min(_ARMED))


def _remaining(deadline) -> float | None:
    if deadline is None:
        return None
    left = deadline - time.monotonic()
    if left <= 0:
        raise _Timeout
    return left


def _solve_exact(eqs, unknowns, deadline, notes=None) -> list[dict]:
    """Every solution of smooth equations, or NotImplementedError when SymPy cannot say.

    ``notes`` (a set) receives "trig-incomplete" when the equations hold trigonometric
    functions of an unknown and were not solved as a polynomial system in their sines and
    cosines (:func:`_solve_trig`): SymPy's own solve then may miss roots (it loses
    theta = pi of sin(theta) + sin(theta) cos(theta) = 0), so the list is not claimed
    complete.

    A system rational in the unknowns with rational coefficients and nothing else (numeric
    params=) is solved completely by :func:`_polynomial_real_solutions`; SymPy's solve of
    such a system can lose real roots (the transducer of seed 001 lost three of four once
    its current, which enters through 1/L(x), was a state). Every solution from any path
    is checked against the equations at the end (:func:`_verified`): one where a
    denominator vanishes (a pole of L(x)) or f is not zero is not an equilibrium.
    """
    # one rational equation in one unknown, and one angle, are solved exactly (real-root
    # isolation of the cancelled numerator, where the denominator is not zero): their
    # roots need no check
    sols = _real_roots_1d(eqs, unknowns)
    if sols is None:
        sols = _solve_trig(eqs, unknowns, deadline)
        if sols is not None:
            return sols
        if notes is not None and _has_trig_of(eqs, unknowns):
            notes.add("trig-incomplete")
        complete = _polynomial_real_solutions(eqs, unknowns)
        if complete is not None:
            if notes is not None and "floats" in notes:
                return complete  # given as floats, the answer is floats: no exact forms
            return _with_exact_forms(complete, eqs, unknowns, deadline)
        sols = _solve_with_budget(eqs, unknowns, _remaining(deadline))
        if not sols and not _proven_unsolvable(eqs, unknowns, _remaining(deadline)):
            # sympy.solve also answers [] when it cannot express the roots (a quintic
            # with symbolic coefficients): that is no proof that there are none
            raise NotImplementedError("SymPy's solve returned no solution, which does "
                                      "not prove that there is none")
        sols = _verified(sols, eqs, unknowns)
        if notes is not None and _missed_at_samples(eqs, unknowns, sols):
            notes.add("incomplete")
    return sols


def _missed_at_samples(eqs, unknowns, sols, tries: int = 3) -> bool:
    """Whether SymPy's solutions of a rational system in symbolic parameters miss real
    roots: at random rational values of the parameters (within their assumptions) the
    complete count (:func:`_polynomial_real_solutions`) exceeds the number of distinct real
    points the solutions give there. Evidence of a loss, which the caller reports; False
    when no sample can be judged."""
    syms = sorted(set().union(*(e.free_symbols for e in eqs)) - set(unknowns), key=str)
    if not syms or not all(e.is_rational_function(*unknowns) for e in eqs):
        return False
    rng = np.random.default_rng(11)
    for _ in range(tries):
        vals = {}
        for s_ in syms:
            mag = sp.Rational(int(rng.integers(1, 60)), int(rng.integers(1, 12)))
            vals[s_] = -mag if (s_.is_negative or s_.is_nonpositive) else (
                mag if (s_.is_positive or s_.is_nonnegative or rng.random() < 0.5) else -mag)
        ref = _polynomial_real_solutions([e.xreplace(vals) for e in eqs], unknowns)
        if ref is None:
            continue
        seen = []
        for sol in sols:
            if any(u not in sol for u in unknowns):
                return False  # a family: not comparable with points
            try:
                point = [complex(sp.N(sol[u].xreplace(vals), 30)) for u in unknowns]
            except (TypeError, ValueError, ZeroDivisionError):
                continue
            if not all(np.isfinite(z.real) and abs(z.imag) <= 1e-12 * max(1.0, abs(z.real))
                       for z in point):
                continue
            if not any(np.allclose([z.real for z in point], q, rtol=1e-9, atol=1e-12)
                       for q in seen):
                seen.append([z.real for z in point])
        return len(seen) < len(ref)
    return False


#: working precision (decimal digits) of the numeric back-substitution, and the relative
#: size below which a residual, an imaginary part or a root's distance counts as zero
_DIGITS = 80
_ZERO = sp.Float("1e-30", _DIGITS)
#: the rounding of a coefficient evaluated at a partial solution's Floats, in digits
#: relative to the size of its terms: 20 digits below the working precision
_ROUNDING_DIGITS = _DIGITS - 20
#: the exact (radical) forms of a polynomial system's roots are sought for this long
_EXACT_FORMS_BUDGET = 2.0


def _rational_parts(eqs, unknowns):
    """(numerators, denominators) as polynomials in the unknowns with rational
    coefficients, or None when an equation is not of that kind (a symbol, a function)."""
    us = set(unknowns)
    nums, dens = [], []
    for e in eqs:
        if e.free_symbols - us or not e.is_rational_function(*unknowns):
            return None
        n, d = sp.fraction(sp.cancel(sp.together(e)))
        try:
            pn, pd = sp.Poly(n, *unknowns), sp.Poly(d, *unknowns)
        except sp.PolynomialError:
            return None
        if not all(q.domain.is_QQ or q.domain.is_ZZ for q in (pn, pd)):
            return None
        nums.append(pn)
        dens.append(pd)
    return nums, dens


def _polynomial_real_solutions(eqs, unknowns):
    """Every real solution of a rational system with rational coefficients, or None.

    Denominators cleared, f = 0 is n_k(x) = 0 for all k with d(x) = prod d_k(x) != 0. The
    points with d = 0 are removed exactly by saturation (Rabinowitsch: w d(x) - 1 = 0 with
    a new unknown w), so a root of a numerator on a pole (1/L(x) = 0 where L has one) is
    never a candidate. A Groebner basis of that ideal decides: {1}, no solution; not
    zero-dimensional, a family (None: the general path names it); else, in lex order
    (fglm), a triangular basis whose last polynomial is univariate. Its real roots are
    isolated exactly (sympy.real_roots: all of them), and each is extended variable by
    variable: every partial solution of a zero-dimensional lex basis extends over C (the
    basis holds, for each variable, a polynomial whose leading coefficient in it is a
    constant), so the roots of one polynomial of the next level, at 80 digits, hold every
    extension, and each is kept when it is real (imaginary part below 1e-30 relative; a
    real solution of a real system has a real partial solution, so none is lost) and the
    other polynomials of its level vanish there. Values are 30-digit Floats.
    """
    parts = _rational_parts(eqs, unknowns)
    if parts is None or not unknowns:
        return None
    nums, dens = parts
    gens = list(unknowns)
    polys = [n.as_expr() for n in nums if not n.is_zero]
    if not polys:
        return None
    poles = [d.as_expr() for d in dens if d.total_degree() > 0]
    w = sp.Dummy("w")
    if poles:
        polys.append(sp.expand(w * sp.Mul(*poles)) - 1)
        gens = [w, *gens]
    try:
        basis = sp.groebner(polys, *gens, order="grevlex")
        if list(basis.exprs) == [1]:
            return []
        if not basis.is_zero_dimensional:
            return None
        lex = [g for g in basis.fglm("lex").exprs if not g.has(w)]
    except (sp.PolynomialError, NotImplementedError, sp.polys.polyerrors.CoercionFailed):
        return None
    import mpmath

    with mpmath.workdps(_DIGITS):
        found = _back_substitute(lex, list(unknowns), mpmath)
    out = []
    for sol in found:
        point = {u: sp.Float(sp.re(v), 30) if not v.is_Integer else v for u, v in sol.items()}
        if point not in out:
            out.append(point)
    return _verified(out, eqs, unknowns)


def _back_substitute(lex, gens, mpmath) -> list[dict]:
    """The real points of a zero-dimensional lex Groebner basis (see
    :func:`_polynomial_real_solutions`), last variable first, as sympy Floats.

    Each partial solution keeps, beside its Floats, the exact roots (CRootOf, rational) of
    the variables isolated exactly: a coefficient in those alone is evaluated against them
    to the digits its cancellation needs (:func:`_at_exact`), not from 80-digit Floats."""
    n = len(gens)
    last = gens[-1]
    uni = [sp.Poly(g, last) for g in lex if g.free_symbols <= {last} and g.has(last)]
    if not uni:
        return []
    g0 = min(uni, key=lambda q: q.degree())
    partial = [({last: sp.Float(sp.N(r, _DIGITS), _DIGITS)}, {last: r})
               for r in sp.real_roots(sp.Poly(sp.sqf_part(g0.as_expr()), last))]
    for k in range(n - 2, -1, -1):
        var, later = gens[k], set(gens[k + 1:])
        level = [sp.Poly(g, var) for g in lex
                 if g.has(var) and g.free_symbols <= later | {var}]
        grown = []
        for part, exact in partial:
            for r, r_exact in _level_roots(level, part, mpmath, exact):
                grown.append(({**part, var: r},
                              exact if r_exact is None else {**exact, var: r_exact}))
        partial = grown
    return [part for part, _ in partial]


#: the most digits a coefficient is evaluated to at exact roots (:func:`_at_exact`)
_MAX_DIGITS = 3000


def _at_exact(c, exact, mpmath):
    """A polynomial c with rational coefficients at exact real values (CRootOf, radical,
    rational) of its variables, to _DIGITS significant digits of its value, or None when c
    is not of that kind. At x = -8.5e144 the terms of 1.6e-139 x^4 + 1.4e6 x^3 + ... cancel
    from 1e440 to -0.04, far below 80 digits of the terms: the digits grow until the value
    is resolved. Whether c is zero there is decided exactly first (:func:`_zero_at_exact`),
    so a nonzero value is never given as 0 however far its terms cancel: when it is still
    not resolved at _MAX_DIGITS, or the exact test cannot decide (several variables) and
    the terms cancel to that many digits, the solve stops with an
    :class:`EquilibriumError` rather than drop a coefficient."""
    zs = sorted(c.free_symbols, key=str)
    if not zs or any(z not in exact for z in zs):
        return None
    try:
        pc = sp.Poly(c, *zs)
    except sp.PolynomialError:
        return None
    if not (pc.domain.is_QQ or pc.domain.is_ZZ):
        return None
    zero = _zero_at_exact(pc, zs, exact)
    if zero:
        return mpmath.mpf(0)
    terms_of = [(sp.Rational(q), m) for m, q in pc.terms()]
    digits = _DIGITS + 10
    while True:
        with mpmath.workdps(digits):
            xs = [_exact_mp(exact[z], digits, mpmath) for z in zs]
            terms = []
            for q, m in terms_of:
                t = mpmath.mpf(q.p) / q.q
                for xv, e in zip(xs, m, strict=True):
                    t *= xv ** e
                terms.append(t)
            value = mpmath.fsum(terms)
            size = mpmath.fsum(abs(t) for t in terms)
        if size == 0 or abs(value) > size * mpmath.mpf(10) ** (_DIGITS + 5 - digits):
            return value
        if digits >= _MAX_DIGITS:
            shown = ", ".join(f"{z} = {exact[z]}" for z in zs)
            raise EquilibriumError(
                f"equilibria: whether the coefficient {text(c)} of the lex Groebner basis is "
                f"zero at {shown} cannot be decided: its terms cancel to beyond "
                f"{_MAX_DIGITS} digits{'' if zero is None else ' (it is not zero)'}. The "
                "real roots of the next variable depend on it, so none is listed; use "
                ".trim(guess=...) to find the equilibria numerically")
        lost = int(mpmath.log10(size / abs(value))) if value else digits
        digits = min(_MAX_DIGITS, max(digits + 20, lost + _DIGITS + 20))


def _exact_mp(r, digits, mpmath):
    """An exact real value (rational, CRootOf, radical) as an mpmath number to ``digits``
    digits. A CRootOf beyond the working precision by Newton's method on its polynomial,
    from SymPy's value at _DIGITS + 10 digits, taken only when it converges inside SymPy's
    isolating interval of the root (which holds no other root): SymPy's own refinement to
    the thousand digits a root near -1e326 needs (k2 = 5e-324) took minutes."""
    if r.is_Rational:
        return mpmath.mpf(r.p) / r.q
    if isinstance(r, sp.CRootOf) and digits > _DIGITS + 10:
        start = sp.N(r, _DIGITS + 10)  # (refines SymPy's isolating interval as well)
        iv = r._get_interval()
        cs = [sp.Rational(c) for c in r.poly.all_coeffs()]
        with mpmath.workdps(digits + 20):
            p = [mpmath.mpf(c.p) / c.q for c in cs]
            dp = [c * (len(p) - 1 - k) for k, c in enumerate(p[:-1])]
            x = mpmath.mpmathify(start)
            for _ in range(60):
                slope = mpmath.polyval(dp, x)
                if slope == 0:
                    break
                step = mpmath.polyval(p, x) / slope
                x -= step
                if abs(step) <= mpmath.mpf(10) ** -(digits + 10) * abs(x):
                    lo, hi = (mpmath.mpf(int(e.numerator)) / int(e.denominator)
                              for e in (iv.a, iv.b))
                    if lo <= x <= hi:
                        return x
                    break
    return mpmath.mpmathify(sp.N(r, digits))


def _zero_at_exact(pc, zs, exact) -> bool | None:
    """Whether the polynomial pc (rational coefficients) is zero at the exact real values
    of its variables zs: exactly, by division by each value's minimal polynomial (the
    irreducible poly of a CRootOf, z - q of a rational q, SymPy's minimal_polynomial of a
    radical). With one variable that decides (True/False); with several, a remainder of
    zero proves it zero, and any other is None (undecided: the remainder may still
    vanish at that combination of conjugates)."""
    try:
        q = pc
        for z in zs:
            r = exact[z]
            if r.is_Rational:
                m = sp.Poly(z - r, z)
            elif isinstance(r, sp.CRootOf):
                m = sp.Poly(r.poly.as_expr(r.poly.gen).xreplace({r.poly.gen: z}), z)
            else:
                m = sp.Poly(sp.minimal_polynomial(r, z), z)
            q = sp.Poly(sp.rem(q.as_expr(), m.as_expr(), z), *zs)
    except (sp.PolynomialError, NotImplementedError, ValueError, TypeError):
        return None
    if q.is_zero:
        return True
    return False if len(zs) == 1 else None


def _level_roots(level, part, mpmath, exact=None) -> list:
    """The real roots in one variable common to the polynomials ``level`` (in that variable,
    with coefficients in the variables ``part`` fixes), as (Float at the working precision,
    exact root or None). ``exact``: exact values of some of those variables; a coefficient
    in them alone is evaluated to the digits it needs (:func:`_at_exact`)."""
    exact = exact or {}
    fixed = set(part)

    def mp(c):
        """(value, rounding): rounding 0 when c is exact or was evaluated at exact roots;
        else c is evaluated at the partial solution's Floats, and its rounding is 1e-60 of
        the size of its terms there (20 digits below the working precision)."""
        if not (c.free_symbols & fixed):
            return mpmath.mpmathify(sp.N(c, _DIGITS)), 0
        value = _at_exact(c, exact, mpmath)
        if value is not None:
            return value, 0
        size = sum(abs(mpmath.mpmathify(sp.N(t.xreplace(part), _DIGITS)))
                   for t in sp.Add.make_args(sp.expand(c)))
        rounding = mpmath.mpf(10) ** -_ROUNDING_DIGITS * size
        return mpmath.mpmathify(sp.N(c.xreplace(part), _DIGITS)), rounding

    numeric, rational = [], []
    for q in level:
        coeffs = q.all_coeffs()
        vals = [mp(c) for c in coeffs]
        cs = [v for v, _ in vals]
        # a leading coefficient is dropped only when it is zero: exactly, or to the
        # precision it was evaluated with (below its rounding), however small it is
        # against the others (monic x^5 + 8.5e144 x^4 + ... of the transducer with
        # k2 = 1e-143 has its root at -8.5e144; a threshold relative to the other
        # coefficients dropped such a leading coefficient, and the root with it)
        while cs and (cs[0] == 0 or abs(cs[0]) <= vals[0][1]):
            cs, coeffs, vals = cs[1:], coeffs[1:], vals[1:]
        if not cs:
            continue  # vanishes identically at this partial solution
        numeric.append(cs)
        if coeffs and not any(c.free_symbols & fixed for c in coeffs):
            rational.append(sp.Poly(coeffs, q.gen))
    if not numeric:
        return []
    pick = min(numeric, key=len)
    if len(pick) < 2:
        return []  # a nonzero constant: this partial solution does not extend
    rational = [q for q in rational
                if q.degree() >= 1 and (q.domain.is_QQ or q.domain.is_ZZ)]
    if rational:
        # rational coefficients at this level: every real root by exact isolation (the
        # numeric roots of a polynomial whose coefficients span 1e144 are not reliable)
        q = min(rational, key=lambda p: p.degree())
        isolated = sp.real_roots(sp.Poly(sp.sqf_part(q.as_expr()), q.gen))
        out = []
        for r in isolated:
            x = mpmath.mpmathify(sp.N(r, _DIGITS))
            if _common_root(numeric, x, mpmath):
                out.append((sp.Float(x, _DIGITS), r))
        return out
    # the working precision of the root finder grows with the span of the coefficients
    # (roots at 1 and -1e400 of 1e-400 x^2 + x - 1 need 1330 bits more than 80 digits
    # to converge), and doubles twice more when they still do not
    sizes = [abs(c) for c in pick if c != 0]
    extra = 4 * _DIGITS + 2 * int(mpmath.log(max(sizes) / min(sizes), 2))
    for _ in range(3):
        try:
            roots = mpmath.polyroots(pick, maxsteps=400, extraprec=extra)
            break
        except mpmath.libmp.NoConvergence:
            extra *= 2
    else:
        raise EquilibriumError(
            f"equilibria: the roots of a polynomial of degree {len(pick) - 1} in "
            f"{level[0].gen} (a level of the lex Groebner basis, at the partial solution "
            f"{', '.join(f'{k} = {sp.N(v, 15)}' for k, v in part.items())}) did not "
            f"converge at {extra // 2} bits beyond {_DIGITS} digits, so its real roots "
            "cannot all be listed; use .trim(guess=...) to find the equilibria "
            "numerically")
    roots = list(roots) if isinstance(roots, list | tuple) else [roots]
    clusters: list[list] = []
    for r in roots:
        for cl in clusters:
            if abs(r - cl[0]) <= mpmath.mpf(10) ** -12 * max(1, abs(r)):
                cl.append(r)
                break
        else:
            clusters.append([r])
    out = []
    for cl in clusters:
        r = sum(cl) / len(cl)  # a multiple root: the mean of its copies is the accurate one
        if abs(r.imag) > _ZERO * max(1, abs(r)):
            continue
        x = r.real
        if _common_root(numeric, x, mpmath):
            out.append((sp.Float(x, _DIGITS), None))
    return out


def _common_root(numeric, x, mpmath) -> bool:
    """Whether every polynomial (coefficient lists) vanishes at x, to 1e-20 of its terms."""
    for cs in numeric:
        value = mpmath.polyval(cs, x)
        size = sum(abs(c) * max(1, abs(x)) ** j for j, c in enumerate(reversed(cs)))
        if abs(value) > mpmath.mpf(10) ** -20 * size:
            return False
    return True


def _with_exact_forms(complete, eqs, unknowns, deadline) -> list[dict]:
    """The complete numeric solutions, each replaced by SymPy's exact form of the same
    point where its solve finds one within a short budget (it may find fewer points: the
    numeric ones are complete)."""
    try:
        with _limit(time.monotonic() + _EXACT_FORMS_BUDGET) as armed:
            if not armed:
                return complete  # no timer here (another thread): no unbounded solve
            exact = sp.solve(eqs, unknowns, dict=True)
    except _Timeout:
        _remaining(deadline)  # the whole budget, not only this one, ran out: stop
        return complete
    except (NotImplementedError, sp.PolynomialError, TypeError, ValueError):
        return complete
    exact = [e for e in _verified(exact, eqs, unknowns, strict=False)
             if all(u in e and not e[u].free_symbols for u in unknowns)]
    # a point takes the exact form that it alone matches and that matches it alone: two
    # roots that agree to 1e-20 (1 and 1 - 1e-400, with y = -1e-400 and 0) are not both
    # made the same exact point (and then listed once)
    matches = [[k for k, e in enumerate(exact)
                if all(_same_number(e[u], point[u]) for u in unknowns)]
               for point in complete]
    uses = [sum(k in m for m in matches) for k in range(len(exact))]
    return [exact[m[0]] if len(m) == 1 and uses[m[0]] == 1 else point
            for point, m in zip(complete, matches, strict=True)]


def _verified(sols, eqs, unknowns, strict: bool = True) -> list[dict]:
    """The solutions at which every equation holds: f = 0 with every denominator nonzero.

    A solution that fixes every symbol is judged by :func:`_vanishes`: an equation whose
    value is not finite (a pole) or whose residual exceeds 1e-20 of the size of its terms
    there is no solution (a root of a numerator where the denominator vanishes as well, as
    clearing denominators makes). One with symbols left (parameters, a family) is dropped
    when a denominator vanishes identically there. A point at which an equation cannot be
    evaluated to a number is not dropped unseen: with ``strict`` it raises
    :class:`EquilibriumError`; without (a candidate that only offers an exact form of a
    point found otherwise) it is left out.
    """
    out = []
    parts = [sp.fraction(sp.together(e)) for e in eqs]
    for sol in sols:
        # each value once at 60 digits (sin(2 atan(radical)) evaluated per term is slow)
        at = {k: v if v.free_symbols or isinstance(v, sp.Set) else sp.N(v, 60)
              for k, v in sol.items()}
        ok = True
        for num, den in parts:
            n_at, d_at = num.xreplace(sol), den.xreplace(sol)
            if d_at.free_symbols:
                ok = sp.cancel(d_at) != 0
            else:
                zero = _vanishes(den, at)
                ok = None if zero is None else not zero
            if ok and n_at != 0 and not n_at.free_symbols:
                ok = _vanishes(num, at)
            if ok is None:
                if not strict:
                    break
                shown = ", ".join(f"{text(k)} = {text(v)}" for k, v in sol.items())
                raise EquilibriumError(
                    f"equilibria: whether {text(num)} = 0 (or its denominator {text(den)} "
                    f"is zero) at the candidate {shown} cannot be decided: it does not "
                    "evaluate to a number there. It is neither listed nor dropped unseen; "
                    "use .trim(guess=...) near it to check it numerically")
            if not ok:
                break
        if ok:
            out.append(sol)
    return out


#: significant digits of each term of an equation when its residual is judged numerically
#: (:func:`_vanishes`): the sum is then known to ~1e-49 of the size of the terms, far below
#: the 1e-20 it is judged against, whatever their magnitude (mpmath has no exponent range)
_CHECK_DIGITS = 50
_CHECK_ZERO = sp.Rational(1, 10**20)


def _vanishes(e, sol) -> bool | None:
    """Whether an expression is zero at a point, to 1e-20 of the size of its terms (the
    sum of their absolute values there); None when it cannot be evaluated to a number.

    Never through doubles, whose range ends at 1.8e308 (the transducer's root at
    x = -5.3e78, with k2 = 1e-76, has terms of 1e364 in its force row, whose 50-digit sum
    became inf as a complex, so a real root was judged a nonzero residual and dropped):
    when every term is a rational number at the point (a Float is an exact binary
    rational), the residual and the size are exact rationals and the comparison is exact;
    else each term is evaluated to 50 significant digits and they are summed in mpmath
    (no exponent limit), which gives the residual to ~1e-49 of the size of the terms,
    whatever their magnitude. A term that is not finite (a pole) is no zero.
    """
    at = e.xreplace(sol)
    if at == 0:
        return True  # exactly (K - a y^2 at y = sqrt(K/a))
    terms = sp.Add.make_args(sp.expand(e))
    exact = {k: v.xreplace({f: sp.Rational(f) for f in v.atoms(sp.Float)})
             if isinstance(v, sp.Expr) else v for k, v in sol.items()}
    rational = [q.xreplace(exact) for q in terms]
    if all(q.is_Rational for q in rational):
        value = sp.Add(*rational)
        size = sp.Add(*(abs(q) for q in rational))
        return bool(abs(value) <= _CHECK_ZERO * size) if size else True
    at_terms = [q.xreplace(sol) for q in terms]
    if any(q.free_symbols for q in at_terms):
        at_terms = [at]  # terms in symbols that cancel in the whole: judged against 1
        unit = True
    else:
        unit = False
    import mpmath

    with mpmath.workdps(_CHECK_DIGITS + 10):
        vals = []
        for q in at_terms:
            w = _mp_number(q, mpmath)
            if w is None:
                return None
            if not mpmath.isfinite(w):
                return False  # a pole
            vals.append(w)
        value = mpmath.fsum(vals)
        size = mpmath.mpf(1) if unit else mpmath.fsum(abs(w) for w in vals)
        return bool(abs(value) <= mpmath.mpf(10) ** -20 * size) if size else True


def _same_number(a, b, floor: int = 1) -> bool:
    """Whether two numbers agree to 1e-20 of max(floor, |b|), in mpmath (no double: a root
    beyond 1.8e308 is compared too); False when one does not evaluate."""
    import mpmath

    with mpmath.workdps(_CHECK_DIGITS + 10):
        x, y = _mp_number(a, mpmath), _mp_number(b, mpmath)
        if x is None or y is None or not (mpmath.isfinite(x) and mpmath.isfinite(y)):
            return False
        return bool(abs(x - y) <= mpmath.mpf(10) ** -20 * max(floor, abs(y)))


def _mp_number(q, mpmath):
    """A number (without free symbols) to _CHECK_DIGITS significant digits as an mpmath
    mpc (inf or nan where it is not finite), or None when it does not evaluate to one."""
    try:
        w = sp.N(q, _CHECK_DIGITS)
    except (TypeError, ValueError, ZeroDivisionError, ArithmeticError):
        return None
    if w.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
        return mpmath.mpc(mpmath.inf, 0)
    try:
        re_, im_ = w.as_real_imag()
        return mpmath.mpc(mpmath.mpmathify(sp.Float(re_, _CHECK_DIGITS)),
                          mpmath.mpmathify(sp.Float(im_, _CHECK_DIGITS)))
    except (TypeError, ValueError, AttributeError):
        return None


_TRIG = (sp.sin, sp.cos, sp.tan, sp.cot, sp.sec, sp.csc)


def _has_trig_of(eqs, unknowns) -> bool:
    """Whether a trigonometric function of an unknown occurs in the equations."""
    us = set(unknowns)
    return any(node.args[0].free_symbols & us for e in eqs for node in sp.preorder_traversal(e)
               if isinstance(node, _TRIG))


def _trig_polynomial_form(eqs, unknowns):
    """The equations as a polynomial system in s_q = sin q, c_q = cos q, or None.

    An unknown q qualifies when it occurs only inside sin, cos, tan, cot, sec, csc of sums of
    integer multiples of the unknowns plus terms free of them (sin(2 q), cos(q - r + a)):
    tan = sin/cos and the like are rewritten, expand_trig turns multiple angles into
    polynomials in sin q and cos q, and these become new unknowns s_q, c_q with
    s_q^2 + c_q^2 = 1. Returns (numerators, denominators, new unknowns, {q: (s_q, c_q)}),
    or None when some q also occurs outside such functions (q sin q, sin(q^2), sin(q/2))
    or the result is not rational in the new unknowns.
    """
    us = set(unknowns)
    angles = {u for e in eqs for node in sp.preorder_traversal(e) if isinstance(node, _TRIG)
              for u in node.args[0].free_symbols & us}
    if not angles:
        return None
    recip = {sp.tan: lambda a: sp.sin(a) / sp.cos(a), sp.cot: lambda a: sp.cos(a) / sp.sin(a),
             sp.sec: lambda a: 1 / sp.cos(a), sp.csc: lambda a: 1 / sp.sin(a)}
    pairs = {q: (sp.Dummy(f"s_{q.name}", real=True), sp.Dummy(f"c_{q.name}", real=True))
             for q in sorted(angles, key=str)}
    new_unknowns = [u for u in unknowns if u not in angles]
    for sq, cq in pairs.values():
        new_unknowns += [sq, cq]
    nums, dens = [], []
    for e in eqs:
        for f, r in recip.items():
            e = e.replace(lambda n, f=f: isinstance(n, f) and bool(n.args[0].free_symbols & us),
                          lambda n, r=r: r(n.args[0]))
        for node in sp.preorder_traversal(e):
            if isinstance(node, sp.sin | sp.cos) and node.args[0].free_symbols & us:
                arg = sp.expand(node.args[0])
                coeffs = [arg.coeff(q) for q in angles]
                if any(not c.is_integer for c in coeffs) or \
                        (arg - sum(c * q for c, q in zip(coeffs, angles, strict=True))
                         ).free_symbols & us:
                    return None  # sin(q/2), sin(q^2), sin(q*r): not a multiple angle
        e = sp.expand_trig(e)
        e = e.xreplace({sp.sin(q): sq for q, (sq, _) in pairs.items()})
        e = e.xreplace({sp.cos(q): cq for q, (_, cq) in pairs.items()})
        if e.free_symbols & angles:
            return None  # q also outside sin and cos (q sin q): no polynomial system
        num, den = sp.fraction(sp.together(e))
        if not (num.is_polynomial(*new_unknowns) and den.is_polynomial(*new_unknowns)):
            return None
        nums.append(sp.expand(num))
        dens.append(den)
    nums += [sq**2 + cq**2 - 1 for sq, cq in pairs.values()]
    return nums, dens, new_unknowns, pairs


def _angle(sv, cv):
    """The angle q in (-pi, pi] with sin q = sv, cos q = cv (sv^2 + cv^2 = 1), in its
    simplest exact form: atan2 where it evaluates (atan2(0, -1) = pi), else +-acos(cv)
    when sv is +-sqrt(1 - cv^2), asin(sv) when cv is +sqrt(1 - sv^2) (cos q >= 0), else
    atan2(sv, cv)."""
    a = sp.atan2(sv, cv)
    if not a.has(sp.atan2):
        return a
    root = sp.sqrt(1 - cv**2)
    for sign in (1, -1):
        if sp.simplify(sv - sign * root) == 0:
            return sign * sp.acos(cv)
    if sp.simplify(cv - sp.sqrt(1 - sv**2)) == 0:
        return sp.asin(sv)
    return a


def _solve_one_angle(form, unknowns):
    """Every solution, exactly, of a system in one angle q with rational coefficients, or None.

    With tau = tan(q/2) (sin q = 2 tau / (1 + tau^2), cos q = (1 - tau^2) / (1 + tau^2)),
    f = 0 becomes rational in tau, and its real roots are isolated exactly
    (:func:`_real_roots_1d`); each gives q = 2 atan(tau) in (-pi, pi). The one angle the
    substitution cannot reach, q = pi (tau infinite), is tested on its own with
    sin q = 0, cos q = -1. None when the system is not of that kind (symbols other than
    the unknowns, another angle): the Groebner path of :func:`_solve_trig` solves it.
    """
    nums, dens, _, pairs = form
    if len(pairs) != 1:
        return None
    ((q, (sq, cq)),) = pairs.items()
    rows = [n / d for n, d in zip(nums, dens, strict=False)]  # the last num is s^2 + c^2 - 1
    tau = sp.Dummy("tau", real=True)
    half = {sq: 2 * tau / (1 + tau**2), cq: (1 - tau**2) / (1 + tau**2)}
    others = [u for u in unknowns if u != q]
    inner = _real_roots_1d([sp.cancel(r.xreplace(half)) for r in rows], [*others, tau])
    if inner is None or any(tau not in sol for sol in inner):
        return None
    out = [{**{u: sol[u] for u in others if u in sol}, q: 2 * sp.atan(sol[tau])}
           for sol in inner]
    if any(d.xreplace({sq: 0, cq: -1}) == 0 for d in dens):
        return out  # an equation has no value at q = pi (tan q has; 1/sin q has not)
    at_pi = [sp.cancel(r.xreplace({sq: 0, cq: -1})) for r in rows]
    at_pi = [r for r in at_pi if r != 0]
    if not at_pi:
        found = [{}] if not others else None  # the other unknowns left free: a family
    else:
        found = _real_roots_1d(at_pi, others) if others else (
            [] if all(r.is_zero is False for r in at_pi) else None)
    if found is None:
        return None
    return out + [{**sol, q: sp.pi} for sol in found]


def _solve_trig(eqs, unknowns, deadline):
    """Every solution of a system polynomial in the sines and cosines of its angles, or None.

    With s_q = sin q, c_q = cos q (:func:`_trig_polynomial_form`), f = 0 becomes a
    polynomial system with s_q^2 + c_q^2 = 1, whose solutions SymPy's solve finds by
    Groebner bases: all of them, where each angle is then the one q = atan2(s_q, c_q) in
    (-pi, pi]. (Solving in q directly, SymPy substitutes tan(q/2) and loses q = pi, where
    it is infinite.) Solutions with s_q or c_q provably not real, or with a denominator of
    the equations that vanishes, are dropped. None when the system is not of that form or
    the solve leaves a family in s_q, c_q (the general path handles those).
    """
    form = _trig_polynomial_form(eqs, unknowns)
    if form is None:
        return None
    exact = _solve_one_angle(form, unknowns)
    if exact is not None:
        return exact  # exact: no check needed (see _solve_exact)
    nums, dens, new_unknowns, pairs = form
    if any(n == 0 for n in nums):
        nums = [n for n in nums if n != 0]
    try:
        sols = _solve_with_budget(nums, new_unknowns, _remaining(deadline))
    except (NotImplementedError, sp.PolynomialError):
        return None
    if not sols:
        # an empty answer is a proof only as a Groebner basis {1}: no complex solution
        try:
            if list(sp.groebner(nums, *new_unknowns)) == [1]:
                return []
        except (sp.PolynomialError, NotImplementedError):
            pass
        return None
    trig_syms = {x for pair in pairs.values() for x in pair}
    out = []
    for sol in sols:
        if any(x not in sol for x in new_unknowns) or any(
                v.free_symbols & set(new_unknowns) for v in sol.values()):
            return None  # a family: the general path names it
        if _is_real_solution({x: sol[x] for x in trig_syms}, list(trig_syms)) is False:
            continue
        if any(sp.simplify(d.xreplace(sol)) == 0 for d in dens):
            continue  # a root of a numerator where the equation is not defined
        mapped = {u: sol[u] for u in unknowns if u in sol}
        for q, (sq, cq) in pairs.items():
            mapped[q] = _angle(sol[sq], sol[cq])
        if mapped not in out:
            out.append(mapped)
    return _verified(out, eqs, unknowns)


_MAX_SPLITS = 6


def _solve_cases(eqs, unknowns, deadline, notes=None,
                 held=None) -> list[tuple[dict, bool]]:
    """(solution, certain) pairs of f = 0, splitting non-smooth terms into smooth cases.

    sign(z), |z| and Piecewise of the unknowns are replaced, one at a time, by their value
    on each region (sign(z) = 1 where z > 0, -1 where z < 0); each smooth case is solved
    exactly and its solutions are kept only where they lie in the region. ``certain`` is
    False when the region test depends on symbols. SymPy's own solve of such equations
    misses solutions (x + sign(x) = 0 at x = 0). On z = 0 itself, with ``held`` (the
    :class:`_Multipliers` of the solve), sign(z) is the unknown mu of the surface
    (Filippov, see :func:`equilibria`): the solution carries mu as a key (mu -> mu when it
    is left free), and :func:`_bands` turns it into the set. Without ``held``, sign(0) = 0.
    """
    nodes = _split_nodes(eqs, unknowns)
    if not nodes or len(nodes) > _MAX_SPLITS:
        if held is not None and any(_mode_surface(n) is not None for n in nodes):
            shown = ", ".join(text(n.xreplace(held.inverse)) for n in nodes)
            raise EquilibriumError(
                f"equilibria: the equations hold {len(nodes)} non-smooth terms ({shown}), "
                f"more than the {_MAX_SPLITS} that are split into cases; solved whole, the "
                "equilibria held on a surface of sign (stuck friction) would be missed. "
                "Use .trim(guess=...) to find an equilibrium numerically, or give values "
                "(params=, inputs=) that remove some of the terms")
        if nodes and notes is not None and _has_trig_of(eqs, unknowns):
            notes.add("trig-incomplete")  # too many cases: solved whole by SymPy
        return [(sol, True) for sol in _solve_exact(eqs, unknowns, deadline, notes)]
    node = nodes[0]
    out: list[tuple[dict, bool]] = []
    surface = None if held is None else _mode_surface(node)
    if surface is not None:
        out.extend(_stuck_case(eqs, node, surface, unknowns, deadline, notes, held))
    for k, (value, conds, extra) in enumerate(_cases(node)):
        if surface is not None and (extra or k == 2):
            continue  # z = 0 (sign's third case, Heaviside's H0): solved with mu above
        case = [e.xreplace({node: value}) for e in eqs] + extra
        case = [e for e in case if e != 0] or [sp.S.Zero]
        for sol, sure in _solve_cases(case, unknowns, deadline, notes, held):
            _remaining(deadline)
            verdict = _holds(conds, sol)
            if verdict is not False:
                out.append((sol, sure and verdict is True))
    unique: list[tuple[dict, bool]] = []
    for sol, sure in out:
        for k, (other, other_sure) in enumerate(unique):
            if other == sol:
                unique[k] = (other, other_sure or sure)
                break
        else:
            unique.append((sol, sure))
    return unique


def _as_sign(term):
    """A mode's term as sign(z): sign(z) itself, or 2 Heaviside(z) - 1."""
    return 2 * term - 1 if isinstance(term, sp.Heaviside) else term


class _Multipliers:
    """The unknowns mu = sign(z) on the surfaces z = 0 met while splitting, one per surface
    (sign(-z) is -mu: the same mode), and what a message or a :class:`Stuck` needs."""

    def __init__(self, inverse: dict, mass_signs: list):
        self.inverse = inverse        # solve symbol -> the user's state
        self.mass_signs = mass_signs  # arguments of sign in the mass matrix E
        self.surface: dict = {}       # mu -> z (in solve symbols)
        self.term: dict = {}          # mu -> sign(z) as the model holds it

    def of(self, z, node):
        """(mu, s) with sign(z) = s mu on z = 0: one mu per surface, whichever side names it."""
        for mu, w in self.surface.items():
            if sp.expand(z - w) == 0:
                return mu, 1
            if sp.expand(z + w) == 0:
                return mu, -1
        mu = sp.Dummy(f"mu{len(self.surface)}", real=True)
        self.surface[mu] = z
        self.term[mu] = sp.Heaviside(z) if _is_heaviside(node) else node
        return mu, 1

    def name(self, mu) -> str:
        return text(self.term[mu].xreplace(self.inverse))

    def show(self, e) -> str:
        """An expression of the solve in the user's terms, each mu shown as its sign(z)."""
        return text(e.xreplace({mu: _as_sign(self.term[mu]) for mu in self.surface})
                    .xreplace(self.inverse))

    def record(self, mu, value, floats: bool) -> Stuck:
        z = self.surface[mu]
        heaviside = isinstance(self.term[mu], sp.Heaviside)
        if value == mu:
            value = sp.Interval(0, 1) if heaviside else sp.Interval(-1, 1)
        else:
            if heaviside:
                value = sp.simplify((1 + value) / 2)  # H = (1 + sign)/2
            if floats:
                value = _as_float(value)
        user = z.xreplace(self.inverse)
        friction = velocities_only(user)  # a relative velocity: friction at rest
        return Stuck(surface=user, term=self.term[mu].xreplace(self.inverse),
                     value=value.xreplace(self.inverse), friction=friction)


def _mass_matrix_signs(model, syms) -> list:
    """The surfaces of the sign and Heaviside modes that the mass matrix E holds, in the
    solve's symbols."""
    out = []
    if not (model.table.nonsmooth or model.table.piecewise):
        return out
    for e in model.E.values():
        if not e.is_Number:
            user = model.table.to_sympy(e)
            out += [z.xreplace(syms) for n in user.atoms(sp.sign, sp.Piecewise)
                    if (z := _mode_surface(n)) is not None]
    return out


def _on_surface(e, z, mu):
    """e on the surface z = 0 with sign(z) = mu (sign(-z) = -mu), Heaviside(+-z) =
    (1 +- mu)/2 (Filippov: the convex hull of the values on the two sides), |z| = 0 and
    the other relations of z at their values there (:func:`on_surfaces_sympy`)."""
    def side(w):
        w = sp.expand(w)
        return 1 if sp.expand(w - z) == 0 else -1 if sp.expand(w + z) == 0 else 0

    e = e.replace(lambda n: isinstance(n, sp.sign) and side(n.args[0]) != 0,
                  lambda n: side(n.args[0]) * mu)
    e = e.replace(lambda n: isinstance(n, sp.Piecewise) and _is_heaviside(n)
                  and side(_mode_surface(n)) != 0,
                  lambda n: (1 + side(_mode_surface(n)) * mu) / 2)
    return on_surfaces_sympy(e, [z])


def _mode_surface(node):
    """z of a mode sign(z) or Heaviside(z) (as the Piecewise((0, z < 0), (1, z > 0),
    (H0, True)) that the model holds), else None."""
    if isinstance(node, sp.sign):
        return node.args[0]
    if not isinstance(node, sp.Piecewise) or len(node.args) != 3:
        return None
    (a, r1), (b, r2), (_, last) = node.args
    if (a, b) != (0, 1) or last != sp.true:
        return None

    def below(r):  # d with r <=> d < 0
        if isinstance(r, sp.StrictLessThan):
            return r.lhs - r.rhs
        if isinstance(r, sp.StrictGreaterThan):
            return r.rhs - r.lhs
        return None

    z, w = below(r1), below(r2)
    if z is None or w is None or sp.expand(z + w) != 0:
        return None
    return z


def _is_heaviside(node) -> bool:
    return not isinstance(node, sp.sign) and _mode_surface(node) is not None


def _stuck_case(eqs, node, z, unknowns, deadline, notes, held):
    """The solutions on the surface z = 0 of the mode sign(z) or Heaviside(z) (``node``),
    with sign(z) = mu an unknown in [-1, 1] (so Heaviside(z) = (1 + mu)/2 in [0, 1])."""
    mu, side = held.of(sp.expand(z), node)
    if any(sp.expand(w - z) == 0 or sp.expand(w + z) == 0 for w in held.mass_signs):
        raise EquilibriumError(
            f"equilibria: the mass matrix holds {held.name(mu)}; on its surface "
            f"{text(z.xreplace(held.inverse))} = 0 the set of vector fields (Filippov) is "
            "not phi with sign = mu in [-1, 1], so the equilibria held there cannot be "
            "found this way; use .trim(guess=...) or simulate")
    case = [_on_surface(e, z, side * mu) for e in eqs] + [z]
    mus = [m for m in held.surface if any(e.has(m) for e in case)]
    for e in case:
        for a in mus:
            for b in mus:
                if sp.simplify(sp.diff(e, a, b)) != 0:
                    names = " and ".join(sorted({held.name(a), held.name(b)}))
                    raise EquilibriumError(
                        f"equilibria: on the switching surface of {names} the equations "
                        f"are not affine in the sign ({held.show(e)} = 0); "
                        "the set of vector fields there (Filippov's convex hull) is not the "
                        "one this solve reports. Use .trim(guess=...) or simulate")
    # z = 0 solved for an unknown it holds linearly (x' = vb of the belt's x' - vb) and
    # substituted: the terms of z that SymPy has already rewritten (|z|^2 as z^2) vanish too,
    # and x' = 0 beside it becomes vb = 0, a proof of no solution
    rest, back = [*unknowns], {}
    for u in unknowns:
        try:
            p = sp.Poly(z, u)
        except sp.PolynomialError:
            continue
        if p.degree() == 1 and not p.LC().free_symbols & set(unknowns) \
                and p.LC().is_zero is False:
            back = {u: sp.expand(-p.all_coeffs()[1] / p.LC())}
            case = [sp.expand(e.xreplace(back)) if e.is_polynomial() else e.xreplace(back)
                    for e in case]
            rest.remove(u)
            break
    case = [e for e in case if e != 0] or [sp.S.Zero]
    if any(not e.free_symbols & {*rest, mu} and e.is_zero is not True for e in case):
        # vb = 0 of the belt: no solution (for generic values of the symbols, the rule of
        # the smooth solve; SymPy's solve would pass over an equation free of the unknowns)
        return []
    out = []
    # mu first: SymPy solves for it where it can (mu = (F - k x)/Fs, x left free), the form
    # that :func:`_bands` turns into the band of x, also for a nonlinear spring
    for sol, sure in _solve_cases(case, [mu, *rest], deadline, notes, held):
        sol = dict(sol)
        for u, value in back.items():
            sol[u] = value.xreplace(sol)
        sol.setdefault(mu, mu)  # left free: any value in [-1, 1] (checked by _bands)
        out.append((sol, sure))
    return out


def _bands(sol, unknowns, held):
    """(solution with bands, multipliers held, inside) of a solution with multipliers mu,
    or None when no mu in [-1, 1] solves it.

    A free mu (sol[mu] = mu) that the states depend on moves them along a segment: it must
    move one state only, affinely; that state spans the interval between its values at
    mu = -1 and 1 (as Min/Max where the slope's sign is not known), and any other state
    that follows it is given in terms of it. A mu fixed by the equations is either a
    function of the parameters (``inside`` is then whether |mu| <= 1: True, or None when
    it depends on the symbols; a proof of |mu| > 1 drops the solution) or a function of
    one free state, which then spans the interval where |mu| <= 1 (in closed form when
    affine, else by SymPy's solveset when that gives one interval). Anything else is no
    box: EquilibriumError.
    """
    on = [m for m in sol if m in held.surface]
    if not on:
        return sol, [], True
    sol = dict(sol)
    states = [u for u in unknowns if u in sol]
    free_mu = [m for m in on if sol[m] == m]
    inside = True
    bands: dict = {}

    def no_box(why):
        names = ", ".join(held.name(m) for m in on)
        shown = ", ".join(f"{text(held.inverse.get(u, u))} = "
                          f"{held.show(sol[u])}" for u in states)
        mus = ", ".join(held.name(m) for m in free_mu)
        raise EquilibriumError(
            f"equilibria: with {names} held on their surfaces the equilibria form a set that "
            f"is not an interval in each state ({why}): {shown}"
            + (f" for {mus} anywhere in [-1, 1]" if mus else "")
            + ". It cannot be reported as a band; use .trim(guess=...) for one of its points")

    def slope(expr, var):
        """d expr / d var, for expr affine in var."""
        c = sp.simplify(sp.diff(expr, var))
        if c.has(var) or c.is_zero:
            no_box(f"{held.show(expr)} is not affine in "
                   f"{text(held.inverse.get(var, var))}")
        return c

    def ordered(lo, hi, c):
        """The ends in order: by the sign of the slope c where it is known, else as
        Min/Max (k1 - k2 of the notes' (k1 - k2 exp(-k3 |v|)) sign(v) has no known sign)."""
        lo, hi = sp.simplify(lo), sp.simplify(hi)
        if c.is_positive:
            return lo, hi
        if c.is_negative:
            return hi, lo
        return sp.Min(lo, hi), sp.Max(lo, hi)

    for u in states:
        if len(sol[u].free_symbols & set(free_mu)) > 1:
            no_box(f"{text(held.inverse[u])} moves with several signs")
    for m in free_mu:
        deps = [u for u in states if sol[u].has(m)]
        if not deps:
            continue
        s0 = deps[0]
        c = slope(sol[s0], m)
        lo, hi = ordered(sol[s0].subs(m, -1), sol[s0].subs(m, 1), c)
        if (lo.free_symbols | hi.free_symbols) & set(unknowns):
            no_box(f"the ends of the band of {text(held.inverse[s0])} move with other states")
        back = (s0 - sol[s0].subs(m, 0)) / c  # mu in terms of the banded state
        for u in deps[1:]:
            sol[u] = sp.simplify(sol[u].xreplace({m: back}))
        sol[m] = sp.simplify(back)
        bands[s0] = sp.Interval(lo, hi)
    for m in on:
        if m in free_mu:
            continue
        g = sol[m]
        if g.free_symbols & set(free_mu):
            no_box(f"{held.name(m)} depends on another held sign")
        depends = g.free_symbols & set(unknowns)
        if not depends:
            verdict = _holds([g >= -1, g <= 1], {})
            if verdict is False:
                return None
            if verdict is None:
                inside = None
            continue
        if len(depends) > 1:
            no_box(f"{held.name(m)} = {held.show(g)} holds several states")
        (s,) = depends
        c = sp.simplify(sp.diff(g, s))
        if not c.has(s) and not c.is_zero:
            c = slope(g, s)  # g = g0 + c s, and |g| <= 1 where s is between (-+1 - g0)/c
            g0 = g.subs(s, 0)
            end_lo, end_hi = ordered((-1 - g0) / c, (1 - g0) / c, c)
            band = sp.Interval(end_lo, end_hi)
        else:  # a nonlinear spring (k x^3 = Fs mu): where -1 <= g <= 1, when one interval
            band = _where_in_unit(g, s)
            if band is None:
                no_box(f"the set where -1 <= {held.show(g)} <= 1 is not one interval that "
                       "SymPy can find")
        if s in bands:
            band = bands[s].intersect(band)
            if band is sp.S.EmptySet:
                return None
            if not isinstance(band, sp.Interval):
                no_box(f"the bands of {text(held.inverse[s])} cannot be intersected")
        bands[s] = band
    for s, band in bands.items():
        if band is sp.S.EmptySet:
            return None
        sol[s] = next(iter(band)) if isinstance(band, sp.FiniteSet) else band
    return sol, on, inside


def _where_in_unit(g, s):
    """The set of real s with -1 <= g(s) <= 1 as one Interval (or FiniteSet, or EmptySet),
    or None when SymPy does not give it in that form."""
    try:
        upper = sp.solveset(g - 1 <= 0, s, sp.S.Reals)
        lower = sp.solveset(g + 1 >= 0, s, sp.S.Reals)
    except (NotImplementedError, ValueError, TypeError):
        return None
    band = upper.intersect(lower)
    if isinstance(band, sp.Interval | sp.FiniteSet) or band is sp.S.EmptySet:
        return band
    if isinstance(upper, sp.Interval) and isinstance(lower, sp.Interval):
        lo, hi = sp.Max(upper.start, lower.start), sp.Min(upper.end, lower.end)
        if not (lo.has(sp.Max) or hi.has(sp.Min)):
            gap = sp.simplify(hi - lo)
            if gap.is_negative:
                return sp.S.EmptySet
            if gap.is_nonnegative:
                return sp.Interval(lo, hi)
    return None


def _split_nodes(eqs, unknowns) -> list:
    us = set(unknowns)
    nodes = []
    for e in eqs:
        for node in sp.preorder_traversal(e):
            if isinstance(node, sp.sign | sp.Abs | sp.Piecewise) and node.free_symbols & us \
                    and node not in nodes:
                nodes.append(node)
    return nodes


def _cases(node):
    """(value, region conditions, extra equations) for each region of a non-smooth node."""
    if isinstance(node, sp.sign):
        z = node.args[0]
        return [(sp.S.One, [z > 0], []), (sp.S.NegativeOne, [z < 0], []), (sp.S.Zero, [], [z])]
    if isinstance(node, sp.Abs):
        z = node.args[0]
        return [(z, [z >= 0], []), (-z, [z < 0], [])]
    out, before = [], []
    for value, cond in node.args:
        out.append((value, [cond, *[sp.Not(c) for c in before]], []))
        before.append(cond)
    return out


def _holds(conds, sol) -> bool | None:
    """Whether a solution lies in a region: True, False, or None (depends on symbols)."""
    verdict = True
    for c in conds:
        try:
            v = c.subs(sol)
            if v not in (sp.true, sp.false):
                v = _numeric_verdict(v)
            if v not in (sp.true, sp.false):
                v = sp.simplify(v)
        except TypeError:  # a comparison of a non-real value: not in any real region
            return False
        if v == sp.false:
            return False
        if v != sp.true:
            verdict = None
    return verdict


def _numeric_verdict(rel):
    """A comparison of numbers decided at 50 digits when its sides differ by more than
    1e-30 of their size (the real roots of a cubic against a kink: SymPy's simplify of
    such a comparison goes through minpoly and can take minutes); else ``rel`` itself.
    In mpmath, not doubles: sides beyond 1.8e308 (or below 1e-308) are decided too."""
    if not isinstance(rel, sp.core.relational.Relational) or rel.free_symbols:
        return rel
    import mpmath

    with mpmath.workdps(_CHECK_DIGITS + 10):
        try:
            a, b = _mp_number(rel.lhs, mpmath), _mp_number(rel.rhs, mpmath)
            d = _mp_number(rel.lhs - rel.rhs, mpmath)
        except (TypeError, ValueError, ZeroDivisionError):
            return rel
        if a is None or b is None or d is None \
                or not all(mpmath.isfinite(w) for w in (a, b, d)):
            return rel
        size = max(abs(a), abs(b))
        tiny = mpmath.mpf(10) ** -30 * size
        if size == 0 or abs(d.imag) > tiny or abs(d.real) <= tiny:
            return rel
        return sp.true if rel.func(sp.Float(d.real, _CHECK_DIGITS), 0) else sp.false


def _proven_unsolvable(eqs, unknowns, timeout) -> bool:
    """True when f = 0 provably has no real solution (an empty solve alone is no proof).

    Proofs: an equation that is a nonzero constant; a polynomial system whose Groebner
    basis is {1} (no complex solution); or a solve over the complex numbers whose every
    solution is provably not real.
    """
    if any(not (e.free_symbols & set(unknowns)) and e.is_zero is False for e in eqs):
        return True
    nums = [sp.numer(sp.together(e)) for e in eqs]
    if all(n.is_polynomial(*unknowns) for n in nums):
        try:
            if list(sp.groebner(nums, *unknowns)) == [1]:
                return True
        except (sp.PolynomialError, NotImplementedError):
            pass
    plain = {u: sp.Dummy(u.name) for u in unknowns}
    try:
        sols = _solve_with_budget([e.xreplace(plain) for e in eqs], list(plain.values()),
                                  timeout)
    except (NotImplementedError, TypeError, ValueError):  # e.g. x < 0 of a complex x
        return False
    return bool(sols) and all(any(v.is_real is False for v in sol.values()) for sol in sols)


def _substitute_linear(eqs, unknowns, accept, only_unknowns=False, tidy=lambda q: q):
    """Solve and substitute, one at a time, the equations linear in a single unknown whose
    polynomial in it ``accept`` takes (v = 0, r i - u = 0). Returns (the nonzero equations
    left, the unknowns left, the values found), or None when ``only_unknowns`` and an
    equation holds a symbol that is not an unknown. ``tidy`` simplifies each substituted
    equation."""
    live = [e for e in eqs if e != 0]
    rest, fixed = list(unknowns), {}
    changed = True
    while changed:
        changed = False
        for e in live:
            mine = e.free_symbols & set(rest)
            if only_unknowns and e.free_symbols - mine:
                return None
            if len(mine) != 1:
                continue
            (u,) = mine
            try:
                p = sp.Poly(e, u)
            except sp.PolynomialError:
                continue
            if p.degree() != 1 or not accept(p):
                continue
            a, b = p.all_coeffs()
            fixed[u] = -b / a
            live = [tidy(q.xreplace({u: fixed[u]})) for q in live if q is not e]
            live = [q for q in live if q != 0]
            rest.remove(u)
            changed = True
            break
    return live, rest, fixed


def _real_roots_1d(eqs, unknowns):
    """The real solutions, by exact isolation, of a system that reduces to one rational
    equation in one unknown, with rational coefficients.

    Equations linear in a single unknown (v = 0, r i - u = 0) are solved and substituted
    first, so a mechanical model with one coordinate qualifies. None when the system is
    not of that kind. The roots are given in the real radical form sympy.solve finds where
    one matches, else as CRootOf (exact either way).
    """
    reduced = _substitute_linear(eqs, unknowns,
                                 lambda p: p.domain.is_QQ or p.domain.is_ZZ,
                                 only_unknowns=True, tidy=sp.cancel)
    if reduced is None:
        return None  # symbols other than the unknowns: the general solve
    live, rest, fixed = reduced
    if any(not (q.free_symbols & set(rest)) for q in live):
        # an equation left without unknowns: a nonzero number proves there is no solution
        return [] if all(q.is_zero is False for q in live if not q.free_symbols) else None
    if not live:
        return [fixed] if not rest else None  # a family: the general path names it
    if len(rest) != 1 or len(live) != 1:
        return None
    z = rest[0]
    e = live[0]
    num, den = sp.fraction(sp.cancel(sp.together(e)))
    try:
        pn = sp.Poly(num, z)
        pd = sp.Poly(den, z)
    except sp.PolynomialError:
        return None
    if not (pn.domain.is_QQ or pn.domain.is_ZZ) or pn.degree() < 1:
        return None
    roots = []
    for r in sp.real_roots(pn):
        if r in roots:
            continue  # a multiple root (1 - cos q = 0: tau^2 = 0) is one equilibrium
        if pd.eval(r) == 0:  # cancel() removed common factors: cannot happen, fail closed
            continue
        roots.append(r)
    nice = []
    if pn.degree() <= 4 and not all(r.is_Rational for r in roots):
        try:
            nice = sp.solve(num, z)
        except NotImplementedError:
            nice = []
    # a root takes the radical form that agrees with it to 1e-20 of its own size (not of
    # max(1, |r|): the roots +-1e-30 of x^2 = 1e-60 would both take the first form, and
    # be listed once); a form with I (casus irreducibilis) reads worse than CRootOf: not
    # taken
    nice = [c for c in nice if not c.has(sp.I)]
    matches = [[k for k, c in enumerate(nice) if _same_number(c, r, floor=0)] for r in roots]
    uses = [sum(k in m for m in matches) for k in range(len(nice))]
    return [{**fixed, z: nice[m[0]] if len(m) == 1 and uses[m[0]] == 1 else r}
            for r, m in zip(roots, matches, strict=True)]


_SAMPLES = 8


def sampled_never_real(v, n: int = _SAMPLES) -> tuple[bool, int]:
    """(complex at every sample, samples evaluated) for an expression in symbols.

    Each symbol is drawn within its assumptions (positive: 10**U(-1, 1); negative: minus
    that; otherwise real in (-10, 10)); a sample that does not evaluate is skipped. This is
    evidence, not proof (a root may be real on a set the samples miss): it only flags.
    """
    rng = np.random.default_rng(7)
    syms = sorted(v.free_symbols, key=str)
    bad = seen = 0
    for _ in range(n):
        vals = {}
        for s_ in syms:
            mag = 10 ** rng.uniform(-1, 1)
            if s_.is_positive or s_.is_nonnegative:
                vals[s_] = sp.Float(mag)
            elif s_.is_negative or s_.is_nonpositive:
                vals[s_] = sp.Float(-mag)
            else:
                vals[s_] = sp.Float(rng.uniform(-10, 10))
        try:
            w = complex(sp.N(v.xreplace(vals), 30))
        except (TypeError, ValueError, ZeroDivisionError):
            continue
        if not np.isfinite(w.real) or not np.isfinite(w.imag):
            continue
        seen += 1
        bad += abs(w.imag) > 1e-12 * max(1.0, abs(w.real))
    return (seen >= n // 2 and bad == seen), seen


def _counted_verdicts(eqs, unknowns, sols) -> list:
    """Realness proven by counting real roots, or None per solution where it cannot be.

    For a smooth system that reduces (by equations linear in one unknown with constant
    coefficients: v = 0) to one polynomial equation p(z) = 0 of degree 2 or 3 in one
    unknown with coefficients in the parameters, the sign of the discriminant D, when
    SymPy proves it under the parameters' assumptions, gives the number of real roots:
    degree 2: D > 0 two, D < 0 none; degree 3: D > 0 three, D < 0 one (and D != 0 means
    they are distinct). With k real roots among the degree-many distinct candidates,
    when exactly k candidates are proven real (is_real), the others are proven not real;
    k = 0 drops all, k = degree keeps all. (K x + a x^3 = c with K, a > 0 has
    D = -a (4 K^3 + 27 a c^2) < 0: one real root, not three.)
    """
    none = [None] * len(sols)
    if _split_nodes(eqs, unknowns):
        return none
    live, rest, _ = _substitute_linear(eqs, unknowns,
                                       lambda p: p.LC().is_number and p.LC() != 0)
    if len(rest) != 1 or len(live) != 1:
        return none
    z = rest[0]
    try:
        p = sp.Poly(sp.numer(sp.together(live[0])), z)
    except sp.PolynomialError:
        return none
    deg = p.degree()
    if deg not in (2, 3) or any(c.has(*unknowns) for c in p.all_coeffs()) \
            or p.LC().is_zero is not False:
        return none
    disc = sp.factor(sp.discriminant(p))
    if disc.is_positive:
        real = deg
    elif disc.is_negative:
        real = deg - 2
    else:
        return none
    if len(sols) != deg or any(z not in sol for sol in sols):
        return none
    values = [sol[z] for sol in sols]
    if real == 0:
        return [False] * deg
    if real == deg:
        return [True] * deg
    proven = [v.is_real is True for v in values]
    if sum(proven) != real:
        return none
    return [bool(k) for k in proven]


def _is_real_solution(sol: dict, unknowns) -> bool | None:
    """True/False when every/some value is (not) real; None when it depends on symbols."""
    verdict = True
    for sym, v in sol.items():
        if sym not in unknowns:
            continue
        if v.is_real:
            continue
        if v.is_real is False:
            return False
        if v.free_symbols:
            verdict = None  # real for some values of the parameters, inputs or unknowns
            continue
        if not real_to_50_digits(v):
            return False
    return verdict


def real_to_50_digits(v) -> bool:
    """A number SymPy cannot classify (a root written with I) is real when its imaginary
    part vanishes to 50 digits, relative to max(1, |real part|)."""
    w = sp.N(v, 50)
    return bool(abs(sp.im(w)) <= sp.Float("1e-40", 50) * max(1, abs(sp.re(w))))


def _as_float(v):
    """A real solution found from rationals, back in floats (imaginary rounding dropped)."""
    if v.free_symbols:
        return v.evalf()
    w = sp.N(v, 30)
    return sp.Float(sp.re(w), 15)


def _solve_with_budget(eqs, unknowns, timeout):
    """sympy.solve(eqs, unknowns, dict=True), stopped after ``timeout`` seconds."""
    if timeout is None:
        return sp.solve(eqs, unknowns, dict=True)
    with _limit(time.monotonic() + timeout) as armed:
        if armed:
            return sp.solve(eqs, unknowns, dict=True)
    return _solve_in_child(eqs, unknowns, timeout)


def _solve_in_child(eqs, unknowns, timeout):
    """The solve in a fresh Python process (safe from any thread), ended at the limit.

    A plain subprocess, not multiprocessing: its "spawn" start re-imports the user's main
    script in the child (running it again), and "fork" is unsafe from a threaded process.
    The child is its own main thread, so it keeps the budget with SIGALRM; the parent
    allows a minute more for the child's start-up (importing SymPy) before ending it.
    """
    import os
    import pickle
    import subprocess
    import sys

    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
    code = "from dynsim.analysis.equilibrium import _child_main; _child_main()"
    try:
        done = subprocess.run([sys.executable, "-c", code],
                              input=pickle.dumps((eqs, unknowns, timeout)),
                              capture_output=True, timeout=timeout + 60, env=env, check=False)
    except subprocess.TimeoutExpired:
        raise _Timeout from None
    try:
        kind, payload = pickle.loads(done.stdout)
    except Exception:  # noqa: BLE001 - the child died before it could answer
        tail = done.stderr.decode(errors="replace").strip().splitlines()[-1:] or ["no output"]
        raise EquilibriumError(
            f"equilibria: the process solving f(x, u) = 0 failed ({tail[0]}); use "
            ".trim(guess=...) to find an equilibrium numerically") from None
    if kind == "timeout":
        raise _Timeout
    if kind == "error":
        raise NotImplementedError(payload)
    return payload


def _child_main():  # pragma: no cover - runs in the child process
    import pickle
    import sys

    eqs, unknowns, timeout = pickle.loads(sys.stdin.buffer.read())
    try:
        answer = ("ok", _solve_with_budget(eqs, unknowns, timeout))
    except _Timeout:
        answer = ("timeout", None)
    except (NotImplementedError, sp.PolynomialError) as exc:
        answer = ("error", str(exc))
    sys.stdout.buffer.write(pickle.dumps(answer))
    sys.stdout.buffer.flush()


def _with_constant_rates(model, inputs):
    """inputs= with each input "<u>_dot" that is left out, beside an input u that is given,
    at 0: the rate of a constant input (a prescribed displacement's velocity, a
    rectifier's source rate), as simulate fills it from u's signal."""
    inputs = dict(inputs or {})
    given = {model.inputs[model.input_index(k)].name for k in inputs}
    for u in model.inputs:
        if u.name.endswith("_dot") and u.name[:-4] in given and u.name not in given:
            inputs[u] = 0
    return inputs


def _equations_in_user_terms(model, inputs, params):
    vals = model.resolve_params(params)
    table = model.table
    given = {}
    for k, v in (inputs or {}).items():
        j = model.input_index(k)
        given[model.u[j]] = constant_value(
            table, v, f"equilibria: the value of input {model.inputs[j].name}")
    syms = {s: sp.Symbol(name, real=True) for s, name in zip(model.states, model.state_names,
                                                             strict=True)}
    eqs = []
    for p in (*model.phi, *model.invariants, *_jump_rows(model, vals, given)):
        # (a multiplier model's constraints and a closed switch's hold too)
        e = table.to_sympy(p.subs(vals).subs(given))
        eqs.append(sp.expand(e.xreplace(syms)) if e.is_polynomial() else e.xreplace(syms))
    return [e for e in eqs if e != 0] or [sp.S.Zero], syms


def _jump_rows(model, vals, given) -> list:
    """x - x+(x) for each of the model's own events that holds at the inputs given (its
    function > 0 there: a switch closed), in the backend: an equilibrium is also a state
    its closing would leave where it is (the capacitors a closed switch joins share one
    voltage), which the joined law alone does not impose. Refused where the function
    holds the states or an input not given (which mode holds cannot be decided)."""
    table, rows = model.table, []
    for ev in holding_events(model, {**vals, **given}, "equilibria and trim"):
        for key, value in ev.reset.items():
            k = model.state_index(key, f"the reset of event {ev.label}")
            rows.append(model.x[k] - table.to_backend(value, f"the reset of {ev.label}"))
    return rows


def constant_value(table, value, what: str):
    """A value held constant at an operating point, in the backend; refused if it holds t.

    An equilibrium is a point where f(x_e, u_e) = 0 with u_e constant: an input that varies
    in time (sin(t)) has no equilibrium, and a "solution" x = sin(t)/K would be wrong.
    """
    out = table.sympify(value, what)
    if out.has(table.time):
        raise ModelError(
            f"{what} is {value}, which depends on time t; an equilibrium (operating point) "
            "holds its values constant: give a number or a constant expression (in the "
            "parameters), or simulate the time-varying input instead"
        )
    return out


def fractional_power_hint(table, exprs) -> str:
    """A note for a value that is not finite where a fractional power may be the cause.

    z**(1/3) (and cbrt(z)) means SymPy's principal root, complex for z < 0, and every
    stage follows that meaning (no real value there); the real cube root is
    sympy.real_root(z, 3), i.e. sign(z) |z|**(1/3), which every stage evaluates as real.
    """
    for e in exprs:
        user = table.to_sympy(e)
        if any(not p.exp.is_integer for p in user.atoms(sp.Pow)):
            return ("; a fractional power of a negative number is not real (z**(1/3) and "
                    "cbrt(z) are the principal, complex roots for z < 0; write "
                    "sympy.real_root(z, 3) for the real cube root)")
    return ""


def _same_input(key, u) -> bool:
    return key == u or (isinstance(key, str) and key == u.name)


@dataclass(frozen=True)
class OperatingPoint:
    """A trimmed equilibrium: state and input values, and the residual max|f| left.

    ``stuck`` maps each sign(z) held on its surface z = 0 at the point (friction at rest)
    to its value there, in [-1, 1] (the friction force as a fraction of its limit): such a
    point is one of a band of equilibria (:func:`equilibria` gives the band), and |value|
    = 1 is its edge, where the contact is about to break away. A Heaviside(z) held so
    maps to its value in [0, 1]. ``contacts`` maps the force symbol lambda of each
    unilateral contact (a :class:`dynsim.core.symbols.Held`; ``.held.part`` names the part,
    "floor (lower)") to its value at the point: > 0 closed (resting on it), 0 open. It
    can be given back as params= to :func:`dynsim.analysis.linearize` (the free-flight
    model with those forces).
    """

    x0: dict
    u0: dict
    residual: float
    names: dict = field(default_factory=dict)
    stuck: dict = field(default_factory=dict)
    contacts: dict = field(default_factory=dict)

    def __str__(self) -> str:
        xs = ", ".join(f"{text(k)} = {v:.6g}" for k, v in self.x0.items())
        us = ", ".join(f"{text(k)} = {v:.6g}" for k, v in self.u0.items())
        out = f"x0: {xs}\nu0: {us or '(none)'}\nresidual max|f| = {self.residual:.2e}"
        for term, mu in self.stuck.items():
            low = 0.0 if isinstance(term, sp.Heaviside) else -1.0
            held = f"{text(term)} = {mu:.6g}, in [{low:g}, 1]"
            if not velocities_only(term.args[0]):
                out += f"\nheld on the switching surface {text(term.args[0])} = 0: {held}"
                continue
            edge = (" (at the edge of the band: about to break away)"
                    if min(mu - low, 1 - mu) <= 1e-9 else "")
            out += (f"\nfriction stuck on {text(term.args[0])} = 0: {held}{edge}; nearby "
                    "positions are at rest too (a stick band)")
        for symbol, force in self.contacts.items():
            part = getattr(symbol.held, "part", symbol.name)
            out += (f"\n{part} closed, force {force:.6g}" if force > 0
                    else f"\n{part} open (force 0)")
        return out


def velocities_only(z) -> bool:
    """Whether z (in the user's terms) holds velocities x'(t) and no other state: a
    relative velocity, whose surface z = 0 is a friction contact at rest."""
    ders = z.atoms(sp.Derivative)
    rest = z.xreplace({d: sp.Dummy() for d in ders})
    return bool(ders) and not rest.atoms(AppliedUndef)


def check_tolerance(tol, what: str) -> None:
    """A tolerance must be a finite positive number (a negative one accepts nothing)."""
    ok = isinstance(tol, int | float | np.integer | np.floating) and not isinstance(tol, bool)
    if not ok or not np.isfinite(tol) or tol <= 0:
        raise ModelError(f"{what}: tol={tol!r}; give a small positive number such as 1e-9")


def residual_scale(terms: np.ndarray, jac: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The scale S_i against which |phi_i| at a candidate equilibrium z is judged.

    S_i = sum_j |t_ij| + sum_k |dphi_i/dz_k| max(|z_k|, 1), where phi_i = sum_j t_ij are
    the terms of row i at z: the size of what cancels in the row, plus how far phi_i moves
    when each unknown changes by its own magnitude (by one unit when it is below 1). So
    |phi_i| <= tol S_i means that the residual is rounding at relative size tol, in the
    model's own units, and no choice of the starting guess can change the verdict:
    x' = x^2 + 1e-4 has S = 1e-4 near x = 0 and its residual 1e-4 is never accepted.
    Shared by :func:`trim` and :func:`dynsim.analysis.linearize`.
    """
    jac = np.asarray(jac, dtype=float).reshape(len(terms), -1)
    return np.asarray(terms, dtype=float) + np.abs(jac) @ np.maximum(np.abs(z), 1.0)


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


def _trim_point(model, args, value, is_fixed, names, row_names, phi, vals, time_value,
                tol):
    """(point, residual max|phi|, held signs) of :func:`trim` on the rows ``phi`` over the
    unknowns ``args`` (the states and inputs, then any closed contact's force), from
    ``value`` with ``is_fixed`` held; EquilibriumError when no point is accepted."""
    from scipy.optimize import least_squares  # imported here: it costs 0.3 s at start-up

    table = model.table
    free = np.flatnonzero(~is_fixed)
    shown = len(model.states) + len(model.inputs)  # the unknowns a message names

    def full(z):
        w = value.copy()
        w[free] = z
        return w

    r0 = _lambdify(table, args, phi)(value)
    if not np.all(np.isfinite(r0)):
        bad = ", ".join(row_names[i] for i in np.flatnonzero(~np.isfinite(r0)))
        at = ", ".join(f"{names[k]} = {value[k]:.6g}" for k in range(shown))
        raise EquilibriumError(
            f"trim: the equation of {bad} is not finite at the starting point ({at}); "
            f"start from another guess={fractional_power_hint(table, phi)}"
        )

    def solve(rows, start):
        """(accepted, point, residual of rows) of least squares on rows from start."""
        jac = [[table.diff(p, a) for a in args] for p in rows]
        terms = [list(terms_of(p)) for p in rows]
        f_num = _lambdify(table, args, rows)
        j_num = _lambdify(table, args, [e for row in jac for e in row])
        t_num = _lambdify(table, args, [e for row in terms for e in row])
        row_of = np.repeat(np.arange(len(rows)), [len(r) for r in terms])

        def scale_at(w):
            mags = np.bincount(row_of, weights=np.abs(t_num(w)), minlength=len(rows))
            return residual_scale(mags, j_num(w), w)

        def weight_at(w):
            # the rows' own sizes, without the unit floor of residual_scale (which would let
            # the solver stop at an error of 1e-16 units in a state of size 1e-4)
            mags = np.bincount(row_of, weights=np.abs(t_num(w)), minlength=len(rows))
            J = j_num(w)
            size = mags + np.abs(J.reshape(len(rows), -1)) @ np.abs(w)
            size = np.where(np.isfinite(size) & (size > 0), size, residual_scale(mags, J, w))
            return 1.0 / np.where(np.isfinite(size) & (size > 0), size, 1.0)

        # Each row is divided by its scale (at the start, then once more at the point
        # found): the zero set is the same, and a model whose forces are 1e-12 is not
        # "converged" before it has moved. No gradient test (gtol=None): on such scaled rows
        # it stops short of the root; the steps (xtol) and the residual (ftol) decide. At a
        # flat minimum (J = 0, no root) SciPy's step divides 0/0 and warns; that point is
        # judged below like any other.
        z, ok, w, resid = start[free], False, start, f_num(start)
        if np.all(np.isfinite(resid)) and np.all(np.abs(resid) <= tol * scale_at(start)):
            return True, start, resid  # already a root (the snapped point on a surface)
        for _ in range(2):
            weight = weight_at(full(z))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                sol = least_squares(lambda q, wt=weight: f_num(full(q)) * wt, z,
                                    jac=lambda q, wt=weight: (j_num(full(q)).reshape(
                                        len(rows), len(args))[:, free] * wt[:, None]),
                                    xtol=1e-15, ftol=1e-15, gtol=None, max_nfev=2000)
            z = sol.x
            w = full(z)
            resid = f_num(w)
            if np.all(np.isfinite(resid)):
                ok = bool(np.all(np.abs(resid) <= tol * scale_at(w)))
            if ok:
                break
        return ok, w, resid

    def solve_held(rows, gains, start):
        """(accepted, point, residual of rows, mu) of least squares on
        rows(w) + gains(w) @ mu = 0 over the free unknowns w and mu in [-1, 1]: one mu per
        sign(z) held on its surface z = 0 (Filippov; see :func:`_held_rows`)."""
        nr, nm, na, nf = len(rows), len(gains[0]), len(args), free.size
        f_num = _lambdify(table, args, rows)
        j_num = _lambdify(table, args, [table.diff(p, a) for p in rows for a in args])
        g_num = _lambdify(table, args, [g for row in gains for g in row])
        dg_num = _lambdify(table, args, [table.diff(g, a) for row in gains for g in row
                                         for a in args])
        terms = [list(terms_of(p)) for p in rows]
        t_num = _lambdify(table, args, [e for row in terms for e in row])
        row_of = np.repeat(np.arange(nr), [len(r) for r in terms])

        def parts(q):
            w = full(q[:nf])
            mu = q[nf:]
            return w, mu, g_num(w).reshape(nr, nm)

        def resid_of(q):
            w, mu, G = parts(q)
            return f_num(w) + G @ mu

        def jac_full(q):
            w, mu, G = parts(q)
            J = j_num(w).reshape(nr, na) + np.einsum("rma,m->ra",
                                                      dg_num(w).reshape(nr, nm, na), mu)
            return J, G

        def scale_at(q):
            # the terms of each row, the held forces |c_j mu_j| among them, and the slopes
            w, mu, G = parts(q)
            mags = np.bincount(row_of, weights=np.abs(t_num(w)), minlength=nr) \
                + np.abs(G) @ np.abs(mu)
            J, G = jac_full(q)
            return residual_scale(mags, np.hstack([J, G]), np.concatenate([w, mu]))

        def accepted(q):
            r = resid_of(q)
            return bool(np.all(np.isfinite(r)) and np.all(np.abs(r) <= tol * scale_at(q)))

        w0, _, G0 = parts(np.concatenate([start[free], np.zeros(nm)]))
        f0 = f_num(w0)
        if not (np.all(np.isfinite(f0)) and np.all(np.isfinite(G0))):
            return False, start, f0, np.zeros(nm)
        # the signs that balance the start best (a start inside the band is a root as it is)
        mu0 = np.clip(np.linalg.lstsq(G0, -f0, rcond=None)[0], -1.0, 1.0)
        q = np.concatenate([start[free], mu0])
        if accepted(q):
            return True, start, resid_of(q), mu0
        lower = np.concatenate([np.full(nf, -np.inf), -np.ones(nm)])
        upper = np.concatenate([np.full(nf, np.inf), np.ones(nm)])
        ok = False
        for _ in range(2):
            scale = scale_at(q)
            weight = 1.0 / np.where(np.isfinite(scale) & (scale > 0), scale, 1.0)

            def jac(p, wt=weight):
                J, G = jac_full(p)
                return np.hstack([J[:, free], G]) * wt[:, None]

            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                sol = least_squares(lambda p, wt=weight: resid_of(p) * wt, q, jac=jac,
                                    bounds=(lower, upper), xtol=1e-15, ftol=1e-15,
                                    gtol=None, max_nfev=2000)
            q = sol.x
            ok = accepted(q)
            if ok:
                break
        return ok, full(q[:nf]), resid_of(q), q[nf:]

    ok, w, resid, held = False, value, None, {}
    surfaces = (_surfaces_of(model, vals, table.time, time_value, args)
                if table.nonsmooth or table.piecewise else [])
    # A guess on a surface of sign(v) (friction at rest, v = 0) is judged there first, with
    # sign(v) any value in [-1, 1] (Filippov: the stick band): a guess inside the band is
    # an equilibrium as it is, and the smooth solve (sign(0) = 0) would move it
    on = _near(table, args, surfaces, value, tol)
    if on:
        ok, w, resid, held = _solve_on(table, phi, surfaces, on, value, args, free, solve,
                                       solve_held, modes_only=True)
    judged = ok  # accepted on the guess's surfaces
    if not ok:
        held = {}
        ok, w, resid = solve(phi, value)
    # A switching surface (v = 0 of sign(v)) within rounding of the point decides the
    # verdict: v = -6e-33 takes sign(v) = -1, a value the model has only off the surface,
    # so a "root" there is an artefact. The point is judged on the surface itself, with the
    # functions' values there (sign and Heaviside any value of their range, |0| = 0, the
    # Piecewise branch whose condition holds with equality): the surfaces are added as
    # equations and the on-surface rows solved. From a guess on a surface (v = 0 exactly)
    # the smooth solve cannot move along it (the sign jumps), so the on-surface solve is
    # tried there too.
    near = [] if judged else _near(table, args, surfaces, w, tol)
    if not ok or near:
        for start in ([w] if ok else [value, w]):
            on = near if ok else sorted(set(_near(table, args, surfaces, start, tol))
                                        | set(near))
            if not on:
                continue
            ok2, w2, resid2, held2 = _solve_on(table, phi, surfaces, on, start, args, free,
                                               solve, solve_held)
            if ok2:
                ok, w, resid, held = True, w2, resid2, held2
                break
        else:
            if ok:
                shown = "; ".join(_describe_surface(table, phi, surfaces[i]) for i in near)
                at = ", ".join(f"{names[k]} = {w[k]:.6g}" for k in range(shown))
                raise EquilibriumError(
                    f"trim: the point found ({at}) lies within rounding of a switching "
                    f"surface ({shown}), where only the sign of a rounding error made the "
                    "residual vanish; on the surface itself it is no equilibrium. Try "
                    "another guess= away from the surface"
                )
    r = float(np.max(np.abs(resid)))
    if not ok:
        at = ", ".join(f"{names[k]} = {w[k]:.6g}" for k in range(shown))
        raise EquilibriumError(
            f"trim found no equilibrium: the smallest residual max|f| = {r:.3g} at {at}, with "
            f"{', '.join(names[k] for k in np.flatnonzero(is_fixed)) or 'nothing'} fixed. "
            "Try another guess=, or free an input that can balance the fixed states"
        )
    return w, r, held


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
    rounding = max(tol, NEAR_SURFACE)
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
            g = gap_at(point)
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
                return point, r, held, forces
            why = [f"{contacts[j][1].part} is penetrated (gap {g[j]:.6g} < 0)" for j in bad]
            why += [f"{contacts[j][1].part} would pull (force {force[j]:.6g} < 0)"
                    for j in pulls]
            tried.append(f"{label}: at the point found, {'; '.join(why)}")
            penetrated |= set(bad)
        if not closed:  # the order of the closed cases, once the free point is known
            subsets = [c for k in range(1, n + 1) for c in itertools.combinations(range(n), k)]
            cases = sorted(subsets, key=lambda c: (len(c), -len(penetrated & set(c))))
    raise EquilibriumError(
        "trim found no equilibrium that meets every contact's conditions (open: force 0, "
        "gap >= 0; closed: gap 0, force >= 0): " + " | ".join(tried)
        + ". Try another guess=, or see .equilibria()")


def _solve_on(table, phi, surfaces, on, start, args, free, solve, solve_held,
              modes_only=False):
    """(accepted, point, residual of phi, {sign term: mu}) of the solve on the surfaces
    ``on``: the surfaces become equations, the rows take their values there, and each
    sign(z) of a surface is an unknown mu in [-1, 1] (:func:`_held_rows`); from ``start``
    snapped onto the surfaces that are one free unknown (v = 0), so that v = 6e-33 does not
    weigh the row v by 1e32. With ``modes_only``, only when a sign or Heaviside is held
    (otherwise: not accepted, nothing tried)."""
    chosen = [surfaces[i] for i in on]
    rows, gains, terms = _held_rows(table, phi, chosen)
    begin = _snap(start, chosen, args, free)
    if not terms and modes_only:
        return False, start, None, {}
    if not terms:
        ok, w, resid = solve(rows + chosen, begin)
        return ok, _snap(w, chosen, args, free), resid[:len(phi)], {}
    zero = [table.to_backend(sp.S.Zero, "trim")] * len(terms)
    ok, w, resid, mu = solve_held(rows + chosen, gains + [zero] * len(chosen), begin)
    # the value of each term: sign(w) = mu, Heaviside(w) = (1 + mu)/2
    return (ok, _snap(w, chosen, args, free), resid[:len(phi)],
            {term: float((1 + m) / 2 if isinstance(term, sp.Heaviside) else m)
             for term, m in zip(terms, mu, strict=True)})


def _held_rows(table, phi, surfaces):
    """The rows of phi on the surfaces z_j = 0 as rows0 + sum_j mu_j c_j, with mu_j the
    value of sign(z_j) there, free in [-1, 1] (Filippov's convex hull of the two sides);
    |z_j| = 0 and the Piecewise branches of z_j take their values on the surface.

    Returns (rows0, gains c as rows of backend expressions, the sign terms of the mu_j in
    the user's terms). A surface with no sign term gets no mu (the function's own value
    there). Rows not affine in the mu_j (sign(v)^3, sign(v1) sign(v2)) have no such form:
    EquilibriumError, rather than a wrong verdict.
    """
    user = [table.to_sympy(p) for p in phi]
    mus, terms = [], []
    for sf in surfaces:
        z = sp.expand(table.to_sympy(sf))
        found = [(n, w) for p in user for n in p.atoms(sp.sign, sp.Piecewise)
                 if (w := _mode_surface(n)) is not None
                 and (sp.expand(w - z) == 0 or sp.expand(w + z) == 0)]
        found.sort(key=lambda f: not isinstance(f[0], sp.sign))  # a sign names it first
        if found:
            node, w = found[0]
            mu = sp.Dummy(f"mu{len(mus)}", real=True)  # sign(w) on z = 0
            mus.append(mu)
            terms.append(node if isinstance(node, sp.sign) else sp.Heaviside(w))
            user = [_on_surface(p, sp.expand(w), mu) for p in user]
        else:
            user = [on_surfaces_sympy(p, [z]) for p in user]
    for p in user:
        for a in mus:
            for b in mus:
                if sp.simplify(sp.diff(p, a, b)) != 0:
                    names = " and ".join(sorted({text(terms[mus.index(a)]),
                                                 text(terms[mus.index(b)])}))
                    raise EquilibriumError(
                        f"trim: on the switching surface of {names} the equations are not "
                        "affine in the sign, so the set of vector fields there (Filippov's "
                        "convex hull) is not the one trim can search; try a guess= away "
                        "from the surface, or simulate")
    rows = [table.to_backend(p.xreplace(dict.fromkeys(mus, 0)), "trim") for p in user]
    gains = [[table.to_backend(sp.diff(p, mu), "trim") for mu in mus] for p in user]
    return rows, gains, terms


#: a point whose surface value is below this times the surface's scale is on the surface
NEAR_SURFACE = float(np.sqrt(np.finfo(float).eps))


def surface_scale(terms, grad, z) -> float:
    """The scale of a switching surface s at z: sum |terms of s| + sum |ds/dz_k| max(|z_k|, 1)
    (as :func:`residual_scale` for a residual row)."""
    return float(np.sum(np.abs(terms)) + np.abs(np.asarray(grad, dtype=float))
                 @ np.maximum(np.abs(np.asarray(z, dtype=float)), 1.0))


def _surfaces_of(model, vals, time, time_value, args) -> list:
    """The model's switching surfaces at the parameter values and instant, those that
    depend on the unknowns (a surface in t or the parameters only is not crossed by trim)."""
    out = []
    for sf in model.switching_surfaces:
        e = sf.subs(vals).subs({time: time_value})
        if any(e.has(a) for a in args):
            out.append(e)
    return out


def _near(table, args, surfaces, w, tol) -> list[int]:
    """Indices of the surfaces s with |s(w)| <= max(tol, sqrt(eps)) * scale(s, w)."""
    out = []
    subs = dict(zip(args, (float(v) for v in w), strict=True))
    for k, sf in enumerate(surfaces):
        try:
            val = float(sf.subs(subs))
            terms = [float(a.subs(subs)) for a in terms_of(sf)]
            grad = [float(table.diff(sf, a).subs(subs)) for a in args]
        except (TypeError, ValueError, RuntimeError):
            continue  # not evaluable there: not a point on it
        if abs(val) <= max(tol, NEAR_SURFACE) * surface_scale(terms, grad, w):
            out.append(k)
    return out


def _matches(z, surfaces) -> bool:
    return any(sp.expand(z - s) == 0 or sp.expand(z + s) == 0 for s in surfaces)


def on_surfaces_sympy(expr, surfaces):
    """A SymPy expression with its non-smooth terms at their values on the surfaces s = 0:
    sign(s) = 0, |s| = 0, a condition s > 0 or s < 0 false and s >= 0, s <= 0 true (so a
    Piecewise takes the branch that holds with equality: Heaviside's H0)."""
    from sympy.core.relational import Relational

    def rel(e):
        if e.rel_op in ("<=", ">=", "=="):
            return sp.true
        return sp.false

    out = expr.replace(lambda e: isinstance(e, sp.sign | sp.Abs) and _matches(e.args[0],
                                                                             surfaces),
                       lambda e: sp.S.Zero)
    return out.replace(lambda e: isinstance(e, Relational) and _matches(e.lhs - e.rhs,
                                                                       surfaces), rel)


def _snap(w, surfaces, args, free):
    """The point with a surface that is one free unknown (v = 0) set exactly on it."""
    w = w.copy()
    for sf in surfaces:
        for k, a in enumerate(args):
            if k in free and (sf == a or sf == -a):
                w[k] = 0.0
    return w


def _describe_surface(table, phi, sf) -> str:
    """'sign(v) switches on v = 0': the surface and the terms of the equations it switches."""
    z = table.to_sympy(sf)
    terms = []
    for p in phi:
        for node in sp.preorder_traversal(table.to_sympy(p)):
            if isinstance(node, sp.sign | sp.Abs) and _matches(node.args[0], [z]) or \
                    isinstance(node, sp.Piecewise) and any(
                        _matches(r.lhs - r.rhs, [z]) for _, c in node.args
                        for r in c.atoms(sp.core.relational.Relational)):
                if text(node) not in terms:
                    terms.append(text(node))
    return f"{', '.join(terms) or 'a term'} switches on {text(z)} = 0"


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


def _lambdify(table, args, exprs):
    """A numeric function of a flat argument vector (SymEngine's Lambdify where possible)."""
    if table.backend == "symengine":
        import symengine as se

        fn = se.Lambdify(args, exprs, real=True)
        return lambda w: np.asarray(fn(w), dtype=float).ravel()
    fn = sp.lambdify([args], exprs, modules=["scipy", "numpy"])
    return lambda w: np.asarray(fn(w), dtype=float).ravel()
