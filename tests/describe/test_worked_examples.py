"""The worked examples of DOMAIN.md, exactly, by Lagrange and by Newton."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from dynsim.examples import dc_motor, dc_motor_current_speed, pendulum
from tests.helpers import same

t = ds.t


def mass_spring_damper():
    """DOMAIN example 1 by its energies: T = M x'^2/2, V = K x^2/2, D = B x'^2/2, Q = f_a."""
    x = ds.coordinates("x")
    M, B, K = ds.parameters("M B K")
    fa = ds.inputs("f_a")
    xd = x.diff(t)
    eom = ds.Lagrangian(M * xd**2 / 2, K * x**2 / 2, B * xd**2 / 2, forces={x: fa}).equations()
    return eom, x, xd, M, B, K, fa


def test_mass_spring_damper_lagrange_gives_textbook_equation():
    eom, x, xd, M, B, K, fa = mass_spring_damper()
    (eq,) = eom.equations
    assert same(eq.lhs - eq.rhs, M * x.diff(t, 2) + B * xd + K * x - fa)
    assert same(eom.mass_matrix, sp.Matrix([[M]]))
    assert same(eom.forcing, sp.Matrix([fa - B * xd - K * x]))


def test_mass_spring_damper_newton_equals_lagrange():
    lag, x, xd, M, B, K, fa = mass_spring_damper()
    newton = ds.Newton([sp.Eq(M * x.diff(t, 2), fa - B * xd - K * x)], [x]).equations()
    assert lag.same_dynamics(newton)
    assert same(newton.mass_matrix, lag.mass_matrix)
    assert same(newton.forcing, lag.forcing)
    # A different spring constant is a different motion.
    wrong = ds.Newton([M * x.diff(t, 2) + B * xd + 2 * K * x - fa], [x]).equations()
    assert not lag.same_dynamics(wrong)


def test_mass_spring_damper_transfer_function():
    eom, x, xd, M, B, K, fa = mass_spring_damper()
    ss = eom.state_space(outputs=[x])
    G = ss.linearize().transfer_function()
    assert same(G, 1 / (M * ds.s**2 + B * ds.s + K))


def test_pendulum_equation_and_linearization_at_hanging():
    ex = pendulum()
    th, m, l, g, c, tau = ex.theta, ex.m, ex.l, ex.g, ex.c, ex.tau
    eom = ex.model.equations()
    (eq,) = eom.equations
    assert same(eq.lhs - eq.rhs,
                m * l**2 * th.diff(t, 2) + c * th.diff(t) + m * g * l * sp.sin(th) - tau)
    lin = eom.state_space().linearize(x0={th: 0})
    assert same(lin.A, sp.Matrix([[0, 1], [-g / l, -c / (m * l**2)]]))
    assert same(lin.B, sp.Matrix([[0], [1 / (m * l**2)]]))
    assert lin.stability() == "stable"


def test_pendulum_is_unstable_inverted():
    ex = pendulum()
    lin = ex.model.equations().state_space().linearize(x0={"theta": sp.pi})
    assert same(lin.A, sp.Matrix([[0, 1], [ex.g / ex.l, -ex.c / (ex.m * ex.l**2)]]))
    assert lin.stability() == "unstable"
    assert lin.subs(ex.values).stability() == "unstable"


def test_pendulum_derivation_steps_match_hand_derivation():
    ex = pendulum()
    th, m, l, g, c, tau = ex.theta, ex.m, ex.l, ex.g, ex.c, ex.tau
    (step,) = ex.model.derivation()
    assert same(step.dL_dqdot, m * l**2 * th.diff(t))
    assert same(step.ddt_dL_dqdot, m * l**2 * th.diff(t, 2))
    assert same(step.dL_dq, -m * g * l * sp.sin(th))
    assert same(step.dD_dqdot, c * th.diff(t))
    assert step.Q == tau
    text = str(ex.model.derivation())
    assert "d/dt(dL/dtheta')" in text and "theta''" in text


def test_pendulum_newton_equals_lagrange():
    ex = pendulum()
    th, m, l, g, c, tau = ex.theta, ex.m, ex.l, ex.g, ex.c, ex.tau
    # Moment balance about the pivot: J alpha = sum of torques.
    newton = ds.Newton([sp.Eq(m * l**2 * th.diff(t, 2),
                              tau - c * th.diff(t) - m * g * l * sp.sin(th))], [th]).equations()
    assert newton.same_dynamics(ex.model.equations())


def test_dc_motor_transfer_function():
    ex = dc_motor()
    s = ds.s
    ss = ex.model.equations().state_space(states=[ex.q.diff(t), ex.theta.diff(t)])
    assert ss.state_names == ["q_dot", "theta_dot"]
    G = ss.linearize().transfer_function(input=ex.u, output="theta_dot")
    expected = ex.K_m / ((ex.L * s + ex.R) * (ex.J * s + ex.f) + ex.K_m * ex.K_b)
    assert same(G, expected)


def test_dc_motor_first_order_newton_in_current_and_speed():
    # L i' + R i + Kb w = u ; J w' + f w = Km i with i, w as coordinates: first-order states.
    i, w = ds.coordinates("i w")
    L, R, J, f, Km, Kb = ds.parameters("L R J f K_m K_b")
    u = ds.inputs("u")
    sysN = ds.Newton([sp.Eq(L * i.diff(t) + R * i + Kb * w, u),
                      sp.Eq(J * w.diff(t) + f * w, Km * i)], [i, w])
    ss = sysN.equations().state_space()
    assert ss.state_names == ["i", "w"]
    assert same(ss.f, sp.Matrix([(u - R * i - Kb * w) / L, (Km * i - f * w) / J]))
    G = ss.linearize().transfer_function(input=u, output="w")
    s = ds.s
    assert same(G, Km / ((L * s + R) * (J * s + f) + Km * Kb))


def test_dc_motor_state_space_by_hand_matches():
    ex = dc_motor_current_speed(stiff=False)
    ss, u, L, R, J, f, Km, Kb = ex.model, ex.u, ex.L, ex.R, ex.J, ex.f, ex.K_m, ex.K_b
    G = ss.linearize().transfer_function(input=u, output="w")
    s = ds.s
    assert same(G, Km / ((L * s + R) * (J * s + f) + Km * Kb))
    assert ss.linearize(params=ex.values).stability() == "stable"


def test_vertical_spring_static_deflection_and_deviation_coordinate():
    x, z = ds.coordinates("x z")
    M, K, g = ds.parameters("M K g")
    # x measured downward from the unstretched spring.
    ss = ds.Lagrangian(M * x.diff(t) ** 2 / 2, K * x**2 / 2 - M * g * x).equations().state_space()
    (eq,) = ss.equilibria()
    assert same(eq[x], M * g / K)
    # In the deviation coordinate z = x - Mg/K the gravity term disappears.
    x0 = M * g / K
    eom = ds.Lagrangian(M * z.diff(t) ** 2 / 2, K * (z + x0) ** 2 / 2 - M * g * (z + x0))\
        .equations()
    assert same(eom.forcing, sp.Matrix([-K * z]))


def test_coulomb_friction_enters_as_sign_of_velocity():
    x = ds.coordinates("x")
    M, K, Fc = ds.parameters("M K F_c")
    eom = ds.Newton([M * x.diff(t, 2) + K * x + Fc * sp.sign(x.diff(t))], [x]).equations()
    assert same(eom.forcing, sp.Matrix([-K * x - Fc * sp.sign(x.diff(t))]))
    lag = ds.Lagrangian(M * x.diff(t) ** 2 / 2, K * x**2 / 2,
                        forces={x: -Fc * sp.sign(x.diff(t))}).equations()
    assert lag.same_dynamics(eom)


def test_pendulum_energy_balance_along_the_motion():
    # dE/dt = tau*theta' - c*theta'^2: input power minus dissipated power.
    ex = pendulum()
    th, c, tau = ex.theta, ex.c, ex.tau
    eom = ex.model.equations()
    E = eom.energy()
    assert same(E, ex.m * ex.l**2 * th.diff(t) ** 2 / 2 - ex.m * ex.g * ex.l * sp.cos(th))
    dEdt = E.diff(t).subs(eom.accelerations())
    assert same(dEdt, tau * th.diff(t) - c * th.diff(t) ** 2)


def test_coordinates_are_read_off_the_energies():
    x, th = ds.coordinates("x theta")
    m, k = ds.parameters("m k")
    sysL = ds.Lagrangian(m * x.diff(t) ** 2 / 2 + m * th.diff(t) ** 2 / 2, k * (x - th) ** 2 / 2)
    assert sysL.coordinates == [th, x]


def test_dc_motor_poles_equal_python_control():
    control = pytest.importorskip("control")
    ex = dc_motor()
    ss = ex.model.equations().state_space(states=[ex.q.diff(t), ex.theta.diff(t)])
    vals = {ex.L: 1e-3, ex.R: 1.0, ex.J: 0.01, ex.f: 0.1, ex.K_m: 0.05, ex.K_b: 0.05}
    lin = ss.linearize(params=vals)
    sys = lin.to_control()
    np.testing.assert_allclose(np.sort_complex(control.poles(sys)),
                               np.sort_complex(lin.eigenvalues()), rtol=1e-10)
    G = lin.transfer_function(input="u", output="theta_dot")
    num, den = sp.fraction(sp.together(G))
    dc_gain = float(G.subs(ds.s, 0))
    assert dc_gain == pytest.approx(0.05 / (1.0 * 0.1 + 0.05 * 0.05), rel=1e-12)
    assert sp.degree(den, ds.s) == 2


def test_sympy_backend_gives_the_same_equations_as_symengine():
    # The fallback for expressions SymEngine cannot hold: slower, never different.
    ex = pendulum()
    eom_se, _ = ex.model._derive("symengine")
    eom_sp, _ = ex.model._derive("sympy")
    assert eom_sp.table.backend == "sympy"
    assert same(eom_se.mass_matrix, eom_sp.mass_matrix)
    assert same(eom_se.forcing, eom_sp.forcing)
    lin = eom_sp.state_space().linearize(x0={ex.theta: 0})
    assert same(lin.A, sp.Matrix([[0, 1], [-ex.g / ex.l, -ex.c / (ex.m * ex.l**2)]]))


def test_noether_conserved_quantities_of_a_central_force():
    r, th = ds.coordinates("r theta")
    m, k = ds.parameters("m k")
    sysL = ds.Lagrangian(m * (r.diff(t) ** 2 + r**2 * th.diff(t) ** 2) / 2, -k / r)
    conserved = sysL.conserved_quantities()
    assert set(conserved) == {"p_theta", "h"}
    assert same(conserved["p_theta"], m * r**2 * th.diff(t))  # angular momentum
    acc = sysL.equations().accelerations()
    for name, q in conserved.items():
        assert same(q.diff(t).subs(acc), 0), name  # constant along every motion
    assert same(conserved["h"], m * (r.diff(t) ** 2 + r**2 * th.diff(t) ** 2) / 2 - k / r)
    # friction or a drive removes them
    assert pendulum().model.conserved_quantities() == {}
