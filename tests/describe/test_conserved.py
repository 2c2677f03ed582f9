"""Noether's theorem: a first integral is reported only when it is conserved, and every one
reported has zero time derivative along the equations of motion."""

from __future__ import annotations

import sympy as sp

import dynsim as ds
from dynsim.examples import n_link_pendulum

t = ds.t


def rate_along_motion(L, P):
    """dP/dt with the accelerations of the equations of motion substituted."""
    acc = L.equations().accelerations()
    return sp.simplify(P.diff(t).subs(acc))


def test_two_masses_joined_by_a_damper_conserve_only_their_total_momentum():
    x, y = ds.coordinates("x y")
    m1, m2, c = ds.parameters("m1 m2 c")
    L = ds.Lagrangian(m1 * x.diff(t) ** 2 / 2 + m2 * y.diff(t) ** 2 / 2,
                      D=c * (x.diff(t) - y.diff(t)) ** 2 / 2)
    found = L.conserved_quantities()
    # the damper's internal force moves momentum between the masses, and dissipates energy
    assert list(found.values()) == [m1 * x.diff(t) + m2 * y.diff(t)]
    assert "h" not in found
    for P in found.values():
        assert rate_along_motion(L, P) == 0


def test_a_damper_to_ground_or_a_force_breaks_the_momentum_of_that_coordinate_only():
    x, y = ds.coordinates("x y")
    m1, m2, c = ds.parameters("m1 m2 c")
    F = ds.inputs("F")
    damped = ds.Lagrangian(m1 * x.diff(t) ** 2 / 2, D=c * x.diff(t) ** 2 / 2)
    assert damped.conserved_quantities() == {}
    pushed = ds.Lagrangian(m1 * x.diff(t) ** 2 / 2 + m2 * y.diff(t) ** 2 / 2, forces={x: F})
    assert pushed.conserved_quantities() == {"p_y": m2 * y.diff(t)}


def test_a_time_dependent_potential_conserves_no_energy():
    x = ds.coordinates("x")
    m, k, w = ds.parameters("m k w")
    L = ds.Lagrangian(m * x.diff(t) ** 2 / 2, k * sp.cos(w * t) * x**2 / 2)
    assert L.conserved_quantities() == {}


def test_a_spring_between_free_masses_conserves_total_momentum_and_energy():
    x, y = ds.coordinates("x y")
    m1, m2, k = ds.parameters("m1 m2 k")
    L = ds.Lagrangian(m1 * x.diff(t) ** 2 / 2 + m2 * y.diff(t) ** 2 / 2, k * (x - y) ** 2 / 2)
    found = L.conserved_quantities()
    assert set(found) == {"p_x + p_y", "h"}
    for P in found.values():
        assert rate_along_motion(L, P) == 0


def test_a_rigid_link_between_two_masses_keeps_their_total_momentum_and_energy():
    # x - y = 0 reacts equally and oppositely on both masses: it moves no net momentum
    x, y = ds.coordinates("x y")
    m1, m2, k = ds.parameters("m1 m2 k")
    L = ds.Lagrangian(m1 * x.diff(t) ** 2 / 2 + m2 * y.diff(t) ** 2 / 2, constraints=[x - y])
    found = L.conserved_quantities()
    assert found["p_x + p_y"] == m1 * x.diff(t) + m2 * y.diff(t)
    assert "h" in found
    pinned = ds.Lagrangian(m1 * x.diff(t) ** 2 / 2 + m2 * y.diff(t) ** 2 / 2,
                           constraints=[x - sp.sin(t)])
    assert "h" not in pinned.conserved_quantities()  # a moving constraint does work


def test_the_double_pendulum_conserves_its_energy_and_no_momentum():
    p = n_link_pendulum(2)
    found = p.model.conserved_quantities()
    assert set(found) == {"h"}
    assert sp.simplify(found["h"] - (p.T + p.V)) == 0


def test_a_symmetry_whose_direction_depends_on_the_parameters_is_found():
    # V depends on a x - b y only: shifting x by b and y by a leaves L unchanged
    x, y = ds.coordinates("x y")
    m1, m2, k, a, b = ds.parameters("m1 m2 k a b")
    L = ds.Lagrangian(m1 * x.diff(t) ** 2 / 2 + m2 * y.diff(t) ** 2 / 2,
                      k * (a * x - b * y) ** 2 / 2)
    momenta = {k_: P for k_, P in L.conserved_quantities().items() if k_ != "h"}
    assert len(momenta) == 1
    (P,) = momenta.values()
    assert sp.simplify(P / (m2 * y.diff(t)) - (b * m1 * x.diff(t) / (a * m2 * y.diff(t)) + 1)) == 0
    assert rate_along_motion(L, P) == 0
