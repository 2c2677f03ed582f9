"""Simulation speed: dynsim's compiled integrators beside what a user would use instead.

1. Double pendulum, 10 s, rtol 1e-8, atol 1e-10, from (pi/2, pi/2) at rest: dynsim RK45
   (the C loop alone, and simulate() end to end) against a plain hand-written Dormand-Prince
   in C with closed-form accelerations (benchmarks/ref, gcc -O2, built by this script) and
   against lambdify + numpy.linalg.solve + scipy solve_ivp RK45.
2. First result in a fresh process (import, derive, compile, simulate), with an empty and
   with a warm compile cache.
3. 1000 double pendulums with different initial angles (simulate_batch, 2 threads).
4. A stiff DC motor (L/R = 1e-6 s, J/f = 1 s, 10 s unit step): dynsim method="auto" against
   scipy solve_ivp Radau with a lambdified right-hand side and CasADi's CVODES (BDF), if
   casadi is installed (pip install casadi).

Anchors (issue 3, this kind of machine): lambdify + solve_ivp 105 ms (3794 calls), pydy
cython 18 ms, odeint + numba 3.0 ms, C Dormand-Prince 0.214 ms, numba Dormand-Prince 0.22 ms;
numba first compile 4 s cold, 0.6 s cached. Run: .venv/bin/python benchmarks/bench_simulate.py
"""

from __future__ import annotations

import ctypes
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import sympy as sp
from _common import ROOT, best_of, fmt, machine
from scipy.integrate import solve_ivp
from scipy.linalg import expm

import dynsim as ds
from dynsim.examples import dc_motor_current_speed, n_link_pendulum

HERE = Path(__file__).resolve().parent
X0 = [np.pi / 2, np.pi / 2, 0.0, 0.0]


def double_pendulum():
    ex = n_link_pendulum(2)
    ss = ex.model.equations().state_space()
    vals = {**{m: 1.0 for m in ex.m}, **{l: 1.0 for l in ex.l}, ex.g: 9.81}
    x0 = dict(zip(ss.states, X0))
    return ex, ss, vals, x0


def hand_c():
    out = Path(tempfile.mkdtemp()) / "ref.so"
    subprocess.run(["gcc", "-O2", "-shared", "-fPIC", "-o", str(out),
                    str(HERE / "ref" / "dopri5_double_pendulum.c"), "-lm"], check=True)
    lib = ctypes.CDLL(str(out))
    lib.dopri5.restype = ctypes.c_long
    lib.dopri5.argtypes = [ctypes.c_double, ctypes.POINTER(ctypes.c_double), ctypes.c_double,
                           ctypes.c_double, ctypes.POINTER(ctypes.c_long)]

    def run():
        y = np.array(X0)
        n = ctypes.c_long()
        lib.dopri5(10.0, y.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), 1e-8, 1e-10,
                   ctypes.byref(n))
        return y, n.value

    return run


def lambdify_path(ex):
    eom = ex.model.equations()
    q, qd = ex.q, [qi.diff(ds.t) for qi in ex.q]
    vals = {**{m: 1.0 for m in ex.m}, **{l: 1.0 for l in ex.l}, ex.g: 9.81}
    syms = sp.symbols("a0:4")
    rep = dict(zip([*q, *qd], syms))
    Mf = sp.lambdify(syms, eom.mass_matrix.subs(vals).xreplace(rep), "numpy")
    Ff = sp.lambdify(syms, eom.forcing.subs(vals).xreplace(rep), "numpy")

    def f(_, y):
        a = np.linalg.solve(np.asarray(Mf(*y), dtype=float),
                            np.asarray(Ff(*y), dtype=float).ravel())
        return np.concatenate([y[2:], a])

    def run():
        return solve_ivp(f, (0, 10), X0, method="RK45", rtol=1e-8, atol=1e-10)

    return run


FIRST = """
import time
t0 = time.perf_counter()
import numpy as np
import dynsim as ds
from dynsim.examples import dc_motor_current_speed, n_link_pendulum
ex = n_link_pendulum(2)
ss = ex.model.equations().state_space()
vals = {**{m: 1.0 for m in ex.m}, **{l: 1.0 for l in ex.l}, ex.g: 9.81}
res = ss.simulate(10, x0=dict(zip(ss.states, [np.pi / 2, np.pi / 2, 0, 0])), params=vals,
                  rtol=1e-8, atol=1e-10)
print(time.perf_counter() - t0, res.stats["compile_cached"])
"""


def fresh_process(cache: str) -> tuple[float, bool]:
    env = dict(os.environ, DYNSIM_CACHE=cache)
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", FIRST], env=env, capture_output=True, text=True,
                         check=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    _inner, cached = out.stdout.split()
    return wall, cached == "True"


