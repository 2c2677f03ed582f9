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
from ..core.sampling import RANDOM_TRIES, evaluate, inconclusive, inertial_coordinates, random_point
from ..core.sparse import SparseRows, nonzero
from ..core.symbols import Input, conditions_on, is_coordinate, require, t
from ..run import simulate as _simulate
from ..run import steady as _steady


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
        table, M, F = eom.table, eom.backend_mass, eom.backend_forcing
        coords = eom.coordinates
        n = len(coords)
        x, v, a = table.x, table.v, table.a
        inertial = inertial_coordinates(M)
        G = [sum((e * a[j] for j, e in M[i].items()), table.sympify(0)) - F[i]
             for i in range(n)]
        has_inertia = set(inertial)
        others = [j for j in range(n) if j not in has_inertia]
        in_G = set().union(*(g.free_symbols for g in G))
        first_order = [j for j in others if v[j] in in_G]
        algebraic = [j for j in others if j not in first_order]
        w = [v[j] for j in first_order] + [a[j] for j in inertial]
        w_coord = first_order + inertial
        # one traversal per equation and per nonzero entry (each holds few rates: sparse)
        w_set = set(w)
        Ew = []  # row i: rate index k -> d G_i / d w_k, where not zero
        w_index = {wk: k for k, wk in enumerate(w)}
        acc, coord_of = set(a), {a[j]: j for j in inertial}
        for i, g in enumerate(G):
            row = {}
            # where F_i holds no acceleration, dG_i/da_j is M_ij itself (G = M a - F): no
            # differentiation of the whole equation per acceleration (the n-link pendulum's
            # equations hold O(n^2) terms each)
            known = not (F[i].free_symbols & acc)
            for wk in g.free_symbols & w_set:
                d = M[i][coord_of[wk]] if known and wk in coord_of else table.diff(g, wk)
                if nonzero(d):
                    row[w_index[wk]] = d
            Ew.append(row)
        for i, row in enumerate(Ew):
            for k, e in sorted(row.items()):
                if e.free_symbols & w_set:
                    kind = "acceleration" if k >= len(first_order) else "velocity"
                    raise ModelError(
                        f"the equation of {display_name(coords[i])} is not linear in the "
                        f"{kind} of {display_name(coords[w_coord[k]])} (for example Coulomb "
                        "friction on a massless part); give the part a mass or a viscous "
                        "path so the rates are determined"
                    )
        rows_w = [i for i in range(n) if Ew[i]]
        in_w = set(rows_w)
        rows_alg = [i for i in range(n) if i not in in_w]
        if len(rows_w) != len(w) or len(rows_alg) != len(algebraic):
            rates_named = ", ".join(_rate_label(coords[j], j in inertial) for j in w_coord)
            fixed_named = ", ".join(display_name(coords[j]) for j in algebraic)
            raise ModelError(
                "the equations do not determine the motion: "
                f"{len(rows_w)} equation(s) hold rates for {len(w)} unknown rate(s) "
                f"({rates_named or 'none'}) and {len(rows_alg)} hold none for "
                f"{len(algebraic)} coordinate(s) without inertia or damping "
                f"({fixed_named or 'none'})"
                "; check that every coordinate without mass is tied to the rest by a spring "
                "or a damper"
            )
        solved = _solve_algebraic(table, coords, G, rows_alg, algebraic)
        if solved:
            G = [g.subs(solved) for g in G]
            Ew = [{k: d for k, e in row.items() if nonzero(d := e.subs(solved))}
                  for row in Ew]
        # State order: positions (coordinate order), then velocities of inertial coordinates.
        fixed = set(algebraic)
        pos = [j for j in range(n) if j not in fixed]
        pos_of = {j: k for k, j in enumerate(pos)}
        state_atoms = [coords[j] for j in pos] + [coords[j].diff(t) for j in inertial]
        xs = [x[j] for j in pos] + [v[j] for j in inertial]
        rates = [v[j] for j in pos] + [a[j] for j in inertial]
        col_of = {str(r): k for k, r in enumerate(rates)}
        nx = len(xs)
        zero, one = table.sympify(0), table.sympify(1)
        rows, phi = [], []
        for j in inertial:  # q_j' = v_j
            rows.append({pos_of[j]: one})
            phi.append(v[j])
        for i in rows_w:
            rows.append({col_of[str(w[k])]: e for k, e in Ew[i].items()})
            # the rates G_i holds set to zero (a substitution of all of them per row would
            # convert the whole map each time: O(n^2))
            phi.append(-G[i].subs({wk: 0 for wk in G[i].free_symbols & w_set}))
        if nx == 0:
            raise ModelError("the model has no states: every coordinate is fixed by the others")
        E = SparseRows(rows, nx, zero)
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
        kept = set(keep)
        dropped = [k for k in range(len(self.states)) if k not in kept]
        # Rows of E x' = phi that define kept rates must not involve dropped states.
        rows = [i for i, row in enumerate(self._E) if any(j in kept for j in row.columns())]
        E_rows = {i: dict(self._E[i].items()) for i in rows}  # column -> nonzero entry
        phi_rows = {i: self._phi[i] for i in rows}
        state_syms = set(self._x)
        unit_row: dict[int, list[int]] = {}  # column -> the other rows that are e_column
        for r, row in enumerate(self._E):
            if r in E_rows:
                continue
            held = row.items()
            if len(held) == 1 and held[0][1] == 1:
                unit_row.setdefault(held[0][0], []).append(r)
        for k in dropped:
            # a dropped state whose rate a unit row gives from the inputs alone (a voltage
            # source's flux, phi' = u): that rate, known, moves to the right-hand side
            if not any(k in E_rows[i] for i in rows):
                continue
            given = unit_row.get(k, [])
            if len(given) != 1 or self._phi[given[0]].free_symbols & state_syms:
                continue
            for i in rows:
                if k in E_rows[i]:
                    phi_rows[i] = phi_rows[i] - E_rows[i].pop(k) * self._phi[given[0]]
        # the symbols the kept rows and the outputs hold, gathered once (not per state)
        in_rows = set().union(*(phi_rows[i].free_symbols for i in rows),
                              *(e.free_symbols for i in rows for e in E_rows[i].values()))
        in_outputs = set().union(*(e.free_symbols for e in self._g.values()))
        for k in dropped:
            xk = self._x[k]
            used = xk in in_rows
            used_out = xk in in_outputs
            if used or (self._output_spec is not None and used_out):
                raise ModelError(
                    f"state {self.state_names[k]} cannot be dropped: the equations of the "
                    "states kept depend on it; only states that nothing else depends on "
                    "(such as the angle of a shaft whose speed is the state) can be left out"
                )
            if any(k in E_rows[i] for i in rows):
                raise ModelError(f"state {self.state_names[k]} cannot be dropped")
        if len(rows) != len(keep):
            raise ModelError("the selected states do not form a closed set of equations")
        for k in dropped:
            # the constraints must stay checkable: they are what keeps the states on them
            if any(h.has(self._x[k]) for h in self._invariants):
                raise ModelError(
                    f"state {self.state_names[k]} cannot be dropped: the constraints "
                    "(constraints='multipliers') involve it, and they are checked on every "
                    "state given; keep it, or use constraints='eliminate'")
        at = {k: c for c, k in enumerate(keep)}
        E = SparseRows(({at[k]: e for k, e in E_rows[i].items()} for i in rows), len(keep),
                       self._E.zero)
        phi = [phi_rows[i] for i in rows]
        # the outputs as resolved here (a dropped first-order coordinate's rate, such as
        # a voltage source's flux rate, is already its law in them)
        spec = (None if self._output_spec is None else
                {n: self.table.to_sympy(e) for n, e in self._g.items()})
        new = StateSpace.__new__(StateSpace)
        new._setup(self.table, [self.states[k] for k in keep], [self._x[k] for k in keep],
                   [self._rates[k] for k in keep], E, phi, self.inputs, spec,
                   self._algebraic, coordinates=self._coordinates,
                   invariants=self._invariants)
        new._events = _kept_events(self.events, [self.states[k] for k in dropped])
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


