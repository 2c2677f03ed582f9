"""The published model contract that analysis, code generation and simulation consume.

A :class:`ImplicitModel` is the frozen form of a state-space model

    E(x, t) x' = phi(x, u, t),        y = g(x, u, t),

over the backend symbols of one :class:`~dynsim.core.algebra.SymbolTable`: states x (with the
user's objects and names beside them), inputs u, the rows of E and phi, named outputs g,
the parameters that appear, and the switching surfaces of the non-smooth terms (the
arguments of sign, Abs, Heaviside and the conditions of Piecewise, Min and Max: the places
where the vector field may jump). ``StateSpace`` builds one and publishes it as
``.contract``; nothing downstream reads ``StateSpace``'s own fields. The lookups every
stage needs (a state or input by key, parameter values, the analysis instant) live here
once, with the messages that name the user's keys.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
import sympy as sp

from ..core.algebra import SymbolTable, display_name
from ..core.errors import ModelError, ParameterError
from ..core.identity import identically_zero
from ..core.sparse import SparseRows
from ..core.symbols import Held, Input, Multiplier, t

__all__ = ["ImplicitModel", "contract_of", "state_name", "key_name", "assumption_rules",
           "check_assumptions", "check_parameter_value", "refuse_bool"]


def state_name(s) -> str:
    """The name of a state: ``x`` for a coordinate x(t), ``x_dot`` for its velocity, the
    symbol's name otherwise."""
    if isinstance(s, sp.Derivative):
        return display_name(s.expr) + "_dot"
    return display_name(s)


def key_name(key) -> str:
    """The name a user means by a key: a string as given, a symbol or coordinate by name."""
    if isinstance(key, str):
        return key
    if isinstance(key, sp.Symbol):
        return key.name
    return state_name(key)


