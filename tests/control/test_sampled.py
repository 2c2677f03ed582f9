"""Sampled control (dynsim.control.sampled): controllers executed exactly at t_k = k T by the
compiled simulator, checked against python-control's sampled-data loop, exact counts and
closed forms."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from dynsim import examples

control = pytest.importorskip("control")


def servo(name="plant"):
    """J theta'' + b theta' = tau (dynsim.examples.position_servo)."""
    ex = examples.position_servo(name)
    return ex.ss, ex.values


@pytest.mark.slow
@pytest.mark.parametrize("method", ["zoh", "tustin"])
def test_a_1khz_pid_loop_matches_python_controls_sampled_data_loop(method):
    """The continuous plant integrated at rtol 1e-10 with the PID discretized and held:
    at the sample instants the angle is python-control's feedback(c2d(P) c2d(C)) step
    response (the ZOH plant is exact at the samples)."""
    plant, vals = servo()
    pid = ds.PID(kp=20, ki=5, kd=2, Tf=0.01)
    loop = ds.feedback(plant, ds.Discrete(pid, 1e-3, method=method))
    T = np.arange(0, 2001) * 1e-3
    res = loop.simulate(2.0, x0={n: 0.0 for n in loop.state_names}, params=vals,
                        inputs={"r": 1.0}, rtol=1e-10, atol=1e-12, t_eval=T)
    assert res.stats["samples"] == 2000  # t = 0, 1 ms, ..., 1.999 s
    P = plant.linearize(params=vals).to_control()[0, 0]
    s = control.tf("s")
    C = 20 + 5 / s + 2 * s / (1 + 0.01 * s)
    Pd = control.c2d(control.ss(P), 1e-3, "zoh")
    Cd = control.c2d(control.ss(C), 1e-3, method)
    ref = control.step_response(control.feedback(Pd * Cd, 1), T)
    np.testing.assert_allclose(res["plant.theta"], ref.outputs, atol=1e-9)


def test_a_million_samples_fall_exactly_on_k_T():
    """A counter n <- n + 1 and a clock c <- t at T = 10 us over 10 s: exactly 10^6
    samples, the last at 999999 T to the last bit (each instant is k T, not a sum)."""
    n, c = sp.symbols("n c", real=True)
    clock = ds.discrete_update({n: n + 1, c: ds.t}, {"count": n}, [n, c], [], 1e-5,
                               name="clk")
    res = clock.simulate(10.0, x0={"n": 0.0, "c": -1.0}, t_eval=[10.0])
    assert res.stats["samples"] == 10**6
    assert res["n"][-1] == 10**6
    assert res["c"][-1] == 999999 * 1e-5


@pytest.mark.slow
def test_a_computation_delay_shifts_the_held_output_by_one_sample():
    """A proportional controller u = 2 e on e = sin(t) sampled at 0.1 s: held, u(t_k) =
    2 sin(t_k); with delay, 2 sin(t_{k-1}); quantized to 0.25, a multiple of 0.5."""
    x = sp.Symbol("x")
    src = ds.StateSpace([sp.cos(ds.t)], [x], name="src")  # x = sin(t) from x(0) = 0
    gain = ds.PID(kp=2.0, name="p")
    T = np.arange(0, 21) * 0.1 + 0.05  # mid-period: the value held over [t_k, t_k+1)
    for delay, quant in ((False, None), (True, None), (False, 0.25)):
        blk = ds.Discrete(gain, 0.1, delay=delay, quantization=quant)
        loop = ds.interconnect([src, blk], connections=[("p.e", "src.x")],
                               outputs={"u": "p.u"})
        res = loop.simulate(2.1, x0={n: 0.0 for n in loop.state_names}, rtol=1e-10,
                            atol=1e-12, t_eval=T[:-1])
        tk = np.floor(T[:-1] / 0.1 + 1e-9) * 0.1
        if delay:
            expected = np.where(tk >= 0.1, 2 * np.sin(tk - 0.1), 0.0)
        elif quant:
            expected = 2 * 0.25 * np.floor(np.sin(tk) / 0.25 + 0.5)
        else:
            expected = 2 * np.sin(tk)
        np.testing.assert_allclose(res["u"], expected, atol=1e-9)


def test_sampled_models_refuse_continuous_analyses_and_mismatched_clocks():
    plant, vals = servo()
    loop = ds.feedback(plant, ds.Discrete(ds.PID(kp=20, ki=5), 1e-3))
    with pytest.raises(ds.ModelError, match="linearize: the model holds a sampled"):
        loop.linearize(params=vals)
    with pytest.raises(ds.ModelError, match="needs a linear time-invariant model"):
        loop.simulate(1.0, x0={n: 0.0 for n in loop.state_names}, params=vals,
                      inputs={"r": 1.0}, method="expm")
    a = ds.Discrete(ds.PID(kp=1, ki=1, name="a"), 1e-3)
    b = ds.Discrete(ds.PID(kp=1, ki=1, name="b"), 2e-3)
    with pytest.raises(ds.ModelError, match="mismatched sample times: a every 0.001 s"):
        ds.interconnect([plant, a, b], connections=[("plant.tau", "a.u", "b.u"),
                                                    ("a.e", "-plant.theta"),
                                                    ("b.e", "-plant.theta")])
    with pytest.raises(ds.ModelError, match="must be linear time-invariant"):
        ds.Discrete(ds.PID(kp=1, ki=1, limits=(-1, 1), name="c"), 1e-3)
    with pytest.raises(ds.ModelError, match="dt must be a positive"):
        ds.Discrete(ds.PID(kp=1, ki=1), 0.0)
