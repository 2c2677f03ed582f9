"""Every case of the bad-input catalogue gets the right answer or an error in the user's
own terms (its type and a fragment naming the user's symbol, part or option)."""

from __future__ import annotations

import importlib
import pkgutil
import re

import pytest

from tests import bad_inputs

ROWS = []
for info in sorted(pkgutil.iter_modules(bad_inputs.__path__), key=lambda m: m.name):
    ROWS.extend(importlib.import_module(f"tests.bad_inputs.{info.name}").ROWS)


def test_ids_are_unique():
    ids = [r.id for r in ROWS]
    assert len(ids) == len(set(ids)), sorted(i for i in ids if ids.count(i) > 1)


@pytest.mark.parametrize("case", ROWS, ids=[r.id for r in ROWS])
def test_case(case):
    if case.expect is None:
        result = case.run()
        assert case.check is not None, f"{case.id}: a legitimate case must check its result"
        case.check(result)
        return
    with pytest.raises(case.expect) as info:
        case.run()
    assert re.search(case.match, str(info.value)), (
        f"{case.id} ({case.what}): the message does not name what it should "
        f"({case.match!r}):\n{info.value}"
    )
