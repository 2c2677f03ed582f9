"""The model files' expression parser (dynsim.core.expressions) reads the notes' notation and
nothing else: hostile text never executes, never hangs, and always fails with a position."""

from __future__ import annotations

import time

import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dynsim as ds
from dynsim.core.expressions import ExpressionError, Where, parse


def names():
    th = ds.coordinates("theta")
    m, l, g = ds.parameters("m l g")
    return {"theta": th, "m": m, "l": l, "g": g, "tau": ds.inputs("tau")}, th, m, l, g


def test_the_notes_notation_parses_to_the_same_expression():
    ns, th, m, l, g = names()
    T = parse("m*l**2*theta'**2/2", ns)
    assert T == m * l**2 * th.diff(ds.t) ** 2 / 2
    assert parse("-m*g*l*cos(theta) + theta''", ns) == -m * g * l * sp.cos(th) + th.diff(ds.t, 2)
    assert parse(2.5, ns) == sp.Float(2.5)


@pytest.mark.parametrize("text,fragment", [
    ("__import__('os').system('true')", "not allowed"),
    ("theta.__class__", "Attribute is not allowed"),
    ("open('/etc/passwd')", "a string is not allowed"),
    ("open(m)", "open is not a function"),
    ("exec(m)", "exec is not a function"),
    ("(lambda: 1)()", "not a function"),
    ("[x for x in ()]", "ListComp is not allowed"),
    ("'text'", "a string is not allowed"),
    ("9**9**9**9", "exponent"),
    ("2**100000", "exponent"),
    ("1" + "0" * 60, "digits"),
    ("-(" * 200 + "1" + ")" * 200, "nest"),
    ("(" * 5000 + "1" + ")" * 5000, "cannot read"),
    ("m +", "cannot read"),
    ("x'", "not a coordinate"),
    ("q", "q is not declared"),
])
def test_hostile_or_wrong_text_is_refused_with_a_position(text, fragment):
    ns = names()[0]
    with pytest.raises(ExpressionError, match=fragment) as info:
        parse(text, ns, Where("model.toml", "lagrangian.T", 7, 5))
    assert str(info.value).startswith("model.toml:7:")


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.text(alphabet="mglthea_()*/+-.'0123456789 ,:[]{}=\"", max_size=60))
def test_random_text_parses_or_fails_cleanly_and_fast(text):
    ns = names()[0]
    t0 = time.perf_counter()
    try:
        out = parse(text, ns)
        assert isinstance(out, sp.Basic)
    except ExpressionError as exc:
        assert str(exc)
    assert time.perf_counter() - t0 < 2.0
