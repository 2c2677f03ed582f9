"""First results of new models against their anchors (issue 26 item 1).

Each case runs in a fresh process with a fresh model cache that holds only the shared
runtime (built once per installation: its own cost is a row of its own), timed from the
model's construction to the first ``simulate()``'s result (code generation, compile, load
and run; ``import dynsim`` is bench_import.py's). Anchors, measured in the same run:

- x' = -k x for 1 s against one ``cc -O2 -c`` of a 200-line C file
  (benchmarks/ref/c200_functions.c: 200 small functions of sin, cos and a division);
  target <= 0.3x;
- the boost converter netlist of bench_converter.py (20 ms, 400 PWM periods) against one
  ``ngspice -b`` run of the same circuit; target <= 1x (ngspice is installed by
  ``make bench``; without it the row says so);
- the servo + PID + saturation loop of bench_control.py (10 s, RK45; the plant netlist,
  the PID with clamping, the feedback, the first simulate) against one python-control run
  of the same loop (``nlsys`` + ``interconnect`` + ``input_output_response``, built and
  run in a fresh process, imports outside the time as on our side); target <= 0.3x.

Also the C loop of both builds on the double pendulum of bench_simulate.py (10 s, RK45,
rtol 1e-8; best of 30): the shared runtime reads the sizes from the model's descriptor
and calls the model's functions through pointers, the specialized unit has both inlined.

Run: .venv/bin/python benchmarks/bench_first.py
"""

from __future__ import annotations

import os
import random
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import ROOT, fmt, machine

TARGET = 0.3
_CASE = """
import os, sys, time
import sympy as sp, dynsim as ds
x = sp.Symbol("x", real=True)
ss = ds.StateSpace([-float(sys.argv[1]) * x], [x])
t0 = time.perf_counter()
res = ss.simulate(1.0, x0={x: 1.0})
dt = time.perf_counter() - t0
k = float(sys.argv[1])
assert res.status == "ok" and abs(res.states[-1][0] - 2.718281828459045 ** -k) < 1e-5
print(dt)
"""
_BOOST = """
import sys, time
sys.path.insert(0, sys.argv[1])
import dynsim as ds
from bench_converter import D, T, T_END, dynsim_model, last_period
t0 = time.perf_counter()
ss, s, values = dynsim_model()
res = ss.simulate(T_END, x0={"L.i": 0.0, "C.v": 0.0}, rtol=1e-8, atol=1e-10, params=values,
                  inputs={s: ds.signals.pulse(1.0, period=T, duty=D)})
dt = time.perf_counter() - t0
avg, _ripple = last_period(res.t, res["out.v"])
assert res.status == "ok" and 22 < avg < 24, avg
print(dt)
"""
_SERVO = """
import sys, time
sys.path.insert(0, sys.argv[1])
import dynsim as ds
from bench_control import servo_pid
t0 = time.perf_counter()
servo, vals = servo_pid.plant()
pid = ds.PID(kp=2.0, ki=2.0, kd=0.05, Tf=1e-3, limits=(-6.0, 6.0), anti_windup="clamping")
loop = ds.feedback(servo, pid, plant_output="shaft")
res = loop.simulate(10.0, x0={n: 0.0 for n in loop.state_names}, params=vals,
                    inputs={"r": 10.0}, method="RK45")
dt = time.perf_counter() - t0
assert res.status == "ok"
print(dt)
"""
_PYTHON_CONTROL = """
import sys, time
sys.path.insert(0, sys.argv[1])
import control
import numpy as np
from bench_control import python_control_loop
t0 = time.perf_counter()
loop = python_control_loop()
out = control.input_output_response(loop, [0, 10.0], 10.0, X0=np.zeros(5),
                                    solve_ivp_method="RK45",
                                    solve_ivp_kwargs={"rtol": 1e-6, "atol": 1e-9})
print(time.perf_counter() - t0)
"""
_LOOP = """
import sys
sys.path.insert(0, sys.argv[1])
from bench_simulate import double_pendulum
_ex, ss, vals, x0 = double_pendulum()
opts = dict(x0=x0, params=vals, rtol=1e-8, atol=1e-10, method="RK45")
ss.simulate(10, **opts)
print(min(ss.simulate(10, **opts).stats["integration_time"] for _ in range(30)))
"""


def _python(code: str, *args: str, env: dict) -> float:
    out = subprocess.run([sys.executable, "-c", code, *args], env=env, check=True,
                         capture_output=True, text=True)
    return float(out.stdout.split()[-1])


