"""First result of a new small model against one compile of a small C file (issue 26 item 1).

The case: x' = -k x, a model never compiled before (k drawn anew each time), simulated for
1 s in a fresh process with a fresh model cache in which only the shared runtime is
already built (it is built once per installation: its own cost is the third row). The
time is that of the first ``simulate()`` (code generation, compile, load, run). The
anchor, in the same run: one ``cc -O2 -c`` of a 200-line C file (benchmarks/ref/
c200_functions.c: 200 small functions of sin, cos and a division). Target: <= 0.3x.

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


def main(rounds: int = 5) -> None:
    cache = Path(tempfile.mkdtemp(prefix="dynsim-bench-first-"))
    env = {**os.environ, "DYNSIM_CACHE": str(cache), "PYTHONPATH": str(ROOT / "src")}
    try:
        t0 = time.perf_counter()
        _python(_CASE, "0.5", env=env)  # builds the shared runtime (once per installation)
        runtime_once = time.perf_counter() - t0
        rng = random.Random(2026)
        firsts, specialized, anchors = [], [], []
        for _ in range(rounds):
            anchors.append(_anchor())
            firsts.append(_python(_CASE, repr(rng.uniform(1, 2)), env=env))
            specialized.append(_python(_CASE, repr(rng.uniform(1, 2)),
                                       env={**env, "DYNSIM_BUILD": "specialized"}))
        loops = {kind: _python(_LOOP, str(ROOT / "benchmarks"),
                               env={**env, "DYNSIM_BUILD": kind})
                 for kind in ("shared", "specialized")}
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    anchor = min(anchors)
    print(f"# bench_first.py: {machine()}, best of {rounds} fresh processes")
    print("| first result of a new x' = -k x (1 s) | time | / anchor | target |")
    print("|---|---|---|---|")
    print(f"| anchor: cc -O2 -c of a 200-line C file | {fmt(anchor)} | 1.00x | - |")
    print(f"| shared runtime (default) | {fmt(min(firsts))} | {min(firsts) / anchor:.2f}x | "
          f"<= {TARGET}x |")
    print(f"| specialized unit (DYNSIM_BUILD=specialized) | {fmt(min(specialized))} | "
          f"{min(specialized) / anchor:.2f}x | - |")
    print(f"| the runtime's own build, once per installation (with the first model) | "
          f"{fmt(runtime_once)} | {runtime_once / anchor:.2f}x | - |")
    print()
    print("| double pendulum C loop, 10 s, RK45, rtol 1e-8 | time | / specialized |")
    print("|---|---|---|")
    for kind, t in loops.items():
        print(f"| {kind} | {fmt(t)} | {t / loops['specialized']:.2f}x |")


if __name__ == "__main__":
    main()
