"""The modes of a network's switching elements joined into one model (modes.py forms the
per-mode netlists, this module joins them): resistive switches and piecewise-linear diodes
resolved in one netlist (:func:`resolve_modes`), ideal ones joined over the union of their
modes' states (:func:`join_modes`), with the diodes' held conduction and the jumps of
switches that join capacitors (one event per switch)."""

from __future__ import annotations

import hashlib
import itertools
from dataclasses import dataclass

import sympy as sp

from ...core.errors import ModelError
from ...core.events import Event
from ...core.identity import identically_zero
from ...core.symbols import ConductionDefinition, Held, Input, t
from ...form.statespace import StateSpace


def _weight(controls: list, closed) -> sp.Expr:
    """The weight of one combination of switch modes (``closed``: one flag per switch):
    the product of s or 1 - s for an input control s (the switching-function form, affine
    in each s), of 1 or 0 as an expression control is > 0 or not."""
    weight = sp.S.One
    for control, on in zip(controls, closed, strict=True):
        if isinstance(control, Input):
            weight *= control if on else 1 - control
        else:
            weight *= sp.Piecewise((int(bool(on)), control > 0), (int(not on), True))
    return weight


def _mixed(weights: list, laws: list) -> list:
    """sum over the switch modes of weight * law, per row; a row whose law is the same in
    every mode is that law (the weights sum to 1: s x + (1 - s) x is x, for every s)."""
    out = []
    for k in range(len(laws[0]) if laws else 0):
        values = [law[k] for law in laws]
        if all(v == values[0] for v in values[1:]):
            out.append(values[0])
        else:
            out.append(sum((w * v for w, v in zip(weights, values, strict=True)), sp.S.Zero))
    return out


def resolve_modes(model: StateSpace, switches: list, diodes: list, outputs: list | None,
                  ) -> StateSpace:
    """Replace the mode symbols of resistive switches and piecewise-linear diodes by the
    modes they are in (the network's Switch and Diode parts).

    ``switches``: (mode symbol, control); an input control s gives the switching-function
    form sum over switch modes sigma of prod_j (s_j or 1 - s_j) f_sigma, exact for s in
    {0, 1} and affine in each s_j; an expression control c gives f_closed while c > 0.
    ``diodes``: (mode symbol, name of its voltage among the model's outputs, Vf). For one
    diode the circuit seen by it is a Thevenin source, so it conducts exactly when its
    voltage with the diode blocking exceeds Vf; for several, the modes are those whose
    voltages are consistent (conducting above Vf, blocking at or below), which is unique
    for a passive circuit with Ron, Roff > 0 (a monotone piecewise-linear resistor).
    ``outputs``: the output names to keep (None: the states).
    """
    f, g = list(model.f), dict(model.outputs)
    nd = len(diodes)

    def at(exprs, sub):
        # (the keys are the mode symbols: xreplace substitutes them exactly, without subs'
        # pattern matching)
        return [sp.cancel(sp.sympify(e).xreplace(sub)) for e in exprs]

    def diode_law(exprs, fixed):
        """exprs with the switch modes ``fixed``, the diodes resolved (a Piecewise)."""
        if nd == 0:
            return at(exprs, fixed)
        combos = list(itertools.product((1, 0), repeat=nd))
        pieces = []
        for combo in combos:
            sub = {**fixed, **{d: c for (d, _, _), c in zip(diodes, combo, strict=True)}}
            if nd == 1 and combo == (1,):
                blocked = {**fixed, diodes[0][0]: 0}
                cond = at([g[diodes[0][1]]], blocked)[0] > diodes[0][2]
            else:
                volts = at([g[name] for _, name, _ in diodes], sub)
                cond = sp.And(*[(v > vf) if c else (v <= vf)
                                for v, (_, _, vf), c in zip(volts, diodes, combo, strict=True)])
            pieces.append((at(exprs, sub), cond))
        pieces[-1] = (pieces[-1][0], sp.true)
        # a law equal in every combination is no Piecewise: SymPy would merge the equal
        # pieces by distributing their conditions into normal form (2^(diodes) squared)
        out = []
        for k in range(len(exprs)):
            values = [p[k] for p, _ in pieces]
            if all(identically_zero(v - values[0]) for v in values[1:]):
                out.append(values[0])
            else:
                out.append(sp.Piecewise(*[(p[k], c) for p, c in pieces], evaluate=False))
        return out

    names = [] if outputs is None else list(outputs)
    exprs = f + [g[n] for n in names]
    weights, laws = [], []
    for combo in itertools.product((1, 0), repeat=len(switches)):
        weights.append(_weight([control for _, control in switches], combo))
        laws.append(diode_law(exprs, {m: c for (m, _), c in zip(switches, combo, strict=True)}))
    total = _mixed(weights, laws)
    new_f = total[:len(f)]
    outs = None if outputs is None else dict(zip(names, total[len(f):], strict=True))
    return StateSpace(new_f, list(model.states), list(model.inputs), outputs=outs)


