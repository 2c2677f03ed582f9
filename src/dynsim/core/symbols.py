"""The vocabulary of a model: time, the Laplace variable, coordinates, parameters and inputs.

Generalized coordinates are real functions of time ``q(t)``, so that velocities and
accelerations are ordinary SymPy time derivatives ``q.diff(t)`` and ``q.diff(t, 2)``.
Parameters are positive real symbols (masses, lengths, stiffnesses). Inputs are real
symbols of their own class, so that a model can tell an exogenous signal (a force, a
voltage) from a constant parameter without being told twice.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

__all__ = ["t", "s", "Input", "Multiplier", "Held", "held", "require", "violated",
           "relevant_conditions",
           "coordinates", "parameters", "inputs", "is_coordinate"]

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


class Held(sp.Symbol):
    """A quantity the simulator holds as a mode, not a parameter: the output of a relay
    with hysteresis (its memory), the force of a unilateral contact (an end stop, a taut
    cable). ``definition`` describes it (a :class:`HeldDefinition`); analysis treats the
    symbol like a parameter (results are conditional on its value), simulation owns it.
    """

    def __new__(cls, name: str, definition=None, **assumptions):
        assumptions.setdefault("real", True)
        obj = super().__new__(cls, name, **assumptions)
        if definition is not None:
            _HELD[name] = definition
        return obj

    @property
    def held(self):
        """The definition given at construction (kept by name: SymPy caches symbols)."""
        return _HELD.get(self.name)

    def __reduce_ex__(self, protocol):
        # the definition travels with the symbol (the registry is per process)
        return (_held_again, (self.name, self.held, dict(self._assumptions_orig)))


def _held_again(name: str, definition, assumptions: dict) -> Held:
    return Held(name, definition, **assumptions)


_HELD: dict[str, object] = {}


_CONDITIONS: dict[sp.Expr, str] = {}


def require(expr, message: str) -> None:
    """Record that ``expr`` >= 0 must hold for the parameter values a model is run with
    (Fs >= Fc of a friction law, lower <= upper of a stop, off <= on of a relay, given as
    symbols); ``message`` says what is wrong in the user's terms. Checked by
    :func:`violated` wherever the values are known."""
    e = sp.sympify(expr)
    if e.is_number:
        return
    _CONDITIONS.setdefault(e, message)


def conditions_on(symbols: set) -> dict:
    """The recorded conditions (expression -> message) in ``symbols`` only: what a saved
    model carries, so that a new process checks them too (see :func:`require`)."""
    return {e: m for e, m in _CONDITIONS.items() if e.free_symbols <= symbols}


def relevant_conditions(symbols: set) -> bool:
    """True when some recorded condition involves only ``symbols``."""
    return any(e.free_symbols <= symbols for e in _CONDITIONS)


def violated(values: dict) -> str | None:
    """The message of the first recorded condition that the parameter ``values`` (symbol
    -> number, covering the condition's symbols) break, or None."""
    for e, message in _CONDITIONS.items():
        if not e.free_symbols <= set(values):
            continue
        v = e.xreplace(values)
        if v.is_number and bool(v < 0):
            shown = ", ".join(f"{s} = {float(values[s]):g}"
                              for s in sorted(e.free_symbols, key=str))
            return f"{message} (with {shown})"
    return None


def held(base: str, definition) -> Held:
    """A :class:`Held` symbol for ``definition`` named ``base`` (or ``base_2``, ``base_3``,
    ... when that name already holds another definition: the registry is by name)."""
    name, n = base, 1
    while name in _HELD and _HELD[name] != definition:
        n += 1
        name = f"{base}_{n}"
    return Held(name, definition)


@dataclass(frozen=True)
class RelayDefinition:
    """A relay with hysteresis: output ``high`` once ``input`` rises to ``on``, ``low``
    once it falls to ``off`` (off < on), held in between; ``initial`` is +1 (high) or -1
    (low), the output at the start when the input is inside (off, on)."""

    input: sp.Expr
    on: sp.Expr
    off: sp.Expr
    high: sp.Expr
    low: sp.Expr
    initial: int
    kind: str = "relay"


@dataclass(frozen=True)
class ConductionDefinition:
    """The held mode of an ideal diode (1 conducting, 0 blocking), stated as Modelica's
    ideal diode states it by one curve parameter s (Modelica.Electrical.Analog.Ideal.
    IdealDiode; Claus, Ideal switching elements, 1995): s = i while conducting, s = v - Vf
    while blocking, and the mode changes where s crosses 0. ``current`` is the diode's
    current with it conducting, ``voltage`` its v - Vf with it blocking, each with the other
    diodes in their held modes; it conducts until ``current`` falls below 0 and blocks until
    ``voltage`` rises to 0. ``initial`` is the mode at the start (+1 conducting, -1
    blocking), corrected there from the state. Held rather than read off the state, because
    while the diode conducts into a capacitor the capacitor voltage follows the source and
    ``voltage`` is 0 to rounding: only the mode can say on which side the state is."""

    current: sp.Expr
    voltage: sp.Expr
    initial: int
    part: str = ""
    kind: str = "conduction"


@dataclass(frozen=True)
class PlayDefinition:
    """The play (backlash) operator of width ``width`` on ``input``: the output y keeps
    |input - y| <= width/2, follows the input at that distance while it pushes on one side
    of the gap, and holds otherwise; ``initial`` is y at the start (clamped into the band)."""

    input: sp.Expr
    width: sp.Expr
    initial: sp.Expr
    kind: str = "play"


@dataclass(frozen=True)
class ContactDefinition:
    """A unilateral contact of part ``part``: the gap ``gap`` (in the coordinates) may not
    become negative; ``rate`` is its time derivative (linear in the velocities). While the
    gap is open the contact force is 0; at a closing impact the velocities jump by Newton's
    law (the gap's rate reverses, times ``restitution``); resting on it (a taut cable, a
    mass on a stop) the force is whatever holds the gap closed while it pushes (>= 0)."""

    gap: sp.Expr
    rate: sp.Expr
    restitution: sp.Expr
    part: str
    kind: str = "contact"


def _split(names: str | list[str] | tuple[str, ...], dotted: bool = False) -> list[str]:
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
        ok = isinstance(name, str) and all(
            piece.isidentifier() for piece in (name.split(".") if dotted else [name]))
        if not ok:
            also = " (an input may be a block's own, 'act.u')" if dotted else ""
            raise ValueError(
                f"{name!r} is not a usable name: names must be identifiers such as 'x' or "
                f"'theta1'{also}"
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
    """Inputs (exogenous signals): real symbols of class :class:`Input`. A dotted name
    ("act.u") is the input u of the block act in an interconnection."""
    objs = [Input(n) for n in _split(names, dotted=True)]
    return _one_or_many(objs, names)


def is_coordinate(obj) -> bool:
    """True for an applied undefined function of time alone, such as ``x(t)``."""
    from sympy.core.function import AppliedUndef

    return isinstance(obj, AppliedUndef) and obj.args == (t,)
