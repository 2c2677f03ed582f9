"""Every error and warning dynsim raises on purpose, in the user's own terms: each names the
coordinate, parameter, part, node, file line or run at fault and says what to do.

One base, :class:`DynsimError`, so that ``except ds.DynsimError`` catches anything dynsim
raised on purpose; each kind also derives from the built-in exception it refines
(ModelError is a ValueError, CompileError and SimulationError are RuntimeErrors), so
code written against those keeps working. Warnings derive from :class:`DynsimWarning`.
"""

from __future__ import annotations


class DynsimError(Exception):
    """Anything dynsim raises on purpose: the message says what is wrong and what to do."""


class DynsimWarning(UserWarning):
    """Anything dynsim warns about: the result stands, but the message says what to check."""


# -- the model ----------------------------------------------------------------------------
class ModelError(DynsimError, ValueError):
    """The model as described cannot be derived or analysed; the message says why and what to do."""


class ParameterError(ModelError):
    """Parameter values are missing, or given for names the model does not have."""


class EquilibriumError(ModelError):
    """The requested operating point is not an equilibrium, or none could be found."""


class ExpressionError(ModelError):
    """An expression of a model file that cannot be read; the message gives where."""


class ModelFileError(ModelError):
    """A model file that cannot be read: the message names the file, line and column."""


class NotLinear(ModelError):
    """The model is not linear time-invariant; the message names the row and the term."""


class DenseOutputError(ModelError):
    """A figure cannot be read exactly off a run's dense output."""


class NeedsSymPy(ModelError):
    """An expression holds a SymPy function SymEngine cannot represent.

    An internal signal: :func:`on_best_backend` rebuilds the model on SymPy. Should it
    escape (an output or a value added to a model already built on SymEngine), it is a
    :class:`ModelError` that names the place (``what``: "output S.energy"), the term, why
    it cannot be held, and what to do.
    """

    def __init__(self, what: str, detail: str = "", why: str = ""):
        self.what = what
        self.detail = detail
        because = f" ({why})" if why else ""
        if why.startswith("an integral"):
            todo = ("give that quantity in closed form (a law whose integral SymPy can "
                    "do), or leave it out and compute it afterwards from the simulated "
                    "states (scipy.integrate.quad)")
        else:
            todo = ("write it with elementary functions (sinc(x) = sin(x)/x, say), or leave "
                    "it out and compute it afterwards from the simulated states "
                    "(sympy.lambdify)")
        super().__init__(
            f"{what} contains {detail or 'a function'}, which the fast algebra backend "
            f"(SymEngine) of this model cannot hold{because}; {todo}"
        )


class TooManyEdges(DynsimError, ValueError):
    """A signal has more edges in the simulated span than :data:`MAX_EDGES`."""


class ModelWarning(DynsimWarning):
    """The model can be derived, but it looks like a known mistake; the message says which
    and how to state it instead."""


# -- the machine --------------------------------------------------------------------------
class CompileError(DynsimError, RuntimeError):
    """The C compiler or the compile cache failed; the message says what to install or fix.

    Not a ModelError: a missing compiler or a full disk is not a fault of the model.
    """


class StoreError(DynsimError, RuntimeError):
    """A sweep's store is damaged or cannot be written; the message names it and says what
    to do (delete it, or make room and resume). Not a ModelError: a lost file or a full
    disk is not a fault of the model."""


# -- runs ---------------------------------------------------------------------------------
class SimulationError(DynsimError, RuntimeError):
    """A simulation stopped early; ``result`` holds the trajectory computed until then."""

    def __init__(self, message: str, result):
        super().__init__(message)
        self.result = result


class SimulationInterrupted(SimulationError, KeyboardInterrupt):
    """Ctrl-C stopped a run; ``result`` holds what was computed until then. It is a
    KeyboardInterrupt, so a script still stops, and a SimulationError, so the partial
    result can be caught and kept."""


class SweepWarning(DynsimWarning):
    """Members of a sweep failed (each is named, with its values and the reason)."""
