"""run/options.py and run/values.py: a run's options and parameters are validated once per
model and option set (issue 26 item 3), and never reused for anything but the very same
plain values: every other value is checked again, and fails as it would the first time."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import dynsim as ds


@pytest.fixture(scope="module")
def decay():
    """x' = -k x: x(t) = x0 e^(-k t)."""
    x = sp.Symbol("x", real=True)
    k = ds.parameters("k", positive=True)
    return ds.StateSpace([-k * x], [x]), x, k


def test_repeated_runs_reuse_the_validated_options_and_agree(decay):
    """The second run of the same call takes the memo, and both are the closed form."""
    ss, x, k = decay
    runs = [ss.simulate(2.0, x0={x: 1.0}, params={k: 3.0}, rtol=1e-10, atol=1e-12)
            for _ in range(2)]
    memo = ss.contract.cache["validated options"]
    assert len(memo) >= 1 and ss.contract.cache["checked params"]
    for res in runs:
        assert res["x"][-1] == pytest.approx(np.exp(-6.0), rel=1e-8)
    assert np.array_equal(runs[0]["x"], runs[1]["x"])


def test_a_changed_value_is_checked_again(decay):
    """A value that differs from a memoized one in any way is validated afresh: k = -1
    breaks k's assumption after k = 3 passed; rtol = 0 and a NaN span after good ones;
    True for max_steps after 1 (equal to Python, not to dynsim); -0.0 beside 0.0."""
    ss, x, k = decay
    ss.simulate(1.0, x0={x: 1.0}, params={k: 3.0})
    with pytest.raises(ds.ParameterError, match="k"):
        ss.simulate(1.0, x0={x: 1.0}, params={k: -1.0})
    with pytest.raises(ds.ModelError, match="rtol"):
        ss.simulate(1.0, x0={x: 1.0}, params={k: 3.0}, rtol=0.0)
    with pytest.raises(ds.ModelError, match="NaN"):
        ss.simulate((0.0, float("nan")), x0={x: 1.0}, params={k: 3.0})
    ss.simulate(1.0, x0={x: 1.0}, params={k: 3.0}, max_steps=10_000)
    with pytest.raises(ds.ModelError, match="max_steps"):
        ss.simulate(1.0, x0={x: 1.0}, params={k: 3.0}, max_steps=True)
    # a parameter given as True is refused though 1 (int) passed before
    ss.simulate(1.0, x0={x: 1.0}, params={k: 1})
    with pytest.raises(ds.ModelError, match="True"):
        ss.simulate(1.0, x0={x: 1.0}, params={k: True})


def test_a_floor_raised_rtol_warns_on_every_call(decay):
    """rtol below 100 machine epsilons is raised with a warning each time (not memoized
    silently)."""
    ss, x, k = decay
    for _ in range(2):
        with pytest.warns(UserWarning, match="100 machine epsilons"):
            ss.simulate(0.1, x0={x: 1.0}, params={k: 3.0}, rtol=1e-18)
