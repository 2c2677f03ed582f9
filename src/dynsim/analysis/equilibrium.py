"""Equilibria and trim: operating points (x_e, u_e) with f(x_e, u_e) = 0.

Because a model is stored as E(x) x' = phi(x, u, t) with E nonsingular, f = 0 exactly where
phi = 0, so equilibria are found without ever inverting the mass matrix. Equilibria are
solved symbolically (all of them, including parametrised families); trim solves numerically
by least squares, with chosen states and inputs held fixed (Stevens & Lewis, Aircraft Control
and Simulation, sec. 3.6).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from ..errors import EquilibriumError, ModelError
from ..printing import latex, text


class Equilibria(list):
    """A list of equilibria, each a dict state -> value.

    ``reason`` explains an empty list; ``free`` lists, per equilibrium, the states left free
    (a parametrised family: such a state maps to itself).
    """

    def __init__(self, items=(), reason: str = "", free=None):
        super().__init__(items)
        self.reason = reason
        self.free = list(free) if free is not None else [[] for _ in items]

    def __str__(self) -> str:
        if not self:
            return "no equilibria: " + self.reason
        lines = []
        for k, eq in enumerate(self):
            body = ", ".join(f"{text(s)} = {text(v)}" for s, v in eq.items())
            fam = ""
            if self.free[k]:
                fam = f"   (a family: {', '.join(map(text, self.free[k]))} free)"
            lines.append(f"{k + 1}. {body}{fam}")
        if self.reason:
            lines.append(self.reason)
        return "\n".join(lines)

    def _repr_latex_(self) -> str:
        if not self:
            return r"$\text{no equilibria: }" + sp.latex(sp.Symbol(self.reason)) + "$"
        rows = [", ".join(f"{latex(s)} = {latex(v)}" for s, v in eq.items()) for eq in self]
        return r"$\begin{aligned}" + r" \\ ".join(rows) + r"\end{aligned}$"


def equilibria(model, inputs: Mapping | None = None, params: Mapping | None = None) -> Equilibria:
    """All equilibria of ``model``: real solutions x_e of f(x_e, u) = 0.

    Inputs not given stay symbolic, so the equilibria come out as functions of them
    (x' = x^2 + u gives x_e = -sqrt(-u), +sqrt(-u)). Only real solutions are kept; periodic
    copies (theta + 2 k pi) are not listed.
    """
    model._time_value(None, "equilibria")
    eqs, syms = _equations_in_user_terms(model, inputs, params)
    try:
        sols = sp.solve(eqs, list(syms.values()), dict=True)
    except NotImplementedError as exc:
        raise EquilibriumError(
            f"f(x, u) = 0 has no closed-form solution that SymPy can find ({exc}); "
            "use .trim(guess=...) to find an equilibrium numerically"
        ) from exc
    out, free = [], []
    inverse = {v: k for k, v in syms.items()}
    for sol in sols:
        if any(v.is_real is False for v in sol.values()):
            continue
        eq = {}
        fr = []
        for state, sym in syms.items():
            if sym in sol:
                eq[state] = sol[sym].xreplace(inverse)
            else:
                eq[state] = state
                fr.append(state)
        out.append(eq)
        free.append(fr)
    reason = ""
    if not out:
        shown = ", ".join(f"{text(e.xreplace(inverse))} = 0" for e in eqs if e != 0)
        reason = f"f(x, u) = 0 has no real solution: {shown}"
    elif any(e.has(sp.sin, sp.cos, sp.tan) for e in eqs):
        reason = "(angles are listed once; each repeats every 2*pi)"
    return Equilibria(out, reason=reason, free=free)


def _equations_in_user_terms(model, inputs, params):
    vals = model.resolve_params(params)
    table = model.table
    given = {model._u[model._input_index(k)]: table.sympify(v) for k, v in (inputs or {}).items()}
    syms = {s: sp.Symbol(name, real=True) for s, name in zip(model.states, model.state_names,
                                                             strict=True)}
    eqs = []
    for p in model._phi:
        e = table.to_sympy(p.subs(vals).subs(given))
        eqs.append(sp.expand(e.xreplace(syms)) if e.is_polynomial() else e.xreplace(syms))
    return [e for e in eqs if e != 0] or [sp.S.Zero], syms


def _same_input(key, u) -> bool:
    return key == u or (isinstance(key, str) and key == u.name)


@dataclass(frozen=True)
class OperatingPoint:
    """A trimmed equilibrium: state and input values, and the residual max|f| left."""

    x0: dict
    u0: dict
    residual: float
    names: dict = field(default_factory=dict)

    def __str__(self) -> str:
        xs = ", ".join(f"{text(k)} = {v:.6g}" for k, v in self.x0.items())
        us = ", ".join(f"{text(k)} = {v:.6g}" for k, v in self.u0.items())
        return f"x0: {xs}\nu0: {us or '(none)'}\nresidual max|f| = {self.residual:.2e}"


def trim(model, fixed: Mapping | None = None, guess: Mapping | None = None,
         params: Mapping | None = None, tol: float = 1e-9, t0=None) -> OperatingPoint:
    """One equilibrium found numerically: minimise |phi(x, u)|^2 over the unknowns.

    ``fixed`` holds states or inputs at given values (keys: state, coordinate, velocity,
    state name or input); every other state and input is solved for, starting from
    ``guess`` (0 where not given). All parameters need numeric values; a time-varying model
    is trimmed at the instant ``t0``.
    """
    from scipy.optimize import least_squares  # imported here: it costs 0.3 s at start-up

    vals = model.resolve_params(params, required=True)
    time_value = model._time_value(t0, "trim")
    nx, nu = len(model.states), len(model.inputs)
    fixed = dict(fixed or {})
    guess = dict(guess or {})
    value = np.zeros(nx + nu)
    is_fixed = np.zeros(nx + nu, dtype=bool)
    for key, v in fixed.items():
        k = _unknown_index(model, key)
        value[k], is_fixed[k] = float(v), True
    for key, v in guess.items():
        k = _unknown_index(model, key)
        if is_fixed[k]:
            raise ModelError(f"{key} is both fixed and guessed; give it in one of the two")
        value[k] = float(v)
    free = np.flatnonzero(~is_fixed)
    if free.size == 0:
        raise ModelError("trim has nothing to solve for: every state and input is fixed")
    table = model.table
    args = list(model._x) + list(model._u)
    phi = [p.subs(vals).subs({table.time: time_value}) for p in model._phi]
    jac = [[table.diff(p, args[k]) for k in free] for p in phi]
    f_num = _lambdify(table, args, phi)
    j_num = _lambdify(table, args, [e for row in jac for e in row])

    def full(z):
        w = value.copy()
        w[free] = z
        return w

    def res(z):
        return f_num(full(z))

    def jacobian(z):
        return j_num(full(z)).reshape(len(phi), free.size)

    start = value[free]
    scale = max(1.0, float(np.max(np.abs(res(start)))))
    sol = least_squares(res, start, jac=jacobian, xtol=1e-15, ftol=1e-15, gtol=1e-15,
                        max_nfev=2000)
    w = full(sol.x)
    r = float(np.max(np.abs(res(sol.x))))
    names = model.state_names + [u.name for u in model.inputs]
    if not np.isfinite(r) or r > tol * scale:
        at = ", ".join(f"{names[k]} = {w[k]:.6g}" for k in range(nx + nu))
        raise EquilibriumError(
            f"trim found no equilibrium: the smallest residual max|f| = {r:.3g} at {at}, with "
            f"{', '.join(names[k] for k in np.flatnonzero(is_fixed)) or 'nothing'} fixed. "
            "Try another guess=, or free an input that can balance the fixed states"
        )
    x0 = {model.states[k]: float(w[k]) for k in range(nx)}
    u0 = {model.inputs[k]: float(w[nx + k]) for k in range(nu)}
    return OperatingPoint(x0=x0, u0=u0, residual=r)


def _unknown_index(model, key) -> int:
    for k, u in enumerate(model.inputs):
        if _same_input(key, u):
            return len(model.states) + k
    return model._state_index(key, "trim")


def _lambdify(table, args, exprs):
    """A numeric function of a flat argument vector (SymEngine's Lambdify where possible)."""
    if table.backend == "symengine":
        import symengine as se

        fn = se.Lambdify(args, exprs, real=True)
        return lambda w: np.asarray(fn(w), dtype=float).ravel()
    fn = sp.lambdify([args], exprs, modules="numpy")
    return lambda w: np.asarray(fn(w), dtype=float).ravel()
