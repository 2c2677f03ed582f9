"""Deriving M and F of the n-link planar pendulum: dynsim against sympy.physics.mechanics.

Prints, for each n, the time dynsim takes through its public API (ds.Lagrangian(T, V)
.equations(), with M and F formed in SymEngine; and again including their SymPy form),
beside KanesMethod and LagrangesMethod measured in the same run, and the anchors of the
issue. Every n also checks that the accelerations agree with Kane's at random points.

Run: .venv/bin/python benchmarks/bench_derive.py [--full]   (--full adds LagrangesMethod
at n = 10, about 15 s, and Kane at n = 20)
"""

from __future__ import annotations

import sys

import numpy as np
import symengine as se
import sympy as sp
import sympy.physics.mechanics as me
from _common import best_of, fmt, machine

import dynsim as ds
from tests.helpers import kane_n_link_pendulum, n_link_pendulum

ANCHORS = {10: "Lagrange 13.6 s, Kane 0.92 s, bare SymEngine 0.014 s"}
TARGETS = {10: 0.1, 20: 1.0}


def dynsim_derive(n):
    qs, ms, ls, g, T, V = n_link_pendulum(n)
    return lambda: ds.Lagrangian(T, V, coordinates=qs).equations()


def dynsim_sympy_form(n):
    qs, ms, ls, g, T, V = n_link_pendulum(n)

    def run():
        eom = ds.Lagrangian(T, V, coordinates=qs).equations()
        return eom.mass_matrix, eom.forcing

    return run


def lagranges_method(n):
    q, u, m, l, g, *_ = kane_n_link_pendulum(1)  # warm import
    qs = me.dynamicsymbols(f"q0:{n}")
    ms, ls = sp.symbols(f"m0:{n}"), sp.symbols(f"l0:{n}")
    gs = sp.Symbol("g")

    def run():
        N = me.ReferenceFrame("N")
        O = me.Point("O")
        O.set_vel(N, 0)
        P, parts = O, []
        for i in range(n):
            A = N.orientnew(f"A{i}", "Axis", [qs[i], N.z])
            A.set_ang_vel(N, qs[i].diff() * N.z)
            Pi = P.locatenew(f"P{i}", ls[i] * A.x)
            Pi.v2pt_theory(P, N, A)
            pa = me.Particle(f"Pa{i}", Pi, ms[i])
            pa.potential_energy = -ms[i] * gs * Pi.pos_from(O).dot(N.x)
            parts.append(pa)
            P = Pi
        lm = me.LagrangesMethod(me.Lagrangian(N, *parts), qs)
        lm.form_lagranges_equations()
        return lm.mass_matrix, lm.forcing

    return run


def check_against_kane(n, eom, kane_mf, points=3) -> float:
    """Largest relative difference of the accelerations at random points."""
    qs, ms, ls, g = eom_symbols(n)
    q, u, m, l, gk, MK, FK = kane_mf
    table = eom.table
    ours_args = [table.backend_of(a) for a in [*qs, *(x.diff(ds.t) for x in qs), *ms, *ls, g]]
    fM = se.Lambdify(ours_args, [e for row in eom._M for e in row])
    fF = se.Lambdify(ours_args, list(eom._F))
    kane_args = [*q, *u, *m, *l, gk]
    kM = sp.lambdify(kane_args, MK, "numpy")
    kF = sp.lambdify(kane_args, FK, "numpy")
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(points):
        vals = np.concatenate([rng.uniform(-2, 2, 2 * n), rng.uniform(0.5, 2, 2 * n), [9.81]])
        a = np.linalg.solve(np.asarray(fM(vals)).reshape(n, n), np.asarray(fF(vals)).ravel())
        b = np.linalg.solve(np.asarray(kM(*vals), dtype=float),
                            np.asarray(kF(*vals), dtype=float).ravel())
        worst = max(worst, float(np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b)))))
    return worst


def eom_symbols(n):
    qs, ms, ls, g, T, V = n_link_pendulum(n)
    return qs, ms, ls, g


def main() -> None:
    full = "--full" in sys.argv
    print(f"n-link pendulum, derive M q'' = F   [{machine()}]")
    head = (f"{'n':>3} | {'dynsim derive':>13} | {'+ SymPy M,F':>11} | {'Kane':>9} | "
            f"{'Lagrange':>9} | {'Kane/dynsim':>11} | {'target':>7} | {'max rel. diff':>13}")
    print(head)
    print("-" * len(head))
    for n in (2, 5, 10, 20):
        d, _ = best_of(dynsim_derive(n))
        dsym, _ = best_of(dynsim_sympy_form(n))
        kane_t = lag_t = None
        if n <= 10 or full:
            kane_t, res = best_of(lambda n=n: kane_n_link_pendulum(n), repeat=1)
            kane_mf = res[:7]
        else:
            kane_mf = kane_n_link_pendulum(n)[:7]  # still checked, not timed twice
        if n <= 5 or (full and n == 10):
            lag_t, _ = best_of(lagranges_method(n), repeat=1)
        qs, ms, ls, g, T, V = n_link_pendulum(n)
        eom = ds.Lagrangian(T, V, coordinates=qs).equations()
        err = check_against_kane(n, eom, kane_mf)
        ratio = f"{kane_t / d:.0f}x" if kane_t else "-"
        target = fmt(TARGETS[n]) if n in TARGETS else "-"
        print(f"{n:>3} | {fmt(d):>13} | {fmt(dsym):>11} | {fmt(kane_t):>9} | {fmt(lag_t):>9} | "
              f"{ratio:>11} | {target:>7} | {err:>13.1e}")
        if n in ANCHORS:
            print(f"    anchor at n = {n} (issue, same kind of machine): {ANCHORS[n]}")


if __name__ == "__main__":
    main()
