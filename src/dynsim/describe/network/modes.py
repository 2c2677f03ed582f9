"""Ideal switches and diodes: one netlist per mode, joined into one switched model.

An ideal element (Ron = 0 or Roff = inf) changes the circuit's topology with its mode. On
(a closed switch, a conducting diode) it is a branch of fixed voltage, 0 or Vf, in series
with Ron if Ron > 0; off it is no branch at all (or the resistor Roff). Each combination
of modes is therefore a netlist of its own (:func:`mode_network`, ``Network.in_mode``),
derived like any circuit with its physical states. A mode's states are a subset of the
circuit's: where the open elements leave an inductor in a cut-set of inductors, Kirchhoff's
current law fixes its current (0 in discontinuous conduction); where the closed ones put
capacitors in a loop, one voltage follows the others. :func:`switched_model` joins the
modes over the union of their states x:

* a state that mode m fixes, x_D = g_m(x_I), follows its constraint there: x_D' = dg_m/dt
  along the mode's law (a blocking diode holds the inductor current at 0);
* the switches are in the modes their controls give (s f_closed + (1 - s) f_open for an
  input s, so ds.average applies); the diodes in the consistent combination: diode j
  conducts exactly when, the other diodes as they are, its current with it conducting is
  positive or its voltage with it blocking exceeds Vf. This is the complementarity of the
  ideal diode (i >= 0, v <= Vf, (Vf - v) i = 0; van Bokhoven, Piecewise-linear modelling
  and analysis, 1981) decided from the state, as Filippov's rule does on a surface: at
  i = 0 with the voltage below Vf the diode blocks and the inductor current stays at 0.
  A state with no consistent combination (a diode that would have to short a capacitor)
  has no law, NaN: the run stops there instead of going on in a wrong mode.

A closed switch is a branch of 0 V that joins the capacitors it puts in a loop (their
voltages are one, a loop of capacitors: circuit.py), and closed switches that put a
capacitor across sources make it follow them. Entering such a mode makes the state jump:
the charge moves in no time. The jump is the limit of a closing through Ron -> 0
(:func:`_joined`): the charges the impulse cannot reach are kept, so C1 at v1 joined to
C2 at v2 gives both (C1 v1 + C2 v2) / (C1 + C2), a capacitor joined to a battery takes
its voltage, one shorted falls to 0. The joined model carries it as an event of its own
per switch (StateSpace.events: at the control's rising crossing, and at the start of a
run with the switch closed), which every simulation fires; equilibria and trim add the
joined voltages' equality where the switch is given closed.

Refused when the model is formed, naming the parts: a switch mode in which every diode
combination is impossible (a closed switch shorting a voltage source: a loop of voltage
sources), and a switch mode that fixes a state the other modes leave free with no jump
to enter it by (opening a switch with no freewheeling path for an inductor current, an
impulse of voltage; a closing whose jump depends on the diodes' modes at that instant):
add the missing path or give the switch Ron > 0 or a finite Roff.

A mode in which ideal elements put a capacitor across a varying source (a rectifier's
diode conducting into its filter capacitor) is formed with the capacitor voltage
following the source, v_C = g(u, t), and its current C dg/dt taking the source's rate
u_dot (:func:`_following`; simulate gives u_dot as the rate of u's signal, refused for a
signal that jumps). While the diode conducts its v - Vf is then 0 to rounding, so the
diode's mode is held by the simulator, as Modelica's ideal diode is: it turns off where
its current falls through 0 and on where its blocking voltage rises through Vf
(symbols.ConductionDefinition, csrc/solvers.c SK_DIODE), and a start with the diode
blocking above Vf (an instant charge: an impulse) stops with a message. A bridge's diodes
turn on and off in pairs: with all four blocking the source's ends have no path to
ground, and their potentials are the limit of equal leakage across the blocking diodes
(:func:`_floating`), so that each of a pair sees half the gap; the first of a pair to
cross switches, and the simulator settles its partner at the same instant.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping

import sympy as sp

from ...core.errors import ModelError
from ...core.symbols import Input, t
from .electrical import Capacitor, CurrentSource, Resistor, VoltageSource, _Drop, _Switching
from .joined import Element, dependent_rate, join_modes
from .outputs import netlist_symbols, output_pairs, refuse_strays, resolved
from .parts import GROUND

#: above this many ideal elements the 2^k mode netlists are too many to derive
MAX_IDEAL = 8


def ideal_elements(net) -> list:
    """The network's ideal switches and diodes (Ron = 0 or Roff = inf), in its order."""
    return [p for p in net.parts if isinstance(p, _Switching) and p.ideal]


