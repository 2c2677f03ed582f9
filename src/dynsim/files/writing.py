"""A model document written as TOML: its scalars, then its tables and arrays of tables,
with keys, strings, numbers (inf and nan too), lists and inline tables (the inverse of
tomllib for what a model file holds).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from ..core.errors import ModelError


def dumps(doc: Mapping) -> str:
    """TOML of a model document (tables, arrays of tables, strings, numbers, lists)."""
    lines: list[str] = []
    scalars = {k: v for k, v in doc.items() if not isinstance(v, dict | list) or
               (isinstance(v, list) and not any(isinstance(x, dict) for x in v))}
    for k, v in scalars.items():
        lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in doc.items():
        if k in scalars:
            continue
        _table(lines, [k], v)
    return "\n".join(lines) + "\n"


def _table(lines, path, value):
    if isinstance(value, list):  # an array of tables
        for item in value:
            lines.append("")
            lines.append(f"[[{'.'.join(map(_key, path))}]]")
            for k, v in item.items():
                lines.append(f"{_key(k)} = {_value(v)}")
        return
    simple = {k: v for k, v in value.items() if not (isinstance(v, list) and any(
        isinstance(x, dict) for x in v)) and not (isinstance(v, dict) and any(
            isinstance(x, dict | list) for x in v.values()) and k != "inputs")}
    lines.append("")
    lines.append(f"[{'.'.join(map(_key, path))}]")
    for k, v in simple.items():
        lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in value.items():
        if k not in simple:
            _table(lines, [*path, k], v)


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else _string(k)


def _string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf") \
            if not math.isnan(v) else "nan"
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }"
    raise ModelError(f"cannot write {v!r} to a model file")

