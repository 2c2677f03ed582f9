"""Switched models stated per mode, and state-space averaging.

A converter's equations differ with its switch closed and open (the course notes' boost
converter, example 2.3.13). ``Switched({"closed": m1, "open": m2}, by=s)`` joins two
first-order models over the same states into one:

* ``by`` an input (a switching function taking the values 1 and 0, such as
  ``ds.signals.pulse(1, period=T, duty=D)``): x' = s f_closed + (1 - s) f_open, exactly
  the mode's law for s = 1 or 0 (the simulator switches at the signal's edges);
* ``by`` an expression of the states, inputs and t: x' = f_closed while by > 0, else
  f_open (a held mode switched where by crosses 0, as any Piecewise).

``average(model, switch=s, duty=d)`` is state-space averaging (Middlebrook and Cuk,
"A general unified approach to modelling switching-converter power stages", 1976): for a
model affine in the switching function s, replacing s by its duty cycle d (an input or a
number) gives the averaged model x' = d f_closed + (1 - d) f_open, valid in continuous
conduction for a switching period short against the model's time constants; linearized
about its operating point it gives the control-to-output transfer function (the boost's
right-half-plane zero R (1 - D)^2 / L).
"""

from __future__ import annotations

from collections.abc import Mapping

import sympy as sp

from ..core.errors import ModelError
from ..core.symbols import Input
from ..form.statespace import StateSpace

__all__ = ["Switched", "average"]


def _laws(name: str, model) -> tuple[list, list, list]:
    if not isinstance(model, StateSpace):
        raise ModelError(f"Switched: mode {name!r} is {type(model).__name__}, not a "
                         "StateSpace; give each mode as ds.StateSpace(f, states, inputs)")
    return list(model.f), list(model.states), list(model.inputs)


def Switched(modes: Mapping, by, outputs=None) -> StateSpace:  # noqa: N802 - a model
    """One model from two modes over the same states (see the module): the first mode's
    law while ``by`` is 1 (an input) or > 0 (an expression), the second's otherwise."""
    if not isinstance(modes, Mapping) or len(modes) != 2:
        raise ModelError("Switched takes two modes, e.g. {'closed': ss_on, 'open': ss_off} "
                         "(the first holds while by > 0)")
    (n1, m1), (n2, m2) = modes.items()
    f1, x1, u1 = _laws(n1, m1)
    f2, x2, u2 = _laws(n2, m2)
    if list(m1.state_names) != list(m2.state_names):
        raise ModelError(f"Switched: mode {n1!r} has states {', '.join(m1.state_names)} but "
                         f"mode {n2!r} has {', '.join(m2.state_names)}; give both modes the "
                         "same states in the same order")
    if x1 != x2:
        raise ModelError(f"Switched: the states of modes {n1!r} and {n2!r} print alike but "
                         "are different symbols; build both modes from the same symbols")
    inputs = list(dict.fromkeys(u1 + u2))
    s = sp.sympify(by)
    if isinstance(s, Input):
        f = [s * a + (1 - s) * b for a, b in zip(f1, f2)]
        if s not in inputs:
            inputs.append(s)
    elif isinstance(s, sp.Expr) and not s.is_number:
        f = [sp.Piecewise((a, s > 0), (b, True)) for a, b in zip(f1, f2)]
    else:
        raise ModelError(f"Switched: by = {by!r} must be an input (a 0/1 switching "
                         "function, ds.inputs('s')) or an expression of the states, inputs "
                         "and t that is > 0 while the first mode holds")
    return StateSpace(f, x1, inputs, outputs=outputs)


def average(model: StateSpace, switch, duty, outputs=None) -> StateSpace:
    """The state-space average of ``model`` over its switching function ``switch`` (see
    the module): ``switch`` replaced by ``duty`` (an input, a parameter or a number in
    [0, 1]); refused unless the model is affine in the switching function."""
    if not isinstance(model, StateSpace):
        raise ModelError(f"average: the model is {type(model).__name__}, not a StateSpace")
    s = sp.sympify(switch)
    if s not in list(model.inputs):
        raise ModelError(f"average: {switch!r} is not an input of the model; its inputs are "
                         f"{', '.join(map(str, model.inputs)) or 'none'}")
    if model.events:
        own = ", ".join(e.label for e in model.events)
        raise ModelError(
            f"average: the model carries events of its own ({own}): its state jumps "
            "where a switch closes (charge shared between "
            "capacitors), a loss that replacing the switching function by its mean leaves "
            "out; simulate the switched model, or give the switch Ron > 0")
    d = sp.sympify(duty)
    if d.is_number and not (0 <= d <= 1):
        raise ModelError(f"average: duty = {d} must be within [0, 1]")
    f = list(model.f)
    for k, e in enumerate(f):
        if sp.simplify(sp.diff(e, s, 2)) != 0:
            raise ModelError(
                f"average: the rate of {model.state_names[k]} is not affine in the switching "
                f"function {s} ({e}); averaging replaces s by its mean, which is exact only "
                "for laws of the form s f_on + (1 - s) f_off (build the model with "
                "ds.Switched(..., by=s))")
    inputs = [u for u in model.inputs if u != s]
    if isinstance(d, Input) and d not in inputs:
        inputs.append(d)
    return StateSpace([e.subs(s, d) for e in f], list(model.states), inputs, outputs=outputs)
