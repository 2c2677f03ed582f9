"""A safe parser of the expressions in model files: no ``eval``, no ``sympify`` of text.

The text is parsed by Python's own grammar (``ast.parse`` in "eval" mode) and the tree is
walked with a whitelist: numbers, the names the file declares (coordinates, parameters,
inputs, states), the functions and constants of :data:`FUNCTIONS` and :data:`CONSTANTS`,
the operators + - * / ** and unary -, and calls of those functions. Anything else (an
attribute, a subscript, a string, a lambda, a comprehension, ``__import__``) is refused
with its position. A velocity is written ``theta'`` (``theta''`` an acceleration), as in
the course notes. Limits keep hostile text cheap: the length, the nesting depth, the
digits of a number and the size of a constant exponent are bounded, so that parsing never
hangs or exhausts memory.
"""

from __future__ import annotations

import ast
import re
from dataclasses import dataclass

import sympy as sp

from .errors import ExpressionError, ModelError
from .symbols import is_coordinate

MAX_LENGTH = 20_000
MAX_DEPTH = 60
MAX_DIGITS = 40
MAX_EXPONENT = 64

FUNCTIONS = {
    "sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "asin": sp.asin, "acos": sp.acos,
    "atan": sp.atan, "atan2": sp.atan2, "sinh": sp.sinh, "cosh": sp.cosh,
    "tanh": sp.tanh, "exp": sp.exp, "log": sp.log, "sqrt": sp.sqrt, "abs": sp.Abs,
    "Abs": sp.Abs, "sign": sp.sign, "min": sp.Min, "max": sp.Max, "Min": sp.Min,
    "Max": sp.Max, "floor": sp.floor, "Heaviside": sp.Heaviside,
}
CONSTANTS = {"pi": sp.pi, "E": sp.E}

