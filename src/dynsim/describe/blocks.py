"""Nonlinear blocks as in Simulink's Discontinuities library, usable inside any expression.

Each function returns a SymPy expression in its input (any expression in the
coordinates, their rates, inputs and t), to be used in equations, forces and outputs:

* ``saturation(x, lower, upper)`` = min(max(x, lower), upper);
* ``dead_zone(x, lower, upper)`` = x - upper above upper, x - lower below lower, else 0;
* ``quantizer(x, step)`` = step * round(x / step) (halves rounded up: floor(x/step + 1/2));
* ``relay(x, on, off, high, low)``: a relay with hysteresis, whose output has memory (see
  :func:`relay`);
* ``backlash(x, width)``: the play operator (Simulink's Backlash), with memory (see
  :func:`backlash`).

The memoryless ones are Min/Max/Piecewise/floor, which the simulator holds as modes with
switching surfaces (sliding on a surface both sides push back onto, Filippov); the relay's
memory is a mode the simulator owns (:class:`dynsim.core.symbols.Held`).
"""

from __future__ import annotations

import itertools

import sympy as sp

from ..core.errors import ModelError
from ..core.symbols import Held, PlayDefinition, RelayDefinition, held, require

__all__ = ["saturation", "dead_zone", "quantizer", "relay", "backlash"]

_RELAYS = itertools.count(1)
_PLAYS = itertools.count(1)


def _number_or_symbol(block: str, what: str, value) -> sp.Expr:
    if isinstance(value, str | bool):
        raise ModelError(f"{block}: {what} = {value!r} is not a number or an expression")
    try:
        e = sp.sympify(value)
    except (sp.SympifyError, TypeError) as exc:
        raise ModelError(f"{block}: {what} = {value!r} is not a number or an expression") \
            from exc
    if e.has(sp.nan, sp.oo, -sp.oo, sp.zoo) or (e.is_number and not e.is_real):
        raise ModelError(f"{block}: {what} = {e} is not a finite real value")
    return e


def _shown(e) -> str:
    """A value as the user wrote it: 1.0, not 1.00000000000000."""
    return f"{float(e):g}" if isinstance(e, sp.Float) else str(e)


def _signal(block: str, x) -> sp.Expr:
    e = _number_or_symbol(block, "the input", x)
    if e.has(sp.Derivative) and any(
            sum(c for _, c in d.variable_count) > 1 for d in e.atoms(sp.Derivative)):
        raise ModelError(f"{block}: the input {e} holds an acceleration; use positions, "
                         "velocities, inputs and t")
    return e


def _ordered(block: str, lo_name: str, lo, hi_name: str, hi) -> None:
    diff = sp.simplify(hi - lo)
    if diff.is_negative:
        raise ModelError(f"{block}: {lo_name} = {_shown(lo)} exceeds {hi_name} = "
                         f"{_shown(hi)}; give {lo_name} <= {hi_name}")
    require(diff, f"{block}: {lo_name} = {_shown(lo)} exceeds {hi_name} = {_shown(hi)}; "
                  f"give {lo_name} <= {hi_name}")


def saturation(x, lower, upper) -> sp.Expr:
    """min(max(x, lower), upper): x limited to [lower, upper] (lower <= upper)."""
    x = _signal("saturation", x)
    lo = _number_or_symbol("saturation", "lower", lower)
    hi = _number_or_symbol("saturation", "upper", upper)
    _ordered("saturation", "lower", lo, "upper", hi)
    return sp.Min(sp.Max(x, lo), hi)


def dead_zone(x, lower, upper) -> sp.Expr:
    """0 for lower <= x <= upper, x - upper above it, x - lower below it (Simulink's Dead
    Zone: the output is continuous, its slope 1 outside the zone)."""
    x = _signal("dead_zone", x)
    lo = _number_or_symbol("dead_zone", "lower", lower)
    hi = _number_or_symbol("dead_zone", "upper", upper)
    _ordered("dead_zone", "lower", lo, "upper", hi)
    return sp.Piecewise((x - hi, x > hi), (x - lo, x < lo), (0, True))


