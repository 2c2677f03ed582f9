"""One validated set of options drives simulate() and simulate_batch() alike: tolerances
(atol per state), step limits, t_eval and parameter assumptions are checked once, in the
user's terms, and a batch reports each failed member with its index and reason."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from dynsim.run.simulate import RTOL_FLOOR


@pytest.fixture(scope="module")
def two_decays():
    """x' = -x and y' = -y: two independent decays, in very different units."""
    x, y = sp.symbols("x y", real=True)
    return ds.StateSpace([-x, -y], [x, y]), x, y


@pytest.fixture(scope="module")
def lag():
    x = sp.Symbol("x", real=True)
    u = ds.inputs("u")
    a = ds.parameters("a")
    return ds.StateSpace([-a * x + u], [x], inputs=[u]), x, u, a


def test_atol_per_state_controls_each_state(two_decays):
    # y starts at 1e-9: a shared atol of 1e-6 lets its relative error be large, while
    # atol 1e-18 for y alone (a dict by state, or one per state in order) keeps it exact.
    ss, x, y = two_decays
    te = [2.0]
    exact = np.exp(-2.0) * np.array([1.0, 1e-9])
    loose = ss.simulate(2, x0={x: 1.0, y: 1e-9}, rtol=1e-8, atol=1e-6, t_eval=te)
    by_dict = ss.simulate(2, x0={x: 1.0, y: 1e-9}, rtol=1e-8, atol={y: 1e-18}, t_eval=te)
    by_list = ss.simulate(2, x0={x: 1.0, y: 1e-9}, rtol=1e-8, atol=[1e-9, 1e-18], t_eval=te)
    assert abs(loose["y"][-1] / exact[1] - 1) > 1e-6
    for res in (by_dict, by_list):
        np.testing.assert_allclose(res.states[-1], exact, rtol=1e-6)
    with pytest.raises(ds.ModelError, match=r"one per state x, y"):
        ss.simulate(2, x0={x: 1.0, y: 0.0}, atol=[1e-9])
    with pytest.raises(ds.ModelError, match=r"atol for y must be a finite positive"):
        ss.simulate(2, x0={x: 1.0, y: 0.0}, atol={y: 0.0})


def test_rtol_below_100_machine_epsilons_is_raised_with_a_warning(two_decays):
    ss, x, y = two_decays
    with pytest.warns(UserWarning, match="below 100 machine epsilons"):
        res = ss.simulate(1, x0={x: 1.0, y: 1.0}, rtol=1e-20, atol=1e-20, t_eval=[1.0])
    assert RTOL_FLOOR == pytest.approx(2.22e-14, rel=1e-2)
    np.testing.assert_allclose(res.states[-1], np.exp(-1.0), rtol=1e-12)


def test_batch_gets_every_option_of_simulate(lag):
    # The hand-over from simulate() to the batch used to drop max_step and first_step.
    ss, x, u, a = lag
    kw = dict(inputs={u: 1.0}, params={a: 2.0}, t_eval=[0.0, 0.5, 1.0], max_step=1e-2,
              first_step=1e-4, rtol=1e-9, atol=1e-12)
    one = ss.simulate(1, x0={x: 0.5}, **kw)
    batch = ss.simulate(1, x0={x: np.array([0.0, 0.5])}, **kw)
    assert (batch.stats["steps"] >= 100).all()
    assert batch.stats["steps"][1] == one.stats["steps"]
    np.testing.assert_allclose(batch["x"][1], one["x"], rtol=0, atol=1e-14)
    assert batch.status == ["ok", "ok"] and batch.failed == []


def test_t_eval_is_checked_for_batches_too(lag):
    ss, x, u, a = lag
    for bad, match in (([0.0, 0.5, 0.2], "increasing"), ([0.0, 2.0], "outside the time span"),
                       ([0.0, np.nan], r"t_eval\[1\] is NaN")):
        with pytest.raises(ds.ModelError, match=match):
            ss.simulate_batch(1, x0={x: np.array([0.0, 1.0])}, inputs={u: 0}, params={a: 1},
                              t_eval=bad)


def test_a_failing_batch_member_is_named_with_its_reason():
    # x' = a x^2 from x0 = 1 blows up at t = 1/a: member 1 (a = 1) fails, member 0 (a = 0.1)
    # does not. The batch raises, naming member 1; its result keeps every member's rows.
    x = sp.Symbol("x", real=True)
    a = ds.parameters("a")
    ss = ds.StateSpace([a * x**2], [x])
    with pytest.raises(ds.SimulationError, match=r"1 of 2 batch members failed: member 1: the "
                                                 r"step size fell .* at t = (0\.99|1\.0)") as info:
        ss.simulate(2, x0={x: 1.0}, params={a: np.array([0.1, 1.0])}, t_eval=[0.5, 2.0])
    res = info.value.result
    assert res.failed == [1] and res.status == ["ok", "step size underflow"]
    assert res.messages[0] == "" and "without bound" in res.messages[1]
    np.testing.assert_allclose(res["x"][0], 1 / (1 - 0.1 * np.array([0.5, 2.0])), rtol=1e-5)
    assert np.isnan(res["x"][1, 1])


def test_parameters_must_respect_their_declared_assumptions():
    q = ds.coordinates("q")
    k = ds.parameters("k")  # positive: SymPy turns sqrt(k**2) into k
    ss = ds.Lagrangian(q.diff(ds.t) ** 2 / 2, sp.sqrt(k**2) * q**2 / 2).equations().state_space()
    with pytest.raises(ds.ParameterError, match=r"parameter k is declared positive.*-1"):
        ss.simulate(3, x0={q: 1.0, "q_dot": 0.0}, params={k: -1.0})
    with pytest.raises(ds.ParameterError, match=r"-2 \(batch member 1\)"):
        ss.simulate(3, x0={q: 1.0, "q_dot": 0.0}, params={k: np.array([1.0, -2.0])})
    # zero, the limit of a positive value (a spring removed), is accepted
    res = ss.simulate(1, x0={q: 1.0, "q_dot": 0.0}, params={k: 0.0}, t_eval=[1.0])
    assert res["q"][-1] == pytest.approx(1.0)
    # a parameter declared real takes any sign: x' = c x with c = -1 decays
    c = ds.parameters("c", real=True)
    y = sp.Symbol("y", real=True)
    res = ds.StateSpace([c * y], [y]).simulate(1, x0={y: 1.0}, params={c: -1.0}, t_eval=[1.0])
    assert res["y"][-1] == pytest.approx(np.exp(-1.0), rel=1e-5)


def test_stats_name_the_method_from_the_registry(lag):
    ss, x, u, a = lag
    for method, name in (("rk45", "RK45"), ("dopri5", "RK45"), ("DOP853", "DOP853"),
                         ("radau", "Radau")):
        res = ss.simulate(1, x0={x: 0.0}, inputs={u: 1.0}, params={a: 1.0}, method=method)
        assert res.stats["method"] == name


def test_no_warning_for_ordinary_options(lag):
    ss, x, u, a = lag
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ss.simulate(1, x0={x: 0.0}, inputs={u: 1.0}, params={a: 1.0}, rtol=1e-12, atol=1e-14)
