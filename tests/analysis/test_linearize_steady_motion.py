"""Affine linearization about a steady motion of a model that keeps holonomic constraints as
invariants beside nonholonomic ones (references review F2, F7: the Whipple bicycle)."""

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from dynsim.core.symbols import t


@pytest.fixture(scope="module")
def sleigh():
    """A knife edge on the plane z = 0 (holonomic) with -sin(th) x' + cos(th) y' = 0,
    reduced to the independent speeds th', x'."""
    x, y, th, z = ds.coordinates("x y theta z")
    m, inertia, g = ds.parameters("m I g")
    T = m / 2 * (x.diff(t)**2 + y.diff(t)**2 + z.diff(t)**2) + inertia / 2 * th.diff(t)**2
    lg = ds.Lagrangian(T, m * g * z, constraints=[z],
                       nonholonomic=[-sp.sin(th) * x.diff(t) + sp.cos(th) * y.diff(t)])
    ss = lg.equations().state_space(independent=[x, th])
    return ss, (x, y, th, z), {m: 1.0, inertia: 0.5, g: 9.81}


def test_straight_running_linearizes_in_independent_coordinates(sleigh):
    """Running straight at x' = V (x advances: not an equilibrium): y' = tan(th) x' gives
    d y'/d th = V; th' and x' are constant. z, which the constraint fixes, is dropped."""
    ss, (x, y, th, z), p = sleigh
    V = 2.0
    lin = ss.linearize(x0={x: 0, y: 0, th: 0, z: 0, x.diff(t): V, th.diff(t): 0}, params=p,
                       affine=True, t0=0)
    assert "z" not in lin.state_names
    names = list(lin.state_names)
    A = np.array(lin.A.tolist(), dtype=float)
    expected = np.zeros_like(A)
    expected[names.index("theta"), names.index("theta_dot")] = 1.0
    expected[names.index("x"), names.index("x_dot")] = 1.0
    expected[names.index("y"), names.index("theta")] = V
    np.testing.assert_allclose(A, expected, atol=1e-12)
    f0 = np.array(lin.f0.tolist(), dtype=float).ravel()
    assert f0[names.index("x")] == pytest.approx(V) and np.count_nonzero(f0) == 1


def test_a_point_off_the_holonomic_constraint_is_refused_naming_it(sleigh):
    ss, (x, y, th, z), p = sleigh
    with pytest.raises(ds.ModelError, match=r"off the constraint z = 0"):
        ss.linearize(x0={x: 0, y: 0, th: 0, z: 0.1, x.diff(t): 1.0, th.diff(t): 0}, params=p,
                     affine=True, t0=0)
