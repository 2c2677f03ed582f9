"""Events: zero crossings g(x, u, t) = 0 located during simulation, optionally resetting the
state or stopping the run (a bouncing ball, a limit switch, a relay)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from .printing import text


@dataclass(frozen=True)
class Event:
    """A zero crossing of ``expression`` (in states, inputs and t).

    direction: +1 counts only rising crossings (g from - to +), -1 only falling, 0 both
    (as in SciPy). terminal: stop the simulation at the first occurrence. reset: a dict
    state -> new value, the values written in the pre-event state
    (a bouncing ball: ``reset={h.diff(t): -e*h.diff(t)}``).

    After a reset the next crossing is judged from g's own value at the new state: a reset
    off the surface (integrate-and-fire, ``Event(v - 1, reset={v: 0})``) fires again when
    the flow brings g back to zero; a reset that leaves g on the surface (or within the
    run's time resolution of it) counts as having crossed in the direction the state then
    moves, and when it does not move (a ball stopped dead on the floor) the next departure
    from the surface is a new crossing. Events that cross at the same instant (to the time
    resolution) are all recorded, their resets applied in the order of ``events``, each to
    the state the previous left. An event at t_end itself is listed, and its reset applied
    to the final state, whichever method runs.

    at_start: the event also fires at the start of a run where ``expression`` is > 0 there
    (with the inputs' right limits at t0), as if it had just crossed: a switch closed from
    the start joins its capacitors at t0. It is recorded only where its reset moves the
    state.
    """

    expression: sp.Expr
    direction: int = 0
    terminal: bool = False
    reset: Mapping | None = None
    name: str | None = None
    at_start: bool = False
    _key: tuple = field(default=(), compare=False, repr=False)

    def __post_init__(self):
        if isinstance(self.expression, str):
            # sympify would make its names new symbols, not the model's states
            raise ValueError(
                f"Event expression {self.expression!r} is a string: write it with the model's "
                "own symbols, e.g. ds.Event(x - 0.5) with x the coordinate"
            )
        object.__setattr__(self, "expression", sp.sympify(self.expression))
        if isinstance(self.direction, bool) or self.direction not in (-1, 0, 1):
            raise ValueError(f"Event direction must be -1, 0 or +1, not {self.direction!r}")
        if not isinstance(self.terminal, bool | np.bool_) and self.terminal not in (0, 1):
            raise ValueError(f"Event terminal must be True or False, not {self.terminal!r}")
        object.__setattr__(self, "terminal", bool(self.terminal))
        if not isinstance(self.at_start, bool | np.bool_) and self.at_start not in (0, 1):
            raise ValueError(f"Event at_start must be True or False, not {self.at_start!r}")
        object.__setattr__(self, "at_start", bool(self.at_start))
        if self.at_start and self.terminal:
            raise ValueError("an Event with at_start=True cannot be terminal: it would end the "
                             "run where it begins")
        for key, value in (self.reset or {}).items():
            v = sp.sympify(value)
            if v.is_number and not (v.is_finite and v.is_real):
                raise ValueError(
                    f"the reset of event {self.label} sets {key} to {value}: a new state "
                    "value must be finite and real"
                )

    @property
    def label(self) -> str:
        return self.name or f"{text(self.expression)} = 0"

    @property
    def sense(self) -> str:
        """How the expression must cross 0 to fire, in words ("rises through 0")."""
        return {1: "rises through 0", -1: "falls through 0", 0: "crosses 0"}[self.direction]

    def key(self) -> tuple:
        reset = tuple(sorted((str(k), str(v)) for k, v in (self.reset or {}).items()))
        return (str(self.expression), self.direction, bool(self.terminal), reset,
                self.at_start)


@dataclass(frozen=True)
class EventRecord:
    """One occurrence: the time, the event (or switching surface) and the state around it."""

    t: float
    event: object
    before: dict
    after: dict

    @property
    def name(self) -> str:
        return self.event.label if isinstance(self.event, Event) else str(self.event)
