"""How a compiled run ended: one table of codes and their short names, from which C's
``enum Status`` is printed (:mod:`dynsim.numeric.abi`).

simulate() builds its messages (with the time, state and a hint) from these members, never
from bare integers.
"""

from __future__ import annotations

from enum import IntEnum


class Status(IntEnum):
    """Exit status of ``dynsim_simulate`` (negative: the run failed)."""

    OK = 0
    TERMINAL = 1
    SMALL_STEP = -1
    NONFINITE = -2
    MAX_STEPS = -3
    ZENO = -4
    SINGULAR = -5
    NOMEM = -6
    INTERRUPTED = -7
    SLIDING = -8
    OUTSIDE = -9
    RESTITUTION = -10
    NOT_CONVERGED = -11

    @property
    def summary(self) -> str:
        """The short name a result's ``status`` carries."""
        return SUMMARY[self]

    @property
    def failed(self) -> bool:
        return self < 0


SUMMARY = {
    Status.OK: "ok",
    Status.TERMINAL: "terminal event",
    Status.SMALL_STEP: "step size underflow",
    Status.NONFINITE: "NaN or Inf from the model",
    Status.MAX_STEPS: "too many steps",
    Status.ZENO: "Zeno behaviour",
    Status.SINGULAR: "singular mass matrix",
    Status.NOMEM: "out of memory",
    Status.INTERRUPTED: "interrupted",
    Status.SLIDING: "undecidable motion on a switching surface",
    Status.OUTSIDE: "state outside a stop",
    Status.RESTITUTION: "restitution outside [0, 1]",
    Status.NOT_CONVERGED: "implicit stages did not converge (fixed step too large)",
}
