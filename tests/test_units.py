"""The dimension check (dynsim.units): every term of every derived equation has one
dimension; the handbook's printed double-pendulum torque equations fail it, named by term
and coordinate, and their corrected form passes."""

from __future__ import annotations

from pathlib import Path

import sympy as sp

import dynsim as ds
from dynsim.units import dimension, unit

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
UNITS = {"m1": "kg", "m2": "kg", "l1": "m", "l2": "m", "g": "m/s**2", "theta1": "rad",
         "theta2": "rad", "T1": "N*m", "T2": "N*m"}


def double_pendulum(rhs1, rhs2):
    """Handbook example 2.3.10 with joint torques, as printed (rhs T1, T2) or corrected."""
    t = ds.t
    th1, th2 = ds.coordinates("theta1 theta2")
    m1, m2, l1, l2, g = ds.parameters("m1 m2 l1 l2 g")
    T1, T2 = ds.inputs("T1 T2")
    d1, d2 = th1.diff(t), th2.diff(t)
    eq1 = sp.Eq((m1 + m2) * l1 * th1.diff(t, 2) + m2 * l2 * sp.cos(th1 - th2) * th2.diff(t, 2)
                + m2 * l2 * sp.sin(th1 - th2) * d2**2 + (m1 + m2) * g * sp.sin(th1),
                rhs1(T1, l1))
    eq2 = sp.Eq(l2 * th2.diff(t, 2) + l1 * sp.cos(th1 - th2) * th1.diff(t, 2)
                - l1 * sp.sin(th1 - th2) * d1**2 + g * sp.sin(th2), rhs2(T2, m2, l2))
    return ds.Newton([eq1, eq2], [th1, th2]).equations()


def test_the_printed_double_pendulum_torque_equations_fail_and_name_the_torques():
    eom = double_pendulum(lambda T1, l1: T1, lambda T2, m2, l2: T2)
    report = eom.check_units(UNITS)
    assert not report
    assert len(report.problems) == 2
    assert report.problems[0].startswith("the equation of theta1: the term T1 is")
    assert report.problems[1].startswith("the equation of theta2: the term T2 is")


def test_the_corrected_equations_pass():
    eom = double_pendulum(lambda T1, l1: T1 / l1, lambda T2, m2, l2: T2 / (m2 * l2))
    report = eom.check_units(UNITS)
    assert report, str(report)
    assert str(report) == "units: every term of every equation agrees"


def test_a_derived_pendulum_is_consistent_and_a_function_of_a_length_is_not():
    model = ds.load(EXAMPLES / "pendulum.toml")
    assert model.check_units()
    th = ds.coordinates("theta")
    l, g = ds.parameters("l g")
    eom = ds.Newton([sp.Eq(th.diff(ds.t, 2), -g / l * sp.sin(l))], [th]).equations()
    report = eom.check_units({"l": "m", "g": "m/s**2", "theta": "rad"})
    assert not report and "argument of sin" in report.problems[0]


def test_units_are_read_by_the_whitelist_and_have_si_dimensions():
    from sympy.physics.units import length, mass, time

    assert dimension(unit("N*m")) == dimension(unit("J"))
    dims = dimension(unit("kg*m/s**2"))
    assert {str(k): v for k, v in dims.items()} == {str(mass): 1, str(length): 1,
                                                      str(time): -2}
    try:
        unit("__import__('os')")
    except ds.ModelError as exc:
        assert "not allowed" in str(exc)
    else:
        raise AssertionError("a hostile unit was accepted")
