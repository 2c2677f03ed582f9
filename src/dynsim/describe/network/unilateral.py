"""The contact law shared by the parts that touch through a gap (see contacts.py)."""

from __future__ import annotations

import sympy as sp

from ...core.errors import ModelError
from ...core.symbols import ContactDefinition, held

__all__ = ["add_contact", "restitution_value"]


def restitution_value(part: str, e) -> sp.Expr:
    """Newton's coefficient of restitution: a number in [0, 1] or a parameter."""
    if isinstance(e, str | bool):
        raise ModelError(f"{part}: restitution = {e!r} is not a number or a symbol")
    try:
        e = sp.sympify(e)
    except (sp.SympifyError, TypeError) as exc:
        raise ModelError(f"{part}: restitution = {e!r} is not a number or a symbol") from exc
    if e.has(sp.nan, sp.oo, -sp.oo, sp.zoo) or (e.is_number and not (0 <= e <= 1)):
        raise ModelError(f"{part}: restitution = {e} must be within [0, 1] (0: plastic, the "
                         "contact stays closed; 1: elastic, no energy lost)")
    return e


def add_contact(a, part, label: str, gap: sp.Expr, restitution) -> sp.Symbol:
    """Register the contact ``gap >= 0`` of ``part`` with the assembler ``a``: its force
    lambda (a held symbol) does virtual work lambda d(gap); returns lambda."""
    gap = sp.sympify(gap)
    rate = gap.diff(sp.Symbol("t", real=True))
    lam = held(f"{part.name}_{label}".replace(".", "_"),
               ContactDefinition(gap, rate, restitution, f"{part.name} ({label})"))
    a.work(lam, gap)
    return lam
