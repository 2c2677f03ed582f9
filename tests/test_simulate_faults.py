"""Right-hand sides that break down (the fault runs F08 of the reliability review): every
method stops with SimulationError, keeps the trajectory so far, and names the likely cause."""

from __future__ import annotations

import pytest
import sympy as sp

import dynsim as ds

METHODS = ["RK45", "DOP853", "Radau", "auto"]
x = sp.Symbol("x", real=True)

CASES = {
    # x' = x^2 from 1: x = 1/(1 - t) blows up at t = 1
    "square": ([x**2], 1.0, r"t = (0\.99|1\.0).*grows without bound"),
    # x' = exp(x) from 0: x = -log(1 - t) blows up at t = 1 while x is still small
    "exp": ([sp.exp(x)], 0.0, r"t = (0\.99|1\.0).*grows without bound"),
    # x' = 1e308 x: the rate overflows at once
    "overflow": ([sp.Float(1e308) * x], 1.0, r"(grows without bound|NaN or Inf)"),
    # x' = -sqrt(x) - 1 reaches x < 0, where sqrt is NaN
    "sqrt": ([-sp.sqrt(x) - 1], 1.0, r"NaN or Inf"),
    # x' = sqrt(x) from x0 = -1: NaN at the start
    "nan at t0": ([sp.sqrt(x)], -1.0, r"NaN or Inf at t = 0 \(x = -1\)"),
}


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("case", list(CASES))
def test_breakdown_is_reported_with_its_cause(case, method):
    f, x0, match = CASES[case]
    with pytest.raises(ds.SimulationError, match=match) as info:
        ds.StateSpace(f, [x]).simulate(2, x0={x: x0}, method=method)
    assert len(info.value.result.t) >= 1


def test_an_infinite_jacobian_is_named_for_radau():
    # x' = cbrt(x) at x = 0: f = 0 is finite, df/dx = inf. Explicit methods stay at 0.
    ss = ds.StateSpace([sp.cbrt(x)], [x])
    assert ss.simulate(1, x0={x: 0.0}, method="RK45")["x"][-1] == 0.0
    with pytest.raises(ds.SimulationError, match=r"Jacobian .* NaN or Inf .* try method='RK45'"):
        ss.simulate(1, x0={x: 0.0}, method="Radau")


def test_a_twisting_law_zeno_stop_gives_the_hints_of_a_switching_law():
    """NS17: x'' = -2 sign(x) - sign(x') converges in finite time after infinitely many
    switchings. The Zeno stop is right; its hint is about the switching surface (the run
    is valid up to t, a smooth saturation goes on), not ds.Stop, which fits a bouncing
    ball written as an event, not a model without events or contacts."""
    xs, v = sp.symbols("xs v", real=True)
    ss = ds.StateSpace([v, -2 * sp.sign(xs) - sp.sign(v)], [xs, v])
    with pytest.raises(ds.SimulationError, match="Zeno") as info:
        ss.simulate(5, x0={xs: 1.0, v: 0.0})
    message = str(info.value)
    assert "ds.Stop" not in message
    assert "switching surface" in message and "tanh" in message
    part = info.value.result  # the state converges to the origin at the accumulation
    assert abs(part["xs"][-1]) < 1e-6 and abs(part["v"][-1]) < 1e-6
