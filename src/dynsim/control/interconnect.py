"""Interconnection of state-space models by signal names, python-control's convention.

Each system has a name; its signals are ``"name.signal"``, with ``signal`` one of its input
names or output names (a network's outputs hold dots themselves: "plant.motor.i"). A
connection ``(destination, source, ...)`` drives an input with the sum of the sources,
each an output ``"sys.y"``, its negative ``"-sys.y"``, a ``(gain, "sys.y")`` pair or a
constant. The interconnected model stacks the systems' states,

    blockdiag(E_1, ..., E_N) x' = (phi_1(x_1, u_1), ..., phi_N(x_N, u_N)),

with every driven input u_i replaced by what drives it. An output that depends on its own
system's inputs (a feedthrough, D != 0) makes the substitution recursive; a cycle of such
dependencies is an algebraic loop. A loop that is linear in its inputs and well posed
(det(I - loop gain) != 0) is solved exactly; any other is an error naming its signals.
Reference: python-control's ``interconnect`` (signal naming, connection lists); Franklin,
Powell & Emami-Naeini, ch. 4 (well-posed loops).
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping, Sequence
from numbers import Number

import sympy as sp

from ..contract.model import contract_of, system_name
from ..core.errors import ModelError
from ..core.symbols import Input
from ..form.statespace import StateSpace

__all__ = ["interconnect", "feedback", "state_feedback", "Static"]


class Static:
    """A memoryless block y = h(u, t) with no states (a gain, a state feedback, a static
    PID): ``outputs`` maps each output name to its expression in the ``inputs`` (Input
    symbols), the parameters and t. It connects like a model; alone it does not simulate."""

    states: tuple = ()

    def __init__(self, outputs: Mapping, inputs: Sequence, name: str | None = None):
        self.inputs = list(inputs)
        for u in self.inputs:
            if not isinstance(u, Input):
                raise ModelError(f"Static: input {u!r} is not an input symbol (ds.inputs)")
        self.outputs = {str(k): sp.sympify(v) for k, v in outputs.items()}
        for k, e in self.outputs.items():
            bad = [x for x in e.free_symbols if isinstance(x, sp.Symbol) and not
                   isinstance(x, Input) and x.name.split(".")[0] == (name or "")]
            if bad:
                raise ModelError(f"Static {name}: output {k} holds {bad[0]}, a state: a "
                                 "static block has none")
        self.name = system_name(name)

    @property
    def output_names(self) -> list[str]:
        return list(self.outputs)

    def named(self, name: str) -> Static:
        out = copy.copy(self)
        out.name = system_name(name)
        return out

    def __repr__(self) -> str:
        return (f"<Static {self.name}: inputs {', '.join(u.name for u in self.inputs)}; "
                f"outputs {', '.join(self.outputs)}>")


class _System:
    """One named system: its signal names -> input symbols and output expressions. A
    block's own inputs are named "block.signal" (ds.PID's "pid.e"): the signal is "e"."""

    def __init__(self, name: str, ss):
        self.name, self.ss = name, ss
        self.static = isinstance(ss, Static)
        if not self.static and ss.contract.invariants:
            raise ModelError(f"system {name} holds constraints (constraints='multipliers'): "
                             "form it with the default constraints to interconnect it")
        self.inputs = {}
        for u in ss.inputs:
            own = u.name.startswith(name + ".")
            self.inputs[u.name[len(name) + 1:] if own else u.name] = u
        self.outputs = dict(ss.outputs)  # name -> SymPy expression in its states, inputs
        # a state is a source too ("plant.theta_dot" when the outputs leave it out)
        self.state_of = {} if self.static else dict(zip(ss.state_names, ss.states,
                                                        strict=True))

    def source(self, sig: str):
        """The expression of the output or state ``sig``."""
        return self.outputs[sig] if sig in self.outputs else self.state_of[sig]


def _systems(systems) -> dict[str, _System]:
    if isinstance(systems, Mapping):
        items = list(systems.items())
    else:
        items = []
        for k, ss in enumerate(systems):
            name = getattr(ss, "name", None)
            if name is None:
                raise ModelError(
                    f"system {k} of the interconnection has no name: give it one with "
                    "ss.named('plant') (its signals are then 'plant.<signal>'), or pass the "
                    "systems as a dict {name: system}")
            items.append((name, ss))
    out: dict[str, _System] = {}
    for name, ss in items:
        if not isinstance(ss, StateSpace | Static):
            raise ModelError(f"system {name} is a {type(ss).__name__}, not a StateSpace: form "
                             "one with eom.state_space(), net.state_space() or ds.StateSpace")
        if name in out:
            raise ModelError(f"two systems are named {name}: give each its own name")
        out[name] = _System(system_name(name), ss)
    owner: dict = {}
    for s in out.values():
        for u in s.inputs.values():
            if u in owner:
                raise ModelError(
                    f"systems {owner[u]} and {s.name} share the input symbol {u.name}: each "
                    "system needs inputs of its own (ds.inputs('u_a'), ds.inputs('u_b'))")
            owner[u] = s.name
        for x in s.ss.states:
            if x in owner:
                raise ModelError(
                    f"systems {owner[x]} and {s.name} share the state {x}: each system needs "
                    "states of its own (make a copy of a model with new coordinates or "
                    "symbols)")
            owner[x] = s.name
    return out


def _signal(systems: dict[str, _System], ref: str, kinds: tuple[str, ...], what: str):
    """(system, signal name, kind) of "sys.signal"; kind is "input" or "output"."""
    if not isinstance(ref, str):
        raise ModelError(f"{what}: {ref!r} is not a signal name; write 'system.signal'")
    for name in sorted(systems, key=len, reverse=True):
        if ref.startswith(name + "."):
            sys_, sig = systems[name], ref[len(name) + 1:]
            if "input" in kinds and sig in sys_.inputs:
                return sys_, sig, "input"
            if "output" in kinds and sig in sys_.outputs:
                return sys_, sig, "output"
            if "output" in kinds and sig in sys_.state_of:
                return sys_, sig, "state"
            have = [*(sys_.inputs if "input" in kinds else ()),
                    *(sys_.outputs if "output" in kinds else ())]
            kind = " or ".join(kinds)
            raise ModelError(f"{what}: system {name} has no {kind} {sig!r}; its "
                             f"{kind}s are {', '.join(have) or 'none'}")
    raise ModelError(f"{what}: no system is called {ref.split('.')[0]!r} (in {ref!r}); the "
                     f"systems are {', '.join(systems)}")


def _sources(systems, srcs, what: str) -> list[tuple[sp.Expr, object]]:
    """[(gain, (system, output) or None for a constant)] of a connection's sources."""
    out = []
    for src in srcs:
        gain = sp.S.One
        if isinstance(src, tuple) and len(src) == 2 and not isinstance(src[0], str):
            gain, src = sp.sympify(src[0]), src[1]
        if isinstance(src, Number | sp.Expr) and not isinstance(src, bool):
            out.append((gain * sp.sympify(src), None))
            continue
        if isinstance(src, str) and src.startswith("-"):
            gain, src = -gain, src[1:]
        sys_, sig, _ = _signal(systems, src, ("output",), what)
        out.append((gain, (sys_, sig)))
    return out


