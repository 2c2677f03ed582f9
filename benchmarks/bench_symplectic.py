"""Symplectic integration (issue 14): a Kepler orbit of eccentricity 0.6 over 10^4 periods.

- dynsim Gauss-Legendre 6 (method="gauss6", 400 steps a period, compiled) and Stormer-Verlet:
  the largest energy error, at the start and at the end (bounded: no drift);
- DOP853 at rtol 1e-10: its energy error grows along the run;
- the anchor: an implicit midpoint rule written with SciPy (scipy.optimize.fsolve per step,
  the usual way without a compiled symplectic integrator), timed on 20 periods at the same
  400 steps a period and scaled per step. Target: 100x.

Run: .venv/bin/python benchmarks/bench_symplectic.py [--periods N]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from _common import fmt, machine
from scipy.optimize import fsolve

from dynsim import examples

E_EXACT = -0.5
P = 2 * np.pi


ORBIT = examples.kepler(0.6)


def model():
    return ORBIT.model, ORBIT.x0


def energy_err(r):
    return np.abs(ORBIT.energy(r) - E_EXACT)


def scipy_midpoint(z0, h, n):
    def f(z):
        x, y, px, py = z
        r3 = (x * x + y * y) ** 1.5
        return np.array([px, py, -x / r3, -y / r3])

    z = np.array(z0, dtype=float)
    for _ in range(n):
        z = fsolve(lambda w, z=z: w - z - h * f((w + z) / 2), z + h * f(z), xtol=1e-13)
    return z


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--periods", type=int, default=10_000)
    n = ap.parse_args().periods
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.2f}")
    ss, x0 = model()
    te = np.arange(0, n + 1) * P
    tail = max(1, n // 10)
    print(f"\nKepler orbit, e = 0.6, {n:,} periods; energy error |E + 1/2| at the period ends")
    print(f"{'method':<34} | {'time':>8} | {'steps':>10} | {'first 10 %':>10} | "
          f"{'last 10 %':>10}")
    print("-" * 84)
    rows = {}
    for name, kw in (("gauss6, 400 steps a period", dict(method="gauss6", step=P / 400)),
                     ("verlet, 4000 steps a period", dict(method="verlet", step=P / 4000)),
                     ("DOP853, rtol 1e-10", dict(method="DOP853", rtol=1e-10, atol=1e-12))):
        ss.simulate(P, x0=x0, **kw)  # (compile)
        t0 = time.perf_counter()
        r = ss.simulate(n * P, x0=x0, t_eval=te, max_steps=10**9, progress=False, **kw)
        el = time.perf_counter() - t0
        err = energy_err(r)
        rows[name] = (el, r.stats["steps"])
        print(f"{name:<34} | {fmt(el):>8} | {r.stats['steps']:>10,} | "
              f"{err[:tail].max():>10.1e} | {err[-tail:].max():>10.1e}")
    m = 20
    z0 = [x0[k] for k in ss.states]
    t0 = time.perf_counter()
    scipy_midpoint(z0, P / 400, 400 * m)
    per_step = (time.perf_counter() - t0) / (400 * m)
    el6, steps6 = rows["gauss6, 400 steps a period"]
    print(f"\nSciPy implicit midpoint (fsolve per step): {per_step * 1e6:.1f} us per step "
          f"(measured on {m} periods); for {steps6:,} steps {fmt(per_step * steps6)}")
    print(f"dynsim gauss6: {el6 / steps6 * 1e6:.3f} us per step: {per_step * steps6 / el6:.0f}x "
          "(target 100x; the midpoint rule is order 2, gauss6 order 6)")


if __name__ == "__main__":
    main()
