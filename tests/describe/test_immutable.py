"""A description is fixed once built: nothing can change it behind the cached equations."""

from __future__ import annotations

import pytest
import sympy as sp

import dynsim as ds

t = ds.t


def spring_mass():
    x = ds.coordinates("x")
    M, K = ds.parameters("M K")
    return ds.Lagrangian(M * x.diff(t) ** 2 / 2, K * x**2 / 2), x, M, K


@pytest.mark.parametrize("name", ["T", "V", "D", "forces", "coordinates", "constraints"])
def test_lagrangian_energies_cannot_be_reassigned_after_deriving(name):
    L, *_ = spring_mass()
    L.equations()
    with pytest.raises(AttributeError, match=rf"Lagrangian\.{name} cannot be changed.*new "
                                             r"ds\.Lagrangian"):
        setattr(L, name, 0)


def test_the_spring_force_stays_in_the_equations_when_one_tries_to_remove_v():
    L, x, M, K = spring_mass()
    before = L.equations().forcing
    with pytest.raises(AttributeError):
        L.V = 0
    assert L.equations().forcing == before == sp.Matrix([-K * x])


def test_forces_and_coordinates_are_copies_or_read_only():
    L, x, M, K = spring_mass()
    with pytest.raises(TypeError):
        L.forces[x] = 1  # a read-only mapping
    L.coordinates.append(sp.Function("y")(t))  # a copy: the description keeps one coordinate
    assert L.coordinates == [x]
    assert L.equations().coordinates == [x]


def test_network_parts_is_a_tuple_and_add_re_derives():
    M, K, B = ds.parameters("M K B")
    net = ds.Network().add(ds.Mass(M, "x"), ds.Spring(K, "x"))
    undamped = net.equations().forcing
    assert isinstance(net.parts, tuple)
    with pytest.raises(TypeError, match=r"add parts with net.add"):
        net.parts.append(ds.Damper(B, "x"))
    with pytest.raises(AttributeError, match="net.add"):
        net.parts = ()
    net.add(ds.Damper(B, "x"))
    damped = net.equations().forcing
    x = net.coordinate("x")
    assert undamped == sp.Matrix([-K * x])
    assert sp.expand(damped[0] - (-K * x - B * x.diff(t))) == 0
