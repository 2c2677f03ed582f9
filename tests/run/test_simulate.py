"""Simulation against closed forms, SciPy at tight tolerance, and conservation laws."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.linalg import expm

import dynsim as ds
from dynsim.examples import dc_motor_current_speed, pendulum
from tests.helpers import n_link_pendulum

t = ds.t
METHODS = ["RK45", "DOP853", "Radau"]


def lag():
    x = sp.Symbol("x", real=True)
    tau, K = ds.parameters("tau K")
    u = ds.inputs("u")
    return ds.StateSpace([(K * u - x) / tau], [x], inputs=[u]), x, tau, K, u


def oscillator():
    x = ds.coordinates("x")
    M, B, K = ds.parameters("M B K")
    F = ds.inputs("F")
    ss = ds.Lagrangian(M * x.diff(t) ** 2 / 2, K * x**2 / 2, B * x.diff(t) ** 2 / 2,
                       forces={x: F}).equations().state_space()
    return ss, x, M, B, K, F


@pytest.mark.parametrize("method", METHODS)
def test_damped_oscillator_matches_closed_form(method):
    ss, x, M, B, K, F = oscillator()
    wn, zeta = 2.0, 0.1
    vals = {M: 1.0, K: wn**2, B: 2 * zeta * wn}
    te = np.linspace(0, 10, 101)
    res = ss.simulate(10, x0={x: 1.0, x.diff(t): 0.0}, inputs={F: 0}, params=vals,
                      rtol=1e-10, atol=1e-12, method=method, t_eval=te)
    wd = wn * np.sqrt(1 - zeta**2)
    exact = np.exp(-zeta * wn * te) * (np.cos(wd * te) + zeta * wn / wd * np.sin(wd * te))
    np.testing.assert_allclose(res["x"], exact, atol=1e-8)


@pytest.mark.parametrize("method", METHODS)
def test_first_order_lag_step_and_ramp_responses(method):
    ss, x, tau, K, u = lag()
    vals = {tau: 0.5, K: 2.0}
    res = ss.simulate(5, x0={x: 0.0}, inputs={u: ds.signals.step(1.0, at=1.0)}, params=vals,
                      rtol=1e-10, atol=1e-12, method=method)
    assert 1.0 in res.t  # the integrator stopped exactly at the step
    exact = np.where(res.t >= 1.0, 2.0 * (1 - np.exp(-(res.t - 1.0) / 0.5)), 0.0)
    np.testing.assert_allclose(res["x"], exact, atol=1e-8)
    ramp = ss.simulate(5, x0={x: 0.0}, inputs={u: ds.signals.ramp(3.0)}, params=vals,
                       rtol=1e-10, atol=1e-12, method=method)
    tt = ramp.t
    exact = 2.0 * 3.0 * (tt - 0.5 + 0.5 * np.exp(-tt / 0.5))
    np.testing.assert_allclose(ramp["x"], exact, atol=1e-8)


@pytest.mark.parametrize("method", METHODS)
def test_each_method_against_scipy_dop853_at_tight_tolerance(method):
    ex = pendulum()
    ss = ex.model.equations().state_space()
    vals = ex.values

    def f(_, y):
        th, w = y
        return [w, (0.3 - vals[ex.c] * w - vals[ex.m] * vals[ex.g] * vals[ex.l] * np.sin(th))
                / (vals[ex.m] * vals[ex.l] ** 2)]

    ref = solve_ivp(f, (0, 5), [1.0, 0.0], method="DOP853", rtol=1e-13, atol=1e-13)
    rtol = 1e-8
    res = ss.simulate(5, x0={ex.theta: 1.0, "theta_dot": 0.0}, inputs={ex.tau: 0.3},
                      params=vals, rtol=rtol, atol=1e-10, method=method)
    err = np.abs(res.states[-1] - ref.y[:, -1]) / (1e-10 + rtol * np.abs(ref.y[:, -1]))
    assert np.max(err) < 50  # within a small multiple of the requested tolerance
    assert res.stats["method"] == method


def test_frictionless_double_pendulum_conserves_energy():
    qs, ms, ls, g, T, V = n_link_pendulum(2)
    eom = ds.Lagrangian(T, V).equations()
    ss = eom.state_space(outputs={"E": eom.energy()})
    vals = {ms[0]: 1.0, ms[1]: 1.0, ls[0]: 1.0, ls[1]: 1.0, g: 9.81}
    res = ss.simulate(10, x0={qs[0]: 2.0, qs[1]: 1.0, "q0_dot": 0, "q1_dot": 0},
                      params=vals, rtol=1e-10, atol=1e-12, method="DOP853")
    E = res["E"]
    assert np.max(np.abs(E - E[0])) / abs(E[0]) < 1e-8


def test_bouncing_ball_event_times_and_zeno():
    h = ds.coordinates("h")
    g, e = ds.parameters("g e")
    ss = ds.Newton([h.diff(t, 2) + g], [h]).equations().state_space()
    hd = h.diff(t)
    bounce = ds.Event(h, direction=-1, reset={hd: -e * hd}, name="impact")
    res = ss.simulate(3.5, x0={h: 1.0, hd: 0.0}, params={g: 9.81, e: 0.8}, events=[bounce],
                      rtol=1e-10, atol=1e-12)
    times = [ev.t for ev in res.events]
    v, exact = np.sqrt(2 * 9.81), [np.sqrt(2 / 9.81)]
    for _ in range(len(times) - 1):
        v *= 0.8
        exact.append(exact[-1] + 2 * v / 9.81)
    assert len(times) >= 6
    np.testing.assert_allclose(times, exact, atol=1e-9)
    ev = res.events[0]
    assert ev.name == "impact" and ev.before["h_dot"] == pytest.approx(-np.sqrt(2 * 9.81))
    assert ev.after["h_dot"] == pytest.approx(0.8 * np.sqrt(2 * 9.81))
    # The ball comes to rest after infinitely many bounces: a clear stop, not a hang.
    t_rest = exact[0] + 2 * np.sqrt(2 * 9.81) * 0.8 / (9.81 * 0.2)
    with pytest.raises(ds.SimulationError, match="Zeno") as info:
        ss.simulate(10, x0={h: 1.0, hd: 0.0}, params={g: 9.81, e: 0.8}, events=[bounce])
    partial = info.value.result
    assert partial.t[-1] == pytest.approx(t_rest, rel=1e-3)
    assert len(partial.events) > 30


def test_terminal_event_stops_the_run():
    ss, x, tau, K, u = lag()
    stop = ds.Event(x - 1.0, direction=1, terminal=True)
    res = ss.simulate(10, x0={x: 0.0}, inputs={u: 1.0}, params={tau: 1.0, K: 2.0},
                      events=[stop], rtol=1e-10, atol=1e-12)
    assert res.status == "terminal event"
    assert res.t[-1] == pytest.approx(np.log(2.0), abs=1e-9)  # 2(1 - e^-t) = 1


def test_square_wave_with_1000_edges_is_hit_exactly():
    ss, x, tau, K, u = lag()
    period, T_end, tau_v = 0.02, 10.0, 0.05
    sig = ds.signals.pulse(1.0, period=period, duty=0.5)
    res = ss.simulate(T_end, x0={x: 0.0}, inputs={u: sig}, params={tau: tau_v, K: 1.0},
                      rtol=1e-10, atol=1e-12)
    edges = np.array(sig.breakpoints(0.0, T_end))
    assert edges.size == 999  # 1000 edges in [0, 10): the one at t = 0 starts the run
    assert np.all(np.isin(edges, res.t))
    # exact: exponential approach to 1 (on) or 0 (off) within each half period
    xv, exact_at_edges = 0.0, []
    for k in range(edges.size):
        on = k % 2 == 0
        target = 1.0 if on else 0.0
        xv = target + (xv - target) * np.exp(-(period / 2) / tau_v)
        exact_at_edges.append(xv)
    got = res["x"][np.searchsorted(res.t, edges)]
    np.testing.assert_allclose(got, exact_at_edges, atol=1e-9)


def test_stiff_dc_motor_auto_picks_radau_and_matches_exact_solution():
    ex = dc_motor_current_speed()  # L/R = 1e-6 s, J/f = 1 s
    ss, i, w, u, vals = ex.model, ex.i, ex.w, ex.u, ex.values
    te = np.linspace(0, 10, 11)
    res = ss.simulate(10, x0={i: 0, w: 0}, inputs={u: 1.0}, params=vals, t_eval=te,
                      rtol=1e-8, atol=1e-10)
    assert res.stats["method"] == "Radau"
    A = np.array([[-1e6, -0.1e6], [0.1, -1.0]])
    B = np.array([1e6, 0.0])
    exact = np.array([np.linalg.solve(A, (expm(A * tk) - np.eye(2)) @ B) for tk in te])
    np.testing.assert_allclose(res.states, exact, rtol=1e-6, atol=1e-9)


def test_coulomb_friction_amplitude_falls_by_4Fc_over_K_per_cycle():
    x = ds.coordinates("x")
    M, K, Fc = ds.parameters("M K F_c")
    ss = ds.Newton([M * x.diff(t, 2) + K * x + Fc * sp.sign(x.diff(t))], [x]).equations()\
        .state_space()
    res = ss.simulate(15, x0={x: 1.0, x.diff(t): 0.0}, params={M: 1.0, K: 1.0, Fc: 0.05},
                      rtol=1e-10, atol=1e-12)
    turning = [s.before["x"] for s in res.switches]  # the velocity changes sign there
    expected = [(-1) ** (k + 1) * (1.0 - 2 * 0.05 * (k + 1)) for k in range(len(turning))]
    assert len(turning) >= 4
    np.testing.assert_allclose(turning, expected, atol=1e-8)


def test_failure_returns_the_trajectory_computed_so_far():
    x = sp.Symbol("x", real=True)
    ss = ds.StateSpace([x**2], [x])  # x = 1/(1 - t) blows up at t = 1
    with pytest.raises(ds.SimulationError, match=r"t = (0\.99|1\.00).*without bound") as info:
        ss.simulate(2, x0={x: 1.0}, rtol=1e-8, atol=1e-10)
    part = info.value.result
    assert part.t[-1] > 0.99 and part.status != "ok"
    early = part.t < 0.9
    assert early.sum() > 10
    np.testing.assert_allclose(part["x"][early], 1 / (1 - part.t[early]), rtol=1e-6)


@pytest.mark.slow
def test_inputs_from_python_callable_and_table_match_compiled_signals():
    ss, x, tau, K, u = lag()
    vals = {tau: 0.3, K: 1.0}
    te = np.linspace(0, 3, 31)
    a = ss.simulate(3, x0={x: 0.0}, inputs={u: ds.signals.sine(1.0, frequency=0.5)},
                    params=vals, t_eval=te, rtol=1e-10, atol=1e-12)
    b = ss.simulate(3, x0={x: 0.0}, inputs={u: lambda s: np.sin(np.pi * s)}, params=vals,
                    t_eval=te, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(a["x"], b["x"], atol=1e-9)
    knots = np.linspace(0, 3, 7)
    c = ss.simulate(3, x0={x: 0.0}, inputs={u: ds.signals.table(knots, knots**2)},
                    params=vals, rtol=1e-10, atol=1e-12)
    assert np.all(np.isin(knots[1:-1], c.t))
    np.testing.assert_allclose(c["u"], np.interp(c.t, knots, knots**2), atol=1e-12)


def test_signal_algebra():
    s = 2 * ds.signals.step(1.0, at=1.0) + ds.signals.ramp(0.5) - 1
    tt = np.array([0.0, 0.5, 1.0, 2.0])
    np.testing.assert_allclose(s(tt), [-1.0, -0.75, 1.5, 2.0])
    assert s.breakpoints(0, 3) == [1.0]


def test_batch_equals_individual_runs():
    qs, ms, ls, g, T, V = n_link_pendulum(2)
    ss = ds.Lagrangian(T, V).equations().state_space()
    vals = {ms[0]: 1.0, ms[1]: 1.0, ls[0]: 1.0, ls[1]: 1.0, g: 9.81}
    angles = np.linspace(0.1, 1.0, 8)
    te = np.linspace(0, 2, 21)
    batch = ss.simulate_batch(2, x0={qs[0]: angles, qs[1]: 0.0, "q0_dot": 0.0, "q1_dot": 0.0},
                              params={**vals, ms[1]: np.linspace(1, 2, 8)}, t_eval=te,
                              rtol=1e-9, atol=1e-11)
    assert batch["q0"].shape == (8, 21)
    for k in (0, 5):
        one = ss.simulate(2, x0={qs[0]: angles[k], qs[1]: 0.0, "q0_dot": 0, "q1_dot": 0},
                          params={**vals, ms[1]: np.linspace(1, 2, 8)[k]}, t_eval=te,
                          rtol=1e-9, atol=1e-11)
        np.testing.assert_allclose(batch["q0"][k], one["q0"], rtol=0, atol=1e-12)


def test_result_lookup_outputs_inputs_and_tables():
    ex = pendulum()
    ss = ex.model.equations().state_space(outputs={"height": -ex.l * sp.cos(ex.theta)})
    res = ss.simulate(2, x0={ex.theta: 1.0, "theta_dot": 0.0},
                      inputs={ex.tau: ds.signals.step(0.1, at=0.5)}, params=ex.values,
                      t_eval=np.linspace(0, 2, 5))
    np.testing.assert_allclose(res[ex.theta], res["theta"])
    np.testing.assert_allclose(res["height"], -0.5 * np.cos(res["theta"]))
    np.testing.assert_allclose(res["tau"], [0, 0.1, 0.1, 0.1, 0.1])
    np.testing.assert_allclose(res[ex.tau], res["tau"])
    df = res.to_pandas()
    assert list(df.columns) == ["theta", "theta_dot", "height", "tau"]
    with pytest.raises(KeyError, match="'phi' is not a state, output or input"):
        res["phi"]
    assert set(res.stats) >= {"steps", "rejected_steps", "rhs_evaluations",
                              "jacobian_evaluations", "compile_time", "integration_time"}


def test_plots_are_drawn():
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    ex = pendulum()
    ss = ex.model.equations().state_space()
    res = ss.simulate(1, x0={ex.theta: 1.0, "theta_dot": 0.0}, inputs={ex.tau: 0},
                      params=ex.values)
    fig = res.plot()
    assert [a.get_ylabel() for a in fig.axes] == ["theta", "theta_dot"]
    fig2 = res.plot(phase=(ex.theta, "theta_dot"))
    assert fig2.axes[0].get_xlabel() == "theta"


def test_simulation_input_errors_name_the_culprit():
    ex = pendulum()
    ss = ex.model.equations().state_space()
    with pytest.raises(ds.ModelError, match="no initial value for state.*theta_dot"):
        ss.simulate(1, x0={ex.theta: 1.0}, inputs={ex.tau: 0}, params=ex.values)
    with pytest.raises(ds.ParameterError, match="parameter.*g"):
        ss.simulate(1, x0={ex.theta: 1.0, "theta_dot": 0}, inputs={ex.tau: 0},
                    params={ex.m: 1, ex.l: 1, ex.c: 0})
    with pytest.raises(ds.ModelError, match="no signal for tau"):
        ss.simulate(1, x0={ex.theta: 1.0, "theta_dot": 0}, params=ex.values)
    with pytest.raises(ds.ModelError, match="method 'euler'"):
        ss.simulate(1, x0={ex.theta: 1.0, "theta_dot": 0}, inputs={ex.tau: 0},
                    params=ex.values, method="euler")


def test_saturation_switches_exactly_where_the_limit_is_left():
    x = sp.Symbol("x", real=True)
    k = ds.parameters("k")
    ss = ds.StateSpace([-sp.Min(sp.Max(k * x, -1), 1)], [x])  # a saturated proportional law
    te = np.array([0.0, 2.0, 4.5, 5.0, 6.0])
    res = ss.simulate(6, x0={x: 5.0}, params={k: 2.0}, t_eval=te, rtol=1e-10, atol=1e-12)
    # x' = -1 while k x > 1 (until x = 0.5 at t = 4.5), then x' = -2 x
    exact = np.where(te <= 4.5, 5.0 - te, 0.5 * np.exp(-2.0 * (te - 4.5)))
    np.testing.assert_allclose(res["x"], exact, atol=1e-9)
    assert res.switches and res.switches[0].t == pytest.approx(4.5, abs=1e-9)


@pytest.mark.slow
def test_parameter_substitution_gives_a_model_that_compiles_afresh():
    ss, x, tau, K, u = lag()
    a = ss.simulate(1, x0={x: 0.0}, inputs={u: 1.0}, params={tau: 1.0, K: 1.0})
    fixed = ss.subs({K: 3.0})
    b = fixed.simulate(1, x0={x: 0.0}, inputs={u: 1.0}, params={tau: 1.0})
    assert b["x"][-1] == pytest.approx(3 * a["x"][-1], rel=1e-6)


def test_nan_from_the_model_stops_with_a_hint_and_keeps_the_trajectory():
    x = sp.Symbol("x", real=True)
    ss = ds.StateSpace([sp.sqrt(1 - ds.t)], [x])  # undefined past t = 1
    with pytest.raises(ds.SimulationError, match=r"t = (0\.99|1\b).*NaN or Inf") as info:
        ss.simulate(2, x0={x: 0.0}, rtol=1e-8, atol=1e-10)
    part = info.value.result
    early = part.t < 0.9
    np.testing.assert_allclose(part["x"][early], (2 / 3) * (1 - (1 - part.t[early]) ** 1.5),
                               atol=1e-7)


def test_auto_hands_over_to_radau_when_the_problem_turns_stiff():
    x = sp.Symbol("x", real=True)
    # not stiff at t = 0 (rate 1), stiff later (rate 1 + 1e4 t^2): the explicit method
    # must notice on the way and hand over
    ss = ds.StateSpace([-(1 + 10**4 * ds.t**2) * (x - sp.cos(ds.t))], [x])
    res = ss.simulate(10, x0={x: 2.0}, rtol=1e-8, atol=1e-10, method="auto",
                      t_eval=np.linspace(0, 10, 11))
    assert "switched_to_radau_at" in res.stats and res.stats["method"] == "Radau"
    ref = solve_ivp(lambda s, y: -(1 + 1e4 * s**2) * (y - np.cos(s)), (0, 10), [2.0],
                    method="Radau", rtol=1e-12, atol=1e-14, t_eval=np.linspace(0, 10, 11))
    np.testing.assert_allclose(res["x"], ref.y[0], atol=1e-6)
    assert res.stats["steps"] < 5000
    with pytest.raises(ds.SimulationError, match="max_steps"):  # what staying explicit costs
        ss.simulate(10, x0={x: 2.0}, rtol=1e-8, atol=1e-10, method="RK45", max_steps=100_000)


def test_pwm_input_switches_the_active_branch_at_each_edge():
    # an idealised switching stage: the inductor current ramps up with the switch closed
    # (u > 1/2) and down with it open; the input's edges move the switching surface
    i_L = sp.Symbol("i_L", real=True)
    u = ds.inputs("u")
    ss = ds.StateSpace([sp.Piecewise((1, u > sp.Rational(1, 2)), (-1, True))], [i_L], inputs=[u])
    te = np.linspace(0, 2, 17)
    res = ss.simulate(2, x0={i_L: 0.0}, inputs={u: ds.signals.pulse(1.0, period=0.5, duty=0.5)},
                      t_eval=te, rtol=1e-10, atol=1e-12)
    phase = np.mod(te, 0.5)
    exact = np.where(phase < 0.25, phase, 0.5 - phase)  # a triangle wave
    np.testing.assert_allclose(res["i_L"], exact, atol=1e-9)


def test_simulate_with_arrays_runs_a_batch():
    ss, x, tau, K, u = lag()
    res = ss.simulate(1, x0={x: np.array([0.0, 1.0, 2.0])}, inputs={u: 1.0},
                      params={tau: 0.5, K: 1.0}, t_eval=[0.0, 1.0])
    assert res["x"].shape == (3, 2)
    np.testing.assert_allclose(res["x"][:, 1], 1 + (np.array([0, 1, 2]) - 1) * np.exp(-2),
                               atol=1e-6)