def interconnect(systems, connections: Sequence = (), inputs=None, outputs=None,
                 name: str | None = None) -> StateSpace:
    """One StateSpace of named systems joined by signal names (see the module docstring).

    ``systems``: named StateSpace models (``ss.named("plant")``) or a dict name -> model.
    ``connections``: ``(destination input, source, ...)`` entries, e.g.
    ``("pid.y", "plant.theta")`` or ``("pid.e", "ref.r", "-plant.theta")``; a number as a
    source holds the input at that constant. ``inputs``: the external inputs, each
    ``"sys.u"`` (the model then takes that input's own symbol) or a dict
    ``{"r": "pid.r"}`` / ``{"r": ["pid.r", "ff.r"]}`` (a new input r drives them); every
    input must be connected or external (both: the sum, a summing junction). ``outputs``:
    ``"sys.y"`` names (kept as the output names), a dict ``{"theta": "plant.theta"}``, or
    None for every system's every output as ``"sys.y"``. The result simulates, linearizes,
    trims and compiles like any other model.
    """
    sysmap = _systems(systems)
    driven = _connections(sysmap, connections)
    external, new_inputs = _external_inputs(sysmap, inputs)
    _refuse_unconnected(sysmap, driven, external)
    values = _resolve(sysmap, driven, external)

    def closed(s: _System, e):
        return sp.sympify(e).xreplace({s.inputs[u]: values[(s.name, u)] for u in s.inputs})

    states, E_rows, phi, events, updates, periods = _stacked(sysmap, closed)
    outs = _outputs(sysmap, outputs, closed, values)
    if len(set(periods.values())) > 1:
        shown = ", ".join(f"{k} every {v:g} s" for k, v in periods.items())
        raise ModelError(f"mismatched sample times: {shown}; one interconnection runs one "
                         "clock: sample every controller at the same period")
    return StateSpace.from_implicit(E_rows, phi, states, inputs=new_inputs, outputs=outs,
                                    name=name, updates=updates or None,
                                    sample_time=next(iter(periods.values()), None),
                                    events=events)