def _kept_events(events, dropped) -> tuple:
    """The model's own events on a subset of its states: a reset of a dropped state is
    dropped with it; an event that reads a dropped state is refused by name."""
    out = []
    for ev in events:
        reset = {k: v for k, v in (ev.reset or {}).items() if k not in dropped}
        for x in dropped:
            if ev.expression.has(x) or any(sp.sympify(v).has(x) for v in reset.values()):
                raise ModelError(
                    f"state {state_name(x)} cannot be dropped: the model's own event "
                    f"{ev.label} reads it; keep it among the states")
        out.append(dataclasses.replace(ev, reset=reset or None))
    return tuple(out)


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


def _rate_label(q, inertial: bool) -> str:
    return display_name(q) + ("''" if inertial else "'")


def _output_name(expr) -> str:
    expr = sp.sympify(expr)
    if is_coordinate(expr) or isinstance(expr, sp.Derivative):
        return state_name(expr)
    return text(expr)


def _solve_algebraic(table: SymbolTable, coords, G, rows, algebraic) -> dict:
    """Solve the equations without rates for the coordinates without inertia or damping."""
    if not algebraic:
        return {}
    names = ", ".join(display_name(coords[j]) for j in algebraic)
    unknowns = [table.x[j] for j in algebraic]
    try:
        sols = table.solve([G[i] for i in rows], unknowns)
    except NotImplementedError:
        sols = []
    if len(sols) != 1 or len(sols[0]) != len(unknowns):
        raise ModelError(
            f"coordinate(s) {names} have neither inertia nor damping, so their equations "
            f"must fix them algebraically, but they have {len(sols)} solution(s) there; "
            "give them a small mass or damping, or eliminate them by hand"
        )
    return sols[0]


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


