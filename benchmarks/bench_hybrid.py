"""Hybrid (stick/slip) simulation speed: dynsim beside a hand-written event-driven SciPy code.

1. The stick-slip belt oscillator m x'' = -k x - F(x' - vb) (m = k = 1, Fc = 0.5, Fs = 1,
   vb = 0.2: period 8.90 s, stick fraction 0.562) over 100 stick-slip cycles, started stuck
   at x = 0, rtol 1e-10, atol 1e-12: dynsim (ds.Newton with ``ds.friction`` if the package
   has it, else the agreed expression sign(v) Piecewise((Fs, Eq(v, 0)), (Fc, True))) against
   the SciPy reference of tests/references/hybrid.py (DOP853, modes switched by hand), as a
   ratio (issue 8's target: dynsim >= 50x faster), with each code's period, stick fraction
   and largest position error against the closed form of the limit cycle.
2. 1000 belt oscillators, belt speeds vb in [0.1, 0.5], 100 s (11 to 14 cycles), 201 output
   points, rtol 1e-8, atol 1e-10: dynsim's batch end to end (target < 1 s on 2 cores),
   with its largest error against the closed form, beside SciPy's time for 20 members scaled
   to 1000.

A dynsim row that raises prints "dynsim: not available (<error>)", so the SciPy side runs
and prints on its own. Run: .venv/bin/python benchmarks/bench_hybrid.py
"""

from __future__ import annotations

import os

import numpy as np
import sympy as sp
from _common import best_of, fmt, machine

import dynsim as ds
from tests.references import hybrid as H

M, K, FC, FS, VB = 1.0, 1.0, 0.5, 1.0, 0.2
CYCLES = 100
RTOL, ATOL = 1e-10, 1e-12


def belt_model():
    """The belt oscillator in dynsim, and its symbols (x, m, k, Fc, Fs, vb)."""
    x = ds.coordinates("x")
    m, k, Fc, Fs, vb = ds.parameters("m k F_c F_s v_b", positive=True)
    v_rel = x.diff(ds.t) - vb
    friction = getattr(ds, "friction", None)
    if friction is not None:
        fr = friction(v_rel, Fc=Fc, Fs=Fs)
    else:  # the agreed representation of static + Coulomb friction (issue 8)
        fr = sp.sign(v_rel) * sp.Piecewise((Fs, sp.Eq(v_rel, 0)), (Fc, True))
    ss = ds.Newton([sp.Eq(m * x.diff(ds.t, 2), -k * x - fr)], [x]).equations().state_space()
    return ss, (x, m, k, Fc, Fs, vb)


def stick_times(t, v, vb, tol=1e-9):
    """Stick starts and break-aways read off a trajectory that holds every event point
    (both sides): the stuck samples are those with |v - vb| <= tol (1 + |vb|)."""
    stuck = np.abs(v - vb) <= tol * (1 + abs(vb))
    edges = np.diff(stuck.astype(int))
    return t[1:][edges == 1], t[:-1][edges == -1]


def unavailable(exc: Exception) -> str:
    first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return f"dynsim: not available ({type(exc).__name__}: {first[:160]})"


def row(name, time, period, frac, err, cf, ratio=""):
    return (f"{name:<40} | {fmt(time):>9} | {period - cf.period:>+10.1e} | "
            f"{frac - cf.stick_fraction:>+10.1e} | {err:>9.1e} | {ratio}")


