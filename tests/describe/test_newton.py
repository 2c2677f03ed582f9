"""Newton's equations written by hand (dynsim/describe/newton.py): bad coefficients are
refused by the equation's number."""

from __future__ import annotations

import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import dynsim as ds
from dynsim.core.errors import ModelError

t = ds.t


@settings(max_examples=20, deadline=None)
@given(bad=st.sampled_from([sp.oo, -sp.oo, sp.zoo, sp.nan]),
       side=st.sampled_from(["stiffness", "damping"]))
def test_a_nonfinite_coefficient_in_an_equation_is_refused_by_number(bad, side):
    """Review F-3's class in Newton: q'' = -oo q stayed in the model as -oo*q (and a NaN
    mass folded the equation to False). Every NaN or infinity is refused, naming the
    equation (a NaN term makes SymPy decide Eq(...) = False: refused as well)."""
    q = ds.coordinates("q")
    rhs = -bad * q if side == "stiffness" else -q - bad * q.diff(t)
    with pytest.raises(ModelError, match="equation 1"):
        ds.Newton([sp.Eq(q.diff(t, 2), rhs)], [q])


def test_a_finite_newton_equation_still_builds():
    """q'' = -4 q: the oscillator's equation, rate -4 q."""
    q = ds.coordinates("q")
    ss = ds.Newton([sp.Eq(q.diff(t, 2), -4 * q)], [q]).equations().state_space()
    assert list(ss.f) == [q.diff(t), -4 * q]
