"""Right-hand sides that break down (the fault runs F08 of the reliability review): every
method stops with SimulationError, keeps the trajectory so far, and names the likely cause."""

from __future__ import annotations

import pytest
import sympy as sp

import dynsim as ds
from tests.helpers import METHODS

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


_SIGINT_SCRIPT = r"""
import os, signal, threading, time
import sympy as sp, dynsim as ds
x = sp.Symbol("x", real=True)
ss = ds.StateSpace([sp.sin(ds.t) * 1e-3 - 1e-9 * x], [x])
ss.simulate(1.0, x0={x: 1}, max_step=1e-3)  # compile before the clock starts
LONG = dict(x0={x: 1}, max_step=1e-3, max_steps=10**11, t_eval=[0.0, 1e5], progress=False)

def kill_soon():
    threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT)).start()

# 1. the run on the main thread, SIGINT from a thread of this process (review A57d)
kill_soon()
t0 = time.time()
try:
    ss.simulate(1e5, **LONG)
    print("main: finished")
except ds.SimulationError as e:
    print("main: interrupted", round(time.time() - t0, 1), e.result.t[-1] < 1e5)

# 2. the run on a worker thread: the main thread gets the KeyboardInterrupt
out = {}
def work():
    try:
        ss.simulate(1e5, **LONG)
        out["r"] = "finished"
    except ds.SimulationError as e:
        out["r"] = "interrupted" if "interrupted (Ctrl-C)" in str(e) else str(e)
th = threading.Thread(target=work)
t0 = time.time()
th.start()
kill_soon()
try:
    while th.is_alive():
        time.sleep(0.05)
except KeyboardInterrupt:
    while "r" not in out:
        time.sleep(0.05)
print("worker:", out["r"], round(time.time() - t0, 1))
"""


@pytest.mark.slow
def test_sigint_from_inside_the_process_stops_runs_on_any_thread():
    """Review F-8 (A57d): a SIGINT sent by the process itself (threading.Timer +
    os.kill) stops a long compiled run on the main thread, and one on a worker thread
    (whose thread can never run Python's signal handler), each with the run so far
    (SimulationError 'interrupted'), well before the 1e5 s run (~80 s of work) ends."""
    import os
    import subprocess
    import sys

    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [os.path.join(os.path.dirname(__file__), "..", "..", "src"), env.get("PYTHONPATH", "")])
    out = subprocess.run([sys.executable, "-c", _SIGINT_SCRIPT], capture_output=True,
                         text=True, timeout=120, env=env).stdout.split("\n")
    main = next(line for line in out if line.startswith("main:")).split()
    worker = next(line for line in out if line.startswith("worker:")).split()
    assert main[1] == "interrupted" and main[3] == "True" and float(main[2]) < 20
    assert worker[1] == "interrupted" and float(worker[2]) < 20
