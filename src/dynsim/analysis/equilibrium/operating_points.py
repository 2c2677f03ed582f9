"""Operating points (x_e, u_e) with f(x_e, u_e) = 0: the trimmed point, the residual rule
|phi_i| <= tol S_i that trim and linearize share, input values held constant, and the rows a
closed switch adds (its joined states)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from ...contract.model import holding_events
from ...core.errors import ModelError
from ...core.printing import text
from .surfaces import velocities_only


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