def quantizer(x, step) -> sp.Expr:
    """step * floor(x/step + 1/2): x rounded to the nearest multiple of step (Simulink's
    Quantizer; a half step rounds up). ``step`` > 0.

    The simulator holds floor as an integer mode, switched where x/step + 1/2 reaches the
    next integer (located like an event), so each jump is exact.
    """
    x = _signal("quantizer", x)
    q = _number_or_symbol("quantizer", "step", step)
    if q.is_number and not q.is_positive:
        raise ModelError(f"quantizer: step = {q} must be positive")
    return q * sp.floor(x / q + sp.S.Half)


def relay(x, on, off, high=1, low=-1, initial: str = "low", name: str | None = None) -> Held:
    """A relay with hysteresis (Simulink's Relay): the output switches to ``high`` once x
    rises to ``on``, to ``low`` once x falls to ``off``, and holds in between (off < on:
    the hysteresis band). Its memory is a mode the simulator owns; at the start it is
    ``initial`` ("low" or "high") unless x is already beyond the other threshold (x >= on
    starts high, x < off starts low).

    With off == on the relay is memoryless: low + (high - low) (1 + sign(x - on))/2, and a
    loop around it slides on x = on (Filippov) when both sides push it back.

    Returns a symbol (its name ``name``, by default relay1, relay2, ...) that stands for
    the output in the equations; analysis treats it like a parameter (an equilibrium or a
    linearization holds for the output's value), simulation switches it.
    """
    block = "relay" if name is None else f"relay {name}"
    z = _signal(block, x)
    on_ = _number_or_symbol(block, "on", on)
    off_ = _number_or_symbol(block, "off", off)
    hi = _number_or_symbol(block, "high", high)
    lo = _number_or_symbol(block, "low", low)
    if sp.simplify(on_ - off_).is_negative:
        raise ModelError(f"{block}: off = {_shown(off_)} exceeds on = {_shown(on_)}: the "
                         "relay switches on "
                         "at the upper threshold and off at the lower one, so give off <= on")
    require(on_ - off_, f"{block}: off = {_shown(off_)} exceeds on = {_shown(on_)}; "
                        "give off <= on")
    if initial not in ("low", "high"):
        raise ModelError(f"{block}: initial = {initial!r} must be 'low' or 'high'")
    if sp.simplify(on_ - off_) == 0:
        return lo + (hi - lo) * (1 + sp.sign(z - on_)) / 2
    if name is None:
        name = f"relay{next(_RELAYS)}"
    elif not isinstance(name, str) or not name.isidentifier():
        raise ModelError(f"relay: name = {name!r} must be an identifier such as 'r1'")
    return held(name, RelayDefinition(z, on_, off_, hi, lo, 1 if initial == "high" else -1))


def backlash(x, width, initial=0, name: str | None = None) -> Held:
    """The play operator of width w (Simulink's Backlash block; Krasnosel'skii and
    Pokrovskii, Systems with Hysteresis, 1989): the output y keeps |x - y| <= w/2; while x
    pushes on an edge of the gap (x - y = w/2 and x rising, or x - y = -w/2 and x falling)
    y follows it at that distance, otherwise y holds. ``initial`` is y at the start (moved
    into [x - w/2, x + w/2] if outside). w = 0 gives y = x.

    The memory is a mode the simulator owns (held, engaged above, engaged below) and the
    held value; the engagement ends where x turns (x' = 0, from the generated rate of x).
    Returns a symbol (``name``, by default backlash1, ...) standing for y.
    """
    block = "backlash" if name is None else f"backlash {name}"
    z = _signal(block, x)
    w = _number_or_symbol(block, "width", width)
    y0 = _number_or_symbol(block, "initial", initial)
    if w.is_number and w.is_negative:
        raise ModelError(f"{block}: width = {_shown(w)} is negative; the play is a width >= 0")
    if w == 0:
        return z
    if name is None:
        name = f"backlash{next(_PLAYS)}"
    elif not isinstance(name, str) or not name.isidentifier():
        raise ModelError(f"backlash: name = {name!r} must be an identifier such as 'b1'")
    return held(name, PlayDefinition(z, w, y0))