@dataclass(frozen=True, eq=False)
class ImplicitModel:
    """E(x, t) x' = phi(x, u, t), y = g(x, u, t) over backend symbols (see module doc).

    ``E`` is a `SparseRows` (row i: its nonzero entries by column; ``E[i][j]`` reads a
    zero elsewhere), ``phi`` a tuple of backend expressions, ``outputs`` maps an
    output name to its backend expression. ``states`` are the user's objects (q(t), q'(t) or
    symbols) and ``state_names`` their names; ``rates[k]`` is the backend symbol of the
    derivative of state k (None for a hand-written symbol state).

    ``invariants`` are backend expressions h_k(x, t) that every admissible state makes zero:
    the holonomic constraints phi(q, t) = 0 and their velocity form Phi q' + phi_t = 0 of a
    model formed with ``constraints="multipliers"`` (empty for every other model). The flow
    keeps them zero, but E x' = phi alone does not impose them: analyses and simulation
    check them (see :mod:`dynsim.contract.invariants`).
    """

    table: SymbolTable
    states: tuple
    state_names: tuple[str, ...]
    x: tuple
    rates: tuple
    inputs: tuple[Input, ...]
    u: tuple
    E: SparseRows
    phi: tuple
    outputs: Mapping[str, object]
    invariants: tuple = ()
    # a sampled controller's held states: (state index, backend expression of its value
    # after the sample, in the values before it), applied at t = k * sample_time (their
    # rates in phi are 0); empty for a continuous model
    samples: tuple = ()
    sample_time: float | None = None
    # events the model itself carries (dynsim.Event, in the user's symbols), fired in every
    # run besides the run's own: a switch that joins charged capacitors shares their charge
    events: tuple = ()
    # derived artefacts (the compiled library, ...) keyed by their maker; not model content
    cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __getstate__(self):
        # the compiled libraries are this process's: a loaded model builds (or finds in
        # the verified cache) its own
        state = {k: v for k, v in self.__dict__.items() if k != "cache"}
        state["outputs"] = dict(self.outputs)
        return state

    def __setstate__(self, state):
        for k, v in state.items():
            object.__setattr__(self, k, v)
        object.__setattr__(self, "outputs", MappingProxyType(dict(state["outputs"])))
        object.__setattr__(self, "cache", {})

    def __post_init__(self):
        object.__setattr__(self, "outputs", MappingProxyType(dict(self.outputs)))
        keys = {}
        for k, (s, name) in enumerate(zip(self.states, self.state_names, strict=True)):
            keys[s] = k
            keys[name] = k
        object.__setattr__(self, "_keys", keys)

    # -- content ------------------------------------------------------------------------
    @property
    def time(self):
        """The backend symbol of t."""
        return self.table.time

    @property
    def state_keys(self) -> Mapping:
        """Every key a state may be given by (its object, velocity or name) -> its index."""
        return MappingProxyType(self._keys)

    @property
    def output_names(self) -> list[str]:
        return list(self.outputs)

    @property
    def parameters(self) -> list[sp.Symbol]:
        """The user's parameter symbols that appear in E, phi, the outputs or the
        invariants (a rod length l that only the constraint holds), by name."""
        found = self.__dict__.get("_parameters")
        if found is None:
            found = _expression_parameters(self)
            # the parameters of what the simulator holds (a stop's restitution, a relay's
            # thresholds) and of the model's own events are the model's too
            states = {str(x) for x in self.states} | set(self.state_names)
            found += _event_parameters(self.events, found, states)
            found += _held_parameters(found, states)
            found = sorted(found, key=lambda s: s.name)
            object.__setattr__(self, "_parameters", found)
        return list(found)

    @property
    def depends_on_time(self) -> bool:
        """True when t appears explicitly in E or phi (a time-varying model)."""
        found = self.__dict__.get("_depends_on_time")
        if found is None:
            # free_symbols (one pass in the backend's C++) rather than has(): a large 3D
            # model's has() walked every entry in Python for minutes
            tt = self.time
            found = any(not e.is_Number and tt in e.free_symbols
                        for e in [*self.phi, *self.E.values()])
            object.__setattr__(self, "_depends_on_time", found)
        return found

    @property
    def switching_surfaces(self) -> list:
        """Backend expressions s(x, u, t) whose sign switches a non-smooth term of phi, E
        or the outputs: arguments of sign, Abs, Heaviside; lhs - rhs of Piecewise, Min and
        Max conditions. On s = 0 the model is not differentiable."""
        found = self.__dict__.get("_surfaces")
        if found is None:
            found = []
            exprs = [*self.phi, *self.E.values(), *self.outputs.values()]
            for e in exprs:
                for s in _surfaces(self.table.to_sympy(e)):
                    if not any(identically_zero(s - o) or identically_zero(s + o)
                               for o in found):
                        found.append(s)
            found = [self.table.to_backend(s, "a switching surface") for s in found]
            object.__setattr__(self, "_surfaces", found)
        return list(found)

    # -- lookups ------------------------------------------------------------------------
    def state_index(self, key, what: str = "state") -> int:
        """The index of a state given by its object, velocity or name."""
        if isinstance(key, str):
            k = self._keys.get(key)
        else:
            try:
                k = self._keys.get(sp.sympify(key))
            except (sp.SympifyError, TypeError):
                k = None
        if k is None:
            if isinstance(key, sp.Derivative) and sum(c for _, c in key.variable_count) >= 2:
                # q'' would print as "q_dot" through state_name: name it for what it is
                raise ModelError(
                    f"{what} key {display_name(key.expr)}'' is the acceleration of "
                    f"{display_name(key.expr)}, which "
                    f"is not a state (the states are {', '.join(self.state_names) or 'none'}):"
                    " give coordinates and velocities only"
                )
            shown = repr(key) if isinstance(key, str) else state_name(sp.sympify(key)) \
                if isinstance(key, sp.Basic) else repr(key)
            raise ModelError(
                f"{what} key {shown} is not a state of this model; its states are "
                f"{', '.join(self.state_names) or 'none'}"
            )
        return k

    def input_index(self, key) -> int:
        """The index of an input given by its symbol or name."""
        for k, u in enumerate(self.inputs):
            if key == u or (isinstance(key, str) and key == u.name):
                return k
        names = ", ".join(u.name for u in self.inputs) or "none"
        hint = ""
        if key_name(key) in {p.name for p in self.parameters}:
            hint = (f"; {key_name(key)} is a parameter of this model (a plain symbol is "
                    f"taken as a constant): make it an input with ds.inputs('{key_name(key)}')"
                    " and use that symbol in the model")
        raise ModelError(
            f"{key!r} is not an input of this model; its inputs are {names}{hint}")

    def resolve_params(self, params: Mapping | None, required: bool = False) -> dict:
        """Backend symbol -> value for the given parameter values (symbols or names as keys).

        Unknown names are an error; with ``required`` every parameter must have a value.
        Each value must fit the parameter's declared assumptions (see
        :func:`check_parameter_value`: positive, integer, real), as in ``simulate``.
        Values go through the symbol table, so a value that holds the user's symbols (an
        operating point M*g/K) refers to the same parameters as the model.
        """
        params = dict(params or {})
        known = {p.name: p for p in self.parameters}
        out = {}
        for key, value in params.items():
            name = key_name(key)
            if name not in known:
                raise ParameterError(
                    f"params gives a value for {name!r}, which is not a parameter of this "
                    f"model; its parameters are {', '.join(sorted(known)) or 'none'}"
                )
            check_finite(name, value)
            check_parameter_value(known[name], name, value)
            out[self.table.backend_of(known[name])] = self.value(
                value, f"the value of parameter {name}", ParameterError)
        if required:
            missing = sorted(set(known) - {key_name(k) for k in params})
            if missing:
                raise ParameterError(
                    f"numeric values are needed for parameter(s) {', '.join(missing)}: "
                    "pass params={...} with a value for each"
                )
        return out

    def value(self, value, what: str, error: type[ModelError] = ModelError):
        """A user value (number or expression in the user's symbols) in the backend, through
        the symbol table (see :meth:`dynsim.core.algebra.SymbolTable.sympify`)."""
        return self.table.sympify(value, what, error)

    def point(self, x0: Mapping | None = None, u0: Mapping | None = None) -> tuple[list, list]:
        """Full state and input values from partial dicts (missing entries are 0)."""
        xv = [0] * len(self.states)
        for key, value in (x0 or {}).items():
            xv[self.state_index(key)] = value
        uv = [0] * len(self.inputs)
        for key, value in (u0 or {}).items():
            uv[self.input_index(key)] = value
        return xv, uv

    def time_value(self, t0, what: str):
        """The instant at which a time-varying model is analysed (0 for autonomous ones)."""
        if t0 is None:
            if self.depends_on_time:
                raise ModelError(
                    f"{what}: the model depends explicitly on time t (a forcing such as "
                    "sin(w*t)); pass t0=... to analyse it at that instant, or make the "
                    "time-varying term an input with ds.inputs(...)"
                )
            t0 = 0
        return self.value(t0, f"{what}: t0")


