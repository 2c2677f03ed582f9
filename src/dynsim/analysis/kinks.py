"""Non-smooth terms at an operating point: each sign, |z|, Piecewise, floor, ceiling,
Heaviside, Min/Max and DiracDelta of a model replaced by the smooth expression it equals
beside the point (sign(z) by the constant sign of z there, |z| by +-z, a Piecewise by its
active branch), so that the model can be differentiated there. A point on a switching
surface z = 0 has no derivative: it is refused, naming the terms, unless ``at_kink``
names the side (the one a small step of the named states or inputs reaches).
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from ..core.algebra import rewrite_nonsmooth
from ..core.errors import ModelError
from ..core.printing import text
from .equilibrium import NEAR_SURFACE, surface_scale


def _directions(model, at_kink) -> dict:
    """at_kink as user atom -> +1 / -1."""
    out = {}
    for key, side in dict(at_kink or {}).items():
        if side in ("+", 1, 1.0, "above", "right"):
            sgn = 1
        elif side in ("-", -1, -1.0, "below", "left"):
            sgn = -1
        else:
            raise ModelError(
                f"at_kink[{key}] is {side!r}: give '+' (the side where {key} is slightly "
                "larger) or '-' (slightly smaller)"
            )
        try:
            atom = model.inputs[model.input_index(key)]
        except ModelError:
            atom = model.states[model.state_index(key, "at_kink")]
        out[atom] = sgn
    return out


class _Localizer:
    """Replaces each non-smooth node by the smooth expression it equals beside the point."""

    def __init__(self, point: dict, directions: dict, variables: dict, tol: float = 1e-9):
        self.tol = tol
        self.point = point            # user atom -> user value
        self.directions = directions  # user atom -> +1/-1
        self.variables = variables    # states and inputs: user atom -> name
        self.kinks: list[tuple[sp.Expr, sp.Expr]] = []   # (term, surface) on the point

    def value(self, e):
        return e.xreplace(self.point)

    def side(self, z, term) -> int:
        """The sign of z beside the point: +1, -1, or 0 only for z identically 0."""
        z0 = self.value(z)
        s = _sign_of(z0)
        if s is None:
            s = _sign_of(sp.simplify(z0))
        if s and z0.is_number and self._within_rounding(z, z0):
            s = 0  # v = -6e-33 is v = 0 with a rounding error, not the side v < 0
        if s is None:
            raise ModelError(
                f"linearize cannot decide on which side of the switching surface "
                f"{text(z)} = 0 of {text(term)} the point lies ({text(z)} = {text(z0)} there); "
                "give numeric values for the parameters with params=..."
            )
        if s != 0:
            return s
        if not any(_uses(z, v) for v in self.variables):
            return 0  # z = 0 whatever the state: not a switching surface
        if not self.directions:
            self.kinks.append((term, z))
            return 1  # go on, to name every kink at once
        slope = sum((sp.diff(z, v) * d for v, d in self.directions.items()), sp.S.Zero)
        s = _sign_of(sp.simplify(self.value(slope)))
        if not s:
            named = ", ".join(self.variables[v] for v in self.directions)
            raise ModelError(
                f"linearize: the point lies on the switching surface {text(z)} = 0 of "
                f"{text(term)}, and at_kink (moving {named}) does not leave it; name a state "
                f"or input that {text(z)} depends on"
            )
        return s

    def _within_rounding(self, z, z0) -> bool:
        """|z| <= max(tol, sqrt(eps)) * its scale at a numeric point (the rule of trim: see
        :func:`dynsim.analysis.equilibrium.surface_scale`): on the surface, not beside it."""
        try:
            terms = [complex(self.value(a)).real for a in sp.Add.make_args(z)]
            grad = [complex(self.value(sp.diff(z, v))).real for v in self.variables]
            at = [complex(self.value(v)).real for v in self.variables]
        except (TypeError, ValueError):
            return False  # a symbolic point: its sign was decided exactly
        return abs(complex(z0)) <= max(self.tol, NEAR_SURFACE) * surface_scale(terms, grad, at)

    def truth(self, cond, pw) -> bool:
        if cond in (sp.true, sp.false):
            return bool(cond)
        if isinstance(cond, sp.And):
            return all(self.truth(c, pw) for c in cond.args)
        if isinstance(cond, sp.Or):
            return any(self.truth(c, pw) for c in cond.args)
        if isinstance(cond, sp.Not):
            return not self.truth(cond.args[0], pw)
        if isinstance(cond, sp.Rel):
            s = self.side(cond.lhs - cond.rhs, pw)
            return {">": s > 0, ">=": s >= 0, "<": s < 0, "<=": s <= 0,
                    "==": s == 0, "!=": s != 0}[cond.rel_op]
        raise ModelError(f"linearize cannot evaluate the condition {cond} of {text(pw)}")

    def __call__(self, e):
        if e.is_Atom or not e.args:
            return e
        if isinstance(e, sp.Piecewise):
            for val, cond in e.args:
                if self.truth(cond, e):
                    return self(val)
            raise ModelError(f"linearize: no branch of {text(e)} holds at the point")
        args = [self(a) for a in e.args]
        if isinstance(e, sp.sign):
            return sp.Integer(self.side(args[0], e))
        if isinstance(e, sp.Abs):
            return self.side(args[0], e) * args[0]
        if isinstance(e, sp.floor | sp.ceiling):
            z0 = self.value(args[0])
            if z0.is_integer is None:
                z0 = sp.simplify(z0)
            if z0.is_integer:  # on a jump: the side decides
                s = self.side(args[0] - z0, e)
                up = isinstance(e, sp.ceiling)
                return z0 + (1 if up and s > 0 else 0) - (1 if not up and s < 0 else 0)
            if not z0.is_number:
                raise ModelError(
                    f"linearize cannot evaluate {text(e)} at a symbolic point; give numeric "
                    "values with params=..."
                )
            return e.func(z0)
        if isinstance(e, sp.DiracDelta):  # 0 beside its surface, undefined on it
            self.side(args[0], e)
            return sp.S.Zero
        if isinstance(e, sp.Heaviside | sp.Max | sp.Min):  # normally rewritten at conversion
            return self(rewrite_nonsmooth(e.func(*args)))
        return e.func(*args) if args != list(e.args) else e


def _as_written(term):
    """A Piecewise that :func:`dynsim.core.algebra.rewrite_nonsmooth` made, as the user wrote it
    (Max/Min(a, b), Heaviside(z)), so that an error names the user's own term."""
    if not isinstance(term, sp.Piecewise):
        return term
    (a, rel), rest = term.args[0], term.args[1:]
    if len(rest) == 1 and rest[0][1] == sp.true and isinstance(rel, sp.Rel):
        b = rest[0][0]
        if {rel.lhs, rel.rhs} == {a, b}:
            a_big = (rel.lhs == a) == (rel.rel_op in (">", ">="))
            return (sp.Max if a_big else sp.Min)(a, b, evaluate=False)
    values = [v for v, _ in term.args]
    if len(rest) == 2 and values[:2] == [0, 1] and rest[1][1] == sp.true \
            and isinstance(rel, sp.Rel) and rel.rel_op in ("<", ">"):
        z = rel.lhs - rel.rhs if rel.rel_op == "<" else rel.rhs - rel.lhs
        h0 = values[2]
        return sp.Heaviside(z) if h0 == sp.S.Half else sp.Heaviside(z, h0)
    return term


