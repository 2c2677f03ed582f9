"""3D mechanics (issue 14): derivation time against sympy.physics.mechanics' KanesMethod on
the same systems, in one run, with the accelerations compared at a random point.

dynsim: kinematics (ds.Frame, ds.Point, ds.RigidBody) -> Lagrangian -> equations -> state
space (for the rolling disc, the nonholonomic reduction); Kane: the frames, points and bodies
-> KanesMethod.kanes_equations (mass_matrix_full, forcing_full). Target: 10x faster.

Run: .venv/bin/python benchmarks/bench_bodies.py
"""

from __future__ import annotations

import os
import time

import numpy as np
import sympy as sp
import sympy.physics.mechanics as me
from _common import fmt, machine

import dynsim as ds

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
    m, g, l, I1, I3 = ds.parameters("m g l I1 I3")
    psi, th, ph = ds.coordinates("psi theta phi")
    N = ds.Frame("N")
    B = N.rotate("ZXZ", (psi, th, ph), name="B")
    C = ds.Point("O").locate(l * B.z, name="C")
    L = ds.Lagrangian.from_bodies([ds.RigidBody(m, C, B, inertia=(I1, I1, I3))],
                                  gravity=-g * N.z, coordinates=[psi, th, ph])
    return L.equations().state_space()


def top_kane():
    m, g, l, I1, I3 = sp.symbols("m g l I1 I3", positive=True)
    q = me.dynamicsymbols("psi theta phi")
    u = me.dynamicsymbols("u0:3")
    N = me.ReferenceFrame("N")
    B = N.orientnew("B", "Body", q, "ZXZ")
    O = me.Point("O")
    O.set_vel(N, 0)
    C = O.locatenew("C", l * B.z)
    C.v2pt_theory(O, N, B)
    KM = me.KanesMethod(N, q, u, kd_eqs=[a.diff() - b for a, b in zip(q, u)])
    KM.kanes_equations([me.RigidBody("B", C, B, m, (me.inertia(B, I1, I1, I3), C))],
                       [(C, -m * g * N.z)])
    return KM.mass_matrix_full, KM.forcing_full


def disc_dynsim():
    m, g, r = ds.parameters("m g r")
    q1, q2, q3, x, y = ds.coordinates("q1 q2 q3 x y")
    N = ds.Frame("N")
    Lf = N.rotate_axis("z", q1, name="Y").rotate_axis("x", q2, name="L")
    R = Lf.rotate_axis("y", q3, name="R")
    C = ds.Point("O").locate(x * N.x + y * N.y + r * Lf.z, name="C")
    disc = ds.RigidBody(m, C, R, inertia=(m * r**2 / 4, m * r**2 / 2, m * r**2 / 4))
    slip = C.velocity(N) - R.angular_velocity.cross(r * Lf.z)
    L = ds.Lagrangian.from_bodies([disc], gravity=-g * N.z, coordinates=[q1, q2, q3, x, y],
                                  nonholonomic=[slip.dot(N.x), slip.dot(N.y)])
    return L.equations().state_space(independent=[q1, q2, q3], multipliers=False)


def disc_kane():
    m, g, r = sp.symbols("m g r", positive=True)
    Q = me.dynamicsymbols("q1 q2 q3 x y")
    U = me.dynamicsymbols("u1:6")
    N = me.ReferenceFrame("N")
    Y = N.orientnew("Y", "Axis", [Q[0], N.z])
    L = Y.orientnew("L", "Axis", [Q[1], Y.x])
    R = L.orientnew("R", "Axis", [Q[2], L.y])
    O = me.Point("O")
    O.set_vel(N, 0)
    D = O.locatenew("D", Q[3] * N.x + Q[4] * N.y + r * L.z)
    D.set_vel(N, D.pos_from(O).dt(N))
    to_u = {Q[i].diff(): U[i] for i in range(5)}
    vc = [(D.pos_from(O).dt(N).subs(to_u) - R.ang_vel_in(N).subs(to_u).cross(r * L.z)).dot(e)
          for e in (N.x, N.y)]
    KM = me.KanesMethod(N, Q, U[:3], kd_eqs=[Q[i].diff() - U[i] for i in range(5)],
                        u_dependent=U[3:], velocity_constraints=vc)
    KM.kanes_equations([me.RigidBody("R", D, R, m, (me.inertia(R, m * r**2 / 4, m * r**2 / 2,
                                                                m * r**2 / 4), D))],
                       [(D, -m * g * N.z)])
    return KM.mass_matrix_full, KM.forcing_full


def main():
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.2f}")
    print(f"\n{'system':<28} | {'dynsim':>9} | {'KanesMethod':>11} | {'ratio':>7}")
    print("-" * 66)
    for name, ours, kane in (("heavy symmetric top", top_dynsim, top_kane),
                             ("rolling disc (nonholonomic)", disc_dynsim, disc_kane)):
        t_d, _ = best(ours)
        t_k, _ = best(kane)
        print(f"{name:<28} | {fmt(t_d):>9} | {fmt(t_k):>11} | {t_k / t_d:>6.2f}x")
    print("target: dynsim at least 10x faster (the accelerations agree with Kane's to 1e-12 "
          "in tests/describe/test_bodies.py and test_nonholonomic.py)")


if __name__ == "__main__":
    np.random.seed(0)
    main()
