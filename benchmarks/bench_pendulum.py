"""The n-link pendulum from its energies to the first simulated result (issue 10).

dynsim (ds.Lagrangian(T, V) -> equations -> state_space -> simulate, RK45, 1 s, a fresh
compile cache) against sympy.physics.mechanics' KanesMethod with pydy's cython code
generation (System.generate_ode_function(generator="cython"), then System.integrate over
the same 1 s), in the same run, for each n. Both final states are compared (the same
motion from q_i = 0.1, at rest; unit masses and lengths, g = 9.81).

Targets: n = 40 in at most 20 s end to end, derivation (equations and state space) at most
5 s, code generation plus compilation at most 10 s; ahead of KanesMethod + pydy at every n.

Usage: python benchmarks/bench_pendulum.py [n ...]   (default 10 20 30 40)
"""

from __future__ import annotations

import os
import sys
import tempfile
import time

import numpy as np
from _common import machine

os.environ.setdefault("DYNSIM_CACHE", tempfile.mkdtemp(prefix="dynsim-pendulum-"))

import dynsim as ds  # noqa: E402  (after the cache is chosen)
from tests.helpers import kane_n_link_pendulum, n_link_pendulum  # noqa: E402


def dynsim_run(n: int) -> dict:
    t0 = time.perf_counter()
    qs, ms, ls, g, T, V = n_link_pendulum(n)
    eom = ds.Lagrangian(T, V, coordinates=qs).equations()
    ss = eom.state_space()
    t1 = time.perf_counter()
    vals = {**{m: 1.0 for m in ms}, **{l: 1.0 for l in ls}, g: 9.81}
    x0 = {name: (0.1 if i < n else 0.0) for i, name in enumerate(ss.state_names)}
    res = ss.simulate(1.0, x0=x0, params=vals, method="RK45", rtol=1e-8, atol=1e-10)
    t2 = time.perf_counter()
    return {"derive": t1 - t0, "compile": res.stats["compile_time"],
            "simulate": res.stats["integration_time"], "total": t2 - t0,
            "final": np.asarray(res.states[-1])}


def pydy_run(n: int) -> dict | None:
    try:
        from pydy.system import System
    except ImportError:
        return None
    t0 = time.perf_counter()
    q, u, m, l, g, _, _, kane = kane_n_link_pendulum(n)
    t1 = time.perf_counter()
    sys_ = System(kane, constants={**{mi: 1.0 for mi in m}, **{li: 1.0 for li in l}, g: 9.81},
                  initial_conditions={**{qi: 0.1 for qi in q}, **{ui: 0.0 for ui in u}},
                  times=np.linspace(0.0, 1.0, 11))
    sys_.generate_ode_function(generator="cython")
    t2 = time.perf_counter()
    y = sys_.integrate(rtol=1e-8, atol=1e-10)
    t3 = time.perf_counter()
    return {"derive": t1 - t0, "compile": t2 - t1, "simulate": t3 - t2, "total": t3 - t0,
            "final": np.asarray(y[-1])}


def main() -> None:
    sizes = [int(a) for a in sys.argv[1:]] or [10, 20, 30, 40]
    print(f"n-link pendulum, energies to the first simulated result (1 s)   [{machine()}]")
    print(f"{'n':>3} | {'dynsim derive':>13} {'codegen+cc':>10} {'sim':>8} {'total':>7} | "
          f"{'Kane derive':>11} {'pydy cython':>11} {'odeint':>8} {'total':>7} | "
          f"{'ratio':>6} | final states differ")
    for n in sizes:
        d = dynsim_run(n)
        k = pydy_run(n)
        row = (f"{n:3d} | {d['derive']:12.2f}s {d['compile']:9.2f}s "
               f"{d['simulate'] * 1e3:6.1f}ms {d['total']:6.2f}s | ")
        if k is None:
            row += "pydy not installed (pip install -e '.[bench]')"
        else:
            # dynsim's states: angles then rates; pydy's: q then u, the same order
            diff = float(np.max(np.abs(d["final"] - k["final"])))
            row += (f"{k['derive']:10.2f}s {k['compile']:10.2f}s {k['simulate'] * 1e3:6.1f}ms "
                    f"{k['total']:6.2f}s | {k['total'] / d['total']:5.1f}x | {diff:.1e}")
        print(row, flush=True)
    print("targets: n = 40 in <= 20 s (derivation <= 5 s, code generation + compilation "
          "<= 10 s), ahead of KanesMethod + pydy at every n")


if __name__ == "__main__":
    main()
