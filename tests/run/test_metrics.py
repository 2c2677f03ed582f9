"""Figures read off a run (dynsim/metrics.py, Trajectory.step_info and Trajectory.at on
dynsim/dense.py) are as exact as the run: an underdamped second-order step response
x'' + 2 zeta wn x' + wn^2 x = wn^2 u, u = 1, has closed forms for every figure, and at
rtol 1e-10 each figure agrees with its closed form to 1e-8, with no t_eval or a coarse one
(read off the solver's output points, the rise time was 1.4 % off and the peak time 0.3 %)."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import sympy as sp
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

import dynsim as ds
from dynsim.core.errors import ModelError
from dynsim.numeric.dense import DenseOutputError

M = ds.metrics
RUN = dict(rtol=1e-10, atol=1e-12)


@pytest.fixture(scope="module")
def plant():
    """One compiled model for every example: the parameters wn and zeta are run-time."""
    x, v = sp.symbols("x v")
    wn, zeta = ds.parameters("wn zeta", positive=True)
    u = ds.inputs("u")
    ss = ds.StateSpace([v, wn**2 * (u - x) - 2 * zeta * wn * v], [x, v], inputs=[u],
                       outputs={"y": x, "y_sq": x**2})
    return ss, x, v, wn, zeta, u


def closed_form(w: float, z: float) -> dict:
    """The step response's figures from y(t) = 1 - e^(-z w t) sin(wd t + phi) / sqrt(1 - z^2)
    (phi = acos z): peak 1 + Mp at tp = pi / wd with Mp = e^(-z pi / sqrt(1 - z^2)); the
    rise and settling times are roots of y itself (brentq to 1e-15)."""
    wd, phi = w * np.sqrt(1 - z**2), np.arccos(z)

    def y(t):
        return 1 - np.exp(-z * w * t) / np.sqrt(1 - z**2) * np.sin(wd * t + phi)

    tp, mp = np.pi / wd, np.exp(-z * np.pi / np.sqrt(1 - z**2))
    t10 = brentq(lambda t: y(t) - 0.1, 0, tp, xtol=1e-15)
    t90 = brentq(lambda t: y(t) - 0.9, 0, tp, xtol=1e-15)
    t_end = 32 / (z * w)  # e^-32: settled to rounding
    grid = np.linspace(0, t_end, 200001)
    k = np.flatnonzero(np.abs(y(grid) - 1) >= 0.02)[-1]
    ts = brentq(lambda t: abs(y(t) - 1) - 0.02, grid[k], grid[k + 1], xtol=1e-15)
    return {"Peak": 1 + mp, "PeakTime": tp, "Overshoot": 100 * mp, "RiseTime": t90 - t10,
            "SettlingTime": ts, "SteadyStateValue": y(t_end), "t_end": t_end, "y": y,
            "SettlingMin": min(0.9, 1 - mp**2), "Integral": t_end - 2 * z / w}


def run(plant, w, z, t_eval=None, x0=0.0, method="auto"):
    ss, x, v, wn, zeta, u = plant
    ref = closed_form(w, z)
    grid = None if t_eval is None else np.linspace(0, ref["t_end"], t_eval)
    res = ss.simulate(ref["t_end"], x0={x: x0, v: 0.0}, inputs={u: 1.0},
                      params={wn: w, zeta: z}, t_eval=grid, method=method, **RUN)
    return res, ref


@settings(max_examples=12, deadline=None)
@given(w=st.floats(0.5, 4.0), z=st.floats(0.1, 0.8), t_eval=st.sampled_from([None, 11, 2]),
       method=st.sampled_from(["auto", "Radau"]))
# (CI's draw: the peak time off by 1.2e-8 when found from the derivative of x's quartic
# interpolant; the root of the model's own rate x' = v puts it within 6e-10)
@example(w=3.0, z=0.5703125, t_eval=None, method="auto")
def test_step_info_and_metrics_equal_the_closed_forms(plant, w, z, t_eval, method):
    """peak, peak time, overshoot, rise time, settling time, final value and integral of the
    step response: each equal to its closed form to 1e-8 (relative), whatever the output
    points (the solver's steps, 11 or just 2 times) and the method (Dormand-Prince's
    quartic interpolant, Radau's collocation polynomial). The peak time is as exact as the
    run's own rate: within twice the time the run's error in v = y' at the true peak
    takes to close at the curvature y'' = -wn^2 Mp there."""
    res, ref = run(plant, w, z, t_eval, method=method)
    info = res.step_info("y")
    tp = ref["PeakTime"]
    v_err = abs(float(res.at(tp, "v")))  # the run's own error in y' at the peak
    own = 2 * v_err / (w**2 * (ref["Peak"] - 1)) + 4e-15 * tp
    assert abs(info["PeakTime"] - tp) <= own
    assert abs(M.peak_time("y")(res) - tp) <= own
    for key in ("Peak", "PeakTime", "Overshoot", "RiseTime", "SettlingTime",
                "SteadyStateValue", "SettlingMin"):
        assert info[key] == pytest.approx(ref[key], rel=1e-8), key
    assert info["SettlingMax"] == pytest.approx(ref["Peak"], rel=1e-8)
    # (from rest, y = wn^2 t^2 / 2 + ...: the interpolant's rounding near t = 0 may dip
    # below 0 by parts in 1e-22, a percentage of rounding size)
    assert info["InitialValue"] == 0.0 and info["Undershoot"] == pytest.approx(0.0, abs=1e-12)
    metric = {"Peak": M.peak("y"), "PeakTime": M.peak_time("y"), "Overshoot": M.overshoot("y"),
              "RiseTime": M.rise_time("y"), "SettlingTime": M.settling_time("y"),
              "SteadyStateValue": M.final("y"), "Integral": M.integral("y")}
    for key, m in metric.items():
        assert m(res) == pytest.approx(ref[key], rel=1e-8), key


def test_the_reviewers_rise_time_error_is_gone(plant):
    """The reviewers' case: rtol 1e-10, no t_eval. The solver's points alone put the rise
    time and peak time off by parts in a thousand; the figures read off the dense output
    agree with the closed forms to 1e-9."""
    control = pytest.importorskip("control")
    res, ref = run(plant, 2.0, 0.3)
    from_points = control.step_info(res["y"], timepts=res.t, final_output=res["y"][-1])
    assert abs(from_points["RiseTime"] / ref["RiseTime"] - 1) > 1e-3  # (what it was)
    info = res.step_info("y")
    assert info["RiseTime"] == pytest.approx(ref["RiseTime"], rel=1e-9)
    assert info["PeakTime"] == pytest.approx(ref["PeakTime"], rel=1e-9)
    assert info["Peak"] == pytest.approx(ref["Peak"], rel=1e-9)


def test_step_info_levels_are_absolute_and_times_count_from_the_step(plant):
    """A step from the level 0.3 (python-control's convention, review S7): InitialValue,
    SteadyStateValue, Peak and SettlingMin/Max are levels of y itself; the overshoot is a
    percentage of the step 0.7; times count from t_step."""
    w, z = 2.0, 0.3
    res, ref = run(plant, w, z, x0=0.3)
    info = res.step_info("y")
    d = 0.7
    assert info["InitialValue"] == 0.3
    assert info["SteadyStateValue"] == pytest.approx(1.0, abs=1e-10)
    assert info["Peak"] == pytest.approx(0.3 + d * ref["Peak"], rel=1e-9)
    assert info["SettlingMax"] == pytest.approx(info["Peak"], rel=1e-12)
    assert info["SettlingMin"] == pytest.approx(0.3 + d * ref["SettlingMin"], rel=1e-9)
    assert info["Overshoot"] == pytest.approx(ref["Overshoot"], rel=1e-8)
    assert info["PeakTime"] == pytest.approx(ref["PeakTime"], rel=1e-8)
    # from a step at t = 1 s on, its times count from 1 s (the response is the same one)
    later = res.step_info("y", t_step=1.0)
    y1 = ref["y"](1.0) * d + 0.3
    assert later["InitialValue"] == pytest.approx(y1, rel=1e-9)
    assert later["PeakTime"] == pytest.approx(ref["PeakTime"] - 1.0, rel=1e-8)


def test_step_info_from_rest_is_python_controls(plant):
    """From rest at 0 every figure is python-control's step_info on a fine grid of the
    closed form: its times within one grid step, its levels to the grid's O(dt^2)."""
    control = pytest.importorskip("control")
    res, ref = run(plant, 1.5, 0.4, t_eval=5)
    t = np.linspace(0, ref["t_end"], 400001)
    theirs = control.step_info(ref["y"](t), timepts=t)
    ours = res.step_info("y")
    dt = t[1] - t[0]
    for key, value in theirs.items():
        # (SettlingMin is the sample after the 90 % crossing: off by the slope times dt)
        tol = (1.01 * dt if "Time" in key else 2 * 1.5 * dt if key == "SettlingMin"
               else 1e-7 * max(1.0, abs(value)))
        assert ours[key] == pytest.approx(value, abs=tol), key


def test_at_evaluates_the_run_at_any_time_from_its_dense_output(plant):
    """res.at(t, name): the solver's interpolant at any times (review S8), to the run's
    accuracy against the closed form; a number for a number, a dict of every variable
    without a name; outputs too (y_sq = y^2); outside the span a clear error."""
    res, ref = run(plant, 2.0, 0.3, t_eval=3)
    t = np.array([0.01, 0.37, 1.0, 2.5, 7.3])
    np.testing.assert_allclose(res.at(t, "y"), ref["y"](t), rtol=0, atol=1e-10)
    np.testing.assert_allclose(res.at(t, "y_sq"), ref["y"](t) ** 2, rtol=0, atol=1e-10)
    assert isinstance(res.at(1.0, "y"), float)
    assert res.at(res.t[-1], "x") == res["x"][-1]  # at a point, the point itself
    every = res.at(1.0)
    assert set(every) == {"x", "v", "y", "y_sq", "u"} and every["u"] == 1.0
    with pytest.raises(ModelError, match="outside the run's span"):
        res.at(-1.0, "y")


def test_a_run_without_dense_output_refuses_its_figures(plant):
    """An unpickled result (its rerun is not kept) has only its points: step_info and the
    metrics raise DenseOutputError instead of reading figures off them."""
    res, _ = run(plant, 2.0, 0.3, t_eval=101)
    back = pickle.loads(pickle.dumps(res))
    with pytest.raises(DenseOutputError, match="no dense output"):
        back.step_info("y")
    with pytest.raises(DenseOutputError, match="no dense output"):
        M.peak("y")(back)
    with pytest.raises(ModelError, match="takes a Trajectory"):
        M.peak("y")(np.zeros(3))


def test_a_sweeps_peak_metrics_equal_the_closed_forms(plant):
    """ds.sweep's built-in metrics come from each member's dense output: the peak, peak
    time and overshoot of three dampings equal the closed forms to 1e-8 (the sweep's grid
    had put the peak 0.1 % off)."""
    pytest.importorskip("xarray")
    ss, x, v, wn, zeta, u = plant
    zs = [0.15, 0.4, 0.7]
    t_end = closed_form(2.0, 0.15)["t_end"]
    res = ds.sweep(ss, params={wn: 2.0, zeta: zs}, x0={x: 0.0, v: 0.0}, inputs={u: 1.0},
                   t_end=t_end, metrics=[M.peak("y"), M.peak_time("y"), M.overshoot("y")],
                   quiet=True, **RUN)
    for i, z in enumerate(zs):
        ref = closed_form(2.0, z)
        assert res.peak_y.values[i] == pytest.approx(ref["Peak"], rel=1e-8)
        assert res.peak_time_y.values[i] == pytest.approx(ref["PeakTime"], rel=1e-8)
        assert res.overshoot_y.values[i] == pytest.approx(ref["Overshoot"], rel=1e-8)


def test_a_batch_member_has_the_dense_output_of_its_own_run(plant):
    """simulate_batch(...).member(b) reads its figures off its own run, rerun alone."""
    ss, x, v, wn, zeta, u = plant
    zs = np.array([0.2, 0.5])
    batch = ss.simulate_batch(20.0, x0={x: 0.0, v: 0.0}, inputs={u: 1.0},
                              params={wn: 2.0, zeta: zs}, **RUN)
    for b, z in enumerate(zs):
        assert batch.member(b).step_info("y", final=1.0)["PeakTime"] == pytest.approx(
            closed_form(2.0, z)["PeakTime"], rel=1e-8)


def test_metric_names_of_dotted_signals_are_identifiers():
    """Review F20 / GN08: a built-in metric of a network signal 'th.v' is named final_th_v
    in a sweep (it was refused as 'final_th.v'), label= names it otherwise, and two metrics
    of one name are refused."""
    pytest.importorskip("xarray")
    Rm, Lm, Km, J, f = ds.parameters("R_m L_m K_m J f")
    um = ds.inputs("u_m")
    net = ds.Network("dc").add(
        ds.VoltageSource(um, "a", name="V"),
        ds.DCMachine(R=Rm, L=Lm, Km=Km, Kb=Km, p="a", shaft="th", name="M"),
        ds.Inertia(J, "th"), ds.RotationalDamper(f, "th"))
    ss = net.state_space(states=["M.i", "th.v"], outputs=["th.v"])
    kw = dict(params={Rm: 2.0, Lm: 0.5, Km: 0.1, J: 0.02, f: [0.1, 0.2]}, inputs={um: 12.0},
              x0={"M.i": 0.0, "th.v": 0.0}, t_end=1.0, quiet=True)
    res = ds.sweep(ss, metrics=[M.final("th.v"), M.peak("th.v", label="top_speed")], **kw)
    direct = ss.simulate(1.0, x0=kw["x0"], inputs=kw["inputs"],
                         params={**kw["params"], f: 0.2})
    assert res.final_th_v.values[1] == pytest.approx(direct["th.v"][-1], rel=1e-5)
    assert res.top_speed.values[1] >= res.final_th_v.values[1]
    with pytest.raises(ModelError, match="both named"):
        ds.sweep(ss, metrics=[M.final("th.v"), M.final("th_v")], **kw)
    with pytest.raises(ModelError, match="identifier"):
        M.final("th.v", label="th.v")


def test_the_dense_output_takes_both_sides_of_an_event_and_stops_with_a_terminal_one(plant):
    """A reset event (v := 0 at t = 0.5) ends a step: at its time the run is the state
    after it, just before it the state before; a terminal event at x = 0.9 ends the run,
    whose final value (read at the event, with t_eval ending earlier) is 0.9."""
    ss, x, v, wn, zeta, u = plant
    events = [ds.Event(ds.t - 0.5, direction=1, reset={v: 0.0}),
              ds.Event(x - 0.9, direction=1, terminal=True)]
    kw = dict(x0={x: 0.0, v: 0.0}, inputs={u: 1.0}, params={wn: 2.0, zeta: 0.3},
              events=events, **RUN)
    res = ss.simulate(10.0, **kw)
    hit = [e for e in res.events if e.after["v"] == 0.0]
    assert len(hit) == 1 and hit[0].before["v"] > 0
    t_e = hit[0].t
    assert t_e == pytest.approx(0.5, abs=1e-12) and res.at(t_e, "v") == 0.0
    assert res.at(t_e, "x") == hit[0].after["x"] == hit[0].before["x"]
    assert res.at(t_e - 1e-9, "v") == pytest.approx(hit[0].before["v"], rel=1e-6)
    coarse = ss.simulate(10.0, t_eval=[0.0, t_e / 2], **kw)
    assert M.final("x")(coarse) == pytest.approx(0.9, abs=1e-12)
    assert M.final("x")(res) == res["x"][-1]


def test_an_input_driven_outputs_extremum_is_the_root_of_its_rate():
    """x' = -a x + sin(w t) from rest, e = x - sin(w t) / 4 (an output holding the input):
    its largest value and when it is reached, from the root of its rate along the flow
    (dh/dx f + dh/du u', u' by differences within the input's segment), agree with the
    closed form x(t) = (a sin wt - w cos wt + w e^(-a t)) / (a^2 + w^2) to 1e-10, for the
    explicit methods' interpolants and Radau's alike."""
    x = sp.symbols("x")
    a = ds.parameters("a", positive=True)
    u = ds.inputs("u")
    w, A = 3.0, 2.0
    ss = ds.StateSpace([-a * x + u], [x], inputs=[u], outputs={"e": x - u / 4})

    def xc(t):
        return (A * np.sin(w * t) - w * np.cos(w * t) + w * np.exp(-A * t)) / (A**2 + w**2)

    def e(t):
        return xc(t) - np.sin(w * t) / 4

    def de(t):
        return -A * xc(t) + np.sin(w * t) - w * np.cos(w * t) / 4

    grid = np.linspace(0.01, 6, 6001)
    roots = np.array([brentq(de, grid[i], grid[i + 1], xtol=1e-15)
                      for i in range(grid.size - 1) if de(grid[i]) * de(grid[i + 1]) < 0])
    t_max = roots[np.argmax(e(roots))]
    for method in ("auto", "Radau"):
        res = ss.simulate(6.0, x0={x: 0.0}, inputs={u: ds.signals.sine(1.0, w / (2 * np.pi))},
                          params={a: A}, method=method, **RUN)
        dense = res.dense()
        assert "e" in dense.rates  # (the model gave the output's rate)
        t_found, e_found = dense.extremum("e", 1.0)
        assert t_found == pytest.approx(t_max, abs=1e-10), method
        assert e_found == pytest.approx(e(t_max), abs=1e-10), method