def _sample(exprs, symbols, seed: int) -> np.ndarray | None:
    """Floats of SymPy expressions at a random point of their symbols (states, the
    ``_x`` Dummies, of either sign), or None where they do not evaluate there
    (sampling.evaluate decides)."""
    rng = np.random.default_rng(1000 + seed)
    point = {x: sp.Float(rng.uniform(0.5, 2.0) * rng.choice([-1, 1]) if x.name.startswith(
        "_x") else rng.uniform(0.5, 2.0)) for x in symbols}
    return evaluate([sp.sympify(e) for e in exprs], point)


def _greedy_independent(rows: np.ndarray, tol: float, stop: int | None = None) -> list[int]:
    """The indices of the rows that raise the rank, scanned in order: each row's distance
    to the span of those taken before (Gram-Schmidt, orthogonalized twice) exceeds
    ``tol`` times its own length. Scaling a row (a state in other units: an inductor
    current has entries 1/L, a capacitor voltage 1) changes neither the rank nor the
    decision. O(rank x size) instead of a rank decomposition per row; ``stop``: at most
    that many."""
    basis = np.zeros((0, rows.shape[1]))
    taken: list[int] = []
    for k, row in enumerate(rows):
        r = np.array(row, dtype=float)
        length = float(np.linalg.norm(r))
        if length == 0.0:
            continue
        r /= length
        for _ in range(2):
            r -= basis.T @ (basis @ r)
        size = float(np.linalg.norm(r))
        if size > tol:
            basis = np.vstack([basis, r / size])
            taken.append(k)
            if stop is not None and len(taken) == stop:
                break
    return taken


def _pivot_columns(rows: np.ndarray, tol: float) -> list[int]:
    """For independent rows (m of them), m columns making a nonsingular block, preferring
    earlier columns: those taken while they raise the rank (greedy pivoting), after
    scaling each row to unit length. The scaling matters: a row in other units (1e9 x1
    beside x1 + x2) would otherwise shrink the others' share of every column until the
    columns looked parallel, and fewer than m were taken. Should the greedy scan still
    stop short (rows independent only just above ``tol``), the rest are completed by
    column pivoting (the column farthest from the span of those taken, each time)."""
    m = rows.shape[0]
    lengths = np.linalg.norm(rows, axis=1)
    scaled = rows / np.where(lengths > 0.0, lengths, 1.0)[:, None]
    taken = _greedy_independent(scaled.T, tol, stop=m)
    if len(taken) < m:
        basis = np.zeros((0, m))
        for j in taken:
            r = scaled[:, j].copy()
            for _ in range(2):
                r -= basis.T @ (basis @ r)
            basis = np.vstack([basis, r / np.linalg.norm(r)])
        while len(taken) < m:
            best, best_r, best_size = None, None, 0.0
            for j in range(scaled.shape[1]):
                if j in taken:
                    continue
                r = scaled[:, j].copy()
                for _ in range(2):
                    r -= basis.T @ (basis @ r)
                size = float(np.linalg.norm(r))
                if size > best_size:
                    best, best_r, best_size = j, r, size
            if best is None:
                break
            taken.append(best)
            basis = np.vstack([basis, best_r / best_size])
        taken.sort()
    return taken


def _solves(equations, sol) -> bool:
    """Whether ``sol`` makes every equation vanish exactly (the back-substitution
    x_p = X(z, w) must reproduce z = h(x), not approximately)."""
    for eq in equations:
        r = eq.xreplace(sol)
        if r.has(sp.zoo, sp.nan, sp.oo, -sp.oo):
            return False
        r = sp.cancel(sp.together(r))
        if r != 0 and sp.simplify(r) != 0:
            return False
    return True