@dataclass(frozen=True)
class Element:
    """An ideal switching element as join_modes sees it: a switch (``control`` an input
    or an expression, > 0 while closed) or a diode (``control`` None, forward voltage
    ``forward``); ``modes`` names its on and off modes."""

    name: str
    modes: tuple[str, str]
    control: object
    forward: sp.Expr

    @property
    def diode(self) -> bool:
        return self.control is None


def dependent_rate(g, model: StateSpace) -> sp.Expr:
    """dg/dt along the law of ``model``, g a function of its states, inputs and t (a state
    that a mode fixes, x_D = g(x_I, u)): dg/dx f + dg/dt + sum_u dg/du u_dot, with u_dot
    the input "<u>_dot" (given, or the rate of u's signal, which simulate fills in)."""
    X = [sp.Dummy(f"x{k}") for k in range(len(model.states))]
    gx = sp.sympify(g).xreplace(dict(zip(model.states, X, strict=True)))
    rate = sp.diff(gx, t) + sum((sp.diff(gx, x) * f for x, f in
                                 zip(X, model.f, strict=True)), sp.S.Zero)
    rate += sum((sp.diff(gx, u) * Input(f"{u.name}_dot")
                 for u in sorted(gx.free_symbols, key=str) if isinstance(u, Input)), sp.S.Zero)
    return sp.sympify(rate).xreplace(dict(zip(X, model.states, strict=True)))


def join_modes(network: str, elements: list[Element], modes: dict, failed: dict,
               outputs: list[str], held: bool = False, project=None) -> StateSpace:
    """One model from the state spaces of every mode of ideal switching elements
    (describe/network/modes.py states the rules).

    ``modes``: combination (a tuple of bools, on = True, in the order of ``elements``) ->
    that mode's StateSpace, whose outputs hold every state candidate, each element's
    "<name>.i" and "<name>.v" and the ``outputs``; ``failed``: combination -> why it has
    no model (an impossible topology). The states are the union of the modes'; the laws
    sum the switch modes weighted by their controls, each a Piecewise over the consistent
    diode combinations, NaN where there is none.

    ``held``: the diodes' modes are held by the simulator (:func:`_held_diodes`) instead of
    read off the state, as they must be where a mode fixes a capacitor voltage to a
    source (a rectifier's diode conducting into its filter capacitor).

    ``project``: combination, union state symbols by name -> the state just after its
    closed switches closed, {name: expression in the states just before} (a switch that
    joins charged capacitors shares their charge), or None where none applies. A switch
    mode that fixes states the other modes leave free is entered by that jump: each switch
    closing carries an event (:func:`_closing_events`); without one it is refused, an
    impulse."""
    if not modes:
        raise ModelError(f"{network}: {next(iter(failed.values()))}")
    order, syms = _union_states(modes)
    law, out, free = _mode_laws(elements, modes, failed, order, syms)
    sw = [k for k, e in enumerate(elements) if not e.diode]
    di = [k for k, e in enumerate(elements) if e.diode]
    _refuse_stuck_diodes(network, elements, di, law, failed)
    names = list(outputs)
    weights, laws = [], []
    entered: dict = {}  # switch mode -> the state just after entering it (a jump)
    flags = _held_diodes(network, elements, di, sw, law, out) if held and di else None
    for sigma in itertools.product((True, False), repeat=len(sw)):
        group = [c for c in itertools.product((True, False), repeat=len(elements))
                 if all(c[k] == s for k, s in zip(sw, sigma, strict=True))]
        ok = [c for c in group if c in law]
        label = _combo_label([elements[k] for k in sw], sigma)
        if not ok:
            raise ModelError(f"{network}: {failed[group[0]]}")
        after = _entry(network, project, ok, group, label, law, out, free, order, syms)
        if after is not None:
            entered[sigma] = after
        joined = _diodes_resolved(elements, di, ok, group, law, out, order, names, syms,
                                  flags)
        weights.append(_weight([elements[k].control for k in sw], sigma))
        laws.append(joined)
    total = _mixed(weights, laws)
    states = [syms[n] for n in order]
    # an output that is a state is that state in every switch mode: the weights sum to 1,
    # so the sum of the modes' weighted copies (s x + (1 - s) x) is the state itself
    outs = ({n: syms[n] if n in syms else e
             for n, e in zip(names, total[len(order):], strict=True)} if names else None)
    _refuse_lost_rates(network, order, total, failed)
    return StateSpace(total[:len(order)], states, _joined_inputs(modes, flags, total),
                      outputs=outs, events=_closing_events(elements, sw, entered, syms))


