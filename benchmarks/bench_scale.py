"""Scale: a chain of N masses, springs and dampers as a ds.Network, stage by stage (issue 10).

Each stage's wall time from the network to the first simulated result (equations,
state_space, C generation and compilation, a 10 s simulation with RK45; "total" is their
sum) and the linearization at rest (not in the total), for growing N,
with the growth exponent between successive sizes (target: at most 1.3 between N = 100
and 1000; N = 100 in at most 2 s and N = 1000 in at most 15 s end to end), and SciPy's
solve_ivp on the same linear system (dense and sparse Jacobian) as the anchor.

Usage: python benchmarks/bench_scale.py [N ...]   (default 10 25 50 100)
       python benchmarks/bench_scale.py --ladder [n ...]   (an RC ladder, n sections)
       python benchmarks/bench_scale.py --stiff [N ...]    (the stiff chain, Radau)
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import time

import numpy as np
import scipy.sparse as sps
from scipy.integrate import solve_ivp

from dynsim import examples


def chain_matrix(n: int, m: float, k: float, c: float):
    """x' = A x + b of examples.mass_chain(n) with F = 1 (positions, then velocities)."""
    main = np.r_[np.full(n - 1, 2.0), 1.0]
    T = sps.diags([main, -np.ones(n - 1), -np.ones(n - 1)], [0, -1, 1], format="csr")
    A = sps.bmat([[None, sps.identity(n)], [-(k / m) * T, -(c / m) * T]], format="csr")
    b = np.zeros(2 * n)
    b[-1] = 1.0 / m
    return A, b


def scipy_reference(n: int) -> tuple[float, float]:
    """SciPy's RK45 on the same chain from rest, F = 1: with a dense and a sparse A."""
    A, b = chain_matrix(n, 1.0, 100.0, 0.5)
    times = []
    for mat in (A.toarray(), A):
        t0 = time.perf_counter()
        solve_ivp(lambda t, x, mat=mat: mat @ x + b, (0, 10), np.zeros(2 * n),
                  method="RK45", rtol=1e-6, atol=1e-9)
        times.append(time.perf_counter() - t0)
    return times[0], times[1]


