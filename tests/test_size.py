"""Every module and function stays small enough to read (issue 25 item 2): no module over
800 lines, no function over 120 lines or of cyclomatic complexity above 30, measured by
radon (the dev extra) on the package's source.

PENDING lists any still over a limit with its measure (none today); the list only shrinks.
A module or function that goes over a limit, a listed one that grows, and a listed one
that no longer exceeds (take it off the list) all fail here.
"""

from __future__ import annotations

from pathlib import Path

from radon.visitors import ComplexityVisitor  # (the dev extra)

import dynsim

SRC = Path(dynsim.__file__).parent
MAX_MODULE_LINES = 800
MAX_FUNCTION_LINES = 120
MAX_COMPLEXITY = 30

#: (module, function or "" for the module itself) -> (complexity, lines) of those still over
#: a limit: none since issue 25 item 2 (a new one is split, not listed)
PENDING: dict[tuple[str, str], tuple[int, int]] = {}


def measures() -> dict[tuple[str, str], tuple[int, int]]:
    """(module, qualified function or "") -> (cyclomatic complexity, lines) of every module
    and of every function or method (closures too), for the whole package."""
    out: dict[tuple[str, str], tuple[int, int]] = {}

    def add(rel: str, block, prefix: str = "") -> None:
        name = prefix + block.name
        out[(rel, name)] = (block.complexity, block.endline - block.lineno + 1)
        for inner in getattr(block, "closures", []):
            add(rel, inner, name + ".")

    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC).as_posix()
        text = path.read_text()
        out[(rel, "")] = (0, text.count("\n"))
        visitor = ComplexityVisitor.from_code(text)
        for f in visitor.functions:
            add(rel, f)
        for c in visitor.classes:
            for m in c.methods:
                add(rel, m, c.name + ".")
    return out


def _over(key, value) -> bool:
    complexity, lines = value
    if key[1] == "":
        return lines > MAX_MODULE_LINES
    return complexity > MAX_COMPLEXITY or lines > MAX_FUNCTION_LINES


def test_no_module_or_function_goes_over_the_limits():
    """A module over 800 lines, or a function over 120 lines or complexity 30, that is not
    on the list of those pending, fails; so does a pending one that grew."""
    found = measures()
    new = sorted(f"{m}:{f or '(module)'} complexity {c}, {n} lines"
                 for (m, f), (c, n) in found.items()
                 if _over((m, f), (c, n)) and (m, f) not in PENDING)
    assert not new, "over the limits (split it):\n" + "\n".join(new)
    grew = sorted(f"{m}:{f or '(module)'} {found[(m, f)]} > {was}"
                  for (m, f), was in PENDING.items()
                  if (m, f) in found and _over((m, f), found[(m, f)])
                  and (found[(m, f)][0] > max(was[0], MAX_COMPLEXITY)
                       or found[(m, f)][1] > max(was[1], MAX_FUNCTION_LINES
                                                 if f else MAX_MODULE_LINES)))
    assert not grew, "pending ones grew:\n" + "\n".join(grew)


def test_the_pending_list_names_only_what_still_exceeds():
    """A pending entry that is gone or within the limits is taken off the list."""
    found = measures()
    done = sorted(f"{m}:{f or '(module)'}" for (m, f) in PENDING
                  if (m, f) not in found or not _over((m, f), found[(m, f)]))
    assert not done, "within the limits now: remove from PENDING:\n" + "\n".join(done)
