"""method="auto" (the default) against the two methods it chooses between, and DOP853.

For each problem and rtol (1e-6, 1e-10): the time of one simulate() call (compiled model
cached, the smallest of several rounds in which the methods take turns, so that the
machine's load hits them alike: 5 rounds or more, up to 40, until each method has run for
0.5 s), its accepted steps and its error at the end, and the
ratio auto / min(RK45, Radau) - the figure issue 24 asks to keep below 1.2 - beside
auto / min(RK45, DOP853, Radau). An explicit run that needs more than 200,000 steps is
stopped and shown as "-" (a stiff problem: hopeless for it).

Problems (Hairer & Wanner, Solving ODEs II; the Bari test set): ROBER (t in [0, 1e11]),
HIRES, OREGO, VDPOL (mu = 1000, scaled), BRUSS 1D with 250 grid points (500 states,
band Jacobian), and a non-stiff one, the Kepler orbit with eccentricity 0.5 over 10
periods. The error is the largest component error relative to max(|ref_i|, floor) with the
reference at the end from Radau at rtol 1e-13 (Kepler: the closed form; ROBER: the test
set's published solution).

    python benchmarks/bench_auto.py [rounds]
"""

from __future__ import annotations

import datetime
import sys
import time

import numpy as np
import sympy as sp
from _common import machine

import dynsim as ds

EXPLICIT_CAP = 200_000


def rober():
    y = sp.symbols("y1:4", real=True)
    k1, k2, k3 = sp.Rational(4, 100), 10**4, 3 * 10**7
    rhs = [-k1 * y[0] + k2 * y[1] * y[2], k1 * y[0] - k2 * y[1] * y[2] - k3 * y[1] ** 2,
           k3 * y[1] ** 2]
    return dict(name="ROBER", states=list(y), rhs=rhs, x0=[1.0, 0.0, 0.0], T=1e11,
                atol=lambda r: 1e-8 * r, floor=1e-12,
                ref=[0.2083340149701255e-07, 0.8333360770334713e-13, 0.9999999791665050e+00])


def hires():
    y = sp.symbols("y1:9", real=True)
    F = sp.Float
    rhs = [
        F("-1.71") * y[0] + F("0.43") * y[1] + F("8.32") * y[2] + F("0.0007"),
        F("1.71") * y[0] - F("8.75") * y[1],
        F("-10.03") * y[2] + F("0.43") * y[3] + F("0.035") * y[4],
        F("8.32") * y[1] + F("1.71") * y[2] - F("1.12") * y[3],
        F("-1.745") * y[4] + F("0.43") * y[5] + F("0.43") * y[6],
        -280 * y[5] * y[7] + F("0.69") * y[3] + F("1.71") * y[4] - F("0.43") * y[5]
        + F("0.69") * y[6],
        280 * y[5] * y[7] - F("1.81") * y[6],
        -280 * y[5] * y[7] + F("1.81") * y[6],
    ]
    return dict(name="HIRES", states=list(y), rhs=rhs, x0=[1.0, 0, 0, 0, 0, 0, 0, 0.0057],
                T=321.8122, atol=lambda r: 1e-4 * r, floor=1e-6)


def orego():
    y = sp.symbols("y1:4", real=True)
    F = sp.Float
    rhs = [F("77.27") * (y[1] + y[0] * (1 - F("8.375e-6") * y[0] - y[1])),
           (y[2] - (1 + y[0]) * y[1]) / F("77.27"),
           F("0.161") * (y[0] - y[2])]
    return dict(name="OREGO", states=list(y), rhs=rhs, x0=[1.0, 2.0, 3.0], T=360.0,
                atol=lambda r: 1e-4 * r, floor=1.0)


def vdpol():
    y = sp.symbols("y1:3", real=True)
    eps = sp.Rational(1, 10**6)
    rhs = [y[1], ((1 - y[0] ** 2) * y[1] - y[0]) / eps]
    return dict(name="VDPOL mu=1000", states=list(y), rhs=rhs, x0=[2.0, -0.66], T=2.0,
                atol=lambda r: r, floor=1.0)


def kepler(e=0.5, periods=10):
    q1, q2, p1, p2 = sp.symbols("q1 q2 p1 p2", real=True)
    r3 = (q1**2 + q2**2) ** sp.Rational(3, 2)
    T = 2 * np.pi * periods  # the period is 2 pi (a = 1, GM = 1): back at the start
    x0 = [1 - e, 0.0, 0.0, float(np.sqrt((1 + e) / (1 - e)))]
    return dict(name="Kepler e=0.5 (non-stiff)", states=[q1, q2, p1, p2],
                rhs=[p1, p2, -q1 / r3, -q2 / r3], x0=x0, T=T, atol=lambda r: r,
                floor=1.0, ref=x0)