_PRIME = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)('{1,2})")


@dataclass(frozen=True)
class Where:
    """Where a text came from: the file, the key, and the line and column of its start."""

    file: str = "<string>"
    key: str = ""
    line: int = 0
    column: int = 0

    def at(self, offset: int = 0) -> str:
        col = self.column + offset
        spot = f"{self.file}:{self.line}:{col}" if self.line else self.file
        return f"{spot}: {self.key}" if self.key else spot


def parse(text, names: dict, where: Where | None = None, functions=None,
          attributes: dict | None = None) -> sp.Expr:
    """The SymPy expression of ``text`` over ``names`` (name -> SymPy object; a name with
    a velocity ``q'`` must map to a coordinate q(t)). Numbers in the file may also be
    given as TOML numbers (``text`` an int or float). ``attributes`` (a type -> the
    attribute names allowed on a name of that type, e.g. a frame's unit vectors ``B.z``)
    admits ``name.attribute`` for exactly those; any other attribute is refused."""
    where = where or Where()
    if isinstance(text, bool):
        raise ExpressionError(f"{where.at()}: {text!r} is not an expression")
    if isinstance(text, int | float):
        return sp.Float(text) if isinstance(text, float) else sp.Integer(text)
    if not isinstance(text, str):
        raise ExpressionError(f"{where.at()}: expected an expression (a string), not "
                              f"{type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"{where.at()}: the expression is {len(text)} characters "
                              f"long, more than {MAX_LENGTH}")
    if not text.strip():
        raise ExpressionError(f"{where.at()}: the expression is empty")
    for k, ch in enumerate(text):  # a quote is a prime after a name (theta'), never a string
        if ch in "'\"" and not (ch == "'" and k and (text[k - 1].isalnum()
                                                     or text[k - 1] in "_'")):
            raise ExpressionError(f"{where.at(k)}: a string is not allowed in an expression "
                                  f"(a prime ' follows a coordinate: theta'); in {text!r}")
    source = _PRIME.sub(lambda m: f"{m.group(1)}__d{len(m.group(2))}", text)
    try:
        tree = ast.parse(source.strip(), mode="eval")
    except SyntaxError as exc:
        col = (exc.offset or 1) - 1
        raise ExpressionError(f"{where.at(col)}: cannot read {text!r}: "
                              f"{exc.msg}") from None
    except (ValueError, RecursionError, MemoryError):
        raise ExpressionError(f"{where.at()}: cannot read {text!r}") from None
    walker = _Walker(names, where, text, functions or FUNCTIONS, attributes or {})
    return walker.visit(tree.body, 0)


class _Walker:
    def __init__(self, names, where, text, functions, attributes):
        self.names, self.where, self.text, self.functions = names, where, text, functions
        self.attributes = attributes

    def fail(self, node, message: str):
        col = getattr(node, "col_offset", 0)
        raise ExpressionError(f"{self.where.at(col)}: {message} (in {self.text!r})")

    def visit(self, node, depth: int):
        if depth > MAX_DEPTH:
            self.fail(node, f"the expression nests deeper than {MAX_DEPTH} levels")
        if isinstance(node, ast.Constant):
            return self.number(node)
        if isinstance(node, ast.Name):
            return self.name(node)
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and type(self.names.get(node.value.id)) in self.attributes):
            return self.attribute(node)
        if isinstance(node, ast.UnaryOp):
            return self.unary(node, depth)
        if isinstance(node, ast.BinOp):
            return self.binary(node, depth)
        if isinstance(node, ast.Call):
            return self.call(node, depth)
        self.fail(node, f"{type(node).__name__} is not allowed in an expression (numbers, "
                  "names, + - * / ** and function calls only)")

    def number(self, node):
        v = node.value
        if isinstance(v, bool) or not isinstance(v, int | float):
            self.fail(node, f"{v!r} is not a number")
        if isinstance(v, int):
            if len(str(abs(v))) > MAX_DIGITS:
                self.fail(node, f"the number has more than {MAX_DIGITS} digits")
            return sp.Integer(v)
        return sp.Float(repr(v))

    def attribute(self, node):
        """``name.attribute`` on a name whose type admits attributes (a frame's ``B.z``)."""
        obj = self.names[node.value.id]
        allowed = self.attributes[type(obj)]
        if node.attr in allowed:
            return getattr(obj, node.attr)
        self.fail(node, f"{node.value.id}.{node.attr} is not allowed; {node.value.id} "
                  f"has {', '.join(sorted(allowed))}")

    def unary(self, node, depth: int):
        operand = self.visit(node.operand, depth + 1)
        if isinstance(node.op, ast.USub):
            try:
                return -operand
            except TypeError:
                self.fail(node, f"{type(operand).__name__} cannot be negated")
        if isinstance(node.op, ast.UAdd):
            return operand
        self.fail(node, "only + and - are allowed before a term")

    def binary(self, node, depth: int):
        a = self.visit(node.left, depth + 1)
        b = self.visit(node.right, depth + 1)
        if not (isinstance(a, sp.Basic) and isinstance(b, sp.Basic)):
            return self.combine(node, a, b)
        op = type(node.op)
        if op is ast.Add:
            return a + b
        if op is ast.Sub:
            return a - b
        if op is ast.Mult:
            return a * b
        if op is ast.Div:
            return a / b
        if op is ast.Pow:
            if b.is_number and (not b.is_finite or abs(b) > MAX_EXPONENT):
                self.fail(node, f"the exponent {b} is beyond +-{MAX_EXPONENT}")
            if a.is_number and b.is_number and abs(a) > 10**MAX_DIGITS:
                self.fail(node, "the power of a number this large is refused")
            return a ** b
        self.fail(node, "only + - * / ** are allowed between terms")

    def call(self, node, depth: int):
        if not isinstance(node.func, ast.Name) or node.func.id not in self.functions:
            name = getattr(node.func, "id", None)
            self.fail(node, f"{name or 'this'} is not a function a model may call; "
                      f"known: {', '.join(sorted(self.functions))}")
        if node.keywords:
            self.fail(node, f"{node.func.id} takes no keyword arguments here")
        args = [self.visit(a, depth + 1) for a in node.args]
        try:
            return self.functions[node.func.id](*args)
        except (TypeError, ValueError) as exc:
            self.fail(node, f"{node.func.id}: {exc}")

    def combine(self, node, a, b):
        """+ - * / of objects that are not SymPy's (a frame's vectors): their own
        operators, whose refusals are reported at the operator."""
        ops = {ast.Add: lambda: a + b, ast.Sub: lambda: a - b, ast.Mult: lambda: a * b,
               ast.Div: lambda: a / b}
        op = ops.get(type(node.op))
        if op is None:
            self.fail(node, "only + - * / are allowed between vectors and numbers")
        try:
            return op()
        except (TypeError, ValueError, ModelError) as exc:
            self.fail(node, f"cannot combine these terms: {exc}")

    def name(self, node):
        ident = node.id
        m = re.fullmatch(r"(.+)__d([12])", ident)
        if m:
            base, order = m.group(1), int(m.group(2))
            q = self.names.get(base)
            if q is None or not is_coordinate(q):
                self.fail(node, f"{base}{chr(39) * order} is the rate of {base}, which is "
                          "not a coordinate of this model")
            return q.diff(q.args[0], order)
        if ident in self.names:
            return self.names[ident]
        if ident in CONSTANTS:
            return CONSTANTS[ident]
        if ident.startswith("__") or ident in ("eval", "exec", "open", "import"):
            self.fail(node, f"{ident} is not allowed")
        known = ", ".join(sorted(self.names)) or "none"
        self.fail(node, f"{ident} is not declared; the names are {known} (declare it under "
                  "[parameters], inputs or coordinates)")
