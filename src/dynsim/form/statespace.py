"""StateSpace: the canonical symbolic form that every analysis and the simulator consume.

A nonlinear model x' = f(x, u, t), y = g(x, u, t) is stored in the implicit form

    E(x, t) x' = phi(x, u, t),

with E nonsingular. For mechanical equations M q'' = F the states are x = (q, q'), E is
block-diagonal (I, M) and phi = (q', F): the symbolic inverse of M is never formed, and
analyses solve numerically with E where they can. Coordinates without inertia enter as
first-order states (their velocity is set by a damper: c q' = ...) or are eliminated as
algebraic (a massless lever between springs: 0 = k1 d1 theta - ...).
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import inspect
from collections.abc import Mapping, Sequence
from functools import cached_property

import numpy as np
import sympy as sp

from .. import analysis as _analysis
from ..contract import units as _units
from ..contract.model import ImplicitModel, refuse_sampled, state_name, system_name
from ..core.algebra import SymbolTable, display_name, on_best_backend, refuse_nonfinite
from ..core.errors import ModelError
from ..core.events import Event
from ..core.printing import Printable, latex, latex_name, text
from ..core.random_checks import RANDOM_TRIES, evaluate, inconclusive, random_point
from ..core.sparse import SparseRows, nonzero
from ..core.symbols import Input, conditions_on, is_coordinate, require, t
from ..run import simulate as _simulate
from ..run import steady as _steady
from .change_of_states import change_states
from .descriptor import descriptor_of
from .selection import kept_events, rows_on_subset


class StateSpace(Printable):
    """A nonlinear state-space model x' = f(x, u, t), y = g(x, u, t).

    ``StateSpace(f, states, inputs=(), outputs=None)`` builds one from first-order equations
    written by hand: ``f`` lists the states' derivatives, ``states`` are coordinates or
    symbols. Models derived from equations of motion come from
    :meth:`EquationsOfMotion.state_space`.
    """

    #: the system's name in an interconnection ("plant" in "plant.theta"); see named()
    name: str | None = None
    #: declared units, name -> unit text (see with_units); empty: none declared
    units: Mapping[str, str] = {}

    def __init__(self, f: Sequence, states: Sequence, inputs: Sequence = (), outputs=None,
                 name: str | None = None, events: Sequence = ()):
        self._build(None, f, states, inputs, outputs, "f")
        self._events = _own_events(events, self)
        self.name = system_name(name)

    @classmethod
    def from_implicit(cls, E, phi: Sequence, states: Sequence, inputs: Sequence = (),
                      outputs=None, name: str | None = None, updates: Mapping | None = None,
                      sample_time: float | None = None, events: Sequence = ()) -> StateSpace:
        """A model written in descriptor form, E(x, t) x' = phi(x, u, t), with E square and
        nonsingular (checked at random points): a mass matrix, a coupled block, or the
        block-diagonal E of an interconnection. E is a matrix or a list of rows, ``phi``
        one expression per state; E may hold the states and t, not the inputs.

        ``updates`` (with ``sample_time`` T) makes states held by a sampled controller: at
        each t = k T each such state takes its update's value, computed from the states and
        inputs just before (x[k+1] = f(x[k], u(kT))); between samples its rate in phi must
        be 0. See :func:`dynsim.control.sampled.Discrete`."""
        ss = cls.__new__(cls)
        ss._build(E, phi, states, inputs, outputs, "phi", updates, sample_time)
        ss._events = _own_events(events, ss)
        ss.name = system_name(name)
        return ss

    @property
    def events(self) -> tuple:
        """The events the model itself carries (``events=``, dynsim.Event), fired in every
        simulation besides the run's own: where an ideal switch joins charged capacitors,
        their charge is shared at its closing (describe/network/modes.py)."""
        return self.__dict__.get("_events", ())

    def __getstate__(self):
        """What a saved model holds: everything but this process's compiled code, plus the
        conditions its parameters must meet (Fs >= Fc), which a new process must check."""
        state = {k: v for k, v in self.__dict__.items() if k not in ("contract", "_compiled")}
        state["_conditions"] = conditions_on(set(self.parameters))
        return state

    def __setstate__(self, state):
        for e, message in state.pop("_conditions", {}).items():
            require(e, message)
        self.__dict__.update(state)

    def named(self, name: str) -> StateSpace:
        """The same model under the name ``name``, by which an interconnection refers to its
        signals ("plant.theta", "plant.tau")."""
        out = copy.copy(self)
        out.name = system_name(name)
        return out

    def with_units(self, units: Mapping) -> StateSpace:
        """The same model with declared units: ``units`` maps parameters, coordinates (a
        coordinate's velocity is per second) and inputs, or their names, to unit text
        ("kg", "N*m") or ``sympy.physics.units`` expressions. A run's ``units`` then label
        its plots, an output's unit follows from its expression, and a value given with units
        in x0 or params must have its name's dimension (it is converted to SI base units)."""
        known = {p.name: p for p in self.parameters}
        for n in [*self.state_names, *(u.name for u in self.inputs)]:
            known[n] = n
            known[_units.base_of(n)[0]] = n
        out = copy.copy(self)
        out.units = {**self.units, **_units.declared_units(units, known)}
        return out

    def signal_units(self) -> dict[str, str]:
        """The unit of every state, input and output under the declared units (see
        :meth:`with_units`; "" where none follows)."""
        return _units.signal_units(self.state_names, [u.name for u in self.inputs],
                                   self.outputs, self.units)

    def _build(self, E, f, states, inputs, outputs, what: str, updates=None,
               sample_time=None) -> None:
        f = [sp.sympify(e) for e in (f if isinstance(f, Sequence | sp.MatrixBase) else [f])]
        for k, e in enumerate(f):
            if not isinstance(e, sp.Expr):
                raise ModelError(f"{what}[{k}] is {e!r}, not an expression: give one "
                                 f"expression per state, {what} = [{what}0, {what}1, ...] "
                                 "(a flat list)")
        states = list(states)
        for k, e in enumerate(f):
            shown = state_name(states[k]) if k < len(states) else "?"
            refuse_nonfinite(e, f"{what}[{k}] (the rate of {shown})")
        names = [str(x) for x in states]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ModelError(f"state {twice[0]} is listed twice in states; list each once")
        if len(f) != len(states):
            raise ModelError(
                f"f has {len(f)} entries but there are {len(states)} states: give one "
                "derivative per state, in the order of the states"
            )
        coords = list(dict.fromkeys(
            [s for s in states if is_coordinate(s)]
            + [s.expr for s in states if _is_velocity(s)]))
        table, xs, rates, phi = on_best_backend(lambda b: _first_order(f, states, coords, b))
        if E is None:
            E = SparseRows.identity(len(states), table.sympify(1), table.sympify(0))
        else:
            E = _mass_rows(table, E, states, xs)
            _check_nonsingular(table, E, states)
        samples = _samples(table, updates, sample_time, states, phi) if updates else ()
        ins = list(inputs)
        for u in ins:
            if not isinstance(u, sp.Symbol):
                raise ModelError(f"input {u!r} is not a symbol; make inputs with ds.inputs('u')")
            table.register_symbol(u)
        for u in table.inputs:
            if u not in ins:
                ins.append(u)
        self._setup(table, states, xs, rates, E, phi, ins, outputs, {}, samples=samples,
                    sample_time=float(sample_time) if samples else None)

    @classmethod
    def from_equations(cls, eom, outputs=None, states=None) -> StateSpace:
        """The state space of unconstrained equations of motion M(q) q'' = F(q, q', u, t)
        (an :class:`~dynsim.form.equations.EquationsOfMotion`; what
        ``eom.state_space()`` returns): states x = (q, q'), E = diag(I, M), phi = (q',
        F), so the mass matrix is never inverted symbolically (see the module
        docstring). ``outputs`` and ``states`` as in ``eom.state_space``."""
        table = eom.table
        coords = eom.coordinates
        state_atoms, xs, rates, E, phi, solved = descriptor_of(
            table, coords, eom.backend_mass, eom.backend_forcing)
        _check_nonsingular(table, E, state_atoms)
        ss = cls.__new__(cls)
        ss._setup(table, state_atoms, xs, rates, E, phi, table.inputs, outputs, solved,
                  coordinates=coords)
        if states is not None:
            ss = ss._select_states(states)
        return ss

    @classmethod
    def _from_descriptor(cls, table, states, xs, rates, E: SparseRows, phi, outputs=None,
                         coordinates=None, invariants=()) -> StateSpace:
        """E x' = phi from backend rows a describer formed in its own table (the
        nonholonomic reduction): E checked nonsingular, nothing converted; ``invariants``
        as in :meth:`_from_accelerations`."""
        _check_nonsingular(table, E, states)
        ss = cls.__new__(cls)
        ss._setup(table, states, xs, rates, E, phi, table.inputs, outputs, {},
                  coordinates=coordinates, invariants=invariants)
        return ss

    @classmethod
    def _from_accelerations(cls, eom, accelerations, outputs=None, states=None,
                            invariants=()) -> StateSpace:
        """x = (q, q'), x' = (q', a(q, q', u, t)) from explicit accelerations.

        ``invariants`` (backend expressions in q, q', t) are the constraints the states must
        satisfy, phi = 0 and Phi q' + phi_t = 0 when the accelerations come from Lagrange
        multipliers: the flow keeps them but does not impose them (see ImplicitModel)."""
        table = eom.table
        n = len(eom.coordinates)
        one, zero = table.sympify(1), table.sympify(0)
        acc = [table.to_backend(a, f"the acceleration of {display_name(q)}")
               for a, q in zip(accelerations, eom.coordinates, strict=True)]
        E = SparseRows.identity(2 * n, one, zero)
        ss = cls.__new__(cls)
        ss._setup(table, list(eom.coordinates) + [q.diff(t) for q in eom.coordinates],
                  table.x + table.v, table.v + table.a, E, list(table.v) + acc, table.inputs,
                  outputs, {}, coordinates=eom.coordinates, invariants=invariants)
        return ss._select_states(states) if states is not None else ss

    def _setup(self, table, state_atoms, xs, rates, E, phi, inputs, outputs, algebraic,
               coordinates=None, invariants=(), samples=(), sample_time=None):
        self.table = table
        self._invariants = list(invariants)
        self._samples = tuple(samples)
        self._sample_time = sample_time
        self.states = list(state_atoms)
        self._x = list(xs)
        self._rates = list(rates)
        # E by its nonzero entries (a dense list of rows is converted)
        self._E = SparseRows.from_dense(E, table.sympify(0))
        self._phi = phi
        self.inputs = list(inputs)
        self._u = [table.backend_of(u) for u in self.inputs]
        self._algebraic = algebraic
        self._coordinates = list(coordinates) if coordinates is not None else [
            s for s in state_atoms if is_coordinate(s)
        ]
        self._output_spec = outputs
        self._g = self._outputs_backend(outputs)
        for u in table.inputs:  # an input that reaches only the outputs (a feedthrough)
            if u not in self.inputs:
                self.inputs.append(u)
                self._u.append(table.backend_of(u))

    # -- outputs --------------------------------------------------------------------------
    def _outputs_backend(self, outputs) -> dict:
        if outputs is None:
            return {name: x for name, x in zip(self.state_names, self._x, strict=True)}
        if isinstance(outputs, Mapping):
            items = list(outputs.items())
        else:
            items = []
            for o in outputs:
                if isinstance(o, str):
                    # the outputs are being formed: look the state up without them
                    k = self._contract({}).state_index(o, "output")
                    items.append((o, self.states[k]))
                else:
                    items.append((_output_name(o), o))
        g = {}
        states = dict(zip(self.state_names, self._x, strict=True))
        for name, expr in items:
            if str(name) in g:
                raise ModelError(f"output {name} is named twice: give each output its own name")
            refuse_nonfinite(expr, f"output {name}")
            e = self.table.adopt(expr, f"output {name}")  # (a backend expression as it is)
            if str(name) in states and e != states[str(name)]:
                # a run's column of that name is the state: the output would be hidden
                raise ModelError(
                    f"output {name} is named like the state {name} but is another quantity "
                    f"({expr}): give it a name of its own, e.g. {name}_out")
            if self._algebraic:
                e = e.subs(self._algebraic_velocities(e)).subs(self._algebraic)
            rate_subs, held, own = {}, e.free_symbols, set(self._x)
            for k, r in enumerate(self._rates):  # (by the symbols e holds: O(n), not O(n^2))
                if r is not None and r in held and r not in own:
                    rate_subs[r] = self.table.to_backend(self.f[k])
            if rate_subs:
                e = e.subs(rate_subs)
            if str(name) in g:  # a second entry would replace the first without a word
                raise ModelError(f"output {name} is named twice; give each output its own "
                                 "name")
            g[str(name)] = e
        return g

    def _algebraic_velocities(self, e) -> dict:
        """The velocity of each coordinate fixed algebraically that ``e`` holds, by the
        chain rule along the states' rates: q_j = h(x, t) gives q_j' = dh/dx x' + dh/dt
        (a node between two series inductors: its potential is such a velocity)."""
        table, out = self.table, {}
        for xj, sol in self._algebraic.items():
            vj = table.v[table.x.index(xj)]
            if not e.has(vj):
                continue
            rates = [table.to_backend(r) for r in self.f]
            vel = sum((table.diff(sol, x) * r for x, r in zip(self._x, rates, strict=True)),
                      table.sympify(0))
            out[vj] = vel + table.diff(sol, table.to_backend(t))
        return out

    # -- views ----------------------------------------------------------------------------
    @property
    def state_names(self) -> list[str]:
        names = self.__dict__.get("_state_names")
        if names is None or len(names) != len(self.states):
            names = self.__dict__["_state_names"] = [state_name(s) for s in self.states]
        return list(names)

    @cached_property
    def contract(self) -> ImplicitModel:
        """The published form E(x) x' = phi, y = g that analysis and simulation consume."""
        return self._contract(self._g)

    def _contract(self, outputs) -> ImplicitModel:
        return ImplicitModel(
            table=self.table, states=tuple(self.states), state_names=tuple(self.state_names),
            x=tuple(self._x), rates=tuple(self._rates), inputs=tuple(self.inputs),
            u=tuple(self._u), E=self._E, phi=tuple(self._phi),
            outputs=outputs, invariants=tuple(self._invariants),
            samples=self.__dict__.get("_samples", ()),
            sample_time=self.__dict__.get("_sample_time"),
            events=self.events,
        )

    @property
    def parameters(self) -> list[sp.Symbol]:
        """The parameters (user symbols) that appear in the model, by name."""
        return self.contract.parameters

    @property
    def depends_on_time(self) -> bool:
        """True when t appears explicitly (a time-varying coefficient or forcing)."""
        return self.contract.depends_on_time

    @cached_property
    def f(self) -> sp.Matrix:
        """x' = f(x, u, t), solving E x' = phi symbolically (only when asked for).

        Unit rows of E give their rate directly; only the block of the rest (the mass
        matrix) is solved, and results are put over a common denominator only for blocks
        of one or two rows: beyond that, cancellation costs minutes and helps no one.
        """
        E, phi = self.implicit
        block = self._block_rows()
        f = sp.Matrix(phi)
        if block:
            sol = E.extract(block, block).LUsolve(phi.extract(block, [0]))
            for k, i in enumerate(block):
                f[i] = sp.cancel(sol[k]) if len(block) <= 2 else sol[k]
        return f

    def _block_rows(self) -> list[int]:
        """Rows of E that are not unit rows with an otherwise empty column."""
        in_column = [0] * len(self._E)
        for _, j, _ in self._E.entries():
            in_column[j] += 1
        return [i for i, row in enumerate(self._E)
                if not (row.items() == [(i, 1)] and in_column[i] == 1)]

    @cached_property
    def outputs(self) -> dict:
        return {k: self.table.to_sympy(e) for k, e in self._g.items()}

    @property
    def g(self) -> sp.Matrix:
        return sp.Matrix(list(self.outputs.values()))

    @property
    def output_names(self) -> list[str]:
        return list(self._g)

    @cached_property
    def implicit(self) -> tuple[sp.Matrix, sp.Matrix]:
        """(E, phi) with E(x, t) x' = phi(x, u, t)."""
        return (
            self.table.matrix_to_sympy(self._E),
            sp.Matrix([self.table.to_sympy(p) for p in self._phi]),
        )

    # -- keys (the contract holds the lookups; these name them for the user) -------------
    def _state_index(self, key, what: str = "state") -> int:
        return self.contract.state_index(key, what)

    def resolve_params(self, params: Mapping | None, required: bool = False) -> dict:
        """Backend symbol -> value for the given parameter values; see
        :meth:`dynsim.contract.model.ImplicitModel.resolve_params`."""
        return self.contract.resolve_params(params, required)

    def point(self, x0: Mapping | None = None, u0: Mapping | None = None) -> tuple[list, list]:
        """Full state and input values from partial dicts (missing entries are 0)."""
        return self.contract.point(x0, u0)

    # -- operations -----------------------------------------------------------------------
    def _select_states(self, states) -> StateSpace:
        """A model on a reordered subset of the states; dropped states must not be needed."""
        keep = [self._state_index(s, "states=") for s in states]
        if len(set(keep)) != len(keep):
            raise ModelError("states= lists a state twice")
        E, phi = rows_on_subset(self._E, self._phi, self._x, keep, self._g,
                                self._output_spec is not None, self._invariants,
                                self.state_names)
        kept = set(keep)
        dropped = [k for k in range(len(self.states)) if k not in kept]
        # the outputs as resolved here (a dropped first-order coordinate's rate, such as
        # a voltage source's flux rate, is already its law in them)
        spec = (None if self._output_spec is None else
                {n: self.table.to_sympy(e) for n, e in self._g.items()})
        new = StateSpace.__new__(StateSpace)
        new._setup(self.table, [self.states[k] for k in keep], [self._x[k] for k in keep],
                   [self._rates[k] for k in keep], E, phi, self.inputs, spec,
                   self._algebraic, coordinates=self._coordinates,
                   invariants=self._invariants)
        new._events = kept_events(self.events, [self.states[k] for k in dropped])
        new.name = self.name
        return new

    def in_states(self, states: Sequence, drop_dependent: bool = False) -> StateSpace:
        """The model in new states z = h(x): any independent expressions of the states
        (coordinates and velocities), given as expressions or ``(name, expression)``
        pairs, e.g. a capacitor voltage or an inductor current, or the notes' change of
        variables z = T(x).

        The rates are z' = (dh/dx) x'(x) with x' solved from E x' = phi. Choosing m states
        x_p with dh/dx_p nonsingular (column-pivoted QR at a random point), x_p = X(z, w)
        is solved (linearly where h is linear in x_p) and substituted; the rest w must
        then drop out exactly (their derivatives simplify to zero), else the states given
        do not determine their own rates and the error names what they need. Outputs are
        rewritten the same way. ``drop_dependent`` skips an expression that depends on
        the ones before it (a capacitor in a loop of capacitors) instead of refusing it.
        """
        spec = _state_spec(states)
        own = set(self.states)
        if all(e in own for _, e in spec):
            try:  # a subset of the states, when the rest are needed by nothing kept
                small = self._select_states([e for _, e in spec])
            except ModelError:
                small = None  # states coupled only through their rates: rewritten below
            if small is not None:
                if all(state_name(e) == name for name, e in spec):
                    return small
                return _change_states(small, spec, drop_dependent)  # renamed, on the subset
        refuse_sampled(self.contract, "in_states")
        return _change_states(self, spec, drop_dependent)

    def subs(self, params: Mapping) -> StateSpace:
        """The same model with parameter values substituted (a new object)."""
        vals = self.resolve_params(params)
        new = StateSpace.__new__(StateSpace)
        new.__dict__.update(self.__dict__)
        for key in ("f", "outputs", "implicit", "contract", "_compiled"):
            new.__dict__.pop(key, None)
        new._E = self._E.map(lambda e: e.subs(vals))
        new._phi = [p.subs(vals) for p in self._phi]
        new._g = {k: e.subs(vals) for k, e in self._g.items()}
        new._invariants = [h.subs(vals) for h in self._invariants]
        new._samples = tuple((i, v.subs(vals)) for i, v in self.__dict__.get("_samples", ()))
        new._events = tuple(dataclasses.replace(
            ev, expression=ev.expression.subs(vals),
            reset={k: sp.sympify(v).subs(vals) for k, v in (ev.reset or {}).items()} or None)
            for ev in self.events)
        return new

    def _numeric_rates(self, values: Mapping) -> np.ndarray | None:
        """x' at a numeric point (backend symbol -> float), by a numeric solve with E."""
        num = evaluate(list(self._E.values()), values)
        phi = evaluate(self._phi, values)
        if num is None or phi is None:
            return None
        try:
            return np.linalg.solve(self._E.scatter(num), phi)
        except np.linalg.LinAlgError:
            return None

    def equilibria(self, inputs: Mapping | None = None, params: Mapping | None = None,
                   timeout: float | None = 10.0):
        """All equilibria f(x, u) = 0, symbolically; see :func:`dynsim.analysis.equilibria`."""
        return _analysis.equilibria(self, inputs=inputs, params=params, timeout=timeout)

    def trim(self, fixed: Mapping | None = None, guess: Mapping | None = None,
             params: Mapping | None = None, tol: float = 1e-9, t0=None):
        """One equilibrium, numerically; see :func:`dynsim.analysis.trim`."""
        return _analysis.trim(self, fixed=fixed, guess=guess, params=params, tol=tol, t0=t0)

    def linearize(self, x0: Mapping | None = None, u0: Mapping | None = None,
                  params: Mapping | None = None, affine: bool = False, t0=None,
                  at_kink: Mapping | None = None, tol: float = 1e-9):
        """The linear model about (x0, u0); see :func:`dynsim.analysis.linearize`."""
        return _analysis.linearize(self, x0=x0, u0=u0, params=params, affine=affine, t0=t0,
                                   at_kink=at_kink, tol=tol)

    def simulate(self, t_span, x0=None, inputs=None, params=None, **options):
        """Simulate from x0; see :func:`dynsim.run.simulate.simulate` for every option."""
        _known_options(options, _simulate.simulate)
        return self._with_units(_simulate.simulate, t_span, x0, inputs, params, options)

    def simulate_batch(self, t_span, x0=None, inputs=None, params=None, **options):
        """One simulation per row of array-valued x0/params; see
        :func:`dynsim.run.simulate.simulate_batch`."""
        _known_options(options, _simulate.simulate_batch)
        return self._with_units(_simulate.simulate_batch, t_span, x0, inputs, params,
                                options)

    def _with_units(self, run, t_span, x0, inputs, params, options):
        """Run with the declared units: values with units checked against them first,
        the result (also a failed run's) labelled with them."""
        if not self.units:
            return run(self, t_span, x0=x0, inputs=inputs, params=params, **options)
        labels = self.signal_units()  # (a state's unit: its coordinate's, per second)
        for what, given in (("x0", x0), ("params", params)):
            for key, value in dict(given or {}).items():
                name = key if isinstance(key, str) else display_name(key)
                declared = self.units.get(name) or labels.get(name, "")
                _units.check_value(f"{what} of {name}", value, declared)
        try:
            res = run(self, t_span, x0=x0, inputs=inputs, params=params, **options)
        except _simulate.SimulationError as exc:
            if exc.result is not None:
                exc.result.units = labels
            raise
        res.units = labels
        return res

    def periodic_steady_state(self, period, guess=None, inputs=None, params=None, **options):
        """The periodic solution under inputs of period ``period``, by shooting; see
        :func:`dynsim.run.steady.periodic_steady_state`."""
        _known_options(options, _steady.periodic_steady_state)
        return _steady.periodic_steady_state(self, period, guess=guess, inputs=inputs,
                                             params=params, **options)

    # -- presentation ---------------------------------------------------------------------
    def __str__(self) -> str:
        lines = [
            "states x = (" + ", ".join(self.state_names) + ")",
            "inputs u = (" + ", ".join(u.name for u in self.inputs) + ")",
        ]
        if len(self.states) <= 8 and len(self._block_rows()) <= 2:
            for name, fk in zip(self.state_names, self.f, strict=True):
                lines.append(f"  d/dt {name} = {text(fk)}")
        else:
            E, phi = self.implicit
            lines.append("E(x) x' = phi(x, u):")
            lines.append(text(E))
            lines.append(text(phi))
        if self._output_spec is not None:
            for name, e in self.outputs.items():
                lines.append(f"  y[{name}] = {text(e)}")
        for h in self._invariants:  # what the states must satisfy (multiplier models)
            lines.append(f"  constraint: {text(self.table.to_sympy(h))} = 0")
        for ev in self.events:  # the jumps the model carries
            sets = "; ".join(f"{state_name(k) if not isinstance(k, str) else k} <- {text(v)}"
                             for k, v in (ev.reset or {}).items())
            lines.append(f"  event {ev.label}: where {text(ev.expression)} {ev.sense}"
                         + (f", {sets}" if sets else ""))
        return "\n".join(lines)

    def _repr_latex_(self) -> str:
        """d/dt x = f (or E d/dt x = phi for a coupled mass block), the states in dot
        notation, then the declared outputs."""
        xs = latex(sp.Matrix(self.states))
        if len(self._block_rows()) > 2:
            E, phi = self.implicit
            body = latex(E) + r"\frac{d}{dt}" + xs + " = " + latex(phi)
        else:
            body = r"\frac{d}{dt}" + xs + " = " + latex(self.f)
        if self._output_spec is not None:
            body += r",\quad " + r",\; ".join(
                f"{latex_name(n)} = {latex(e)}" for n, e in self.outputs.items())
        return "$" + body + "$"


_SOLVE_IVP = {"dense_output": "t_eval=[...] (the dense output at those times)",
              "args": "params={...} (values by parameter name)",
              "vectorized": "simulate_batch (arrays of x0 or params values)",
              "jac": "nothing: the analytic Jacobian is generated"}


@functools.cache
def _options_of(fn) -> tuple[str, ...]:
    return tuple(n for n in inspect.signature(fn).parameters
                 if n not in ("model", "t_span", "x0", "inputs", "params", "period", "guess"))


def _known_options(options: Mapping, fn) -> None:
    """Refuse an option ``fn`` does not take, naming the ones it does (and, for
    solve_ivp's names, what dynsim does instead)."""
    known = _options_of(fn)
    if all(name in known for name in options):
        return
    for name in options:
        if name not in known:
            hint = f"; instead of {name}= use {_SOLVE_IVP[name]}" if name in _SOLVE_IVP else ""
            raise ModelError(f"{fn.__name__}() has no option {name!r}{hint}; its options "
                             f"are {', '.join(known)}")


def _own_events(events, model) -> tuple:
    """``events=`` of a model, checked: dynsim.Event objects whose resets set its states."""
    out = tuple([events] if isinstance(events, Event) else (events or ()))
    for ev in out:
        if not isinstance(ev, Event):
            raise ModelError(f"events= takes dynsim.Event objects; got {ev!r}")
        for key in ev.reset or {}:
            if key not in model.states and str(key) not in model.state_names:
                raise ModelError(f"the reset of event {ev.label} sets {key}, which is not a "
                                 f"state of the model ({', '.join(model.state_names)})")
    return out


def _first_order(f, states, coords, backend):
    """The table, state symbols, their rates and phi = f for hand-written x' = f. A state
    may be a coordinate q, its velocity q' (then q' may appear in f) or a symbol."""
    table = SymbolTable(coords, backend=backend)
    xs, rates = [], []
    for s in states:
        if is_coordinate(s):
            i = coords.index(s)
            xs.append(table.x[i])
            rates.append(table.v[i])
        elif _is_velocity(s) and s.expr in coords:
            i = coords.index(s.expr)
            xs.append(table.v[i])
            rates.append(table.a[i])
        elif isinstance(s, sp.Symbol):
            xs.append(table.register_symbol(s))
            rates.append(None)
        else:
            raise ModelError(f"state {s!r} is neither a coordinate (ds.coordinates) nor a symbol")
    phi = []
    for k, fk in enumerate(f):
        e = table.to_backend(fk, f"f[{k}] (the derivative of {state_name(states[k])})")
        for i, q in enumerate(coords):
            if e.has(table.x[i]) and table.x[i] not in xs:
                raise ModelError(f"f[{k}] contains {display_name(q)}, which is not a state; "
                                 "list it among the states")
            if (e.has(table.v[i]) and table.v[i] not in xs) or e.has(table.a[i]):
                raise ModelError(
                    f"f[{k}] contains a derivative of {display_name(q)}: write each state "
                    "derivative in terms of the states and inputs only"
                )
        phi.append(e)
    return table, xs, rates, phi


def _samples(table, updates: Mapping, dt, states, phi) -> tuple:
    """(state index, backend update) of from_implicit's ``updates``; the sample time must
    be a positive number and every held state's rate 0."""
    try:
        T = float(dt)
    except (TypeError, ValueError):
        T = float("nan")
    if not (np.isfinite(T) and T > 0):
        raise ModelError(f"updates need a sample time: a positive number of seconds, not "
                         f"{dt!r}")
    names = [state_name(x) for x in states]
    out = []
    for key, value in dict(updates).items():
        k = states.index(key) if key in states else (
            names.index(key) if isinstance(key, str) and key in names else None)
        if k is None:
            raise ModelError(f"updates: {key!r} is not a state of this model; its states are "
                             f"{', '.join(names)}")
        if nonzero(phi[k]):
            raise ModelError(f"updates: state {names[k]} is held between samples, so its "
                             f"rate must be 0, not {table.to_sympy(phi[k])}")
        out.append((k, table.to_backend(sp.sympify(value), f"the update of {names[k]}")))
    return tuple(sorted(out, key=lambda kv: kv[0]))


def _mass_rows(table, E, states, xs) -> SparseRows:
    """E of from_implicit in the backend, by its nonzero entries; each entry may hold the
    states, the parameters and t, and nothing else (no input, no rate)."""
    n = len(states)
    rows = E.tolist() if isinstance(E, sp.MatrixBase) else [list(r) for r in E]
    if len(rows) != n or any(len(r) != n for r in rows):
        shape = (len(rows), len(rows[0]) if rows else 0)
        raise ModelError(f"E must be {n} x {n} (one row and column per state), not "
                         f"{shape[0]} x {shape[1]}")
    own = set(xs)
    rates = set(table.v) | set(table.a)
    zero = table.sympify(0)
    out = []
    for i, row in enumerate(rows):
        entries = {}
        for j, e in enumerate(row):
            refuse_nonfinite(sp.sympify(e), f"E[{i}, {j}]")
            b = table.to_backend(sp.sympify(e), f"E[{i}, {j}]")
            held = b.free_symbols
            if (held & rates) - own or any(isinstance(table.user_of(h), Input) for h in held):
                raise ModelError(f"E[{i}, {j}] = {e} holds an input or a rate: E may depend "
                                 "on the states, the parameters and t only")
            if nonzero(b):
                entries[j] = b
        out.append(entries)
    return SparseRows(out, n, zero)


def _is_velocity(s) -> bool:
    return (isinstance(s, sp.Derivative) and is_coordinate(s.expr)
            and sum(c for _, c in s.variable_count) == 1)


def _output_name(expr) -> str:
    expr = sp.sympify(expr)
    if is_coordinate(expr) or isinstance(expr, sp.Derivative):
        return state_name(expr)
    return text(expr)


def _check_nonsingular(table: SymbolTable, E, state_atoms) -> None:
    valid = 0
    # the entries that are not the number 0, evaluated (a chain's E is mostly zeros)
    held = list(E.values())
    for seed in range(RANDOM_TRIES):  # singular at every random point, not by an unlucky draw
        if valid == 3:
            break
        num = evaluate(held, random_point(table, seed))
        if num is None:  # no evidence: draw another point
            continue
        valid += 1
        A = E.scatter(num)
        if not np.any(A - np.diag(np.diagonal(A))):  # diagonal (a chain's masses): exactly
            s = np.sort(np.abs(np.diagonal(A)))[::-1]
        else:
            s = np.linalg.svd(A, compute_uv=False)
        if s[-1] > 1e-10 * max(s[0], 1e-300):
            return
    if valid == 0:
        raise inconclusive("that the rates of the states "
                           f"({', '.join(state_name(s) for s in state_atoms)}) are determined "
                           "(the matrix multiplying them)", RANDOM_TRIES)
    raise ModelError(
        "the equations do not determine the rates of the states "
        f"({', '.join(state_name(s) for s in state_atoms)}): the matrix multiplying them is "
        "singular; check that the coordinates are independent"
    )


def _state_spec(states) -> list[tuple[str, sp.Expr]]:
    out = []
    for item in states:
        if isinstance(item, tuple) and len(item) == 2 and isinstance(item[0], str):
            out.append((item[0], sp.sympify(item[1])))
        elif isinstance(item, str):
            raise ModelError(f"states= entry {item!r} is a name this model does not know; "
                             "give an expression of the states, or (name, expression)")
        else:
            e = sp.sympify(item)
            out.append((state_name(e) if is_coordinate(e) or _is_velocity(e)
                        else _output_name(e), e))
    return out


def _change_states(ss: StateSpace, spec: list, drop_dependent: bool) -> StateSpace:
    """See :meth:`StateSpace.in_states`."""
    if ss._invariants:
        raise ModelError("states= with expressions is not available for a model that keeps "
                         "constraints (constraints='multipliers'); use constraints='eliminate'")
    E, phi = ss.implicit

    def resolve(name, expr):
        return ss.table.to_sympy(ss._outputs_backend({name: expr})[name])

    changed = change_states(E, phi, list(ss.states), ss.state_names, ss.inputs, spec,
                            drop_dependent, resolve,
                            None if ss._output_spec is None else ss.outputs, ss.events)
    if changed is None:  # every candidate fixed (a circuit an open switch leaves without states)
        return ss._select_states([])
    f, Z, outputs, events = changed
    return StateSpace(f, Z, ss.inputs, outputs=outputs, events=events)