def _expression_parameters(model: ImplicitModel) -> list:
    """The user's parameter symbols in E, phi, the outputs, the invariants and the sampled
    updates: every symbol held that is neither a state, an input nor t."""
    names = set()
    for e in [*model.phi, *(x for x in model.E.values() if not x.is_Number),
              *model.outputs.values(), *model.invariants,
              *(v for _, v in model.samples)]:
        names |= {str(s) for s in e.free_symbols}
    names -= {str(x) for x in model.x} | {str(u) for u in model.u} | {str(model.time)}
    found = []
    for name in names:
        user = model.table.user_of(name)
        if isinstance(user, sp.Symbol) and not isinstance(user, Input | Multiplier):
            found.append(user)
    return found


def _event_parameters(events, found: list, states: set) -> list:
    """The parameters of the model's own events (their surfaces and resets) that ``found``
    does not hold yet."""
    added: list = []
    for ev in events:
        for e in [ev.expression, *(ev.reset or {}).values()]:
            added += [s for s in sp.sympify(e).free_symbols
                      if isinstance(s, sp.Symbol) and s != t and s not in found
                      and s not in added
                      and not isinstance(s, Input | Multiplier | Held)
                      and s.name not in states]
    return added


def _held_parameters(found: list, states: set) -> list:
    """The parameters of what the simulator holds (a stop's restitution, a relay's
    thresholds), read from the held quantities among ``found``, that it does not hold yet."""
    added: list = []
    for h in [p for p in found if isinstance(p, Held) and p.held is not None]:
        for v in vars(h.held).values():
            if isinstance(v, sp.Basic):
                added += [s for s in v.free_symbols if isinstance(s, sp.Symbol)
                          and s != t and not isinstance(s, Input | Multiplier | Held)
                          and s not in found and s not in added and s.name not in states]
    return added


