"""Random-point checks fail closed, constrained outputs are rewritten, and a nonlinear
spring's stored energy keeps the network's power balance."""

from __future__ import annotations

import pytest
import sympy as sp

import dynsim as ds

t = ds.t


def newton(rhs):
    x = ds.coordinates("x")
    return ds.Newton([x.diff(t, 2) - rhs(x)], [x]).equations()


def test_same_dynamics_compares_only_where_both_evaluate():
    a = newton(lambda x: -sp.sqrt(x - 5))       # real only for x > 5
    assert a.same_dynamics(newton(lambda x: 7 * x)) is False
    assert a.same_dynamics(newton(lambda x: -3 * sp.sqrt(x - 5))) is False
    assert a.same_dynamics(newton(lambda x: -sp.sqrt(x - 5))) is True


def test_same_dynamics_without_a_point_that_evaluates_is_inconclusive():
    a = newton(lambda x: sp.sqrt(-1 - x**2))     # never real
    b = newton(lambda x: 2 * sp.sqrt(-1 - x**2))
    with pytest.raises(ds.ModelError, match="same_dynamics.*inconclusive"):
        a.same_dynamics(b)


def test_a_mass_matrix_that_never_evaluates_is_not_accepted_unchecked():
    x = ds.coordinates("x")
    with pytest.raises(ds.ModelError, match="kinetic energy is positive definite.*cannot be "
                                            "checked"):
        ds.Lagrangian(sp.sqrt(-1 - x**2) * x.diff(t) ** 2 / 2, x**2 / 2).equations()


def geared_pair():
    th1, th2 = ds.coordinates("theta1 theta2")
    J1, J2, N = ds.parameters("J1 J2 N")
    tau = ds.inputs("tau")
    L = ds.Lagrangian(J1 * th1.diff(t) ** 2 / 2 + J2 * th2.diff(t) ** 2 / 2, forces={th1: tau},
                      constraints=[th1 - N * th2])
    return L.equations(), th1, th2, N


def test_an_output_on_an_eliminated_coordinate_is_written_in_the_kept_one():
    eom, th1, th2, N = geared_pair()
    ss = eom.state_space(outputs={"load speed": th2.diff(t), "load angle": th2})
    assert ss.outputs == {"load speed": th1.diff(t) / N, "load angle": th1 / N}
    by_name = eom.state_space(outputs=["theta2_dot", "theta1"])
    assert by_name.outputs == {"theta2_dot": th1.diff(t) / N, "theta1": th1}


def test_accelerations_answer_for_the_coordinate_and_its_second_derivative():
    eom, th1, th2, N = geared_pair()
    acc = eom.accelerations()
    assert acc[th1] == acc[th1.diff(t, 2)]
    assert sp.simplify(acc[th1] - N * acc[th2]) == 0  # the gear ties them
    assert all(k.is_Derivative for k in acc)  # .subs(acc) replaces accelerations only


def test_a_nonlinear_spring_stores_the_integral_of_its_law():
    M, K, K3 = ds.parameters("M K K3")
    net = ds.Network().add(ds.Mass(M, "x"), ds.Spring(K, "x", law=lambda d: K * d + K3 * d**3))
    x = net.coordinate("x")
    E = net.energy()
    assert sp.expand(E - (M * x.diff(t) ** 2 / 2 + K * x**2 / 2 + K3 * x**4 / 4)) == 0
    assert net.outputs["K.energy"] == K * x**2 / 2 + K3 * x**4 / 4
    # power balance along the motion: dE/dt = supplied - dissipated = 0
    acc = net.equations().accelerations()
    assert sp.simplify(E.diff(t).subs(acc)) == 0