def _anchor() -> float:
    cc = os.environ.get("CC", "cc")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        subprocess.run([cc, "-O2", "-c", str(ROOT / "benchmarks/ref/c200_functions.c"), "-o",
                        str(Path(tmp) / "a.o")], check=True)
        return time.perf_counter() - t0


def _fresh(installed: Path, env: dict, **extra) -> dict:
    """An environment whose model cache holds only the installed runtime."""
    cache = Path(tempfile.mkdtemp(prefix="dynsim-bench-first-"))
    for f in installed.glob("runtime_*"):
        shutil.copy2(f, cache / f.name)
    return {**env, "DYNSIM_CACHE": str(cache), **extra}


def _ngspice() -> float | None:
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_converter import ngspice

    out = ngspice()
    return None if out is None else out[0]


def _row(label: str, t: float | None, anchor: float | None, target: str) -> str:
    if t is None or anchor is None:
        return f"| {label} | {fmt(t)} | - | {target} |"
    return f"| {label} | {fmt(t)} | {t / anchor:.2f}x | {target} |"


def main(rounds: int = 5) -> None:
    installed = Path(tempfile.mkdtemp(prefix="dynsim-bench-runtime-"))
    bench = str(ROOT / "benchmarks")
    env = {**os.environ, "DYNSIM_CACHE": str(installed), "PYTHONPATH": str(ROOT / "src")}
    envs = []
    try:
        t0 = time.perf_counter()
        _python(_CASE, "0.5", env=env)  # builds the shared runtime (once per installation)
        runtime_once = time.perf_counter() - t0
        rng = random.Random(2026)
        rows = {k: [] for k in ("cc", "new", "specialized", "boost", "ngspice", "servo",
                                "python-control")}
        for _ in range(rounds):
            rows["cc"].append(_anchor())
            envs += [_fresh(installed, env) for _ in range(4)]
            rows["new"].append(_python(_CASE, repr(rng.uniform(1, 2)), env=envs[-4]))
            rows["specialized"].append(_python(_CASE, repr(rng.uniform(1, 2)),
                                               env={**envs[-3], "DYNSIM_BUILD": "specialized"}))
            rows["boost"].append(_python(_BOOST, bench, env=envs[-2]))
            ng = _ngspice()
            if ng is not None:
                rows["ngspice"].append(ng)
            rows["servo"].append(_python(_SERVO, bench, env=envs[-1]))
            rows["python-control"].append(_python(_PYTHON_CONTROL, bench, env=env))
        loops = {kind: _python(_LOOP, bench, env={**env, "DYNSIM_BUILD": kind})
                 for kind in ("shared", "specialized")}
    finally:
        for e in [env, *envs]:
            shutil.rmtree(e["DYNSIM_CACHE"], ignore_errors=True)
    best = {k: (min(v) if v else None) for k, v in rows.items()}
    print(f"# bench_first.py: {machine()}, best of {rounds} fresh processes")
    print("| first result (fresh process, new model) | time | / its anchor | target |")
    print("|---|---|---|---|")
    print(_row("anchor: cc -O2 -c of a 200-line C file", best["cc"], best["cc"], "-"))
    print(_row("x' = -k x, 1 s: shared runtime (default)", best["new"], best["cc"],
               f"<= {TARGET}x"))
    print(_row("x' = -k x: specialized unit (DYNSIM_BUILD=specialized)", best["specialized"],
               best["cc"], "-"))
    print(_row("the runtime's own build, once per installation (with the first model)",
               runtime_once, best["cc"], "-"))
    ng = best["ngspice"]
    print(_row("anchor: one ngspice -b run of the boost converter, 20 ms" if ng else
               "anchor: ngspice not installed (make bench installs it)", ng, ng, "-"))
    print(_row("boost converter netlist, 20 ms: netlist, state space, first simulate",
               best["boost"], ng, "<= 1x"))
    pc = best["python-control"]
    print(_row("anchor: one python-control run of the servo loop, 10 s", pc, pc, "-"))
    print(_row("servo + PID + saturation loop, 10 s: build, first simulate", best["servo"], pc,
               "<= 0.3x"))
    print()
    print("| double pendulum C loop, 10 s, RK45, rtol 1e-8 | time | / specialized |")
    print("|---|---|---|")
    for kind, t in loops.items():
        print(f"| {kind} | {fmt(t)} | {t / loops['specialized']:.2f}x |")


if __name__ == "__main__":
    main()