def example_assignment(parts) -> str:
    return ", ".join(f'{p.name}="{p.modes[0]}"' for p in parts)


def _label(on: dict) -> str:
    return ", ".join(f"{p.name} {p.modes[0] if v else p.modes[1]}" for p, v in on.items())


def _on(part, value) -> bool:
    if value is True or value == part.modes[0]:
        return True
    if value is False or value == part.modes[1]:
        return False
    raise ModelError(f"{part.name}: mode {value!r}; a {type(part).__name__} is "
                     f"{part.modes[0]!r} or {part.modes[1]!r} (or True/False)")


def mode_network(net, assignment: Mapping):
    """The netlist of ``net`` with each ideal element in the mode ``assignment`` gives it
    (part name -> mode name or True/False)."""
    ideal = ideal_elements(net)
    by_name = {p.name: p for p in ideal}
    for name in assignment:
        if name not in by_name:
            raise ModelError(f"{net.name}: {name!r} is not an ideal switching element of the "
                             f"network; those are {', '.join(by_name) or 'none'}")
    missing = [p.name for p in ideal if p.name not in assignment]
    if missing:
        raise ModelError(f"{net.name}.in_mode: give the mode of {', '.join(missing)} too "
                         f"(e.g. net.in_mode({example_assignment(ideal)}))")
    return _build(net, {p: _on(p, assignment[p.name]) for p in ideal})


def _build(net, on: dict, replace: Mapping | None = None):
    parts, ends = [], set()
    for p in net.parts:
        if replace and p in replace:
            parts.append(replace[p])
            continue
        if p not in on:
            parts.append(p)
            continue
        parts += p.in_mode(on[p])
        if not on[p] and p.Roff == sp.oo:  # open: its nodes may hang on one part now
            ends |= {n for n in p.nodes() if n != GROUND}
    mode = type(net)(f"{net.name} [{_label(on)}]", open_ends=frozenset(ends))
    mode.add(*parts)
    for node, ref in net.measured.items():
        mode.measure(node, ref)
    return mode


def switched_model(net, outputs, states):
    """The switched model of a network with ideal elements (see the module)."""
    ideal = ideal_elements(net)
    if len(ideal) > MAX_IDEAL:
        raise ModelError(
            f"{net.name}: {len(ideal)} ideal switching elements make 2^{len(ideal)} mode "
            f"netlists; at most {MAX_IDEAL} are derived: give some of them a finite Ron and "
            "Roff (resistive elements are resolved in one netlist)")
    names = output_pairs(outputs)
    refuse_strays(names, netlist_symbols(net.parts))
    modes, failed, held = {}, {}, False
    for combo in itertools.product((True, False), repeat=len(ideal)):
        on = dict(zip(ideal, combo, strict=True))
        try:
            try:
                modes[combo] = _mode_model(_build(net, on), ideal, on, names)
            except ModelError as exc:
                leaky = _floating(net, on, exc, ideal, names)
                if leaky is None:
                    raise
                modes[combo] = leaky
        except ModelError as exc:
            following = _following(net, on, exc, ideal, names)
            if following is not None:
                modes[combo] = following
                held = True
                continue
            failed[combo] = f"with {_label(on)}: {exc}"
    elements = [Element(p.name, p.modes, p.control, p.forward)
                for p in ideal]
    model = join_modes(net.name, elements, modes, failed, [n for n, _ in names], held=held,
                       project=lambda combo, syms: _joined(net, ideal, combo, syms))
    return model if states is None else model.in_states(states)


def _floating(net, on: dict, exc: ModelError, ideal, names):
    """The mode in which blocking ideal diodes leave nodes with no path to ground (a
    bridge with every diode blocking: the source's two ends float), or None. Their
    potentials, and so the blocking diodes' voltages, are those of the limit of equal
    leakage conductances G -> 0 across the diodes that reach those nodes (the ideal diode
    as the limit Roff -> oo of a resistive one): each law and output is formed with
    resistors 1/G there and taken at G = 0 (a rational function of G, finite there, or the
    mode stays a failed one). The bridge's four diodes then each see half the gap between
    the source and the capacitor, so that a pair reaches Vf together."""
    floating = set(getattr(exc, "floating", ()) or ())
    if not floating:
        return None
    G = sp.Dummy("G", positive=True)
    leaks = {p: Resistor(1 / G, *p.nodes()[:2], name=p.name) for p in ideal
             if not on[p] and p.control is None and p.Roff == sp.oo
             and set(p.nodes()) & floating}
    if not leaks:
        return None
    try:
        model = _mode_model(_build(net, on, leaks), ideal, on, names)
    except ModelError:
        return None

    try:
        f = [_at_zero(e, G) for e in model.f]
        outs = {k: _at_zero(e, G) for k, e in model.outputs.items()}
    except ZeroDivisionError:
        return None
    return type(model)(f, list(model.states), outputs=outs)


