"""n-link pendulum accelerations against sympy.physics.mechanics (Kane's method)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
import sympy.physics.mechanics as me

import dynsim as ds
from tests.helpers import n_link_pendulum


def mechanics_accelerations(n):
    q = me.dynamicsymbols(f"q0:{n}")
    u = me.dynamicsymbols(f"u0:{n}")
    m = sp.symbols(f"m0:{n}")
    l = sp.symbols(f"l0:{n}")
    g = sp.Symbol("g")
    N = me.ReferenceFrame("N")
    O = me.Point("O")
    O.set_vel(N, 0)
    P = O
    bodies, loads = [], []
    for i in range(n):
        Ai = N.orientnew(f"A{i}", "Axis", [q[i], N.z])
        Ai.set_ang_vel(N, u[i] * N.z)
        Pi = P.locatenew(f"P{i}", l[i] * Ai.x)  # N.x points down
        Pi.v2pt_theory(P, N, Ai)
        bodies.append(me.Particle(f"Pa{i}", Pi, m[i]))
        loads.append((Pi, m[i] * g * N.x))
        P = Pi
    kane = me.KanesMethod(N, q_ind=q, u_ind=u, kd_eqs=[qi.diff() - ui for qi, ui in zip(q, u)])
    kane.kanes_equations(bodies, loads)
    return q, u, m, l, g, kane.mass_matrix, kane.forcing


@pytest.mark.parametrize("n", [1, 2, 3, 5])
def test_n_link_pendulum_accelerations_agree_with_kane(n):
    qs, ms, ls, g, T, V = n_link_pendulum(n)
    eom = ds.Lagrangian(T, V).equations()
    q, u, m, l, gk, MK, FK = mechanics_accelerations(n)
    rng = np.random.default_rng(n)
    for _ in range(3):
        qv, uv = rng.uniform(-2, 2, n), rng.uniform(-2, 2, n)
        mv, lv = rng.uniform(0.5, 2, n), rng.uniform(0.5, 2, n)
        ours = {**dict(zip(qs, qv)), **{qi.diff(ds.t): ui for qi, ui in zip(qs, uv)},
                **dict(zip(ms, mv)), **dict(zip(ls, lv)), g: 9.81}
        ref = {**dict(zip(q, qv)), **dict(zip(u, uv)), **dict(zip(m, mv)), **dict(zip(l, lv)),
               gk: 9.81}
        a = np.linalg.solve(np.array(eom.mass_matrix.subs(ours), dtype=float),
                            np.array(eom.forcing.subs(ours), dtype=float).ravel())
        b = np.linalg.solve(np.array(MK.subs(ref), dtype=float),
                            np.array(FK.subs(ref), dtype=float).ravel())
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-10)
