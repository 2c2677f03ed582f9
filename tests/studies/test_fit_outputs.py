"""Fits of outputs (dynsim/fit.py): the parameters of a first-order lag driven by a step,
x' = -a x + b u, are recovered from samples of an input-driven output y = c x + d u and of
z = x (a state by another name, whose fit failed with KeyError 'z__d__a'); the data are the
closed-form step response, exact, or that response with Gaussian noise."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy import stats

import dynsim as ds

T_STEP = 0.35
TIMES = np.linspace(0, 4, 41)
x = sp.Symbol("x", real=True)
a, b, c, d = sp.symbols("a b c d", real=True)
u = ds.inputs("u")
TRUE = {a: 1.3, b: 0.7, c: 2.0, d: 0.5}
X0 = 0.4
GUESS = {a: 1.0, b: 1.0, c: 1.5, d: 0.3}


@pytest.fixture(scope="module")
def lag():
    return ds.StateSpace([-a * x + b * u], [x], inputs=[u], outputs={"y": c * x + d * u, "z": x})


def step_response(v: dict, x0: float) -> dict[str, np.ndarray]:
    """z = x and y = c x + d u at TIMES for u = step(1) at T_STEP, in closed form."""
    before = x0 * np.exp(-v[a] * TIMES)
    at_step = x0 * np.exp(-v[a] * T_STEP)
    after = v[b] / v[a] + (at_step - v[b] / v[a]) * np.exp(-v[a] * (TIMES - T_STEP))
    z = np.where(TIMES >= T_STEP, after, before)
    return {"z": z, "y": v[c] * z + v[d] * (TIMES >= T_STEP)}


def fit(lag, data, params, **options):
    return ds.fit(lag, data, TIMES, params=params, x0={x: X0},
                  inputs={u: ds.signals.step(1.0, at=T_STEP)}, **options)


def test_exact_data_of_an_input_driven_output_give_the_parameters_to_1e_9(lag):
    """a, b, c and d from y = c x + d u alone (x0 known): each to 1e-9 at rtol 1e-11."""
    r = fit(lag, {"y": step_response(TRUE, X0)["y"]}, GUESS, rtol=1e-11, atol=1e-13)
    assert r.success and not r.unidentifiable
    for p, v in TRUE.items():
        assert abs(r.values[p] - v) < 1e-9, (p, r.values[p] - v)


def test_two_outputs_fix_what_one_leaves_open(lag):
    """From y alone, y = c x + d u sees c x0 and c b but not c, b, x0 apart: fit names those
    three. With z = x beside it (the output that is a state by another name), all five are
    recovered to 1e-9."""
    data = step_response(TRUE, X0)
    five = {**GUESS, "x0:x": 0.2}
    alone = fit(lag, {"y": data["y"]}, five, rtol=1e-11, atol=1e-13)
    assert set(alone.unidentifiable) == {"b", "c", "x0:x"}
    both = fit(lag, data, five, rtol=1e-11, atol=1e-13)
    assert both.success and not both.unidentifiable
    for p, v in {**TRUE, "x0:x": X0}.items():
        assert abs(both.values[p] - v) < 1e-9, (p, both.values[p] - v)


def test_noisy_output_data_give_intervals_that_hold_the_true_values(lag):
    """y with noise of sigma 0.01, ten noise draws: the 95 % intervals hold the true values
    in about 95 % of the 40 cases (at least 34: the binomial 0.3 % tail), and
    chi^2 / dof is about 1 (the sigma was the true one)."""
    exact = step_response(TRUE, X0)["y"]
    inside = 0
    for seed in range(10):
        noise = 0.01 * np.random.default_rng(seed).normal(size=TIMES.size)
        r = fit(lag, {"y": exact + noise}, GUESS, sigma=0.01)
        assert r.success and r.dof == TIMES.size - 4
        assert 0.4 < r.scale < 1.8
        for p, v in TRUE.items():
            lo, hi = r.interval[p]
            inside += lo <= v <= hi
            assert abs(r.values[p] - v) < 4 * r.stderr[p]
    assert inside >= 34


def test_the_interval_is_the_t_quantile_times_the_standard_error(lag):
    """Its half-width at level L is t_{(1 + L)/2, dof} times the standard error, for any L in
    (0, 1); one fit's 50 % interval lies inside its 95 % one."""
    noisy = step_response(TRUE, X0)["y"] + 0.01 * np.random.default_rng(1).normal(
        size=TIMES.size)
    wide = fit(lag, {"y": noisy}, GUESS, sigma=0.01, level=0.95)
    narrow = fit(lag, {"y": noisy}, GUESS, sigma=0.01, level=0.5)
    for p in TRUE:
        for r in (wide, narrow):
            lo, hi = r.interval[p]
            q = stats.t.ppf((1 + r.level) / 2, r.dof)
            assert (hi - lo) / 2 == pytest.approx(q * r.stderr[p], rel=1e-12)
        assert wide.interval[p][0] < narrow.interval[p][0] < narrow.interval[p][1] \
            < wide.interval[p][1]