def _union_states(modes: dict) -> tuple[list, dict]:
    """The union of the modes' states, by name in the order of the mode with the most
    states first: (names, name -> symbol)."""
    order, syms = [], {}
    for m in sorted(modes.values(), key=lambda m: -len(m.states)):
        for n, x in zip(m.state_names, m.states, strict=True):
            if n not in syms:
                syms[n] = x
                order.append(n)
    return order, syms


def _mode_laws(elements, modes: dict, failed: dict, order: list, syms: dict):
    """Per combination, the law of every union state (a state the mode fixes, x_D = g,
    follows dg/dt), its outputs and the states it leaves free, all in the union's
    symbols; a combination whose law cannot be formed goes to ``failed``."""
    law, out, free = {}, {}, {}
    for combo, m in modes.items():
        sub = {x: syms[n] for n, x in zip(m.state_names, m.states, strict=True)
               if x != syms[n]}
        own = dict(zip(m.state_names, m.f, strict=True))
        try:
            law[combo] = {n: sp.sympify(own[n] if n in own
                                        else dependent_rate(m.outputs[n], m)).xreplace(sub)
                          for n in order}
        except (ModelError, KeyError) as exc:
            failed[combo] = f"with {_combo_label(elements, combo)}: {exc}"
            continue
        out[combo] = {k: sp.sympify(e).xreplace(sub) for k, e in m.outputs.items()}
        free[combo] = set(m.state_names)
    return law, out, free


def _refuse_stuck_diodes(network: str, elements, di: list, law: dict, failed: dict) -> None:
    """A diode no netlist lets conduct (or block) would need an impulse."""
    for j in di:
        for on in (True, False):
            if not any(c[j] == on for c in law):
                why = next(failed[c] for c in failed if c[j] == on)
                raise ModelError(f"{network}: {elements[j].name} can never be "
                                 f"{elements[j].modes[0 if on else 1]}: {why}")


def _entry(network: str, project, ok: list, group: list, label: str, law: dict, out: dict,
           free: dict, order: list, syms: dict) -> dict | None:
    """How a switch mode is entered: the state just after (:func:`_jumped`) where it fixes
    states the other modes leave free, None where nothing jumps; a jump that cannot be
    formed is refused, an impulse."""
    fixed = set(order) - set().union(*(free[c] for c in ok))
    elsewhere = set().union(*(free[c] for c in law if c not in group))
    jump = [n for n in order if n in fixed and n in elsewhere]
    if jump:
        after = _jumped(network, project, ok, label, jump, out, syms)
        if after is not None:
            return after
        n = jump[0]
        raise ModelError(
            f"{network}: with {label}, {n} is fixed ({n} = {out[ok[0]][n]}) while the "
            "other switch modes leave it free, so switching into that mode would make "
            "it jump: an impulse the ideal elements cannot carry (an inductor current "
            "with no freewheeling path, a charged capacitor shorted); add the missing "
            "path (a freewheeling diode) or give the switch Ron > 0 or a finite Roff")
    return None


def _diodes_resolved(elements, di: list, ok: list, group: list, law: dict, out: dict,
                     order: list, names: list, syms: dict, flags: dict | None) -> list:
    """The laws and outputs of one switch mode, over its consistent diode combinations
    ``ok``: by the held diodes' modes, or a Piecewise on the state's consistency."""
    # (an output that is a state is the state: where a mode fixes it, x_D = g, its
    # law keeps it equal to g)
    rows = [[law[c][n] for n in order] + [syms[n] if n in syms else out[c][n]
                                           for n in names] for c in ok]
    if flags:
        return _held_law(rows, [_flag_weight(flags, c) for c in ok],
                         [_flag_weight(flags, c) for c in group if c not in law])
    if di:
        conds = [_consistent(elements, di, c, law, out) for c in ok]
        return _piecewise(rows, conds)
    return rows[0]


