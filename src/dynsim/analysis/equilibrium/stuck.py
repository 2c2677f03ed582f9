"""Equilibria held on a switching surface (Filippov): the multiplier mu = sign(z) of each
surface z = 0, and the bands into which a free or state-dependent mu in [-1, 1] spreads the
states (friction stuck: every x with |F - k x| <= Fs).

The set is reported when it is a box: each free mu moves one state only (that state spans an
interval, the others that follow it are given in terms of it), and each mu that the equations
fix is a function of one free state (an interval for that state), or of the parameters (then
|mu| <= 1 decides whether the equilibrium exists)."""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ...core.errors import EquilibriumError
from ...core.printing import text
from .cases import _holds
from .checks import _as_float
from .surfaces import _as_sign, _is_heaviside, velocities_only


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
    box = _Box(sol, unknowns, held, on)
    sol = box.sol
    inside = True
    bands: dict = {}
    for u in box.states:
        if len(sol[u].free_symbols & set(box.free_mu)) > 1:
            box.no_box(f"{text(held.inverse[u])} moves with several signs")
    for m in box.free_mu:
        _band_of_free_sign(box, m, bands)
    for m in on:
        if m in box.free_mu:
            continue
        verdict = _band_of_fixed_sign(box, m, bands)
        if verdict is False:
            return None
        if verdict is None:
            inside = None
    for s, band in bands.items():
        if band is sp.S.EmptySet:
            return None
        sol[s] = next(iter(band)) if isinstance(band, sp.FiniteSet) else band
    return sol, on, inside


class _Box:
    """A solution with multipliers being turned into bands (:func:`_bands`): its states,
    its free multipliers, and the refusal when its set is not a box."""

    def __init__(self, sol, unknowns, held, on):
        self.sol = dict(sol)
        self.unknowns = unknowns
        self.held = held
        self.on = on
        self.states = [u for u in unknowns if u in self.sol]
        self.free_mu = [m for m in on if self.sol[m] == m]

    def no_box(self, why):
        held, sol = self.held, self.sol
        names = ", ".join(held.name(m) for m in self.on)
        shown = ", ".join(f"{text(held.inverse.get(u, u))} = "
                          f"{held.show(sol[u])}" for u in self.states)
        mus = ", ".join(held.name(m) for m in self.free_mu)
        raise EquilibriumError(
            f"equilibria: with {names} held on their surfaces the equilibria form a set that "
            f"is not an interval in each state ({why}): {shown}"
            + (f" for {mus} anywhere in [-1, 1]" if mus else "")
            + ". It cannot be reported as a band; use .trim(guess=...) for one of its points")

    def slope(self, expr, var):
        """d expr / d var, for expr affine in var."""
        c = sp.simplify(sp.diff(expr, var))
        if c.has(var) or c.is_zero:
            self.no_box(f"{self.held.show(expr)} is not affine in "
                        f"{text(self.held.inverse.get(var, var))}")
        return c

    @staticmethod
    def ordered(lo, hi, c):
        """The ends in order: by the sign of the slope c where it is known, else as
        Min/Max (k1 - k2 of the notes' (k1 - k2 exp(-k3 |v|)) sign(v) has no known sign)."""
        lo, hi = sp.simplify(lo), sp.simplify(hi)
        if c.is_positive:
            return lo, hi
        if c.is_negative:
            return hi, lo
        return sp.Min(lo, hi), sp.Max(lo, hi)


def _band_of_free_sign(box: _Box, m, bands: dict) -> None:
    """The band of the one state that a free mu moves (the others that follow it given in
    terms of it), and mu in terms of that state."""
    sol, held, unknowns = box.sol, box.held, box.unknowns
    deps = [u for u in box.states if sol[u].has(m)]
    if not deps:
        return
    s0 = deps[0]
    c = box.slope(sol[s0], m)
    lo, hi = box.ordered(sol[s0].subs(m, -1), sol[s0].subs(m, 1), c)
    if (lo.free_symbols | hi.free_symbols) & set(unknowns):
        box.no_box(f"the ends of the band of {text(held.inverse[s0])} move with other states")
    back = (s0 - sol[s0].subs(m, 0)) / c  # mu in terms of the banded state
    for u in deps[1:]:
        sol[u] = sp.simplify(sol[u].xreplace({m: back}))
    sol[m] = sp.simplify(back)
    bands[s0] = sp.Interval(lo, hi)


def _band_of_fixed_sign(box: _Box, m, bands: dict) -> bool | None:
    """For a mu the equations fix: in the parameters alone, whether |mu| <= 1 (True, False,
    or None when it depends on the symbols); in one state, that state's band where
    |mu| <= 1, cut with any band it has (True, or False when they do not meet)."""
    sol, held, unknowns = box.sol, box.held, box.unknowns
    g = sol[m]
    if g.free_symbols & set(box.free_mu):
        box.no_box(f"{held.name(m)} depends on another held sign")
    depends = g.free_symbols & set(unknowns)
    if not depends:
        return _holds([g >= -1, g <= 1], {})
    if len(depends) > 1:
        box.no_box(f"{held.name(m)} = {held.show(g)} holds several states")
    (s,) = depends
    c = sp.simplify(sp.diff(g, s))
    if not c.has(s) and not c.is_zero:
        c = box.slope(g, s)  # g = g0 + c s, and |g| <= 1 where s is between (-+1 - g0)/c
        g0 = g.subs(s, 0)
        end_lo, end_hi = box.ordered((-1 - g0) / c, (1 - g0) / c, c)
        band = sp.Interval(end_lo, end_hi)
    else:  # a nonlinear spring (k x^3 = Fs mu): where -1 <= g <= 1, when one interval
        band = _where_in_unit(g, s)
        if band is None:
            box.no_box(f"the set where -1 <= {held.show(g)} <= 1 is not one interval that "
                       "SymPy can find")
    if s in bands:
        band = bands[s].intersect(band)
        if band is sp.S.EmptySet:
            return False
        if not isinstance(band, sp.Interval):
            box.no_box(f"the bands of {text(held.inverse[s])} cannot be intersected")
    bands[s] = band
    return True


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