def _connections(sysmap, connections) -> dict[tuple[str, str], list]:
    """(system, input) -> [the connection's label, its sources] for each connection."""
    driven: dict[tuple[str, str], list] = {}
    for entry in connections:
        if isinstance(entry, str) or not isinstance(entry, Sequence) or len(entry) < 2:
            raise ModelError(f"connection {entry!r} must be (destination input, source, ...) "
                             "such as ('pid.y', 'plant.theta')")
        dest, *srcs = entry
        what = f"connection {tuple(entry)!r}"
        sys_, sig, _ = _signal(sysmap, dest, ("input",), what)
        key = (sys_.name, sig)
        if key in driven:
            raise ModelError(f"input {dest} is driven twice (by {driven[key][0]} and by "
                             f"{what}): give one connection per input, with every source "
                             "in it (they are summed)")
        driven[key] = [what, _sources(sysmap, srcs, what)]
    return driven


def _external_inputs(sysmap, inputs) -> tuple[dict, list]:
    """((system, input) -> the external input symbol driving it, the model's inputs in
    order) from ``inputs=``."""
    external: dict[tuple[str, str], sp.Symbol] = {}
    new_inputs: list[sp.Symbol] = []
    spec = inputs or []
    items = list(spec.items()) if isinstance(spec, Mapping) else [(None, r) for r in spec]
    for new_name, refs in items:
        refs = [refs] if isinstance(refs, str) else list(refs)
        sym = None if new_name is None else Input(str(new_name))
        for ref in refs:
            sys_, sig, _ = _signal(sysmap, ref, ("input",), f"inputs entry {ref!r}")
            key = (sys_.name, sig)
            if key in external:
                raise ModelError(f"input {ref} is listed twice in inputs=")
            own = sys_.inputs[sig]
            use = sym if sym is not None else own
            if use not in new_inputs:
                if any(u.name == use.name for u in new_inputs):
                    raise ModelError(
                        f"two external inputs are named {use.name}: name them with a dict, "
                        f"inputs={{'{sys_.name}_{sig}': '{ref}', ...}}")
                new_inputs.append(use)
            external[key] = use
    return external, new_inputs


def _refuse_unconnected(sysmap, driven: dict, external: dict) -> None:
    """Every input is connected or external."""
    missing = [f"{s.name}.{u}" for s in sysmap.values() for u in s.inputs
               if (s.name, u) not in driven and (s.name, u) not in external]
    if missing:
        raise ModelError(
            f"input(s) {', '.join(missing)} are neither connected nor external: connect each "
            f"(connections=[('{missing[0]}', 'sys.y')]), list it in inputs=, or hold it at a "
            f"constant with ('{missing[0]}', 0.0)")