def _refuse_lost_rates(network: str, order: list, total: list, failed: dict) -> None:
    """Never a model that is NaN wherever it is (every mode it needs refused)."""
    lost = [n for n, e in zip(order, total[:len(order)], strict=True)
            if sp.sympify(e).has(sp.nan) and not sp.sympify(e).has(sp.Piecewise)]
    if lost:
        reasons = list(failed.values())
        why = "; ".join(reasons[:2]) + (f"; and {len(reasons) - 2} more" if len(reasons) > 2
                                        else "") if reasons else "none is consistent"
        raise ModelError(f"{network}: the rate of {lost[0]} has no consistent mode at any "
                         f"state (the modes it would need cannot be formed: {why})")


def _joined_inputs(modes: dict, flags: dict | None, total: list) -> list:
    """The inputs of the modes, of the held diodes' definitions and of the joined laws."""
    # (an input may enter only the held diodes' definitions: the source of a rectifier
    # whose law holds its rate alone)
    inputs = [u for m in modes.values() for u in m.inputs]
    for d in (flags or {}).values():
        inputs += [u for e in (d.held.current, d.held.voltage)
                   for u in sorted(sp.sympify(e).free_symbols, key=str) if isinstance(u, Input)]
    inputs += [u for e in total for u in sorted(sp.sympify(e).free_symbols, key=str)
               if isinstance(u, Input)]
    return list(dict.fromkeys(inputs))


def _jumped(network: str, project, ok: list, label: str, jump: list, out: dict,
            syms: dict) -> dict | None:
    """The state just after entering a switch mode whose states ``jump`` the other modes
    leave free, {name: expression in the state just before}, the same for every
    consistent diode combination ``ok`` of it and on its constraints x_D = g(x_I) (checked
    exactly), or None where ``project`` gives none (an impulse: refused by the caller)."""
    if project is None:
        return None
    found = None
    for c in ok:
        after = project(c, syms)
        if after is None or not set(jump) <= set(after):
            return None
        if found is not None and any(sp.simplify(found.get(n, syms[n]) - after.get(n, syms[n]))
                                     != 0 for n in set(found) | set(after)):
            raise ModelError(
                f"{network}: with {label}, the state just after the switches close depends "
                "on the diodes' modes at that instant, which the ideal switched model does not "
                "decide; give a capacitor a series resistance (its ESR) or the switch Ron > 0")
        found = after
    at = {syms[n]: e for n, e in found.items()}
    for c in ok:
        for n in jump:
            miss = sp.simplify(found[n] - sp.sympify(out[c][n]).xreplace(at))
            if miss != 0:
                raise ModelError(
                    f"{network}: with {label}, the state just after the switches close misses "
                    f"the mode's constraint {n} = {out[c][n]} by {miss}: the jump cannot be "
                    "formed; give the switch Ron > 0")
    return found


def _closing_events(elements, sw: list, entered: dict, syms: dict) -> list:
    """One event per switch whose closing enters a mode with a jump (``entered``: switch
    mode -> the state just after): at its control's rising crossing (s - 1/2 for an input
    s, a 0/1 switching function; the control itself for an expression) the state takes
    sum over the switch modes sigma with it closed of w_sigma x+_sigma, w_sigma the weight
    of the other switches' modes (at the crossing, the inputs' right limits) and x+_sigma
    the state just after entering sigma (the state itself where sigma has no jump). The
    same event also fires at the start of a run with the switch closed."""
    events = []
    for k in sw:
        mine = [sigma for sigma in entered if sigma[sw.index(k)]]
        if not mine:
            continue
        others = [j for j in sw if j != k]
        names = list(dict.fromkeys(n for sigma in mine for n in entered[sigma]))
        reset = {}
        for n in names:
            value = sp.S.Zero
            for sigma in itertools.product((True, False), repeat=len(sw)):
                if not sigma[sw.index(k)]:
                    continue
                w = _weight([elements[j].control for j in others],
                            [sigma[sw.index(j)] for j in others])
                value += w * entered.get(sigma, {}).get(n, syms[n])
            reset[syms[n]] = value
        control = elements[k].control
        g = control - sp.Rational(1, 2) if isinstance(control, Input) else control
        events.append(Event(g, direction=1, reset=reset, name=f"{elements[k].name} closes",
                            at_start=True))
    return events


def _flag_weight(flags: dict, combo, leave: int | None = None) -> sp.Expr:
    """prod over the held diodes j (but ``leave``) of D_j or 1 - D_j as ``combo`` has
    them: 1 in that combination of held modes, 0 in every other."""
    w = sp.S.One
    for j, d in flags.items():
        if j != leave:
            w *= d if combo[j] else 1 - d
    return w


