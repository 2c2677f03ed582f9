"""A cube root means the same in every stage: z**(1/3) (and cbrt) is SymPy's principal
root, complex for z < 0, so the compiled model has no real value there (as trim and
linearize say); sympy.real_root(z, 3) is the real root, also in C."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

import dynsim as ds

x = sp.Symbol("x", real=True)


@pytest.mark.parametrize("root", [sp.cbrt(x), x ** sp.Rational(1, 3)])
def test_principal_cube_root_matches_scipy_where_real_and_refuses_negative_values(root):
    ss = ds.StateSpace([1 - root], [x])
    r = ss.simulate(1.0, x0={x: 8.0}, t_eval=[1.0], rtol=1e-11, atol=1e-13)
    ref = solve_ivp(lambda t, y: [1 - np.cbrt(y[0])], (0, 1), [8.0], rtol=1e-12, atol=1e-14)
    assert r["x"][-1] == pytest.approx(ref.y[0, -1], rel=1e-9)
    with pytest.raises(ds.SimulationError, match=r"real_root"):
        ss.simulate(1.0, x0={x: -8.0}, t_eval=[1.0])


def test_real_root_is_the_real_cube_root_in_c():
    ss = ds.StateSpace([1 - sp.real_root(x, 3)], [x])
    r = ss.simulate(1.0, x0={x: -8.0}, t_eval=[1.0], rtol=1e-11, atol=1e-13)
    ref = solve_ivp(lambda t, y: [1 - np.cbrt(y[0])], (0, 1), [-8.0], rtol=1e-12, atol=1e-14)
    assert r["x"][-1] == pytest.approx(ref.y[0, -1], rel=1e-9)
