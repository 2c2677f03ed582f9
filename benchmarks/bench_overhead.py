"""simulate() end to end against its own compiled loop (issue 26 item 3: <= 1.1x).

The double pendulum of bench_simulate.py, 10 s with RK45 at rtol 1e-8 (652 steps, each
recorded): the best of 50 calls of ``ss.simulate`` (the wall time, all Python around the
C loop included) beside the same calls' ``stats["integration_time"]`` (the C loop with the
progress tracker and the Ctrl-C watch around it).

Run: .venv/bin/python benchmarks/bench_overhead.py
"""

from __future__ import annotations

import time

from _common import fmt, machine
from bench_simulate import double_pendulum

TARGET = 1.1


def main(calls: int = 50) -> None:
    _ex, ss, vals, x0 = double_pendulum()
    opts = dict(x0=x0, params=vals, rtol=1e-8, atol=1e-10, method="RK45")
    ss.simulate(10, **opts)  # compile (or load) once
    wall = loop = float("inf")
    for _ in range(calls):
        t0 = time.perf_counter()
        res = ss.simulate(10, **opts)
        wall = min(wall, time.perf_counter() - t0)
        loop = min(loop, res.stats["integration_time"])
    print(f"# bench_overhead.py: {machine()}, best of {calls} calls")
    print("| double pendulum, 10 s, RK45, rtol 1e-8 | time | / C loop | target |")
    print("|---|---|---|---|")
    print(f"| compiled loop (integration_time) | {fmt(loop)} | 1.00x | - |")
    print(f"| simulate() end to end | {fmt(wall)} | {wall / loop:.2f}x | <= {TARGET}x |")
    print(f"| Python around the loop | {fmt(wall - loop)} | - | - |")


if __name__ == "__main__":
    main()