def _held_diodes(network: str, elements, di, sw, law, out) -> dict:
    """Diode index -> its held conduction D_j (a :class:`dynsim.core.symbols.Held`, 1 while it
    conducts), defined by its current with it conducting and v - Vf with it blocking,
    each summed over the switch modes (their weights) and the other diodes' held modes
    (symbols.ConductionDefinition; a combination that cannot be formed counts 0)."""
    marks = {j: sp.Dummy(f"D_{elements[j].name}") for j in di}
    current, voltage = {}, {}
    for j in di:
        e, i_sum, v_sum = elements[j], sp.S.Zero, sp.S.Zero
        for c in itertools.product((True, False), repeat=len(elements)):
            if c not in law:
                continue
            w = _weight([elements[k].control for k in sw], [c[k] for k in sw]) \
                * _flag_weight(marks, c, leave=j)
            if c[j]:
                i_sum += w * out[c][f"{e.name}.i"]
            else:
                v_sum += w * (out[c][f"{e.name}.v"] - e.forward)
        current[j], voltage[j] = i_sum, v_sum
    key = hashlib.sha1(repr((network, sorted(map(str, current.items())),
                             sorted(map(str, voltage.items())))).encode()).hexdigest()[:8]
    flags = {j: Held(f"on_{elements[j].name}_{key}") for j in di}
    to_flags = {marks[j]: flags[j] for j in di}
    for j in di:
        Held(flags[j].name, ConductionDefinition(current[j].xreplace(to_flags),
                                                 voltage[j].xreplace(to_flags), -1,
                                                 elements[j].name))
    return flags


def _held_law(rows, weights, impossible):
    """sum_c W_c row_c over the formed combinations, W_c their held-mode weights (exactly
    one is 1); divided by 1 - sum W over the combinations that cannot be formed, exactly
    1 (x / 1 = x in floating point) unless the held modes are in one of those, where the
    law is infinite and the run stops (a diode that would short a source)."""
    n, same = len(rows[0]), _same_in_every_row(rows)
    guard = 1 - sum(impossible, sp.S.Zero)
    return [rows[0][k] if same[k] else
            sum((w * r[k] for w, r in zip(weights, rows, strict=True)), sp.S.Zero) / guard
            for k in range(n)]


def _combo_label(elements, combo) -> str:
    return ", ".join(f"{e.name} {e.modes[0] if on else e.modes[1]}"
                     for e, on in zip(elements, combo, strict=True)) or "every element"


def _consistent(elements, di, combo, law, out):
    """The condition under which the diodes are as ``combo`` has them: each diode j on
    exactly when it would conduct, the other elements as in ``combo``."""
    terms = []
    for j in di:
        e = elements[j]
        c1 = tuple(True if k == j else v for k, v in enumerate(combo))
        c0 = tuple(False if k == j else v for k, v in enumerate(combo))
        i1 = out[c1].get(f"{e.name}.i") if c1 in law else None
        v0 = out[c0].get(f"{e.name}.v") if c0 in law else None
        if i1 is not None and v0 is not None and sp.simplify(v0 - e.forward) != 0:
            ratio = sp.simplify(i1 / (v0 - e.forward))
            if ratio.is_positive:  # a Thevenin source: the same surface, said once
                i1 = None
        parts = ([] if i1 is None else [i1 > 0]) + ([] if v0 is None else [v0 > e.forward])
        conducts = sp.Or(*parts) if parts else sp.false
        terms.append(conducts if combo[j] else sp.Not(conducts))
    return sp.And(*terms)


def _same_in_every_row(rows) -> list[bool]:
    """Per component, whether it is equal in every row (such a component is that value,
    not a law per mode), all but the first when every one is: one component keeps the
    guard against a state in no formed mode."""
    same = [all(identically_zero(r[k] - rows[0][k]) for r in rows[1:])
            for k in range(len(rows[0]))]
    if all(same):
        same[0] = False
    return same


def _piecewise(rows, conds):
    """Per component, Piecewise((row_c, cond_c), ..., (nan, True)); a component equal in
    every row is no Piecewise (one component keeps the guard, so that a state outside
    every condition still has no law)."""
    n, same = len(rows[0]), _same_in_every_row(rows)
    return [rows[0][k] if same[k] else
            sp.Piecewise(*[(r[k], c) for r, c in zip(rows, conds, strict=True)],
                         (sp.nan, True), evaluate=False)
            for k in range(n)]
