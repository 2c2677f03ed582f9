"""The vocabulary of a model: time, the Laplace variable, coordinates, parameters and inputs.

Generalized coordinates are real functions of time ``q(t)``, so that velocities and
accelerations are ordinary SymPy time derivatives ``q.diff(t)`` and ``q.diff(t, 2)``.
Parameters are positive real symbols (masses, lengths, stiffnesses). Inputs are real
symbols of their own class, so that a model can tell an exogenous signal (a force, a
voltage) from a constant parameter without being told twice.
"""

from __future__ import annotations

import sympy as sp

__all__ = ["t", "s", "Input", "Multiplier", "coordinates", "parameters", "inputs", "is_coordinate"]

#: Time, the independent variable of every model.
t = sp.Symbol("t", real=True)

#: The Laplace variable of transfer functions.
s = sp.Symbol("s")


class Input(sp.Symbol):
    """An exogenous signal u (a force, torque or voltage): a real symbol that is not a parameter.

    Inputs are held constant by equilibrium and linearization (u = u_e + du) and are fed
    by signals in simulation.
    """

    def __new__(cls, name: str, **assumptions):
        assumptions.setdefault("real", True)
        return super().__new__(cls, name, **assumptions)


class Multiplier(sp.Symbol):
    """A Lagrange multiplier lambda_k: the reaction that enforces constraint k (not a parameter)."""

    def __new__(cls, name: str, **assumptions):
        assumptions.setdefault("real", True)
        return super().__new__(cls, name, **assumptions)


def _split(names: str | list[str] | tuple[str, ...]) -> list[str]:
    if isinstance(names, str):
        parts = names.replace(",", " ").split()
    elif isinstance(names, list | tuple):
        parts = list(names)
    else:
        raise ValueError(
            f"names must be a string such as 'x theta' or a list of strings, not {names!r}"
        )
    if not parts:
        raise ValueError("no names given: pass names separated by spaces, e.g. 'x theta'")
    for name in parts:
        if not isinstance(name, str) or not name.isidentifier():
            raise ValueError(
                f"{name!r} is not a usable name: names must be identifiers such as 'x' or 'theta1'"
            )
    return parts


def _one_or_many(objs: list, names):
    # Like sympy.symbols: a single name gives a single object.
    if isinstance(names, str) and len(objs) == 1 and "," not in names:
        return objs[0]
    return tuple(objs)


def coordinates(names: str | list[str]):
    """Generalized coordinates q_i(t): real functions of time.

    ``x, th = coordinates("x theta")``; one name gives one object, as ``sympy.symbols``.
    """
    objs = [sp.Function(n, real=True)(t) for n in _split(names)]
    return _one_or_many(objs, names)


def parameters(names: str | list[str], **assumptions):
    """Constant parameters: positive real symbols unless other assumptions are given."""
    if not assumptions:
        assumptions = {"positive": True}
    objs = [sp.Symbol(n, **assumptions) for n in _split(names)]
    return _one_or_many(objs, names)


def inputs(names: str | list[str]):
    """Inputs (exogenous signals): real symbols of class :class:`Input`."""
    objs = [Input(n) for n in _split(names)]
    return _one_or_many(objs, names)


def is_coordinate(obj) -> bool:
    """True for an applied undefined function of time alone, such as ``x(t)``."""
    from sympy.core.function import AppliedUndef

    return isinstance(obj, AppliedUndef) and obj.args == (t,)
