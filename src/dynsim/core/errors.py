"""Errors in the user's own terms: each names the coordinate, parameter or equation at fault."""

from __future__ import annotations


class ModelError(ValueError):
    """The model as described cannot be derived or analysed; the message says why and what to do."""


class ParameterError(ModelError):
    """Parameter values are missing, or given for names the model does not have."""


class EquilibriumError(ModelError):
    """The requested operating point is not an equilibrium, or none could be found."""


class ModelWarning(UserWarning):
    """The model can be derived, but it looks like a known mistake; the message says which
    and how to state it instead."""


class CompileError(RuntimeError):
    """The C compiler or the compile cache failed; the message says what to install or fix.

    Not a ModelError: a missing compiler or a full disk is not a fault of the model.
    """


class StoreError(RuntimeError):
    """A sweep's store is damaged or cannot be written; the message names it and says what
    to do (delete it, or make room and resume). Not a ModelError: a lost file or a full
    disk is not a fault of the model."""