def stages(n: int) -> dict[str, float]:
    out = {}
    t0 = time.perf_counter()
    ex = examples.mass_chain(n)
    net, values = ex.net, ex.values
    eom = net.equations()
    out["equations"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    ss = net.state_space()
    out["state_space"] = time.perf_counter() - t1
    t1 = time.perf_counter()
    ss.linearize(x0={x: 0.0 for x in ss.state_names}, u0={ss.inputs[0]: 0.0}, params=values)
    out["linearize"] = time.perf_counter() - t1
    t2 = time.perf_counter()
    F = ss.inputs[0]
    res = ss.simulate(10.0, x0={x: 0.0 for x in ss.state_names}, params=values,
                      inputs={F: 1.0}, method="RK45")
    total_sim = time.perf_counter() - t2
    out["compile"] = res.stats.get("compile_time", float("nan"))
    out["simulate"] = res.stats["integration_time"]
    out["codegen"] = total_sim - out["compile"] - out["simulate"]
    out["total"] = time.perf_counter() - t0 - out["linearize"]  # to the first result
    del eom
    return out


def ladder_stages(n: int) -> tuple[float, float]:
    """An n-section RC ladder as a junction netlist: equations and state_space (physical
    states, the capacitor voltages) wall times."""
    net = examples.rc_ladder(n).net
    t0 = time.perf_counter()
    net.equations()
    t1 = time.perf_counter()
    ss = net.state_space()
    assert ss.state_names == [f"C{i}.v" for i in range(1, n + 1)]
    return t1 - t0, time.perf_counter() - t1


def stiff_chain(n: int) -> None:
    """The stiff chain (k = 1e4, m = 1e-3, c = 1) for 1 s with Radau: dynsim's compiled
    loop against SciPy's Radau with the exact sparse Jacobian, and the agreement."""
    ex = examples.mass_chain(n)
    ss = ex.net.state_space()
    values = {ex.m: 1e-3, ex.k: 1e4, ex.c: 1.0}
    opts = dict(x0={x: 0.0 for x in ss.state_names}, params=values,
                inputs={ex.F: 1.0}, method="Radau", rtol=1e-6, atol=1e-9)
    ss.simulate(1.0, **opts)  # compiled once
    res = ss.simulate(1.0, **opts)
    A, b = chain_matrix(n, 1e-3, 1e4, 1.0)
    t0 = time.perf_counter()
    sol = solve_ivp(lambda t, x: A @ x + b, (0, 1), np.zeros(2 * n), method="Radau", jac=A,
                    rtol=1e-6, atol=1e-9)
    wall = time.perf_counter() - t0
    ours = res.stats["integration_time"]
    print(f"stiff chain N = {n}, Radau, 1 s: dynsim loop {ours * 1e3:.1f} ms "
          f"({res.stats['steps']} steps), SciPy sparse {wall * 1e3:.1f} ms ({sol.t.size - 1} "
          f"steps): {wall / ours:.2f}x (target 10x); x{n}(1) differs by "
          f"{abs(res[f'x{n}'][-1] - sol.y[n - 1, -1]) / abs(sol.y[n - 1, -1]):.1e}")


def exact_path(n: int, stiff: bool = False) -> None:
    """The linear fast path (method="expm", no C generation or compilation) against the
    compiled RK45/Radau path and SciPy, from a formed state space to the first result, on
    the chain of n masses for 10 s (the stiff chain: 1 s), 1001 output times."""
    ex = examples.mass_chain(n)
    ss = ex.net.state_space()
    vals = {ex.m: 1e-3, ex.k: 1e4, ex.c: 1.0} if stiff else ex.values
    m, k, c = (vals[p] for p in (ex.m, ex.k, ex.c))
    t_end = 1.0 if stiff else 10.0
    te = np.linspace(0, t_end, 1001)
    opts = dict(x0={x: 0.0 for x in ss.state_names}, params=vals, inputs={ex.F: 1.0},
                t_eval=te)
    t0 = time.perf_counter()
    exact = ss.simulate(t_end, method="expm", **opts)
    t_exact = time.perf_counter() - t0
    method = "Radau" if stiff else "RK45"
    t0 = time.perf_counter()
    res = ss.simulate(t_end, method=method, **opts)  # C generation + compile + run
    t_first = time.perf_counter() - t0
    res = ss.simulate(t_end, method=method, **opts)
    t_loop = res.stats["integration_time"]
    A, b = chain_matrix(n, m, k, c)
    t0 = time.perf_counter()
    sol = solve_ivp(lambda t, x: A @ x + b, (0, t_end), np.zeros(2 * n), method=method,
                    t_eval=te, rtol=1e-6, atol=1e-9, **({"jac": A} if stiff else {}))
    t_scipy = time.perf_counter() - t0
    err = np.max(np.abs(res.states - exact.states))
    err_sp = np.max(np.abs(sol.y.T - exact.states))
    print(f"{'stiff ' if stiff else ''}chain N = {n} ({2 * n} states), {t_end:g} s: expm "
          f"{t_exact * 1e3:.0f} ms to the result (no compile) | compiled {method}: first "
          f"{t_first * 1e3:.0f} ms, loop {t_loop * 1e3:.1f} ms, max error {err:.1e} | SciPy "
          f"sparse {method} {t_scipy * 1e3:.0f} ms, max error {err_sp:.1e} | expm / SciPy "
          f"{t_scipy / t_exact:.2f}x, first result vs compiled {t_first / t_exact:.2f}x")


def star(n: int) -> None:
    """Radau on the star network (sparse LU of the Newton matrices) against SciPy's Radau
    with the exact sparse Jacobian (from LinearModel.arrays(sparse=True)), 1 s."""
    ex = examples.star_network(n)
    ss, vals, F = ex.net.state_space(), ex.values, ex.F
    x0 = {x: 0.0 for x in ss.state_names}
    opts = dict(x0=x0, params=vals, inputs={F: 1.0}, method="Radau", rtol=1e-6, atol=1e-9)
    ss.simulate(1.0, **opts)  # compiled once
    res = ss.simulate(1.0, **opts)
    lin = ss.linearize(x0=x0, u0={F: 0.0}, params=vals)
    A, B, _, _ = lin.arrays(sparse=True)
    b = B.toarray().ravel()
    t0 = time.perf_counter()
    sol = solve_ivp(lambda t, x: A @ x + b, (0, 1), np.zeros(A.shape[0]), method="Radau",
                    jac=A, rtol=1e-6, atol=1e-9)
    wall = time.perf_counter() - t0
    ours = res.stats["integration_time"]
    print(f"star N = {n} ({2 * n + 2} states), Radau, 1 s: dynsim loop {ours * 1e3:.1f} ms "
          f"({res.stats['steps']} steps), SciPy sparse {wall * 1e3:.1f} ms ({sol.t.size - 1} "
          f"steps): {wall / ours:.2f}x; the hub's final position differs by "
          f"{abs(res['hub'][-1] - sol.y[0, -1]) / abs(sol.y[0, -1]):.1e}", flush=True)


def main() -> None:
    if sys.argv[1:2] == ["--star"]:
        os.environ.setdefault("DYNSIM_CACHE", tempfile.mkdtemp(prefix="dynsim-scale-"))
        for n in [int(a) for a in sys.argv[2:]] or [100]:
            star(n)
        return
    if sys.argv[1:2] == ["--expm"]:
        os.environ.setdefault("DYNSIM_CACHE", tempfile.mkdtemp(prefix="dynsim-scale-"))
        for n in [int(a) for a in sys.argv[2:]] or [100]:
            exact_path(n)
            exact_path(n, stiff=True)
        return
    if sys.argv[1:2] == ["--stiff"]:
        for n in [int(a) for a in sys.argv[2:]] or [100]:
            stiff_chain(n)
        return
    if sys.argv[1:2] == ["--ladder"]:
        print("RC ladder of n sections as a junction netlist: wall time (s)")
        for n in [int(a) for a in sys.argv[2:]] or [25, 50, 100]:
            eq, st = ladder_stages(n)
            print(f"{n:5d} sections | equations {eq:8.3f} | state_space {st:8.3f}", flush=True)
        return
    sizes = [int(a) for a in sys.argv[1:]] or [10, 25, 50, 100]
    os.environ.setdefault("DYNSIM_CACHE", tempfile.mkdtemp(prefix="dynsim-scale-"))
    print("chain of N masses as a ds.Network: wall time per stage (s), a fresh cache")
    cols = ["equations", "state_space", "linearize", "codegen", "compile", "simulate",
            "total"]
    print(f"{'N':>5} {'states':>6} | " + " | ".join(f"{c:>11}" for c in cols)
          + " | SciPy dense / sparse")
    rows = []
    for n in sizes:
        st = stages(n)
        dense, sparse = scipy_reference(n)
        rows.append((n, st))
        print(f"{n:5d} {2 * n:6d} | " + " | ".join(f"{st[c]:11.3f}" for c in cols)
              + f" | {dense * 1e3:.1f} ms / {sparse * 1e3:.1f} ms", flush=True)
    if len(rows) > 1:
        print("growth exponents d log(time) / d log(N) between successive sizes:")
        pairs = list(zip(rows, rows[1:]))
        by_n = dict(rows)
        if 100 in by_n and 1000 in by_n and (100, 1000) not in [
                (a[0], b[0]) for a, b in pairs]:  # the span, one exponent per stage
            pairs.append(((100, by_n[100]), (1000, by_n[1000])))
        for (n0, a), (n1, b) in pairs:
            ex = [math.log(max(b[c], 1e-6) / max(a[c], 1e-6)) / math.log(n1 / n0) for c in cols]
            print(f"{n0:>5}->{n1:<5} | " + " | ".join(f"{e:11.2f}" for e in ex))
    print("targets: N = 100 in <= 2 s and N = 1000 in <= 15 s total; exponents <= 1.3")


if __name__ == "__main__":
    main()
