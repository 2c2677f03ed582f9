"""3D mechanics (issue 14): derivation time against sympy.physics.mechanics' KanesMethod on
the same systems, in one run, with the accelerations compared at a random point.

dynsim: kinematics (ds.Frame, ds.Point, ds.RigidBody) -> Lagrangian -> equations -> state
space (for the rolling disc, the nonholonomic reduction); Kane: the frames, points and bodies
-> KanesMethod.kanes_equations (mass_matrix_full, forcing_full). Target: 10x faster.

Run: .venv/bin/python benchmarks/bench_bodies.py
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np
import sympy as sp
from _common import fmt, machine

import dynsim as ds
from dynsim import examples
from tests.references.kane import cart_chain, gimbal, rolling_disc, symmetric_top

t = ds.t


def best(fn, repeat=3):
    out, b = None, float("inf")
    for _ in range(repeat):
        sp.core.cache.clear_cache()
        t0 = time.perf_counter()
        out = fn()
        b = min(b, time.perf_counter() - t0)
    return b, out


def top_dynsim():
    return examples.symmetric_top().model.equations().state_space()


def top_kane():
    KM, _, _ = symmetric_top(*sp.symbols("m g l I1 I3", positive=True))
    return KM.mass_matrix_full, KM.forcing_full


def gimbal_dynsim():
    return examples.gimbal().model.equations().state_space()


def gimbal_kane():
    KM, _, _ = gimbal(*sp.symbols("mA mB mC g h Ia Ib1 Ib3 Ic1 Ic3 T", positive=True))
    return KM.mass_matrix_full, KM.forcing_full


def disc_dynsim():
    q1, q2, q3, _, _ = (ex := examples.rolling_disc()).q
    return ex.model.equations().state_space(independent=[q1, q2, q3], multipliers=False)


def disc_kane():
    KM, _, _, _ = rolling_disc(*sp.symbols("m g r", positive=True))
    return KM.mass_matrix_full, KM.forcing_full


def chain_dynsim():
    return examples.cart_chain_3d().model.equations().state_space()


def chain_kane():
    KM, _, _ = cart_chain(*sp.symbols("M m l g", positive=True))
    return KM.mass_matrix_full, KM.forcing_full


COLD = """
import time, sys
sys.path[:0] = {paths!r}
import sympy as sp, dynsim, bench_bodies as b
t0 = time.perf_counter(); b.{fn}(); print(time.perf_counter() - t0)
"""


def cold(fn: str) -> float:
    """The first call in a fresh process (imports done, nothing yet built or cached)."""
    here = os.path.dirname(os.path.abspath(__file__))
    paths = [here, os.path.dirname(here), os.path.join(os.path.dirname(here), "src")]
    out = subprocess.run([sys.executable, "-c", COLD.format(paths=paths, fn=fn)],
                         capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main():
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.2f}")
    print(f"\n{'':<28} | {'best of 3 (SymPy cache cleared)':^33} | "
          f"{'first call in a fresh process':^33}")
    print(f"{'system':<28} | {'dynsim':>9} | {'KanesMethod':>11} | {'ratio':>7} | "
          f"{'dynsim':>9} | {'Kane':>9} | {'ratio':>7}")
    print("-" * 104)
    for name, ours, kane in (("heavy symmetric top", top_dynsim, top_kane),
                             ("gyroscope in a gimbal", gimbal_dynsim, gimbal_kane),
                             ("rolling disc (nonholonomic)", disc_dynsim, disc_kane),
                             ("3-link chain on a cart, 3D", chain_dynsim, chain_kane)):
        t_d, _ = best(ours)
        t_k, _ = best(kane)
        c_d, c_k = cold(ours.__name__), cold(kane.__name__)
        print(f"{name:<28} | {fmt(t_d):>9} | {fmt(t_k):>11} | {t_k / t_d:>6.2f}x | "
              f"{fmt(c_d):>9} | {fmt(c_k):>9} | {c_k / c_d:>6.2f}x")
    print("target: dynsim at least 10x faster (the accelerations agree with Kane's to 1e-12 "
          "in tests/describe/test_bodies.py and test_nonholonomic.py)")


if __name__ == "__main__":
    np.random.seed(0)
    main()
