"""The signals of a model file's [simulate] inputs, from their text: calls of the signals
of :mod:`dynsim.core.signals` with numeric arguments, numbers, and their sums, differences,
products and quotients by a number, read by walking Python's syntax tree over that
whitelist (nothing is evaluated).
"""

from __future__ import annotations

import ast

from ..core import signals as _signals
from ..core.expressions import ExpressionError, Where

SIGNALS = {"constant": _signals.constant, "step": _signals.step, "ramp": _signals.ramp,
           "sine": _signals.sine, "pulse": _signals.pulse}


def signal(text, where: Where | None = None):
    """A signal of ``dynsim.core.signals`` from its text: calls of :data:`SIGNALS` with numeric
    arguments (``step(1.0, at=0.5)``), numbers, and their sums, differences, products and
    quotients by a number (``0.00024 + step(5e-5, at=50)``, ``2*sine(1, frequency=5)``),
    as in Python. Nothing is evaluated: the tree is walked over this whitelist."""
    where = where or Where()
    if not isinstance(text, str) or len(text) > 500:
        raise ExpressionError(f"{where.at()}: a signal is a number or a call such as "
                              "\"step(1.0, at=0.5)\"")
    try:
        node = ast.parse(text.strip(), mode="eval").body
    except SyntaxError as exc:
        raise ExpressionError(f"{where.at((exc.offset or 1) - 1)}: cannot read the signal "
                              f"{text!r}: {exc.msg}") from None

    def refuse(a, what):
        raise ExpressionError(f"{where.at(getattr(a, 'col_offset', 0))}: {what} (in "
                              f"{text!r}); a signal is one of {', '.join(SIGNALS)} called "
                              "with numbers, numbers, and their sums and products")

    def number(a):
        v = parse_number(a)
        if v is None:
            refuse(a, "the signal's arguments must be numbers")
        return v

    def walk(a, depth=0):
        if depth > 60:
            refuse(a, "the signal is nested too deeply")
        v = parse_number(a)
        if v is not None:
            return v
        if isinstance(a, ast.UnaryOp) and isinstance(a.op, ast.USub | ast.UAdd):
            inner = walk(a.operand, depth + 1)
            return -inner if isinstance(a.op, ast.USub) else inner
        if isinstance(a, ast.BinOp) and isinstance(a.op, ast.Add | ast.Sub | ast.Mult):
            left, right = walk(a.left, depth + 1), walk(a.right, depth + 1)
            if isinstance(a.op, ast.Add):
                return left + right
            return left - right if isinstance(a.op, ast.Sub) else left * right
        if isinstance(a, ast.BinOp) and isinstance(a.op, ast.Div):
            divisor = parse_number(a.right)
            if not divisor:
                refuse(a, "a signal may be divided only by a nonzero number")
            return walk(a.left, depth + 1) * (1.0 / divisor)
        if not (isinstance(a, ast.Call) and isinstance(a.func, ast.Name)
                and a.func.id in SIGNALS):
            refuse(a, f"{ast.get_source_segment(text.strip(), a) or text!r} is not one of "
                      "the signals")
        args = [number(x) for x in a.args]
        kwargs = {k.arg: number(k.value) for k in a.keywords if k.arg}
        try:
            return SIGNALS[a.func.id](*args, **kwargs)
        except (TypeError, ValueError) as exc:
            raise ExpressionError(f"{where.at()}: {exc}") from None

    return walk(node)


def parse_number(node):
    """The number of a numeric literal node (with a sign), else None."""
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        v = parse_number(node.operand)
        return None if v is None else (-v if isinstance(node.op, ast.USub) else v)
    if isinstance(node, ast.Constant) and isinstance(node.value, int | float) and not \
            isinstance(node.value, bool):
        return float(node.value)
    return None

