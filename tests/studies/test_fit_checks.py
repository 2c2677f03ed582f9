"""Bad input to fit (dynsim/fit.py) is refused before any run, in the user's terms: which
argument, which parameter or sample, what is wrong. (The reliability review's cases FI02-FI09
and F-5: a level outside (0, 1) gave [nan, nan] or inverted intervals; bounds (2, 1) were
reported as a bad initial guess.)"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from dynsim.core.errors import ModelError

x = sp.Symbol("x", real=True)
a = ds.parameters("a")          # declared positive
b = sp.Symbol("b", real=True)
T = np.linspace(0, 2, 21)
DATA = {"x": np.exp(-1.3 * T)}


@pytest.fixture(scope="module")
def decay():
    return ds.StateSpace([-a * x + b], [x], outputs={"y": 2 * x, "x": x})


def refused(decay, match, **kw):
    args = {"data": DATA, "t": T, "params": {a: 0.5}, "fixed": {b: 0.0}, "x0": {x: 1.0}, **kw}
    with pytest.raises(ModelError, match=match):
        ds.fit(decay, **args)


@pytest.mark.parametrize("level", [1.5, -0.2, 1.0, 0.0, 95, float("nan"), "0.95", True])
def test_a_level_outside_0_1_is_refused(decay, level):
    refused(decay, r"level must be in \(0, 1\)", level=level)


def test_bounds_with_low_above_high_are_named_as_such(decay):
    refused(decay, "the bounds of a have low 2 > high 1", bounds={a: (2, 1)})
    refused(decay, "the bounds of a have low 1 = high 1", bounds={a: (1, 1)})
    refused(decay, "bounds of a must be a pair", bounds={a: 3})
    refused(decay, "bounds of a must be a pair", bounds={a: (np.nan, 2)})
    refused(decay, "high -1, but a is declared positive", bounds={a: (-2, -1)})
    refused(decay, r"initial guess of a, 0.5, is not inside its bounds \(1, 2\)",
            bounds={a: (1, 2)})
    refused(decay, "bounds give 'b', which is not being fitted; those fitted are a",
            bounds={b: (0, 1)})


def test_bad_samples_are_named_by_argument_and_time(decay):
    refused(decay, r"data\['x'\] holds NaN or infinite values \(the first at t = 0.5\)",
            data={"x": np.where(T == 0.5, np.nan, DATA["x"])})
    refused(decay, r"data\['x'\] has shape \(7,\), but t has \(21,\)",
            data={"x": DATA["x"][:7]})
    refused(decay, r"data\['x'\] must be numbers", data={"x": ["one"] * 21})
    refused(decay, "data gives 'x' twice", data={"x": DATA["x"], x: DATA["x"]})
    refused(decay, "data gives 'w', which is not a state or output", data={"w": DATA["x"]})
    refused(decay, r"t\[2\] = 0.5 follows t\[1\] = 1", t=np.array([0, 1, 0.5, 2]),
            data={"x": np.ones(4)})
    refused(decay, r"t\[1\] is nan", t=np.array([0, np.nan, 1.0]), data={"x": np.ones(3)})
    refused(decay, "at least two", t=[0.0], data={"x": [1.0]})


def test_bad_weights_guesses_and_fixed_values_are_named(decay):
    refused(decay, "sigma of 'x' must be one positive finite number", sigma=0.0)
    refused(decay, "not an array of shape", sigma=np.ones(21))
    refused(decay, "sigma gives 'y', which has no data; the data are x", sigma={"y": 0.1})
    refused(decay, "initial guess of a must be a finite number, not nan",
            params={a: np.nan})
    refused(decay, "a is both fitted .in params. and fixed", fixed={a: 1.0, b: 0.0})
    refused(decay, "fixed gives 'c', which is not a parameter", fixed={b: 0.0, "c": 1.0})
    refused(decay, "no value for b: give each parameter that is not fitted", fixed={})


def test_an_estimate_is_found_by_the_parameters_symbol_and_name(decay):
    """FI01: x' = -a x fitted to exact samples of e^(-1.3 t) gives a = 1.3 (to 1e-8), under
    r.values[a] and r.values["a"] alike."""
    r = ds.fit(decay, DATA, T, params={a: 0.5}, fixed={b: 0.0}, x0={x: 1.0}, rtol=1e-10,
               atol=1e-12)
    assert r.values[a] == r.values["a"] and a in r.values and r.stderr[a] > 0
    assert abs(r.values[a] - 1.3) < 1e-8
    assert r.interval[a][0] < 1.3 < r.interval[a][1]