def holding_events(model, point: Mapping, what: str) -> list:
    """The model's own events that hold at ``point`` (backend symbol -> value): those that
    also fire at a run's start (``Event.at_start``, a switch that joins capacitors) whose
    function is > 0 there, so that the state must be the one their reset leaves. Refused,
    naming the event, where the point does not decide it (a state or an input not given)."""
    table, out = model.table, []
    for ev in model.events:
        if not ev.at_start or not ev.reset:
            continue
        g = table.to_sympy(table.to_backend(ev.expression, f"event {ev.label}").subs(point))
        if not g.is_number:
            raise ModelError(
                f"{what}: the model's own event {ev.label} holds where {g} > 0, which the "
                "values given do not decide; give its input a value (1 for a closed switch, "
                "0 for an open one)")
        if g > 0:
            out.append(ev)
    return out


def refuse_sampled(model, what: str) -> None:
    """A model with a sampled controller is a sampled-data system: the continuous analyses
    (linearize, equilibria, trim, the exact LTI response) do not describe it."""
    if model.samples:
        raise ModelError(
            f"{what}: the model holds a sampled controller (updated every "
            f"{model.sample_time:g} s), which is not a continuous-time model: analyse the "
            "plant with the controller before ds.Discrete, or simulate the sampled loop")


def system_name(name) -> str | None:
    """A system's name in an interconnection, checked: it prefixes its signals
    ("plant.theta"), so it is a non-empty string without '.'."""
    if name is None:
        return None
    if not isinstance(name, str) or not name or "." in name or name != name.strip():
        raise ModelError(f"a system's name must be a non-empty string without '.' (it "
                         f"prefixes its signals, 'plant.theta'), not {name!r}")
    return name


def check_finite(name: str, given) -> None:
    """A parameter value that is NaN or infinite turns every result into NaN: refuse it."""
    try:
        v = sp.sympify(given)
    except (sp.SympifyError, TypeError, ValueError):
        return  # not a number at all: the symbol table says so in its own words
    if isinstance(v, sp.Basic) and v.has(sp.nan, sp.zoo, sp.oo, -sp.oo):
        raise ParameterError(f"parameter {name} = {given!r} is not finite: give a finite value")


# -- parameter values against the parameters' declared assumptions --------------------------
# (assumption, the values that contradict it, how to say so); zero is accepted for a
# positive parameter, as its limit
_RULES = [("positive", lambda v: v < 0, "negative"),
          ("nonnegative", lambda v: v < 0, "negative"),
          ("negative", lambda v: v > 0, "positive"),
          ("nonpositive", lambda v: v > 0, "positive"),
          ("integer", lambda v: v != np.round(v), "not a whole number")]


def assumption_rules(symbol) -> list:
    """The value rules a parameter's declared assumptions imply (see check_assumptions)."""
    return [r for r in _RULES if getattr(symbol, f"is_{r[0]}", None)]


def _assumption_error(name: str, assumption: str, shown: str, what: str) -> ParameterError:
    return ParameterError(
        f"parameter {name} is declared {assumption}, and the value {shown} is {what}: SymPy "
        f"may already have simplified the equations with that assumption (sqrt({name}**2) "
        f"-> {name}), so they would be wrong for it. Declare it with "
        f"ds.parameters('{name}', real=True) to allow any value"
    )


