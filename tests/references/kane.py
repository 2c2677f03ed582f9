"""Reference models in sympy.physics.mechanics' KanesMethod, for the 3D mechanics tests and
benchmarks (tests/describe/test_bodies.py, test_nonholonomic.py, benchmarks/bench_bodies.py):
each takes the parameter symbols and returns the KanesMethod after kanes_equations."""

from __future__ import annotations

import sympy.physics.mechanics as me


def kane(frame, qs, bodies, loads, us=None, **constraints):
    """KanesMethod with u_i = q_i' (kinematic equations q' - u = 0)."""
    us = us or me.dynamicsymbols(f"u0:{len(qs)}")
    n = len(qs) - len(constraints.get("u_dependent", []))
    KM = me.KanesMethod(frame, qs, us[:n], kd_eqs=[q.diff() - u for q, u in zip(qs, us)],
                        **constraints)
    KM.kanes_equations(bodies, loads)
    return KM, us


def axis_chain(names: str, angles, axes: str):
    """The inertial frame N, a chain of frames each turned about an axis of the one before
    ("zxy": the first about N.z, ...), and a point O at rest in N."""
    N = me.ReferenceFrame("N")
    frames = [N]
    for name, angle, axis in zip(names.split(), angles, axes):
        frames.append(frames[-1].orientnew(name, "Axis", [angle, getattr(frames[-1], axis)]))
    O = me.Point("O")
    O.set_vel(N, 0)
    return frames, O


def symmetric_top(m, g, l, I1, I3):
    """A heavy symmetric top on a fixed tip: ZXZ angles (psi, theta, phi), centre of mass
    at l along the symmetry axis."""
    q, N, O, C, body = symmetric_top_parts(m, l, I1, I3)
    KM, us = kane(N, q, [body], [(C, -m * g * N.z)])
    return KM, q, us


def symmetric_top_parts(m, l, I1, I3):
    """The top's mechanics objects: coordinates, frame N, tip O, centre C, the body."""
    q = me.dynamicsymbols("psi theta phi")
    N = me.ReferenceFrame("N")
    B = N.orientnew("B", "Body", q, "ZXZ")
    O = me.Point("O")
    O.set_vel(N, 0)
    C = O.locatenew("C", l * B.z)
    C.v2pt_theory(O, N, B)
    body = me.RigidBody("B", C, B, m, (me.inertia(B, I1, I1, I3), C))
    return q, N, O, C, body


def rolling_disc(m, g, r):
    """A thin disc rolling without slipping: yaw q1, lean q2, spin q3, contact x, y; the
    dependent speeds are x' and y'."""
    Q = me.dynamicsymbols("q1 q2 q3 x y")
    U = me.dynamicsymbols("u1:6")
    (N, _, L, R), O = axis_chain("Y L R", Q[:3], "zxy")
    D = O.locatenew("D", Q[3] * N.x + Q[4] * N.y + r * L.z)
    D.set_vel(N, D.pos_from(O).dt(N))
    to_u = {Q[i].diff(): U[i] for i in range(5)}
    vc = [(D.pos_from(O).dt(N).subs(to_u) - R.ang_vel_in(N).subs(to_u).cross(r * L.z)).dot(e)
          for e in (N.x, N.y)]
    disc = me.RigidBody("R", D, R, m, (me.inertia(R, m * r**2 / 4, m * r**2 / 2,
                                                  m * r**2 / 4), D))
    KM, _ = kane(N, Q, [disc], [(D, -m * g * N.z)], us=U, u_dependent=U[3:],
                 velocity_constraints=vc)
    return KM, Q, U, vc


def cart_chain(M, m, l, g):
    """A cart on N.x carrying a chain of three point masses on massless links turning about
    N.y, then the first link's x, then the second's y (a 3D chain): coordinates x, a, b, c."""
    q = me.dynamicsymbols("x a b c")
    (N, A, B, C), O = axis_chain("A B C", q[1:], "yxy")
    P0 = O.locatenew("P0", q[0] * N.x)
    P1 = P0.locatenew("P1", -l * A.z)
    P2 = P1.locatenew("P2", -l * B.z)
    P3 = P2.locatenew("P3", -l * C.z)
    for P in (P0, P1, P2, P3):
        P.set_vel(N, P.pos_from(O).dt(N))
    parts = [me.Particle("cart", P0, M)] + [me.Particle(f"m{i}", P, m)
                                            for i, P in enumerate((P1, P2, P3), 1)]
    loads = [(P, -mass * g * N.z) for P, mass in ((P1, m), (P2, m), (P3, m))]
    KM, us = kane(N, q, parts, loads)
    return KM, q, us


def gimbal(mA, mB, mC, g, h, Ia, Ib1, Ib3, Ic1, Ic3, T):
    """dynsim.examples.gimbal in KanesMethod: outer gimbal about N.z (a), inner about A.x
    (b), rotor about B.z (c) at h along B.z; the motor torque T on the rotor, -T on the
    inner gimbal."""
    q = me.dynamicsymbols("a b c")
    (N, A, B, C), O = axis_chain("A B C", q, "zxz")
    P = O.locatenew("P", h * B.z)
    P.v2pt_theory(O, N, B)
    bodies = [me.RigidBody("A", O, A, mA, (me.inertia(A, Ia, Ia, Ia), O)),
              me.RigidBody("B", O, B, mB, (me.inertia(B, Ib1, Ib1, Ib3), O)),
              me.RigidBody("C", P, C, mC, (me.inertia(C, Ic1, Ic1, Ic3), P))]
    KM, us = kane(N, q, bodies, [(P, -mC * g * N.z), (C, T * B.z), (B, -T * B.z)])
    return KM, q, us
