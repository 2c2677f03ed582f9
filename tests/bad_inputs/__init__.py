"""The bad-input catalogue of the reliability review, one row per case.

Each area of the package keeps its rows in its own module (``describe.py``,
``analysis.py``, ``numeric.py``, ``simulate.py``). A row is a :class:`Case`: the review's
id, what was tried, a function that does it, and the error expected (its type and a
regular-expression fragment that names the user's symbol, part or option). Rows whose
input is legitimate give ``expect=None`` and a ``check`` that asserts the correct result.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Case:
    id: str                      # the review's case id, e.g. "A63"
    what: str                    # what the user tried, in the user's words
    run: Callable[[], object]    # does it; returns whatever check() needs
    expect: type[BaseException] | None = None   # the error type expected, or None
    match: str = ""              # regex that must appear in str(error)
    check: Callable[[object], None] | None = None  # for legitimate input: asserts the result