def main() -> None:
    print(f"dynsim simulation benchmarks   [{machine()}]")
    ex, ss, vals, x0 = double_pendulum()
    opts = dict(x0=x0, params=vals, rtol=1e-8, atol=1e-10, method="RK45")
    ss.simulate(10, **opts)  # compile (or load) once
    c_run = hand_c()
    # interleaved, best of 50 each: this shared machine drifts by 1.5x over seconds
    t_wall = t_loop = t_c = float("inf")
    for _ in range(50):
        tw, res = best_of(lambda: ss.simulate(10, **opts), repeat=1)
        t_wall, t_loop = min(t_wall, tw), min(t_loop, res.stats["integration_time"])
        tc, (y_c, n_c) = best_of(c_run, repeat=1)
        t_c = min(t_c, tc)
    lam = lambdify_path(ex)
    t_lam, ref = best_of(lam, repeat=3)
    agree = np.max(np.abs(res.states[-1] - y_c))
    print("\n1. double pendulum, 10 s, RK45 (Dormand-Prince 5(4)), rtol 1e-8, atol 1e-10")
    head = f"{'path':<46} | {'time':>9} | {'rhs calls':>9} | {'vs hand C':>9} | anchor"
    print(head + "\n" + "-" * (len(head) + 10))
    rows = [
        ("hand-written C Dormand-Prince (gcc -O2)", t_c, n_c, "0.214 ms"),
        ("dynsim, compiled loop alone", t_loop, res.stats["rhs_evaluations"], "<= 2x C"),
        ("dynsim, simulate() end to end", t_wall, res.stats["rhs_evaluations"], "<= 2x C"),
        ("lambdify + linalg.solve + solve_ivp RK45", t_lam, ref.nfev, "105 ms"),
    ]
    for name, tt, calls, anchor in rows:
        print(f"{name:<46} | {fmt(tt):>9} | {calls:>9} | {tt / t_c:>8.2f}x | {anchor}")
    print(f"solve_ivp path / dynsim simulate(): {t_lam / t_wall:.0f}x (target >= 100x); "
          f"final states of dynsim and the hand C agree to {agree:.1e}")

    print("\n2. first result in a fresh process (import, derive, compile, simulate)")
    with tempfile.TemporaryDirectory() as cache:
        cold, c1 = fresh_process(cache)
        warm, c2 = fresh_process(cache)
    print(f"cold cache: {fmt(cold)} (target <= 3 s; compiled: {not c1})   "
          f"warm cache: {fmt(warm)} (target <= 1 s; loaded from cache: {c2})")
    print("anchor: numba first compile about 4 s cold, 0.6 s from its cache")

    print("\n3. 1000 double pendulums, initial angle q0 in [0.5, 2.5], 10 s, 201 output points")
    bx0 = {**x0, ex.q[0]: np.linspace(0.5, 2.5, 1000)}
    ss.simulate_batch(10, x0=bx0, params=vals, rtol=1e-8, atol=1e-10, method="RK45")
    t_b, b = best_of(lambda: ss.simulate_batch(10, x0=bx0, params=vals, rtol=1e-8, atol=1e-10,
                                               method="RK45"), repeat=3)
    print(f"simulate_batch on {os.cpu_count()} cores: {fmt(t_b)} (target <= 0.3 s), "
          f"{int(b.stats['steps'].sum())} steps in all, {b.stats['failed_members']} failures")

    print("\n4. stiff DC motor (L/R = 1e-6 s, J/f = 1 s), 10 s unit step, rtol 1e-6, atol 1e-9")
    ex_m = dc_motor_current_speed()
    mot, i, w, u, mv = ex_m.model, ex_m.i, ex_m.w, ex_m.u, ex_m.values
    mopts = dict(x0={i: 0.0, w: 0.0}, inputs={u: 1.0}, params=mv, rtol=1e-6, atol=1e-9)
    mot.simulate(10, **mopts)
    t_m, rm = best_of(lambda: mot.simulate(10, **mopts), repeat=10)
    A = np.array([[-1e6, -0.1e6], [0.1, -1.0]])
    Bv = np.array([1e6, 0.0])
    fr = sp.lambdify(sp.symbols("y0:2"), [(1 - sp.Symbol("y0") - 0.1 * sp.Symbol("y1")) / 1e-6,
                                         0.1 * sp.Symbol("y0") - sp.Symbol("y1")], "numpy")
    t_r, rr = best_of(lambda: solve_ivp(lambda _, y: fr(*y), (0, 10), [0, 0], method="Radau",
                                        rtol=1e-6, atol=1e-9), repeat=3)
    exact = np.linalg.solve(A, (expm(10 * A) - np.eye(2)) @ Bv)  # x(10) in closed form
    print(f"{'path':<46} | {'time':>9} | {'final |err|':>11} | {'vs dynsim':>9}")
    print("-" * 86)
    print(f"{'dynsim auto (picked ' + rm.stats['method'] + ')':<46} | {fmt(t_m):>9} | "
          f"{np.max(np.abs(rm.states[-1] - exact)):>11.1e} | {1.0:>8.1f}x")
    print(f"{'scipy solve_ivp Radau, lambdified rhs':<46} | {fmt(t_r):>9} | "
          f"{np.max(np.abs(rr.y[:, -1] - exact)):>11.1e} | {t_r / t_m:>8.1f}x  (target >= 20x)")
    try:
        import casadi as ca
    except ImportError:
        print("casadi not installed: pip install casadi to measure CVODES beside dynsim")
        return
    xs = ca.SX.sym("x", 2)
    us = ca.SX.sym("u")
    ode = ca.vertcat((us - xs[0] - 0.1 * xs[1]) / 1e-6, (0.1 * xs[0] - xs[1]) / 1.0)
    F = ca.integrator("F", "cvodes", {"x": xs, "p": us, "ode": ode}, 0.0, 10.0,
                      {"abstol": 1e-9, "reltol": 1e-6})
    t_cv, rc = best_of(lambda: F(x0=[0, 0], p=1.0), repeat=10)
    xf = np.array(rc["xf"]).ravel()
    print(f"{'casadi cvodes (BDF)':<46} | {fmt(t_cv):>9} | "
          f"{np.max(np.abs(xf - exact)):>11.1e} | {t_cv / t_m:>8.1f}x  "
          "(target: dynsim <= 3x cvodes)")


if __name__ == "__main__":
    main()
