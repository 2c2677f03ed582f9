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


def test_at_reads_outputs_between_the_steps_and_refuses_one_too_fast_for_them():
    """Trajectory.at(t, name) is the run at any time from its dense output: x' = -x gives
    e^-t and the output x^3 e^-3t between the solver's points to the run's accuracy; an
    output sin(2000 x), which turns hundreds of times within a step, has no exact dense
    output: reading it raises DenseOutputError naming it, and the others stand."""
    from dynsim.numeric.dense import DenseOutputError
    ss = ds.StateSpace([-x], [x], outputs={"x": x, "cube": x**3, "fast": sp.sin(2000 * x)})
    r = ss.simulate(3.0, x0={x: 1.0}, rtol=1e-10, atol=1e-12)
    t = np.array([0.123, 1.0, 2.71])
    np.testing.assert_allclose(r.at(t, "x"), np.exp(-t), rtol=1e-9)
    np.testing.assert_allclose(r.at(t, "cube"), np.exp(-3 * t), rtol=1e-9)
    assert r.at(0.0, "x") == 1.0
    with pytest.raises(DenseOutputError, match="fast: the dense output over the step"):
        r.at(1.0, "fast")