def _at_zero(e, var) -> sp.Expr:
    """A rational function of ``var`` at var = 0; ZeroDivisionError where it has a pole
    there."""
    num, den = sp.fraction(sp.cancel(sp.together(sp.sympify(e))))
    den0 = den.subs(var, 0)
    if den0 == 0:
        raise ZeroDivisionError
    return sp.cancel(num.subs(var, 0) / den0)


def _joined(net, ideal, combo, syms: dict) -> dict | None:
    """The state just after the closed ideal switches of the mode ``combo`` close, as the
    limit of a closing through a resistance R -> 0 (the ideal switch as the limit Ron -> 0
    of a resistive one); None when no switch is closed or the limit cannot be formed.

    With every closed switch a resistor R, the mode's law is x' = f0(x) + h(x)/R + O(R)
    (impulse currents flow only through the switches, capacitors and sources; an inductor
    current and a flux stay put), and as R -> 0 the state runs in no time along h to its
    rest h(x+) = 0, the closed mode's constraint. h is affine in x for linear capacitors,
    h = A x + b: along it w x is constant for every w with w A = 0, so x+ solves
    A x+ + b = 0 and W x+ = W x. Those conserved sums are the charges of the capacitors
    the switches join (C1 v1 + C2 v2 where one joins C1 to C2: v+ = (C1 v1 + C2 v2) /
    (C1 + C2)); a capacitor joined to a source takes its voltage, one shorted falls to 0.
    ``syms``: state name -> the joined model's symbol; the result {name: x+ in them}."""
    on = dict(zip(ideal, combo, strict=True))
    R = sp.Dummy("R", positive=True)
    closing = {p: Resistor(R, *p.nodes()[:2], name=p.name) for p in ideal
               if on[p] and p.control is not None and p.Ron == 0}
    if not closing:
        return None
    try:
        model = _mode_model(_build(net, on, closing), ideal, on, [])
    except ModelError:
        return None
    if not set(model.state_names) <= set(syms):
        return None
    X = list(model.states)
    to = {x: syms[n] for x, n in zip(X, model.state_names, strict=True)}
    try:
        h = [_at_zero(R * sp.sympify(e), R) for e in model.f]
    except ZeroDivisionError:
        return None
    A = sp.Matrix([[sp.diff(e, x) for x in X] for e in h])
    if any(a.free_symbols & set(X) for a in A):
        return None  # a nonlinear capacitor: no closed form here
    b = sp.Matrix(h) - A * sp.Matrix(X)
    W = [w.T for w in A.T.nullspace()]
    Y = [sp.Dummy(f"after_{n}") for n in model.state_names]
    equations = list(A * sp.Matrix(Y) + b) + [(w * (sp.Matrix(Y) - sp.Matrix(X)))[0]
                                              for w in W]
    sols = sp.linsolve([e for e in equations if e != 0], Y)
    if len(sols) != 1:
        return None
    (values,) = sols
    if any(v.free_symbols & set(Y) for v in values):
        return None
    return {n: sp.cancel(sp.sympify(v)).xreplace(to)
            for n, x, v in zip(model.state_names, X, values, strict=True) if v != x}


def _varies(value) -> bool:
    """True for a source value that holds an input or t."""
    e = sp.sympify(value)
    return e.has(t) or any(isinstance(s, Input) for s in e.free_symbols)


