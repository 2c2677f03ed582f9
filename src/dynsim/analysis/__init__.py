"""Analyses of a state-space model: equilibria, trim, linearization, linear models."""

from .equilibrium import Equilibria, OperatingPoint, equilibria, trim
from .linear import LinearModel, Mode
from .linearize import linearize

__all__ = ["Equilibria", "OperatingPoint", "equilibria", "trim", "LinearModel", "Mode",
           "linearize"]