def main() -> None:
    print(f"dynsim hybrid (stick/slip) benchmarks   [{machine()}]")
    cf = H.BeltLimitCycle(M, K, FC, FS, VB)
    t_end = (CYCLES + 1.5) * cf.period  # started stuck at 0: 101 stick starts, 100 cycles
    print(f"\n1. belt oscillator, {CYCLES} stick-slip cycles ({t_end:.0f} s), rtol {RTOL:g}, "
          f"atol {ATOL:g}; closed form: period {cf.period:.6f} s, stick fraction "
          f"{cf.stick_fraction:.6f}")
    head = (f"{'path':<40} | {'time':>9} | {'period err':>10} | {'frac. err':>10} | "
            f"{'max |dx|':>9} | SciPy / this")
    print(head + "\n" + "-" * (len(head) + 4))

    def scipy_run():
        return H.belt_reference(M, K, FC, FS, VB, 0.0, VB, t_end, rtol=RTOL, atol=ATOL)

    t_sc, ref = best_of(scipy_run, repeat=3)
    p_sc, f_sc, n_sc = H.cycle_statistics(ref.times("stick"), ref.times("break"))
    tg = np.linspace(0, t_end, 20001)
    err_sc = np.max(np.abs(ref(tg)[0] - cf.x(tg)))
    print(row(f"SciPy DOP853, hand-switched ({n_sc} cyc.)", t_sc, p_sc, f_sc, err_sc, cf,
              "1.0x"))
    try:
        ss, (x, m, k, Fc, Fs, vb) = belt_model()
        opts = dict(x0={x: 0.0, x.diff(ds.t): VB}, params={m: M, k: K, Fc: FC, Fs: FS, vb: VB},
                    rtol=RTOL, atol=ATOL)
        ss.simulate(t_end, **opts)  # compile (or load) once
        t_ds = loop = float("inf")
        for _ in range(5):  # best of 5, end to end and the compiled loop each
            tw, res = best_of(lambda: ss.simulate(t_end, **opts), repeat=1)
            t_ds = min(t_ds, tw)
            loop = min(loop, res.stats.get("integration_time", float("nan")))
        starts, ends = stick_times(res.t, res[x.diff(ds.t)], VB)
        p_ds, f_ds, n_ds = H.cycle_statistics(starts, ends)
        err_ds = np.max(np.abs(res[x] - cf.x(res.t)))
        print(row(f"dynsim simulate() end to end ({n_ds} cyc.)", t_ds, p_ds, f_ds, err_ds, cf,
                  f"{t_sc / t_ds:.1f}x  (target >= 50x)"))
        if np.isfinite(loop):
            print(f"{'dynsim, compiled loop alone':<40} | {fmt(loop):>9} | "
                  f"{'':>10} | {'':>10} | {'':>9} | {t_sc / loop:.1f}x")
        print(f"dynsim: {res.stats.get('steps')} steps, {len(res.switches)} switches, "
              f"{len(res.events)} events; SciPy: {ref.nfev} rhs calls, {len(ref.log)} switches")
    except Exception as exc:  # the C core is being rewritten: report, keep the SciPy rows
        print(unavailable(exc))

    n_b, t_b_end = 1000, 100.0
    speeds = np.linspace(0.1, 0.5, n_b)
    te = np.linspace(0, t_b_end, 201)
    print(f"\n2. {n_b} belt oscillators, vb in [{speeds[0]}, {speeds[-1]}], {t_b_end:g} s, "
          f"{te.size} output points, rtol 1e-8, atol 1e-10")
    closed = np.array([H.BeltLimitCycle(M, K, FC, FS, s).x(te, 0.0) for s in speeds])
    few = speeds[:: n_b // 20]

    def scipy_few():
        return [H.belt_reference(M, K, FC, FS, s, 0.0, s, t_b_end, rtol=1e-8, atol=1e-10)
                for s in few]

    t_few, runs = best_of(scipy_few, repeat=1)
    err_few = max(np.max(np.abs(r(te)[0] - H.BeltLimitCycle(M, K, FC, FS, s).x(te, 0.0)))
                  for r, s in zip(runs, few))
    print(f"SciPy reference, {few.size} members: {fmt(t_few)}, scaled to {n_b}: "
          f"{fmt(t_few * n_b / few.size)}; max |dx| vs closed form {err_few:.1e}")
    try:
        ss, (x, m, k, Fc, Fs, vb) = belt_model()
        bopts = dict(x0={x: 0.0, x.diff(ds.t): speeds},
                     params={m: M, k: K, Fc: FC, Fs: FS, vb: speeds}, t_eval=te,
                     rtol=1e-8, atol=1e-10)
        ss.simulate_batch(t_b_end, **bopts)  # compile (or load) once
        t_b, b = best_of(lambda: ss.simulate_batch(t_b_end, **bopts), repeat=3)
        err_b = np.max(np.abs(b[x] - closed))
        print(f"dynsim simulate_batch on {os.cpu_count()} cores: {fmt(t_b)} (target < 1 s), "
              f"{int(np.sum(b.stats['steps']))} steps, {b.stats['failed_members']} failures, "
              f"max |dx| vs closed form {err_b:.1e}; SciPy (scaled) / dynsim: "
              f"{t_few * n_b / few.size / t_b:.0f}x")
    except Exception as exc:
        print(unavailable(exc))


if __name__ == "__main__":
    main()