def bruss(N=250):
    u = sp.symbols(f"u1:{N + 1}", real=True)
    v = sp.symbols(f"v1:{N + 1}", real=True)
    c = sp.Rational(1, 50) * (N + 1) ** 2
    states, rhs = [], []
    for i in range(N):
        ul = u[i - 1] if i > 0 else 1
        ur = u[i + 1] if i < N - 1 else 1
        vl = v[i - 1] if i > 0 else 3
        vr = v[i + 1] if i < N - 1 else 3
        states += [u[i], v[i]]
        rhs += [1 + u[i] ** 2 * v[i] - 4 * u[i] + c * (ul - 2 * u[i] + ur),
                3 * u[i] - u[i] ** 2 * v[i] + c * (vl - 2 * v[i] + vr)]
    xg = np.arange(1, N + 1) / (N + 1)
    x0 = np.empty(2 * N)
    x0[0::2] = 1 + np.sin(2 * np.pi * xg)
    x0[1::2] = 3.0
    return dict(name=f"BRUSS 1D, {2 * N} states (band)", states=states, rhs=rhs,
                x0=list(x0), T=10.0, atol=lambda r: 1e-4 * r, floor=1e-2)


METHODS = ("auto", "RK45", "DOP853", "Radau")


def run(ss, p, method, rtol, max_steps=1_000_000):
    x0 = dict(zip(p["states"], p["x0"]))
    t = time.perf_counter()
    try:
        r = ss.simulate(p["T"], x0=x0, method=method, rtol=rtol, atol=p["atol"](rtol),
                        t_eval=[p["T"]], progress=False, max_steps=max_steps)
    except ds.SimulationError:
        return None
    return time.perf_counter() - t, r


def main(rounds: int = 5) -> None:
    print(f"# method='auto' against RK45, DOP853 and Radau ({datetime.date.today()}, "
          f"{machine()}; best of >= {rounds} interleaved rounds)")
    for make in (rober, hires, orego, vdpol, kepler, bruss):
        p = make()
        ss = ds.StateSpace(p["rhs"], p["states"])
        if "ref" in p:
            ref = np.asarray(p["ref"], dtype=float)
        else:
            ref = run(ss, p, "Radau", 1e-13)[1]
            ref = np.array([ref[str(s)][-1] for s in p["states"]])
        print(f"\n## {p['name']}\n")
        print("| rtol | method | time | steps | error | auto / min(RK45, Radau) "
              "| auto / min(all) |")
        print("|---|---|---|---|---|---|---|")
        for rtol in (1e-6, 1e-10):
            best = dict.fromkeys(METHODS, np.inf)
            spent = dict.fromkeys(METHODS, 0.0)
            out = {}
            alive = set(METHODS)
            # at least `rounds` rounds, more (up to 8x) while a method has run for less than
            # 0.5 s in all: the minimum of a millisecond run needs many tries on a busy machine
            for k in range(8 * rounds):
                if k >= rounds and all(spent[m] >= 0.5 for m in alive):
                    break
                for m in METHODS:
                    if m not in alive:
                        continue
                    got = run(ss, p, m, rtol, EXPLICIT_CAP if m in ("RK45", "DOP853")
                              else 1_000_000)
                    if got is None:
                        alive.discard(m)  # over the cap: a stiff problem, not retried
                        continue
                    best[m] = min(best[m], got[0])
                    spent[m] += got[0]
                    out[m] = got[1]
            for m in METHODS:
                if m not in out:
                    print(f"| {rtol:g} | {m} | - | > {EXPLICIT_CAP:,} | - | | |")
                    continue
                r = out[m]
                y = np.array([r[str(s)][-1] for s in p["states"]])
                err = float(np.max(np.abs(y - ref) / np.maximum(np.abs(ref), p["floor"])))
                used = ""
                if m == "auto":
                    used = " (" + ", ".join(f"{n} from {t:.3g}" for t, n
                                            in r.stats["methods"][:6])
                    used += ", ...)" if len(r.stats["methods"]) > 6 else ")"
                r1 = r2 = ""
                if m == "auto":
                    r1 = f"{best['auto'] / min(best['RK45'], best['Radau']):.2f}"
                    r2 = f"{best['auto'] / min(best[k] for k in METHODS[1:]):.2f}"
                print(f"| {rtol:g} | {m}{used} | {best[m] * 1e3:.2f} ms | {r.stats['steps']} "
                      f"| {err:.1e} | {r1} | {r2} |")
        sys.stdout.flush()


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
