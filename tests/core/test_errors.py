"""Bad input gets an error in the user's own terms: it names the coordinate or parameter."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from dynsim.examples import pendulum

t = ds.t


def test_force_keyed_by_a_non_coordinate():
    x = ds.coordinates("x")
    m = ds.parameters("m")
    F = ds.inputs("F")
    with pytest.raises(ds.ModelError, match=r"forces has a key F.*not one of the coordinates"):
        ds.Lagrangian(m * x.diff(t) ** 2 / 2, forces={F: 1})


def test_kinetic_energy_singular_combination_named():
    x, y = ds.coordinates("x y")
    m, k = ds.parameters("m k")
    T = m * (x.diff(t) + y.diff(t)) ** 2 / 2
    with pytest.raises(ds.ModelError, match=r"not positive definite.*x'.*y'"):
        ds.Lagrangian(T, k * (x**2 + y**2) / 2).equations()


def test_negative_kinetic_energy_rejected():
    x = ds.coordinates("x")
    m, k = ds.parameters("m k")
    with pytest.raises(ds.ModelError, match="indefinite"):
        ds.Lagrangian(-m * x.diff(t) ** 2 / 2, k * x**2 / 2).equations()


def test_constraint_with_velocity_rejected():
    x, th = ds.coordinates("x theta")
    m, r = ds.parameters("m r")
    T = m * x.diff(t) ** 2 / 2 + m * th.diff(t) ** 2 / 2
    with pytest.raises(ds.ModelError, match="constraint 1.*velocity of theta, x.*holonomic"):
        ds.Lagrangian(T, constraints=[x.diff(t) - r * th.diff(t)]).equations()


def test_unknown_parameter_name():
    ss = pendulum().model.equations().state_space()
    with pytest.raises(ds.ParameterError, match=r"'k', which is not a parameter.*c, g, l, m"):
        ss.linearize(params={"k": 1})


def test_missing_parameters_for_numeric_result():
    ex = pendulum()
    ss = ex.model.equations().state_space()
    with pytest.raises(ds.ParameterError, match="parameter.*c, g"):
        ss.trim(params={ex.m: 1, ex.l: 1})
    with pytest.raises(ds.ParameterError, match="modes.*c, g, l, m"):
        ss.linearize().modes()


def test_linearize_away_from_equilibrium_shows_f():
    ex = pendulum()
    ss = ex.model.equations().state_space()
    with pytest.raises(ds.EquilibriumError, match=r"not an equilibrium.*theta_dot = -g\*sin"):
        ss.linearize(x0={ex.theta: 1})


def test_unknown_state_key():
    ss = pendulum().model.equations().state_space()
    with pytest.raises(ds.ModelError, match="'phi' is not a state.*theta, theta_dot"):
        ss.linearize(x0={"phi": 1})


def test_function_of_time_not_declared():
    x = ds.coordinates("x")
    y = sp.Function("y")(t)
    m = ds.parameters("m")
    with pytest.raises(ds.ModelError, match=r"y\(t\), a function of time that is not among"):
        ds.Lagrangian(m * x.diff(t) ** 2 / 2 + m * y * x, coordinates=[x]).equations()


def test_newton_equation_count_and_python_equality():
    x, y = ds.coordinates("x y")
    m = ds.parameters("m")
    with pytest.raises(ds.ModelError, match="1 equation.*2 coordinate"):
        ds.Newton([m * x.diff(t, 2)], [x, y])
    with pytest.raises(ds.ModelError, match="sympy.Eq"):
        ds.Newton([m * x.diff(t, 2) == 0], [x])


def test_newton_nonlinear_in_acceleration():
    x = ds.coordinates("x")
    m = ds.parameters("m")
    with pytest.raises(ds.ModelError, match="not linear in the acceleration of x"):
        ds.Newton([m * x.diff(t, 2) ** 2 + x], [x]).equations()


def test_massless_coordinate_with_only_friction_is_explained():
    x1, x2 = ds.coordinates("x1 x2")
    m, k, F = ds.parameters("m k F_c")
    newton = ds.Newton([sp.Eq(F * sp.sign(x1.diff(t)) * x1.diff(t), k * (x2 - x1)),
                        sp.Eq(m * x2.diff(t, 2), -k * (x2 - x1))], [x1, x2])
    with pytest.raises(ds.ModelError, match="equation of x1 is not linear in the velocity of x1"):
        newton.equations().state_space()


def test_velocity_coupled_coordinate_without_inertia_is_named():
    x, y = ds.coordinates("x y")
    m, k = ds.parameters("m k")
    T = m * x.diff(t) ** 2 / 2 + m * x.diff(t) * y.diff(t)
    with pytest.raises(ds.ModelError, match="coordinate y lacks inertia of its own"):
        ds.Lagrangian(T, k * (x**2 + y**2) / 2).equations()


def test_coordinate_that_nothing_determines_is_named():
    x, y = ds.coordinates("x y")
    m, k, F0 = ds.parameters("m k F_0")
    # y has no inertia or damping, and its equation (F_0 = 0) does not involve it.
    eom = ds.Lagrangian(m * x.diff(t) ** 2 / 2, k * x**2 / 2 + F0 * y).equations()
    with pytest.raises(ds.ModelError, match="coordinate.*y have neither inertia nor damping"):
        eom.state_space()


def test_time_varying_model_needs_an_instant_to_linearize():
    x = ds.coordinates("x")
    m, k, w = ds.parameters("m k omega")
    ss = ds.Lagrangian(m * x.diff(t) ** 2 / 2, k * x**2 / 2,
                       forces={x: sp.sin(w * t)}).equations().state_space()
    with pytest.raises(ds.ModelError, match="depends explicitly on time.*t0="):
        ss.linearize()
    lin = ss.linearize(t0=0)
    assert lin.A[1, 0] == -k / m


def test_input_inside_the_momentum_is_rejected():
    x = ds.coordinates("x")
    m = ds.parameters("m")
    u = ds.inputs("u_dot")  # a base velocity inside T would need its derivative
    with pytest.raises(ds.ModelError, match="momentum dL/dx' depends on input u_dot"):
        ds.Lagrangian(m * (x.diff(t) + u) ** 2 / 2).equations()


def test_every_error_dynsim_raises_on_purpose_has_one_base_and_one_home():
    """`except ds.DynsimError` catches every kind (each still the built-in it refines), and
    every public exception class of the package is defined in core/errors.py."""
    import ast
    import inspect
    from pathlib import Path

    from dynsim.core import errors

    kinds = [c for _, c in inspect.getmembers(errors, inspect.isclass)
             if c.__module__ == errors.__name__]
    for c in kinds:
        assert issubclass(c, ds.DynsimError | ds.DynsimWarning), c
    assert issubclass(ds.ModelError, ValueError) and issubclass(ds.CompileError, RuntimeError)
    assert issubclass(ds.SimulationError, RuntimeError)
    elsewhere = []
    src = Path(errors.__file__).parents[1]
    for path in src.rglob("*.py"):
        if path.name == "errors.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef) and not node.name.startswith("_") and any(
                    getattr(b, "id", getattr(b, "attr", "")).endswith(("Error", "Warning"))
                    for b in node.bases):
                elsewhere.append(f"{path.relative_to(src)}: {node.name}")
    assert elsewhere == []


def test_simulate_is_the_verb():
    """ds.simulate(model, ...) is the function every model's .simulate calls."""
    x = ds.coordinates("x")
    ss = ds.StateSpace([-x], [x])
    a = ds.simulate(ss, 1.0, x0={x: 1.0}, rtol=1e-10, atol=1e-12)
    b = ss.simulate(1.0, x0={x: 1.0}, rtol=1e-10, atol=1e-12)
    assert a.status == b.status == "ok"
    assert a[x][-1] == b[x][-1]
    assert abs(a[x][-1] - np.exp(-1.0)) < 1e-9
