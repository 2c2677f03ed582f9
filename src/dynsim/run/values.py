"""The values a run is given, checked in the user's terms: its events (the model's own and
the run's), the input signals (an input named ``<u>_dot`` is u's rate), the initial state,
the parameters (their assumptions and the conditions the model's laws put on them, for
every member), and a batch's size.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import sympy as sp

from ..contract.model import check_assumptions, key_name, refuse_bool
from ..contract.units import si_magnitude
from ..core.errors import ModelError, ParameterError
from ..core.events import Event
from ..core.signals import as_signal
from ..core.symbols import Held, relevant_conditions, violated
from .options import _state_keys


def _events(model, events) -> list[Event]:
    """The model's own events (ImplicitModel.events) and the run's (a list, or one Event
    alone), their reset keys checked."""
    own = list(model.events)
    if events is None:
        events = []
    if isinstance(events, Event):
        events = [events]
    events = own + [ev for ev in events if ev not in own]  # (a rerun passes them again)
    for ev in events:
        if not isinstance(ev, Event):
            raise ModelError(f"events must be ds.Event objects; got {ev!r}")
        for key in (ev.reset or {}):
            if isinstance(key, sp.Symbol) and key.name in model.state_names \
                    and key not in model.states:
                k = model.state_names.index(key.name)
                raise ModelError(
                    f"the reset of event {ev.label} is keyed by a new symbol {key.name}, not by "
                    f"the state {key.name} (which is {model.states[k]}): key it by the state "
                    f"itself or by its name as a string, '{key.name}'"
                )
    return events


def _whose(model) -> str:
    """', and the model carries events of its own (...)' where it does."""
    own = list(model.events)
    return (f", and the model carries events of its own ({', '.join(e.label for e in own)})"
            if own else "")


def _signals(model, inputs, span: tuple[float, float] = (-math.inf, math.inf)) -> dict:
    """Input index -> Signal. An input named "<u>_dot" that is not given, beside an input
    u that is, is u's rate (``Signal.rate`` over the span): the velocity of a prescribed
    displacement (``ds.Displacement``'s default velocity input)."""
    inputs = dict(inputs or {})
    out = {}
    for key, value in inputs.items():
        j = model.input_index(key)
        name = model.inputs[j].name
        if j in out:
            raise ModelError(f"inputs gives input {name} twice: give it once")
        try:
            out[j] = as_signal(value)
        except (TypeError, ValueError) as exc:  # name the input: "constant: ... not nan"
            raise type(exc)(f"the signal for input {name}: {exc}") from exc
    index = {u.name: j for j, u in enumerate(model.inputs)}
    for j, u in enumerate(model.inputs):
        base = index.get(u.name[:-4]) if u.name.endswith("_dot") else None
        if j in out or base not in out:
            continue
        try:
            out[j] = out[base].rate(*span)
        except ValueError as exc:
            raise ModelError(
                f"input {u.name} is the rate of {u.name[:-4]}, and {exc}: give "
                f"{u.name[:-4]} without jumps (a ramp, a sine, a table) or {u.name} a "
                "signal of its own") from exc
    missing = [u.name for j, u in enumerate(model.inputs) if j not in out]
    if missing:
        raise ModelError(
            f"inputs= gives no signal for {', '.join(missing)}: pass one for each input "
            f"(0 for none), e.g. inputs={{{missing[0]}: ds.signals.step(1.0, at=0.5)}}"
        )
    return out


def _check_conditions(model, names: list[str], P: np.ndarray) -> None:
    """The conditions the model's laws put on their parameters (Fs >= Fc, lower <= upper,
    off <= on: :func:`dynsim.core.symbols.require`), for every member's values."""
    by_name = {p.name: p for p in model.parameters}
    syms = [by_name.get(n) for n in names]
    if not relevant_conditions(set(syms)):
        return
    for b in range(P.shape[0]):
        values = {s: sp.Float(float(v)) for s, v in zip(syms, P[b]) if s is not None}
        why = violated(values)
        if why:
            raise ParameterError(why + (_member(b) if P.shape[0] > 1 else ""))


def _check_restitutions(model, names: list[str], P: np.ndarray) -> None:
    """Every contact's restitution, with the parameter values of every member, in [0, 1]."""
    if not any(isinstance(p, Held) for p in model.parameters):
        return
    for h in [p for p in model.parameters if isinstance(p, Held)]:
        d = h.held
        if d is None or d.kind != "contact" or d.restitution.is_number:
            continue
        args = [sp.Symbol(n) for n in names]
        plain = d.restitution.xreplace({s: sp.Symbol(s.name) for s in d.restitution.free_symbols})
        values = np.broadcast_to(sp.lambdify(args, plain, "numpy")(*P.T), (P.shape[0],))
        for b, v in enumerate(values):
            if not (0.0 <= float(v) <= 1.0):
                raise ParameterError(
                    f"the restitution of {d.part} is {d.restitution} = {float(v):.6g}"
                    f"{_member(b) if P.shape[0] > 1 else ''}, outside [0, 1] (0: plastic, 1: "
                    "elastic): give a value within it")


def _member(b: int | None) -> str:
    return "" if b is None else f" (batch member {b})"


def _params_values(model, params, prepared) -> dict:
    """Parameter name -> value (a float, or a 1-D array for a batch), checked; unknown or missing
    names, non-numbers, NaN or infinity and assumption violations are errors. Plain numbers
    checked once for a model are not checked again (issue 26 item 3: a run repeated with the
    same values)."""
    key = _plain_params(params, prepared)
    memo = model.cache.setdefault("checked params", {})
    if key is not None and key in memo:
        return dict(memo[key])
    out = _checked_params(model, params, prepared)
    if key is not None and len(memo) < _CHECKED_SETS:
        memo[key] = dict(out)
    return out


#: parameter sets a model keeps (in its contract's cache) as checked
_CHECKED_SETS = 256


def _plain_params(params, prepared) -> tuple | None:
    """The parameters as a key when every value is a plain float, NumPy float64 or int
    (each with its type, a float by its exact bits), with the names the compiled model asks
    for; None otherwise (arrays, expressions with units: checked on every call)."""
    if params is None:
        return (tuple(prepared.parameter_names),)
    if not isinstance(params, Mapping):
        return None
    items = []
    for k, v in params.items():
        tv = type(v)
        if tv is float or tv is np.float64:
            items.append((k, tv, float(v).hex()))
        elif tv is int:
            items.append((k, tv, v))
        else:
            return None
    try:
        return (tuple(prepared.parameter_names), frozenset(items))
    except TypeError:  # (an unhashable key: the check names it)
        return None


def _checked_params(model, params, prepared) -> dict:
    """:func:`_params_values` itself, on every call."""
    by_name: dict = {}
    for key, value in (params or {}).items():
        name = key_name(key)
        if name in by_name:
            raise ParameterError(f"params gives parameter {name} twice: give it once")
        by_name[name] = value
    known = prepared.parameter_names
    unknown = sorted(set(by_name) - set(known))
    if unknown:
        raise ParameterError(
            f"params gives a value for {unknown[0]!r}, which is not a parameter of this "
            f"model; its parameters are {', '.join(known) or 'none'}"
        )
    missing = [n for n in known if n not in by_name]
    if missing:
        raise ParameterError(
            f"numeric values are needed for parameter(s) {', '.join(missing)}: pass "
            "params={...} with a value for each"
        )
    out = {}
    for rules, name in zip(prepared.rules, known):
        refuse_bool(name, by_name[name])
        out[name] = _numbers(by_name[name], f"parameter {name}", ParameterError,
                             strings=True)
        if rules:
            check_assumptions(rules, name, out[name])
    return out


def _numbers(value, what: str, error=ModelError, strings: bool = False):
    """A finite float, or a 1-D array of finite floats (a batch); errors name ``what``.
    A value with units (``50 * units.cm``) is taken in SI base units (see
    :func:`dynsim.contract.units.si_magnitude`)."""
    if isinstance(value, sp.Expr):
        value = si_magnitude(value)
    if type(value) in (float, int) or isinstance(value, np.floating | np.integer):
        v = float(value)  # the common case, kept cheap: simulate() is called in loops
        if not math.isfinite(v):
            raise error(f"{what} is {v}: give a finite number")
        return v
    if isinstance(value, str | bytes) and not strings:
        raise error(f"{what} must be a number, not the string {value!r}")
    try:
        arr = np.asarray(value)
        if arr.dtype.kind == "c" or isinstance(value, complex):
            raise error(f"{what} must be a real number, not {value!r}")
        arr = arr.astype(float)
    except (TypeError, ValueError) as exc:
        raise error(f"{what} must be a real number, not {value!r}") from exc
    if arr.ndim > 1:
        raise error(f"{what} must be a number or a 1-D array (a batch), not of shape "
                    f"{arr.shape}")
    if arr.ndim == 1 and arr.size == 0:
        raise error(f"{what} is an empty array: a batch needs at least one member")
    bad = np.flatnonzero(~np.isfinite(arr.reshape(-1)))
    if bad.size:
        b = int(bad[0]) if arr.ndim else None
        raise error(f"{what} is {arr.reshape(-1)[bad[0]]}{_member(b)}: give a finite number")
    return float(arr) if arr.ndim == 0 else arr


def _x0_values(model, x0) -> list:
    """Initial states in model order; every state needs exactly one finite number."""
    given = _state_keys(model, dict(x0 or {}), "x0")
    missing = [model.state_names[k] for k in range(len(model.states)) if k not in given]
    if missing:
        raise ModelError(
            f"x0 gives no initial value for state(s) {', '.join(missing)}: every state needs "
            "one (keys may be the coordinate, its velocity or the state name)"
        )
    return [_numbers(given[k][1], f"x0 of {model.state_names[k]}")
            for k in range(len(model.states))]


def _batch_size(model, x0_vals, p_vals) -> int | None:
    """The batch size when any value is an array (they must agree), else None."""
    sizes = {}
    for k, v in enumerate(x0_vals):
        if np.ndim(v) == 1:
            sizes[f"x0 of {model.state_names[k]}"] = v.size
    for name, v in p_vals.items():
        if np.ndim(v) == 1:
            sizes[f"parameter {name}"] = v.size
    if not sizes:
        return None
    lengths = {n for n in sizes.values() if n != 1}
    if len(lengths) > 1:
        listed = ", ".join(f"{k}: {n}" for k, n in sizes.items())
        raise ModelError(f"the batch arrays have different lengths ({listed}): give arrays "
                         "of one length (or scalars, shared by every member)")
    return lengths.pop() if lengths else 1
