"""Sensitivities and fitting (issue 13).

1. Forward sensitivities of the double pendulum (10 s, RK45, rtol 1e-8, atol 1e-10) to 1, 2
   and 5 parameters: the cost against one simulation (target: at most 3x) and against the
   finite differences they replace (m + 1 runs), with the agreement with central
   differences at rtol 1e-13.
2. Fitting c and k of a damped oscillator to 201 noisy samples: ds.fit (compiled
   sensitivities) against scipy.optimize.least_squares with 2-point finite differences on a
   lambdified right-hand side and solve_ivp (RK45, the same tolerances). Target: 10x.

Run: .venv/bin/python benchmarks/bench_fit.py
"""

from __future__ import annotations

import os

import numpy as np
import sympy as sp
from _common import best_of, fmt, machine
from scipy.integrate import solve_ivp
from scipy.optimize import least_squares

import dynsim as ds
from dynsim.examples import n_link_pendulum


def part1():
    print("\n1. double pendulum sensitivities, 10 s, RK45 rtol 1e-8 atol 1e-10")
    ex = n_link_pendulum(2)
    ss = ex.model.equations().state_space()
    vals = {**{m: 1.0 for m in ex.m}, **{l: 1.0 for l in ex.l}, ex.g: 9.81}
    x0 = dict(zip(ss.states, [np.pi / 2, np.pi / 2, 0.0, 0.0]))
    kw = dict(x0=x0, params=vals, rtol=1e-8, atol=1e-10, method="RK45")
    ss.simulate(10.0, **kw)
    t1, r = best_of(lambda: ss.simulate(10.0, **kw), 20)
    print(f"one simulation: {fmt(t1)}, {r.stats['steps']} steps")
    print(f"{'parameters':>10} | {'sensitivities':>13} | {'vs one run':>10} | "
          f"{'vs m+1 runs':>11} | steps | {'max |err| vs FD':>15}")
    print("-" * 82)
    te = np.linspace(0, 10, 101)
    for wrt in ([ex.l[0]], list(ex.l), [*ex.l, *ex.m, ex.g]):
        ds.sensitivities(ss, 10.0, wrt, **kw)
        t2, S = best_of(lambda wrt=wrt: ds.sensitivities(ss, 10.0, wrt, **kw), 10)
        tight = ds.sensitivities(ss, 3.0, wrt, **{**kw, "rtol": 1e-12, "atol": 1e-12},
                                 t_eval=te[te <= 3])
        err = 0.0
        for w in wrt:
            h = 1e-5
            a = ss.simulate(3.0, **{**kw, "params": {**vals, w: vals[w] + h}, "rtol": 1e-13,
                                    "atol": 1e-14}, t_eval=te[te <= 3])
            b = ss.simulate(3.0, **{**kw, "params": {**vals, w: vals[w] - h}, "rtol": 1e-13,
                                    "atol": 1e-14}, t_eval=te[te <= 3])
            for st in ss.state_names:
                fd = (a[st] - b[st]) / (2 * h)
                err = max(err, np.abs(tight.of(st, w) - fd).max() / (1 + np.abs(fd).max()))
        m = len(wrt)
        print(f"{m:>10} | {fmt(t2):>13} | {t2 / t1:>9.2f}x | {t2 / ((m + 1) * t1):>10.2f}x | "
              f"{S.trajectory.stats['steps']:>5} | {err:>15.1e}")
    print("target: at most 3x one simulation; each parameter adds a variational system of "
          "the model's size, so the ratio grows with the number of parameters")


def part2():
    print("\n2. fit c and k of m x'' + c x' + k x = 0 to 201 noisy samples (sigma 0.01)")
    x = ds.coordinates("x")
    m, c, k = ds.parameters("m c k")
    w = x.diff(ds.t)
    ss = ds.Lagrangian(T=m * w**2 / 2, V=k * x**2 / 2, D=c * w**2 / 2).equations().state_space()
    t = np.linspace(0, 10, 201)
    clean = ss.simulate(10.0, x0={x: 1.0, "x_dot": 0.0}, params={m: 1.0, c: 0.3, k: 4.0},
                        t_eval=t, rtol=1e-12, atol=1e-12)
    data = clean["x"] + 0.01 * np.random.default_rng(0).normal(size=t.size)
    opts = dict(rtol=1e-8, atol=1e-10)

    def ours():
        return ds.fit(ss, {"x": data}, t, params={c: 1.0, k: 2.0}, fixed={m: 1.0},
                      x0={x: 1.0, "x_dot": 0.0}, sigma=0.01, method="RK45", **opts)

    ours()
    t_ds, r = best_of(ours, 5)
    # the anchor: what a user writes with SciPy alone
    X, V, C, K = sp.symbols("X V C K")
    rhs = sp.lambdify((X, V, C, K), [V, -C * V - K * X], "numpy")

    def scipy_fit():
        def resid(p):
            sol = solve_ivp(lambda _, y: rhs(y[0], y[1], p[0], p[1]), (0, 10), [1.0, 0.0],
                            t_eval=t, method="RK45", **opts)
            return (sol.y[0] - data) / 0.01
        return least_squares(resid, [1.0, 2.0], jac="2-point", x_scale="jac")

    t_sp, s = best_of(scipy_fit, 3)
    print(f"{'path':<52} | {'time':>8} | {'c':>10} | {'k':>10} | runs")
    print("-" * 96)
    print(f"{'scipy least_squares, 2-point FD, lambdify + solve_ivp':<52} | {fmt(t_sp):>8} | "
          f"{s.x[0]:>10.6f} | {s.x[1]:>10.6f} | {s.nfev + 2 * s.njev}")
    print(f"{'ds.fit (compiled sensitivities)':<52} | {fmt(t_ds):>8} | {r.values['c']:>10.6f} "
          f"| {r.values['k']:>10.6f} | {r.nfev}")
    print(f"speed-up {t_sp / t_ds:.0f}x (target at least 10x); true c = 0.3, k = 4; ds.fit's "
          f"95 % intervals c {r.interval['c'][0]:.4f}..{r.interval['c'][1]:.4f}, "
          f"k {r.interval['k'][0]:.4f}..{r.interval['k'][1]:.4f}")


def main():
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.2f}")
    part1()
    part2()


if __name__ == "__main__":
    main()
