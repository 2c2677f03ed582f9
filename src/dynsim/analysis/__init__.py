"""Analyses of a state-space model: equilibria, trim, linearization, linear models, and
describing-function limit cycles of a loop with a nonlinearity."""

from .describing import describing_function, limit_cycles
from .equilibrium import Equilibria, OperatingPoint, equilibria, trim
from .linear import LinearModel, Mode
from .linearize import linearize

__all__ = ["Equilibria", "OperatingPoint", "equilibria", "trim", "LinearModel", "Mode",
           "linearize", "describing_function", "limit_cycles"]
