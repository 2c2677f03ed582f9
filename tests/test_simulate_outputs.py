"""Outputs are evaluated, not integrated: a value that overflows there cannot stop the run,
so it is reported (a warning naming the output), never passed on silently as inf."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

import dynsim as ds

x = sp.Symbol("x", real=True)


def test_an_overflowing_output_is_named_while_the_states_stay_right():
    ss = ds.StateSpace([-x], [x], outputs={"big": sp.exp(800 * x), "x": x})
    with pytest.warns(RuntimeWarning, match=r"output big is inf at t = 0"):
        r = ss.simulate(1.0, x0={x: 1.0}, t_eval=[0.0, 1.0], rtol=1e-10, atol=1e-12)
    assert r["x"][-1] == pytest.approx(math.exp(-1), rel=1e-8)
    assert np.isinf(r["big"][0]) and r["big"][-1] == pytest.approx(math.exp(800 * math.exp(-1)),
                                                                   rel=1e-6)


def test_finite_outputs_raise_no_warning(recwarn):
    ds.StateSpace([-x], [x], outputs={"y": 2 * x}).simulate(1.0, x0={x: 1.0})
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]