def _change_states(ss: StateSpace, spec: list, drop_dependent: bool) -> StateSpace:
    """See :meth:`StateSpace.in_states`."""
    if ss._invariants:
        raise ModelError("states= with expressions is not available for a model that keeps "
                         "constraints (constraints='multipliers'); use constraints='eliminate'")
    atoms = list(ss.states)
    X = [sp.Dummy(f"_x{k}", real=True) for k in range(len(atoms))]
    to_X = dict(zip(atoms, X, strict=True))
    E, phi = ss.implicit
    E, phi = E.xreplace(to_X), phi.xreplace(to_X)
    if all(E[i, j] == 0 for i, j in E.todok() if i != j):  # diagonal (unit rows, masses)
        rates = sp.Matrix([phi[i] / E[i, i] for i in range(len(X))])
    else:
        try:
            rates = E.LUsolve(phi)
        except (ValueError, ZeroDivisionError, ArithmeticError, NotImplementedError) as exc:
            raise ModelError(
                f"the rates of the states ({', '.join(ss.state_names)}) cannot be solved "
                f"symbolically from E x' = phi ({exc}), so the states "
                f"{', '.join(name for name, _ in spec)} cannot be given") from exc
    names, H = [], []
    for name, expr in spec:
        e = ss.table.to_sympy(ss._outputs_backend({name: expr})[name]).xreplace(to_X)
        left = [a for a in e.atoms(sp.Derivative, sp.core.function.AppliedUndef)]
        if left:
            raise ModelError(f"state {name} = {expr} is not a function of the model's states "
                             f"({', '.join(ss.state_names)}): it holds {left[0]}")
        if not e.free_symbols & set(X):
            if drop_dependent:  # fixed in this circuit (an inductor an open switch cuts)
                continue
            raise ModelError(
                f"{name} = {text(e)} whatever the states: it is fixed by the inputs and "
                "parameters, so it is no state (a capacitor across a voltage source, or an "
                "inductor in series with a current source?); leave it out of states=")
        if any(u in e.free_symbols for u in ss.inputs):
            raise ModelError(f"state {name} = {text(e)} depends on an input, so its rate "
                             "would need the input's derivative; give states of the model only")
        names.append(name)
        H.append(e)
    if not H:  # every candidate fixed (a circuit an open switch leaves without states)
        return ss._select_states([])
    symbols = set().union(*(h.free_symbols for h in H), *(r.free_symbols for r in rates))
    index = {x: k for k, x in enumerate(X)}
    J = sp.zeros(len(H), len(X))
    for r, h in enumerate(H):  # only where a state appears
        for x in h.free_symbols:
            if x in index:
                J[r, index[x]] = sp.diff(h, x)
    Jn = None
    held = [(r, c, e) for (r, c), e in J.todok().items()]  # the nonzero entries
    for seed in range(RANDOM_TRIES):
        values = _sample([e for _, _, e in held], symbols, seed)
        if values is not None:
            Jn = np.zeros((len(H), len(X)))
            for (r, c, _), value in zip(held, values, strict=True):
                Jn[r, c] = value
            break
    if Jn is None:
        raise inconclusive("that the states given are independent", RANDOM_TRIES)
    tol = 1e-9
    keep = _greedy_independent(Jn, tol)  # rows: the candidates, in their order
    if not drop_dependent and len(keep) < len(H):
        k = next(k for k in range(len(H)) if k not in keep)
        before = ", ".join(names[j] for j in keep if j < k) or "the parameters"
        raise ModelError(f"state {names[k]} depends on {before}: the states must be "
                         "independent; leave it out")
    names, H = [names[k] for k in keep], [H[k] for k in keep]
    J = J.extract(keep, list(range(len(X))))
    p_idx = _pivot_columns(Jn[keep], tol)
    w_idx = [j for j in range(len(X)) if j not in p_idx]
    Z = []  # the new states as the model will hold them, and as Dummies meanwhile
    for name, (_, expr) in zip(names, [spec[k] for k in keep], strict=True):
        e = sp.sympify(expr)
        Z.append(e if e in atoms and state_name(e) == name else sp.Symbol(name, real=True))
    Zd = [sp.Dummy(f"_z{k}", real=True) for k in range(len(Z))]
    Xp = [X[j] for j in p_idx]
    pivots = set(Xp)
    linear = all(sp.diff(h, a, b) == 0 for h in H
                 for a in h.free_symbols & pivots for b in h.free_symbols & pivots)
    solving = (f"the states {', '.join(names)} cannot be solved for the model's states "
               f"({', '.join(state_name(atoms[j]) for j in p_idx)})")
    if len(p_idx) < len(H):  # independent rows always find as many columns; kept as a guard
        raise ModelError(f"{solving}: no {len(H)} of them make dh/dx nonsingular; give "
                         "independent states")
    equations = [z - h for z, h in zip(Zd, H, strict=True)]
    sol = None
    if linear:
        A = J.extract(list(range(len(H))), p_idx)
        b = sp.Matrix([z - h.xreplace({x: 0 for x in Xp}) for z, h in zip(Zd, H, strict=True)])
        try:
            if all(A[i, j] == 0 for i, j in A.todok() if i != j):  # diagonal: each alone
                solved = [b[i] / A[i, i] for i in range(len(Xp))]
            else:
                solved = list(A.LUsolve(b))
            sol = dict(zip(Xp, [sp.cancel(e) for e in solved], strict=True))
        except (ValueError, ZeroDivisionError, ArithmeticError, NotImplementedError):
            sol = None  # a pivot SymPy could not decide: the general solve below
        if sol is not None and not _solves(equations, sol):
            sol = None
    if sol is None:
        try:
            sols = sp.solve(equations, Xp, dict=True)
        except (ValueError, ZeroDivisionError, ArithmeticError, NotImplementedError) as exc:
            raise ModelError(f"{solving}: SymPy could not solve them ({exc}); give states "
                             "that are solvable for them") from exc
        if len(sols) != 1:
            raise ModelError(f"the states {', '.join(names)} cannot be solved uniquely for the "
                             f"model's states ({len(sols)} solutions); give states that are")
        sol = sols[0]
        if set(sol) != set(Xp) or not _solves(equations, sol):
            raise ModelError(f"{solving}: the solution found does not reproduce them; give "
                             "states that are solvable for them")
    free = [X[j] for j in w_idx]
    seen_symbols = symbols | set(Zd)

    def rewrite(e, what):
        e = sp.cancel(sp.together(e.xreplace(sol)))
        held = e.free_symbols
        for w in free:
            if w not in held:
                continue
            d = sp.diff(e, w)
            if sp.simplify(d) == 0:
                continue
            vals = None
            for seed in range(RANDOM_TRIES):
                vals = _sample([d], seen_symbols | set(free), seed)
                if vals is not None:
                    break
            named = state_name(atoms[X.index(w)])
            if vals is None or abs(vals[0]) > 1e-9:
                raise ModelError(
                    f"{what} depends on {named}, which is not among the states "
                    f"({', '.join(names)}): they do not determine their own motion; add "
                    f"{named} (or what it stands for) to states=")
            raise inconclusive(f"that {what} does not depend on {named}", RANDOM_TRIES)
        zero = e.xreplace({w: 0 for w in free})
        if zero.has(sp.zoo, sp.nan, sp.oo):
            zero = e.xreplace({w: 1 for w in free})
        return sp.cancel(zero) if not zero.has(sp.Piecewise) else zero

    back = dict(zip(Zd, Z, strict=True))
    f = []
    for name, h in zip(names, H, strict=True):
        # the chain rule over the states h holds only (O(n) per state, not O(n^2))
        rate = sum((sp.diff(h, x) * rates[index[x]] for x in sorted(
            h.free_symbols & set(index), key=index.get)), sp.S.Zero)
        rate += sp.diff(h, t)  # X are independent of t: this is the explicit dependence
        f.append(rewrite(rate, f"the rate of {name}").xreplace(back))
    outputs = None
    if ss._output_spec is not None:
        outputs = {}
        for name, e in ss._g.items():
            outputs[name] = rewrite(ss.table.to_sympy(e).xreplace(to_X),
                                    f"output {name}").xreplace(back)
    events = []
    for ev in ss.events:  # z+ = h(x+): each new state at the reset's values of the old
        what = f"the model's own event {ev.label}"
        after = {}
        for key, value in (ev.reset or {}).items():
            k = atoms.index(key) if key in atoms else ss.state_names.index(str(key))
            after[X[k]] = sp.sympify(value).xreplace(to_X)
        reset = {z: rewrite(h.xreplace(after), f"the reset of {what}").xreplace(back)
                 for z, h in zip(Z, H, strict=True) if h.free_symbols & set(after)}
        events.append(dataclasses.replace(
            ev, expression=rewrite(ev.expression.xreplace(to_X), what).xreplace(back),
            reset=reset or None))
    return StateSpace(f, Z, ss.inputs, outputs=outputs, events=events)
