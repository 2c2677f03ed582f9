"""Radau IIA on stiff reference problems, beside SciPy's Radau and BDF and CasADi's CVODES.

Problems (Hairer & Wanner, Solving ODEs II, IV.1 and IV.10):
1. Robertson's chemical kinetics over [0, 1e11], rtol 1e-10, atol 1e-18.
2. Van der Pol, mu = 1000 in Hairer's scaled form (VDPOL): y1' = y2,
   y2' = ((1 - y1^2) y2 - y1) / eps with eps = 1/mu^2 = 1e-6, y(0) = (2, -0.66), over
   [0, 2], rtol 1e-8, atol 1e-10.
3. The stiff DC motor of dynsim.examples (L/R = 1e-6 s, J/f = 1 s), unit step over 10 s,
   rtol 1e-6, atol 1e-9.

Each path gets the same tolerances; SciPy is given the exact Jacobian (lambdified from the
same SymPy model), CVODES its own from CasADi's symbolic expression. Times are the best of
a few runs, compilation excluded (dynsim's model is compiled and cached first). Steps are
accepted steps; "vs dynsim" is the ratio of time (and of steps) over dynsim's Radau. The
final state of each is compared with dynsim's, relative to the state's size.
"""

from __future__ import annotations

import datetime

import numpy as np
import sympy as sp
from _common import best_of, fmt, machine
from scipy.integrate import solve_ivp

import dynsim as ds
from dynsim.examples import dc_motor_current_speed


def robertson():
    y1, y2, y3 = sp.symbols("y1 y2 y3", real=True)
    k1, k2, k3 = sp.Rational(4, 100), 10**4, 3 * 10**7
    rhs = [-k1 * y1 + k2 * y2 * y3, k1 * y1 - k2 * y2 * y3 - k3 * y2**2, k3 * y2**2]
    return dict(name="Robertson, t in [0, 1e11]", states=[y1, y2, y3], rhs=rhs, params={},
                inputs={}, x0=[1.0, 0.0, 0.0], T=1e11, rtol=1e-10, atol=1e-18)


def van_der_pol(mu=1000):
    y1, y2 = sp.symbols("y1 y2", real=True)
    eps = sp.Rational(1, mu**2)
    rhs = [y2, ((1 - y1**2) * y2 - y1) / eps]
    return dict(name=f"Van der Pol, mu = {mu} (scaled), t in [0, 2]", states=[y1, y2], rhs=rhs,
                params={}, inputs={}, x0=[2.0, -0.66], T=2.0, rtol=1e-8, atol=1e-10)


def dc_motor():
    ex = dc_motor_current_speed()
    vals = ex.values
    rhs = [e.subs(vals).subs(ex.u, 1.0) for e in ex.model.f]
    return dict(name="stiff DC motor (examples), 10 s step", states=[ex.i, ex.w], rhs=rhs,
                model=ex.model, params=vals, inputs={ex.u: 1.0}, x0=[0.0, 0.0], T=10.0,
                rtol=1e-6, atol=1e-9)


def run_dynsim(p):
    ss = p.get("model") or ds.StateSpace(p["rhs"], p["states"])
    x0 = dict(zip(p["states"], p["x0"]))

    def go():
        return ss.simulate(p["T"], x0=x0, inputs=p["inputs"], params=p["params"],
                           method="Radau", rtol=p["rtol"], atol=p["atol"], t_eval=[p["T"]])

    go()  # compile (cached) before timing
    t, res = best_of(go, repeat=3)
    return t, res.stats["steps"], res.states[-1]


def run_scipy(p, method):
    f = sp.lambdify([p["states"]], p["rhs"], "numpy")
    jac = sp.lambdify([p["states"]], sp.Matrix(p["rhs"]).jacobian(p["states"]), "numpy")
    t, sol = best_of(lambda: solve_ivp(lambda _, y: f(y), (0, p["T"]), p["x0"], method=method,
                                       rtol=p["rtol"], atol=p["atol"],
                                       jac=lambda _, y: jac(y)), repeat=1)
    return t, len(sol.t) - 1, sol.y[:, -1]


def run_cvodes(p):
    import casadi as ca

    xs = ca.SX.sym("x", len(p["states"]))
    ode = ca.vertcat(*[ca.SX(0) + eval_casadi(e, p["states"], xs) for e in p["rhs"]])
    F = ca.integrator("F", "cvodes", {"x": xs, "ode": ode}, 0.0, p["T"],
                      {"abstol": p["atol"], "reltol": p["rtol"], "max_num_steps": 10**7})
    t, out = best_of(lambda: F(x0=p["x0"]), repeat=3)
    return t, int(F.stats()["nsteps"]), np.array(out["xf"]).ravel()


def eval_casadi(expr, symbols, xs):
    return sp.lambdify(symbols, expr, modules=[{"sqrt": lambda v: v ** 0.5}])(*[
        xs[k] for k in range(len(symbols))])


def main() -> None:
    print(f"bench_stiff, {datetime.date.today()}, {machine()}")
    try:
        import casadi  # noqa: F401
        have_casadi = True
    except ImportError:
        have_casadi = False
        print("casadi not installed (pip install -e .[bench]): CVODES is left out")
    for p in (robertson(), van_der_pol(), dc_motor()):
        print(f"\n{p['name']}: rtol {p['rtol']:g}, atol {p['atol']:g}")
        t0, n0, x0 = run_dynsim(p)
        rows = [("dynsim Radau IIA (compiled)", t0, n0, x0)]
        rows.append(("scipy Radau, exact Jacobian", *run_scipy(p, "Radau")))
        rows.append(("scipy BDF, exact Jacobian", *run_scipy(p, "BDF")))
        if have_casadi:
            rows.append(("casadi CVODES (BDF)", *run_cvodes(p)))
        print(f"{'path':<30} | {'time':>9} | {'steps':>7} | {'time vs dynsim':>14} | "
              f"{'steps vs dynsim':>15} | {'final state vs dynsim':>21}")
        print("-" * 110)
        scale = np.abs(x0) + p["atol"]
        for name, t, n, xf in rows:
            diff = float(np.max(np.abs(xf - x0) / scale))
            print(f"{name:<30} | {fmt(t):>9} | {n:>7} | {t / t0:>13.1f}x | {n / n0:>14.2f}x | "
                  f"{diff:>21.1e}")


if __name__ == "__main__":
    main()
