"""A netlist's ``outputs=``, read once for both of its paths (one netlist with its
resistive switches' mode symbols, or a netlist per mode of its ideal elements).

The user's outputs become (published name, source) pairs: a quantity by name ("C1.v",
"S1.i", "out.v") names itself; an expression names itself by its text; a mapping
{"vout": "out.v", "p": C1v**2 / R} keeps its keys. A source is a quantity's name or an
expression in the circuit's quantities (symbols named like them, ``Symbol("C1.v")``), its
parameters, inputs and t; a symbol that is none of those (a coordinate of the whole
netlist, which no mode has) is refused by name, since each path reads it otherwise.
"""

from __future__ import annotations

from collections.abc import Mapping

import sympy as sp

from ...core.errors import ModelError
from ...core.symbols import t


def output_pairs(outputs) -> list[tuple[str, str | sp.Expr]]:
    """The user's outputs as (published name, source) pairs (see the module)."""
    if outputs is None:
        return []
    items = outputs.items() if isinstance(outputs, Mapping) else [(o, o) for o in outputs]
    pairs = []
    for name, source in items:
        if not isinstance(source, str):
            try:
                source = sp.sympify(source)
            except (sp.SympifyError, TypeError, ValueError):
                raise ModelError(f"output {name!r}: {source!r} is neither a quantity's name "
                                 "('C1.v', 'S1.i', 'out.v') nor an expression") from None
        pairs.append((name if isinstance(name, str) else str(name), source))
    return pairs


def netlist_symbols(parts) -> set:
    """Every symbol the parts' values hold (parameters, inputs, controls): what an output
    expression may hold besides the quantities and t."""
    found: set = set()
    for part in parts:
        for value in vars(part).values():
            if isinstance(value, sp.Basic):
                found |= value.free_symbols
    return found


def resolved(name: str, source: sp.Expr, lookup) -> sp.Expr:
    """The output expression ``source`` in one netlist's terms: each symbol named like a
    quantity ("<part or node>.<variable>") replaced by ``lookup(its name)``, the quantity
    (None where the netlist has none: refused by name). A quantity given by its name is
    each path's own look-up."""
    named = {}
    for s in sorted(source.free_symbols, key=str):
        if isinstance(s, sp.Symbol) and "." in s.name:
            found = lookup(s.name)
            if found is None:
                raise ModelError(f"output {name!r} = {source}: {s.name} is not a quantity "
                                 "of the circuit here (a node that only open elements "
                                 "connect has no potential)")
            named[s] = found
    return source.xreplace(named)


def refuse_strays(pairs, allowed: set) -> None:
    """Refuse an output expression holding a symbol that is no quantity's name (see
    :func:`resolved`), nor in ``allowed`` (the parts' parameters and inputs), nor t: a
    netlist per mode has coordinates of its own, so no other symbol means the same in all."""
    for name, source in pairs:
        if isinstance(source, str):
            continue
        stray = sorted(str(s) for s in source.free_symbols
                       if not (isinstance(s, sp.Symbol) and "." in s.name)
                       and s not in allowed and s != t)
        if stray:
            raise ModelError(
                f"output {name!r} = {source}: {', '.join(stray)} is not a quantity of the "
                "circuit, nor a parameter or input of its parts; name quantities as symbols "
                "of their names (Symbol('C1.v', real=True)) or give them by name ('C1.v')")