def _following(net, on: dict, exc: ModelError, ideal, names):
    """The mode in which closed ideal elements put a capacitor C across sources (a
    rectifier's diode conducting into its filter capacitor), or None when ``exc`` is no
    such loop. The capacitor's voltage then follows the sources, v_C = g(u, t) (a signed
    sum of their voltages and the elements' drops round the loop), and its current is
    C dg/dt = C (sum_u dg/du u_dot + dg/dt), u_dot the input "<u>_dot" (given, or the
    rate of u's signal: simulate fills it). The mode's netlist has the capacitor replaced
    by that current; v_C is a state the mode fixes (joined.join_modes gives it the rate
    dg/dt) and the diodes' modes are held (symbols.ConductionDefinition), since their
    voltage v - Vf is then 0 to rounding. Refused by name where the loop holds more than
    one capacitor (their voltages would share the charge by the capacitances, a
    constraint on the states themselves) or a source that jumps (a step has no rate: an
    impulse of current)."""
    stand_ins: dict = {}  # each capacitor that follows sources -> (its current, part)
    while True:
        loop = getattr(exc, "loop", None)
        cap = _following_capacitor(net, on, exc, loop) if loop else None
        if cap is None or cap in stand_ins:
            return None
        current = sp.Dummy(f"i_{cap.name}")
        stand_ins[cap] = (current, CurrentSource(current, *cap.nodes()[:2], name=cap.name))
        try:
            model = _mode_model(_build(net, on, {c: p for c, (_, p) in stand_ins.items()}),
                                ideal, on, names, extra=tuple(f"{c.name}.v" for c in stand_ins))
            break
        except ModelError as again:  # another capacitor across sources (both of a switched-
            exc = again              # capacitor stage's switches closed), or a failed mode
    fill, outs = {}, {}
    for cap, (current, _) in stand_ins.items():
        g = sp.sympify(model.outputs[f"{cap.name}.v"])
        if g.free_symbols & set(model.states) or any(g.has(i) for i, _ in stand_ins.values()):
            raise ModelError(
                f"{net.name}: with {_label(on)}, {cap.name}'s voltage would follow {g}, "
                "which holds the circuit's states: give the capacitor a series resistance "
                "(its ESR)")
        fill[current] = cap.value * dependent_rate(g, model)  # (g holds no state)
        outs[f"{cap.name}.q"] = cap.value * g
        outs[f"{cap.name}.energy"] = cap.value * g**2 / 2
    outs = {**{k: sp.sympify(e).xreplace(fill) for k, e in model.outputs.items()}, **outs}
    return type(model)([sp.sympify(e).xreplace(fill) for e in model.f], list(model.states),
                       outputs=outs)


def _following_capacitor(net, on: dict, exc: ModelError, loop):
    """The capacitor of a refused loop of capacitors and sources that closed ideal elements
    put across the sources, or None (see :func:`_following`)."""
    names_in_loop = {q.name for q in loop}
    closed = [p for p in on if on[p] and p.name in names_in_loop]
    caps = [p for p in net.parts if isinstance(p, Capacitor) and p.name in names_in_loop]
    # (closed switches that put a capacitor across a battery charge it at once: the
    # joined model enters that mode by a jump, joined.join_modes; a diode conducting
    # into it from a battery turns on where the capacitor voltage meets the battery's.
    # With both in the loop the mode stays a failed one, which the diode's other mode
    # never needs)
    sources = [p for p in loop if isinstance(p, VoltageSource) and not isinstance(p, _Drop)]
    if not closed or not caps or not sources:
        return None
    switches = {p.control is not None for p in closed}
    if switches == {True, False} and not any(_varies(p.value) for p in sources):
        return None
    if len(caps) > 1:
        raise ModelError(
            f"{net.name}: with {_label(on)}, the ideal {', '.join(p.name for p in closed)} "
            f"put{'s' if len(closed) == 1 else ''} the capacitors "
            f"{', '.join(p.name for p in caps)} in one loop with sources (the loop "
            f"{', '.join(p.name for p in loop)}): their voltages would have to share the "
            "source's voltage at once, which the ideal switched model does not resolve; "
            "give a capacitor a series resistance (its ESR) or the elements a finite Ron "
            "and Roff") from exc
    return caps[0]


def _mode_model(mode, ideal, on: dict, names: list[tuple[str, str | sp.Expr]], extra=()):
    """One mode's state space, with outputs: every state candidate (so that a state this
    mode fixes is known as a function of its states), each ideal element's current,
    voltage and power, the user's outputs and the quantities ``extra``."""
    outs = mode.outputs
    req = {n: outs[n] for n in [*mode.physical_states(), *extra]}
    for p in ideal:
        i, v = p.mode_current_voltage(on[p], outs)
        req[f"{p.name}.i"] = i
        if v is not None:
            req[f"{p.name}.v"] = v
            req[f"{p.name}.power"] = i * v
    for n, source in names:
        if not isinstance(source, str):  # an expression in the quantities: this mode's
            req[n] = resolved(n, source, lambda q: req.get(q, outs.get(q)))
            continue
        if n in req and n == source:
            continue
        if source in req:
            req[n] = req[source]
            continue
        if source not in outs:
            raise ModelError(f"the output {n!r} ({source}) is not defined in this mode (a "
                             "node that only open elements connect has no potential)")
        req[n] = outs[source]
    model = mode.state_space(outputs=req)
    for n, source in names:
        if n not in model.outputs:
            raise ModelError(f"the output {n!r} ({source}) is not defined in this mode")
    return model