def _stacked(sysmap, closed):
    """The systems' states stacked: (states, rows of blockdiag(E_i), phi, events, sampled
    updates, sample periods by system), each law with its driven inputs ``closed``."""
    states, E_rows, phi, offset, updates, periods = [], [], [], 0, {}, {}
    events = []
    total = sum(len(s.ss.states) for s in sysmap.values())
    if total == 0:
        raise ModelError("the interconnection has no states: every system is static; "
                         "evaluate the map directly")
    for s in sysmap.values():
        if s.static:
            continue
        model = contract_of(s.ss)
        n = len(model.states)
        for row in model.E:
            full = [0] * total
            for j, e in row.items():
                full[offset + j] = model.table.to_sympy(e)
            E_rows.append(full)
        phi += [closed(s, model.table.to_sympy(p)) for p in model.phi]
        states += list(s.ss.states)
        offset += n
        for ev in model.events:  # its own events (a switch joining capacitors), closed too
            events.append(dataclasses.replace(
                ev, expression=closed(s, ev.expression), name=f"{s.name}: {ev.label}",
                reset={k: closed(s, v) for k, v in (ev.reset or {}).items()} or None))
        if model.samples:  # a sampled controller: its updates read the connected signals
            periods[s.name] = model.sample_time
            for k, v in model.samples:
                updates[model.states[k]] = closed(s, model.table.to_sympy(v))
    return states, E_rows, phi, events, updates, periods


def _outputs(sysmap, outputs, closed, values) -> dict:
    if outputs is None:
        return {f"{s.name}.{y}": closed(s, e) for s in sysmap.values()
                for y, e in s.outputs.items()}
    items = list(outputs.items()) if isinstance(outputs, Mapping) else [(o, o)
                                                                       for o in outputs]
    out = {}
    for new_name, refs in items:
        refs = [refs] if isinstance(refs, str) else list(refs)
        total = sp.S.Zero
        for gain, src in _sources(sysmap, refs, f"outputs entry {new_name!r}"):
            total += gain if src is None else gain * closed(src[0], src[0].source(src[1]))
        out[str(new_name)] = total
    return out


def _resolve(sysmap, driven, external) -> dict:
    """(system, input) -> its value in the states and the external inputs: substitution in
    dependency order, then the algebraic loops (see the module docstring)."""
    values = {k: v for k, v in external.items() if k not in driven}
    rhs = {}
    for key, (_, sources) in driven.items():
        # an input both connected and external takes their sum (python-control's rule)
        total = external.get(key, sp.S.Zero)
        for gain, src in sources:
            total += gain if src is None else gain * sp.sympify(src[0].source(src[1]))
        rhs[key] = total
    symbol_of = {(s.name, u): sym for s in sysmap.values() for u, sym in s.inputs.items()}
    key_of = {sym: key for key, sym in symbol_of.items()}
    pending = dict(rhs)
    while pending:
        progress = False
        for key, e in list(pending.items()):
            deps = [key_of[s] for s in e.free_symbols if s in key_of]
            if all(d in values for d in deps):
                values[key] = e.xreplace({symbol_of[d]: values[d] for d in deps})
                del pending[key]
                progress = True
        if not progress:
            values.update(_solve_loop(pending, values, symbol_of, key_of))
            break
    return values


def _solve_loop(pending, values, symbol_of, key_of) -> dict:
    """The inputs left on algebraic loops: u = r(x, u), solved when linear and well posed."""
    keys = list(pending)
    unknowns = [sp.Dummy(f"{k[0]}_{k[1]}") for k in keys]
    sub = {symbol_of[k]: u for k, u in zip(keys, unknowns, strict=True)}
    for key, v in values.items():
        sub[symbol_of[key]] = v
    eqs = [u - pending[k].xreplace(sub) for k, u in zip(keys, unknowns, strict=True)]
    loop = " -> ".join(f"{k[0]}.{k[1]}" for k in _cycle(pending, key_of))
    try:
        A, b = sp.linear_eq_to_matrix(eqs, unknowns)
    except (sp.PolynomialError, ValueError, NotImplementedError):
        raise ModelError(f"algebraic loop {loop}: the loop's signals depend on each other "
                         "instantly and nonlinearly; break it with a state (a filter, a "
                         "sample delay) or remove the feedthrough") from None
    det = sp.simplify(A.det())
    if det == 0:
        raise ModelError(f"algebraic loop {loop} is ill posed (det(I - loop gain) = 0: the "
                         "loop's signals are not determined); change a gain or add a state")
    sol = A.LUsolve(b)
    return {k: sp.simplify(sol[i]) if len(keys) <= 3 else sol[i] for i, k in enumerate(keys)}


