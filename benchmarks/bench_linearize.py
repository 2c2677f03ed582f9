"""Linearizing the 5-link pendulum about its hanging equilibrium: dynsim against Kane.

dynsim: StateSpace.linearize with numeric parameters (target 50 ms) and with symbolic ones
(target 0.3 s); KanesMethod.linearize (anchor 1.2 s in the issue) measured in the same run.
The A matrices are checked against each other at numeric parameter values.

Run: .venv/bin/python benchmarks/bench_linearize.py
"""

from __future__ import annotations

import numpy as np
import sympy as sp
from _common import best_of, fmt, machine

import dynsim as ds
from tests.helpers import kane_n_link_pendulum, n_link_pendulum

N_LINKS = 5


def main() -> None:
    n = N_LINKS
    qs, ms, ls, g, T, V = n_link_pendulum(n)
    ss = ds.Lagrangian(T, V, coordinates=qs).equations().state_space()
    vals = {**{m: 1.0 + 0.1 * i for i, m in enumerate(ms)},
            **{l: 0.5 + 0.1 * i for i, l in enumerate(ls)}, g: 9.81}
    t_num, lin_num = best_of(lambda: ss.linearize(params=vals))
    t_sym, lin_sym = best_of(lambda: ss.linearize())

    def whole():
        s2 = ds.Lagrangian(T, V, coordinates=qs).equations().state_space()
        return s2.linearize(params=vals)

    t_whole, _ = best_of(whole)
    q, u, m, l, gk, MK, FK, kane = kane_n_link_pendulum(n)
    op = {**{qi: 0 for qi in q}, **{ui: 0 for ui in u}}
    t_kane, (A_k, B_k, _) = best_of(
        lambda: kane.linearize(A_and_B=True, op_point=op, simplify=False), repeat=1)
    kvals = {**{m[i]: 1.0 + 0.1 * i for i in range(n)}, **{l[i]: 0.5 + 0.1 * i for i in range(n)},
             gk: 9.81}
    Ak = np.array(A_k.subs(kvals).evalf(), dtype=float)
    A_ours = np.array(lin_num.A, dtype=float)
    A_sym = np.array(lin_sym.subs(vals).A, dtype=float)
    diff = max(np.max(np.abs(Ak - A_ours)), np.max(np.abs(Ak - A_sym)))
    print(f"{n}-link pendulum, linearize about the hanging equilibrium   [{machine()}]")
    head = f"{'case':<44} | {'time':>9} | {'target':>7} | {'Kane / this':>11}"
    print(head)
    print("-" * len(head))
    rows = [
        ("dynsim linearize, numeric parameters", t_num, 0.05),
        ("dynsim linearize, symbolic parameters", t_sym, 0.3),
        ("dynsim derive + state space + linearize (num.)", t_whole, None),
        ("KanesMethod.linearize (symbolic), this run", t_kane, None),
    ]
    for name, tt, target in rows:
        print(f"{name:<44} | {fmt(tt):>9} | {fmt(target):>7} | {t_kane / tt:>10.1f}x")
    print("anchor (issue, same kind of machine): Kane's linearize 1.2 s")
    print(f"max |A_dynsim - A_Kane| at numeric parameters: {diff:.1e}")
    _ = sp  # SymPy is the common language of both sides


if __name__ == "__main__":
    main()
