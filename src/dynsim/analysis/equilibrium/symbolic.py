"""All equilibria, solved symbolically: every case of the contacts solved exactly, its real
solutions given in the user's terms, and the reasons that explain an empty list or one that
may be incomplete."""

from __future__ import annotations

import itertools
import time
from collections.abc import Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field

import sympy as sp

from ...contract.model import contract_of, refuse_sampled
from ...core.errors import EquilibriumError, ModelError
from ...core.printing import latex, latex_text, text
from .angles import _has_trig_of
from .budget import _limit, _remaining, _Timeout
from .cases import _solve_cases
from .checks import _SAMPLES, _as_float, _is_real_solution, sampled_never_real
from .contacts import (
    _MAX_CONTACTS,
    _contact_records,
    _gaps_in_user_terms,
    _parameter_conditions,
    contacts_of,
    held_modes,
    refuse_given_forces,
)
from .exact import _counted_verdicts
from .operating_points import _jump_rows, constant_value
from .stuck import _bands, _Multipliers
from .surfaces import _mass_matrix_signs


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
    s_q = sin q, c_q = cos q with s_q^2 + c_q^2 = 1, and is solved as such (:mod:`.angles`):
    each angle once, in (-pi, pi] (its copies q + 2 k pi are not listed). Where trig
    functions of a state occur in another form (q sin q, sin(q^2), sin(q/2)), SymPy's solve
    is used as it is, which can miss roots, and ``reason`` says that the list may be
    incomplete.

    Exactly the real solutions are kept. Floats in the equations are first made exact
    rationals (0.1 -> 1/10), so that roots are neither lost nor invented by rounding, and
    the solutions are given back as floats. One polynomial equation in one unknown, and a
    system rational in the states with numbers for coefficients (numeric params= and
    inputs=), are solved completely, by exact real-root isolation (:mod:`.roots`; the
    solenoid transducer of seed 001, whose current enters through 1/L(x), has its four).
    Otherwise a numeric solution is real when SymPy proves it, or when its imaginary part
    vanishes to 50 digits; where the coefficients are symbols, SymPy's solve is checked at
    random values of them against the complete count, and ``reason`` says when it gave
    fewer (the list may then be incomplete). Every solution is checked against f at the end
    (:mod:`.checks`): one at which an equation has a pole (a root of a cleared numerator
    where 1/L(x) = 0) or a nonzero residual (beyond 1e-20 of the size of its terms) is not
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
    or Heaviside. The set is reported when it is a box, as :mod:`.stuck` says (``reason``
    says when it exists only for some values of the symbols); anything else (two stuck
    contacts coupled by a spring give a parallelogram; sign(z) entering phi non-linearly,
    or the mass matrix) raises :class:`EquilibriumError` rather than report a wrong set.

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
    :class:`EquilibriumError` that points to :func:`trim` (the limit is kept as
    :mod:`.budget` says: a SIGALRM timer on the main thread, elsewhere each solve in a
    fresh Python process, about a second more for its start-up).
    """
    model, contacts = _checked(model, params, timeout)
    problem = _problem(model, contacts, inputs, params, timeout)
    found = _Found()
    notes: set = {"floats"} if problem.floats else set()
    # every stage (the solves, and the region and realness tests after them, whose
    # simplify and minpoly can run for minutes too) is inside the one time budget
    with _closed_form_search(problem, timeout):
        # Signorini's conditions, contact by contact: open (lambda = 0, gap >= 0) or closed
        # (gap = 0, lambda >= 0); every combination is solved as a smooth(er) system
        for closed in itertools.product((False, True), repeat=len(contacts)):
            _solve_contact_case(problem, closed, notes, found)
    reasons = _reasons(model, problem, found, notes)
    return Equilibria(found.out, reason=" ".join(reasons), free=found.free,
                      stuck=found.stuck, contacts=found.touching,
                      conditions=found.conditions)


def _checked(model, params, timeout):
    """(the model's contract, its contacts) once the arguments are checked: a positive
    timeout, a continuous time-invariant model with at most _MAX_CONTACTS contacts, and
    no contact force in params=."""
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
    return model, contacts


@dataclass
class _Problem:
    """f = 0 as :func:`equilibria` solves it: the equations and gaps in the solve's symbols
    (rationals where floats were given), the unknowns (the states, then a Dummy per contact
    force) and the way back to the user's terms."""

    contacts: list
    eqs: list
    gaps: list
    syms: dict            # the user's state -> its symbol in the solve
    forces: list          # a Dummy per contact force lambda
    inverse: dict         # solve symbol -> the user's state or contact force
    held: _Multipliers
    floats: bool          # floats were given (made exact rationals, and given back)
    deadline: float | None
    symbolic: bool        # the equations hold symbols beyond the unknowns

    @property
    def unknowns(self) -> list:
        return list(self.syms.values())


def _problem(model, contacts, inputs, params, timeout) -> _Problem:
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
    symbolic = any(e.free_symbols - set(unknowns) - set(forces) for e in [*eqs, *gaps])
    return _Problem(contacts=contacts, eqs=eqs, gaps=gaps, syms=syms, forces=forces,
                    inverse=inverse, held=held, floats=had_floats, deadline=deadline,
                    symbolic=symbolic)


@contextmanager
def _closed_form_search(problem: _Problem, timeout):
    """The search within the time budget; the budget run out, or SymPy finding no closed
    form, as the EquilibriumError that points to trim."""
    try:
        with _limit(problem.deadline):
            yield
    except _Timeout:
        hint = "give numeric params= (and inputs=), or " if problem.symbolic else ""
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


@dataclass
class _Found:
    """The equilibria found so far, with what each needs, and what the reason will say."""

    out: list = field(default_factory=list)
    free: list = field(default_factory=list)
    stuck: list = field(default_factory=list)
    touching: list = field(default_factory=list)
    conditions: list = field(default_factory=list)
    maybe: bool = False          # some are real or in their region only for some symbols
    indeterminate: bool = False  # a contact force in terms of another's
    flagged: list = field(default_factory=list)  # complex at every sample


def _solve_contact_case(p: _Problem, closed, notes, found: _Found) -> None:
    """Solve the case of the contacts ``closed`` (a bool per contact) and admit its real
    solutions to ``found``."""
    case = [e.xreplace({f: 0 for f, c in zip(p.forces, closed, strict=True) if not c})
            for e in p.eqs]
    case += [g for g, c in zip(p.gaps, closed, strict=True) if c]
    case_unknowns = p.unknowns + [f for f, c in zip(p.forces, closed, strict=True) if c]
    case, given = _parameter_conditions(case, case_unknowns)
    if case is None:
        return  # an equation without unknowns that is proven nonzero (-m g = 0)
    solved = _solve_cases(case, case_unknowns, p.deadline, notes, p.held)
    counted = _counted_verdicts(case, case_unknowns, [sol for sol, _ in solved])
    for (sol, sure), known in zip(solved, counted, strict=True):
        _remaining(p.deadline)  # (off the main thread, no timer: checked here)
        verdict = _is_real_solution(sol, case_unknowns) if known is None else known
        if verdict is False:
            continue
        _admit(p, closed, case_unknowns, sol, sure, verdict, given, found)


def _admit(p: _Problem, closed, case_unknowns, sol, sure, verdict, given,
           found: _Found) -> None:
    """Add a real (or possibly real) solution of one case to ``found``, with its bands on
    the stuck surfaces and its contacts, unless no sign in [-1, 1] or no contact condition
    admits it; a point found before is listed once."""
    banded = _bands(sol, case_unknowns, p.held)
    if banded is None:
        return  # a stuck surface that needs |sign| > 1: no equilibrium there
    sol, on, inside = banded
    records = _contact_records(p.contacts, p.forces, p.gaps, closed, sol, p.held,
                               p.inverse, p.floats)
    if records is None:
        return  # a contact condition proven false: penetration or a pull
    sure = sure and inside is True
    found.maybe = found.maybe or verdict is None or not sure
    eq, fr = _in_user_terms(sol, p.syms, p.inverse, p.floats)
    loose = any(r.force.has(*(h for h, _ in p.contacts)) for r in records)
    found.indeterminate = found.indeterminate or loose
    if eq in found.out:
        # touching: open with gap 0 and closed with force 0 coincide; or closed
        # contacts whose forces the point leaves free (statically indeterminate),
        # whose general form replaces the one with a force set to 0
        if loose:
            found.touching[found.out.index(eq)] = records
        return
    if verdict is None and _never_real_at_samples(sol, case_unknowns):
        found.flagged.append(len(found.out) + 1)
    found.out.append(eq)
    found.free.append(fr)
    found.stuck.append([p.held.record(mu, sol[mu], p.floats) for mu in on])
    found.touching.append(records)
    found.conditions.append([c.xreplace(p.inverse) for c in given])


def _never_real_at_samples(sol, case_unknowns) -> bool:
    """Whether a solution that may be real is complex at every sample of its symbols."""
    return all(sampled_never_real(v)[0] for k, v in sol.items() if k in case_unknowns
               and not v.is_real) and any(not v.is_real for v in sol.values())


def _in_user_terms(sol, syms, inverse, floats) -> tuple[dict, list]:
    """(state -> value, the states left free) of a solution: in the user's terms, as
    floats where floats were given; a free state maps to itself."""
    eq = {}
    fr = []
    for state, sym in syms.items():
        if sym in sol:
            value = sol[sym]
            if floats:
                value = (sp.Interval(_as_float(value.start), _as_float(value.end))
                         if isinstance(value, sp.Interval) else _as_float(value))
            eq[state] = value.xreplace(inverse)
        else:
            eq[state] = state
            fr.append(state)
    return eq, fr


def _reasons(model, p: _Problem, found: _Found, notes) -> list[str]:
    """The sentences of ``Equilibria.reason``: why the list is empty, or what its
    equilibria need, and when it may be incomplete or is conditional on a held memory."""
    reasons = [_no_solution(p)] if not found.out else _caveats(p, found, notes)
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
    return reasons


def _no_solution(p: _Problem) -> str:
    shown = ", ".join(f"{text(e.xreplace(p.inverse))} = 0" for e in p.eqs if e != 0)
    if p.contacts:
        return ("f(x, u) = 0 has no real solution with every contact open (force 0, gap "
                ">= 0) or closed (gap 0, force >= 0), in each of the "
                f"{2 ** len(p.contacts)} combinations of "
                f"{', '.join(d.part for _, d in p.contacts)}: {shown}")
    return f"f(x, u) = 0 has no real solution: {shown}"


def _caveats(p: _Problem, found: _Found, notes) -> list[str]:
    """The notes of a list that is not empty: what its equilibria need, in words."""
    reasons = []
    if found.maybe:
        reasons.append("(some equilibria are real, or lie in the region of their "
                       "branch, only for some values of the symbols they hold)")
    if any(r.condition is not None and not r.condition.has(*(h for h, _ in p.contacts))
           for rs in found.touching for r in rs) or any(found.conditions):
        reasons.append("(an equilibrium whose contact or equation condition is shown "
                       "with 'if' exists only for the values of the symbols that meet "
                       "it; give numeric params= (and inputs=) to decide)")
    if found.indeterminate:
        reasons.append("(a contact force given in terms of another contact's force is "
                       "statically indeterminate: any value that meets the conditions "
                       "holds the point)")
    if found.flagged:
        reasons.append(
            f"(equilibria {', '.join(map(str, found.flagged))} are complex at every one of "
            f"{_SAMPLES} random values of the symbols they hold, within their "
            "assumptions: probably never real, which no sample can prove)")
    if _has_trig_of(p.eqs, p.unknowns) and "trig-incomplete" not in notes:
        reasons.append("(angles are listed once, in (-pi, pi]; each repeats every 2*pi)")
    return reasons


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
