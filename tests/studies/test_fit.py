"""Parameter estimation (dynsim/fit.py): known parameters of a damped oscillator are recovered
from noisy simulated data, inside their confidence intervals; a parameter the data cannot
determine is named, not given a finite interval."""

from __future__ import annotations

import numpy as np
import pytest

import dynsim as ds
from dynsim.core.errors import ModelError


@pytest.fixture(scope="module")
def oscillator():
    x = ds.coordinates("x")
    m, c, k = ds.parameters("m c k")
    w = x.diff(ds.t)
    ss = ds.Lagrangian(T=m * w**2 / 2, V=k * x**2 / 2, D=c * w**2 / 2).equations().state_space()
    return ss, x, m, c, k


def noisy(ss, x, params, sigma, seed, t):
    clean = ss.simulate(t[-1], x0={x: 1.0, "x_dot": 0.0}, params=params, t_eval=t,
                        rtol=1e-12, atol=1e-12)
    return clean["x"] + sigma * np.random.default_rng(seed).normal(size=t.size)


@pytest.mark.slow
def test_fit_recovers_the_damping_and_stiffness_inside_their_intervals(oscillator):
    ss, x, m, c, k = oscillator
    t = np.linspace(0, 10, 201)
    true = {c: 0.3, k: 4.0}
    inside = 0
    for seed in range(5):
        data = noisy(ss, x, {m: 1.0, **true}, 0.01, seed, t)
        r = ds.fit(ss, {"x": data}, t, params={c: 1.0, k: 2.0}, fixed={m: 1.0},
                   x0={x: 1.0, "x_dot": 0.0}, sigma=0.01)
        assert r.success and r.dof == 199
        for p, v in true.items():
            lo, hi = r.interval[p.name]
            assert abs(r.values[p.name] - v) < 4 * r.stderr[p.name]
            inside += lo <= v <= hi
        assert 0.6 < r.scale < 1.5  # chi^2/dof about 1: the sigma was the true one
    assert inside >= 8  # of 10 intervals at 95 %


@pytest.mark.slow
def test_fit_estimates_an_initial_value_and_names_what_the_data_cannot_determine(oscillator):
    """x(0) is estimated with k. With m, c and k all free, x(t) sees only c/m and k/m (x'' +
    (c/m) x' + (k/m) x = 0): scaling all three changes nothing, and fit names them."""
    ss, x, m, c, k = oscillator
    t = np.linspace(0, 10, 101)
    data = noisy(ss, x, {m: 1.0, c: 0.3, k: 4.0}, 0.01, 3, t)
    r = ds.fit(ss, {"x": data}, t, params={k: 3.0, "x0:x": 0.8}, fixed={m: 1.0, c: 0.3},
               x0={x: 1.0, "x_dot": 0.0}, sigma=0.01)
    assert abs(r.values["x0:x"] - 1.0) < 4 * r.stderr["x0:x"]
    both = ds.fit(ss, {"x": data}, t, params={k: 3.0, m: 0.8, c: 0.2},
                  x0={x: 1.0, "x_dot": 0.0}, sigma=0.01)
    assert set(both.unidentifiable) == {"m", "k", "c"}
    assert np.isinf(both.stderr["m"])


def test_bad_fit_input_is_named(oscillator):
    ss, x, m, c, k = oscillator
    t = np.linspace(0, 1, 11)
    base = dict(fixed={m: 1.0, c: 0.1}, x0={x: 1.0, "x_dot": 0.0})
    with pytest.raises(ModelError, match="'y', which is not a state or output"):
        ds.fit(ss, {"y": np.zeros(11)}, t, params={k: 1.0}, **base)
    with pytest.raises(ModelError, match=r"data\['x'\] has shape \(5,\)"):
        ds.fit(ss, {"x": np.zeros(5)}, t, params={k: 1.0}, **base)
    with pytest.raises(ModelError, match="k is declared positive; its initial guess -1"):
        ds.fit(ss, {"x": np.zeros(11)}, t, params={k: -1.0}, **base)
    with pytest.raises(ModelError, match="'kk' is not a parameter"):
        ds.fit(ss, {"x": np.zeros(11)}, t, params={"kk": 1.0}, **base)
