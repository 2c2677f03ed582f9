"""Events: zero crossings g(x, u, t) = 0 located during simulation, optionally resetting the
state or stopping the run (a bouncing ball, a limit switch, a relay)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import sympy as sp

from .printing import text


@dataclass(frozen=True)
class Event:
    """A zero crossing of ``expression`` (in states, inputs and t).

    direction: +1 counts only rising crossings (g from - to +), -1 only falling, 0 both
    (as in SciPy). terminal: stop the simulation at the first occurrence. reset: a dict
    state -> new value, the values written in the pre-event state
    (a bouncing ball: ``reset={h.diff(t): -e*h.diff(t)}``).
    """

    expression: sp.Expr
    direction: int = 0
    terminal: bool = False
    reset: Mapping | None = None
    name: str | None = None
    _key: tuple = field(default=(), compare=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "expression", sp.sympify(self.expression))
        if self.direction not in (-1, 0, 1):
            raise ValueError(f"Event direction must be -1, 0 or +1, not {self.direction!r}")

    @property
    def label(self) -> str:
        return self.name or f"{text(self.expression)} = 0"

    def key(self) -> tuple:
        reset = tuple(sorted((str(k), str(v)) for k, v in (self.reset or {}).items()))
        return (str(self.expression), self.direction, bool(self.terminal), reset)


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