def check_assumptions(rules, name: str, values) -> None:
    """Refuse float values (a number, or a 1-D array: a batch) that contradict the
    parameter's declared assumptions: SymPy may have used them to simplify the equations
    (sqrt(k**2) -> k for a positive k), which are then wrong for such a value."""
    for assumption, bad, what in rules:
        if not np.ndim(values) and not bad(values):
            continue  # the common case, a number that fits: kept cheap
        hits = np.flatnonzero(bad(np.atleast_1d(values)))
        if hits.size:
            member = f" (batch member {int(hits[0])})" if np.ndim(values) else ""
            raise _assumption_error(name, assumption,
                                    f"{np.atleast_1d(values)[hits[0]]:g}{member}", what)


def refuse_bool(name: str, value) -> None:
    """A bool (or an array of them) is no parameter value: True would silently be 1."""
    if isinstance(value, bool | np.bool_) or (
            isinstance(value, np.ndarray | list | tuple) and np.asarray(value).dtype.kind == "b"):
        raise ParameterError(f"parameter {name} = {value!r} is a bool, not a number: give a "
                             "number (1.0, 0.0)")


def check_parameter_value(symbol, name: str, value) -> None:
    """Refuse a value for parameter ``symbol`` that contradicts its declared assumptions.

    The rule of :func:`check_assumptions`, applied to any value an analysis accepts: a bool
    is refused; a number (an exact one such as -1/10**400 included, or a numeric string
    '9.81') is checked exactly; a complex value is refused for a real parameter; a symbolic
    value (2*K, an operating point M*g/K) is refused when its own assumptions prove the
    contradiction (-K for a positive M), and accepted when they prove nothing either way.
    """
    refuse_bool(name, value)
    rules = assumption_rules(symbol)
    real = getattr(symbol, "is_extended_real", None) or bool(rules)
    if not rules and not real:
        return
    try:
        v = sp.sympify(value)
    except (sp.SympifyError, TypeError, ValueError):
        return  # not a number at all: the symbol table says so in its own words
    if not isinstance(v, sp.Expr):
        return
    shown = str(value) if v.free_symbols else f"{value!r}".strip("'")
    if real and v.is_extended_real is False:
        raise ParameterError(
            f"parameter {name} is declared real, and the value {shown} is not real: the "
            "equations hold for real values only; give a real number"
        )
    for assumption, _, what in rules:
        if assumption in ("positive", "nonnegative"):
            bad = v.is_extended_negative
        elif assumption in ("negative", "nonpositive"):
            bad = v.is_extended_positive
        else:  # integer: 2.0 is a whole number, as in simulate
            bad = v.is_integer is False and not (v.is_Float and v == sp.floor(v))
        if bad:
            raise _assumption_error(name, assumption, shown, what)


def contract_of(model) -> ImplicitModel:
    """The :class:`ImplicitModel` of a model (a ``StateSpace`` publishes it as .contract)."""
    if isinstance(model, ImplicitModel):
        return model
    contract = getattr(model, "contract", None)
    if isinstance(contract, ImplicitModel):
        return contract
    raise ModelError(
        f"{type(model).__name__} is not a state-space model: form one with "
        "eom.state_space() or ds.StateSpace(f, states)"
    )


def _surfaces(expr) -> list:
    """Switching surfaces of one SymPy expression (see ImplicitModel.switching_surfaces)."""
    out = []
    for node in sp.preorder_traversal(expr):
        if isinstance(node, sp.sign | sp.Abs | sp.Heaviside):
            out.append(node.args[0])
        elif isinstance(node, sp.Max | sp.Min):
            a = node.args
            out.extend(a[i] - a[j] for i in range(len(a)) for j in range(i + 1, len(a)))
        elif isinstance(node, sp.Piecewise):
            for _, cond in node.args:
                for rel in cond.atoms(sp.core.relational.Relational):
                    out.append(rel.lhs - rel.rhs)
    return out
