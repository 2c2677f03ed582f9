"""A model on a subset of its states (states= naming some of them): the rows of
E x' = phi that define the kept rates, which must hold none of the dropped states, nor
must the outputs, the constraints or the model's own events read them. A dropped state
whose rate a unit row gives from the inputs alone is known, and moves to the right.
"""

from __future__ import annotations

import dataclasses

import sympy as sp

from ..contract.model import state_name
from ..core.errors import ModelError
from ..core.sparse import SparseRows


def rows_on_subset(E: SparseRows, phi, x, keep, outputs, outputs_declared: bool,
                   invariants, state_names) -> tuple[SparseRows, list]:
    """(E, phi) over the states ``keep`` (indices, in their new order) of E x' = phi over
    the states ``x``; ``outputs`` (name -> backend expression) may read a dropped state
    only when none were declared (``outputs_declared`` false: they are the states)."""
    kept = set(keep)
    dropped = [k for k in range(len(x)) if k not in kept]
    # Rows of E x' = phi that define kept rates must not involve dropped states.
    rows = [i for i, row in enumerate(E) if any(j in kept for j in row.columns())]
    E_rows = {i: dict(E[i].items()) for i in rows}  # column -> nonzero entry
    phi_rows = {i: phi[i] for i in rows}
    _move_known_rates(E, phi, x, rows, E_rows, phi_rows, dropped)
    _refuse_needed(x, rows, E_rows, phi_rows, outputs, outputs_declared, dropped,
                   state_names)
    if len(rows) != len(keep):
        raise ModelError("the selected states do not form a closed set of equations")
    for k in dropped:
        # the constraints must stay checkable: they are what keeps the states on them
        if any(h.has(x[k]) for h in invariants):
            raise ModelError(
                f"state {state_names[k]} cannot be dropped: the constraints "
                "(constraints='multipliers') involve it, and they are checked on every "
                "state given; keep it, or use constraints='eliminate'")
    at = {k: c for c, k in enumerate(keep)}
    out = SparseRows(({at[k]: e for k, e in E_rows[i].items()} for i in rows), len(keep),
                     E.zero)
    return out, [phi_rows[i] for i in rows]


def _move_known_rates(E, phi, x, rows, E_rows, phi_rows, dropped) -> None:
    """A dropped state whose rate a unit row gives from the inputs alone (a voltage
    source's flux, phi' = u): that rate, known, moves to the right-hand side of the kept
    rows (E_rows and phi_rows, in place)."""
    state_syms = set(x)
    unit_row: dict[int, list[int]] = {}  # column -> the other rows that are e_column
    for r, row in enumerate(E):
        if r in E_rows:
            continue
        held = row.items()
        if len(held) == 1 and held[0][1] == 1:
            unit_row.setdefault(held[0][0], []).append(r)
    for k in dropped:
        if not any(k in E_rows[i] for i in rows):
            continue
        given = unit_row.get(k, [])
        if len(given) != 1 or phi[given[0]].free_symbols & state_syms:
            continue
        for i in rows:
            if k in E_rows[i]:
                phi_rows[i] = phi_rows[i] - E_rows[i].pop(k) * phi[given[0]]


def _refuse_needed(x, rows, E_rows, phi_rows, outputs, outputs_declared, dropped,
                   state_names) -> None:
    """Refuse a dropped state that the kept rows or the declared outputs hold."""
    # the symbols the kept rows and the outputs hold, gathered once (not per state)
    in_rows = set().union(*(phi_rows[i].free_symbols for i in rows),
                          *(e.free_symbols for i in rows for e in E_rows[i].values()))
    in_outputs = set().union(*(e.free_symbols for e in outputs.values()))
    for k in dropped:
        xk = x[k]
        used = xk in in_rows
        used_out = xk in in_outputs
        if used or (outputs_declared and used_out):
            raise ModelError(
                f"state {state_names[k]} cannot be dropped: the equations of the "
                "states kept depend on it; only states that nothing else depends on "
                "(such as the angle of a shaft whose speed is the state) can be left out"
            )
        if any(k in E_rows[i] for i in rows):
            raise ModelError(f"state {state_names[k]} cannot be dropped")


def kept_events(events, dropped) -> tuple:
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