def _cycle(pending, key_of) -> list:
    """One cycle among the pending inputs' dependencies, to name the loop."""
    deps = {k: [key_of[s] for s in e.free_symbols if key_of.get(s) in pending]
            for k, e in pending.items()}
    for start in deps:
        path, seen = [start], {start}
        node = start
        while deps[node]:
            node = sorted(deps[node])[0]
            if node in seen:
                return path[path.index(node):] + [node]
            path.append(node)
            seen.add(node)
    return list(pending)


def state_feedback(plant: StateSpace, gain: Static, name: str | None = None) -> StateSpace:
    """The plant under the state feedback ``gain`` (ds.design.lqr, ds.design.place or
    ds.controllers.StateFeedback): each of the gain's inputs reads the plant's state of
    that name, each of its outputs drives the plant's input of that name; the plant's other
    inputs stay external. Outputs: the plant's, as "plant.y", and the gain's, as "K.u"."""
    pname, kname = plant.name or "plant", gain.name or "K"
    plnt, k = _System(pname, plant), _System(kname, gain)
    conns = []
    for sig in k.inputs:
        if sig not in plnt.state_of and sig not in plnt.outputs:
            raise ModelError(f"state_feedback: the gain {kname} reads {sig!r}, which is not "
                             f"a state of {pname} (its states are "
                             f"{', '.join(plnt.state_of)})")
        conns.append((f"{kname}.{sig}", f"{pname}.{sig}"))
    for sig in k.outputs:
        if sig not in plnt.inputs:
            raise ModelError(f"state_feedback: the gain {kname} drives {sig!r}, which is not "
                             f"an input of {pname} (its inputs are "
                             f"{', '.join(plnt.inputs) or 'none'})")
        conns.append((f"{pname}.{sig}", f"{kname}.{sig}"))
    ext = [f"{pname}.{u}" for u in plnt.inputs if u not in k.outputs]
    return interconnect({pname: plant, kname: gain}, connections=conns, inputs=ext, name=name)


def feedback(plant: StateSpace, controller: StateSpace, sign: int = -1,
             plant_input: str | None = None, plant_output: str | None = None,
             reference: str = "r", name: str | None = None) -> StateSpace:
    """The loop e = r + sign y, u = controller(e), y = plant(u): python-control's
    ``feedback(plant * controller, 1, sign)``, the controller in the forward path.

    The controller has one input (the error) and one output, which drives the plant's input
    ``plant_input`` (by default its only input); ``plant_output`` (by default the plant's
    first output) is fed back. The loop's inputs are the reference, named ``reference``,
    and the plant's other inputs (disturbances) under their own symbols; its outputs are
    every output of both systems, as "plant.y" and "controller.u".
    """
    if sign not in (-1, 1):
        raise ModelError(f"feedback: sign is -1 (negative feedback) or +1, not {sign!r}")
    pname, cname = plant.name or "plant", controller.name or "controller"
    if pname == cname:
        raise ModelError(f"feedback: the plant and the controller are both named {pname}: "
                         "name them apart with .named()")
    ctrl, plnt = _System(cname, controller), _System(pname, plant)
    if len(ctrl.inputs) != 1 or len(ctrl.outputs) != 1:
        raise ModelError(
            f"feedback: the controller {cname} must have one input (the error) and one "
            f"output; it has inputs ({', '.join(ctrl.inputs)}) and outputs "
            f"({', '.join(ctrl.outputs)}): use ds.interconnect")
    if plant_input is None:
        if len(plnt.inputs) != 1:
            raise ModelError(f"feedback: the plant {pname} has inputs "
                             f"({', '.join(plnt.inputs) or 'none'}); name the one the "
                             "controller drives with plant_input=")
        plant_input = next(iter(plnt.inputs))
    plant_output = plant_output or next(iter(plnt.outputs))
    fb = f"{pname}.{plant_output}"
    (e_in,), (u_out,) = ctrl.inputs, ctrl.outputs
    ext = {reference: f"{cname}.{e_in}"}
    for u in plnt.inputs:
        if u != plant_input:
            ext[u] = f"{pname}.{u}"
    return interconnect(
        {pname: plant, cname: controller},
        connections=[(f"{pname}.{plant_input}", f"{cname}.{u_out}"),
                     (f"{cname}.{e_in}", fb if sign > 0 else "-" + fb)],
        inputs=ext, name=name)