def _uses(z, v) -> bool:
    """True when z depends on the state or input v (x(t) is not used by x'(t) alone)."""
    if not isinstance(v, sp.Derivative):
        z = z.xreplace({d: sp.Dummy() for d in z.atoms(sp.Derivative)})
    return z.has(v)


def _sign_of(z) -> int | None:
    if z.is_zero:
        return 0
    if z.is_positive:
        return 1
    if z.is_negative:
        return -1
    if z.is_number:
        try:
            v = complex(z)
        except TypeError:
            return None
        if v.imag == 0:
            return int(np.sign(v.real))
    return None


def _localize_model(model, pt: dict, directions: dict, tol: float):
    """phi, E and g with every non-smooth term replaced by its smooth form at the point."""
    table = model.table
    point = {table.user_of(k): table.to_sympy(v) for k, v in pt.items()}
    variables = dict(zip(model.states, model.state_names, strict=True))
    variables.update({u: u.name for u in model.inputs})
    loc = _Localizer(point, directions, variables, tol)

    def local(e, what):
        user = table.to_sympy(e)
        if not user.has(sp.Piecewise, sp.sign, sp.Abs, sp.floor, sp.ceiling, sp.Heaviside,
                        sp.Max, sp.Min, sp.DiracDelta):
            return e
        return table.to_backend(loc(user), what)

    phi = [local(p, f"phi[{k}]") for k, p in enumerate(model.phi)]
    E = [[local(e, "E") for e in row] for row in model.E]
    g = {name: local(e, f"output {name}") for name, e in model.outputs.items()}
    if loc.kinks:
        seen, parts = set(), []
        for term, z in loc.kinks:
            key = (text(_as_written(term)), text(z))
            if key not in seen:
                seen.add(key)
                parts.append(f"{key[0]} switches on {key[1]} = 0")
        names = sorted({name for _, z in loc.kinks for v, name in variables.items()
                        if _uses(z, v)})
        # a surface of velocities only (a relative velocity v = 0): friction at rest, which
        # sticks (Filippov) with a force between the two sides' values, so neither side's
        # linear model describes the point itself
        at_rest = sorted({text(z) for _, z in loc.kinks
                          if (used := [v for v in variables if _uses(z, v)])
                          and all(isinstance(v, sp.Derivative) for v in used)})
        stuck = (f" On {', '.join(f'{z} = 0' for z in at_rest)} a friction contact is at "
                 "rest: it sticks there (any force up to its limit; see .equilibria() for "
                 "the band of rest points), and neither side's model describes the stuck "
                 "contact." if at_rest else "")
        raise ModelError(
            "linearize: (x0, u0) lies on a switching surface, where the model has no "
            f"derivative: {'; '.join(parts)}. The linear model differs on the two sides: "
            f"pass at_kink={{{names[0] if names else 'u'}: '+'}} (or '-') to take the side "
            "where that variable is slightly larger (smaller), or linearize beside the "
            "surface." + stuck
        )
    return phi, E, g
