"""Code generation by the model's structure (issue 10): the Jacobian from the entries a
state appears in, a diagonal mass block solved by division, a large model's equations in a
unit of their own. Each path must give what the dense one gives."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from dynsim import examples
from dynsim.model import contract_of
from dynsim.numeric import codegen

from ..helpers import chain_eigenvalues


def chain(n, coupled=False):
    ex = examples.mass_chain(n, relative=coupled)
    return ex.net.state_space(), ex.values


def test_the_sparse_jacobian_is_the_models_jacobian_and_radau_follows_it():
    ss, values = chain(6)
    code = codegen.generate(contract_of(ss), [], {})
    # only the entries a state appears in are written (a chain: a few per row)
    assert code.jacobian_source.count("J[") < 0.3 * len(ss.states) ** 2
    lin = ss.linearize(x0={x: 0.0 for x in ss.state_names}, u0={ss.inputs[0]: 0.0},
                       params=values)
    eig = np.sort_complex(np.linalg.eigvals(np.array(lin.A, dtype=float)))
    np.testing.assert_allclose(eig, chain_eigenvalues(6), rtol=1e-10)
    x0 = {x: 0.0 for x in ss.state_names}
    a = ss.simulate(2.0, x0=x0, params=values, inputs={ss.inputs[0]: 1.0}, method="Radau",
                    rtol=1e-10, atol=1e-12, t_eval=np.linspace(0, 2, 21))
    b = ss.simulate(2.0, x0=x0, params=values, inputs={ss.inputs[0]: 1.0}, method="RK45",
                    rtol=1e-10, atol=1e-12, t_eval=np.linspace(0, 2, 21))
    np.testing.assert_allclose(a.states, b.states, atol=1e-8)


@pytest.mark.parametrize("coupled", [False, True], ids=["diagonal", "coupled"])
def test_a_diagonal_or_coupled_mass_block_gives_the_same_motion(coupled):
    ss, values = chain(4, coupled=coupled)
    code = codegen.generate(contract_of(ss), [], {})
    assert f"#define EB_DIAGONAL {int(not coupled)}" in code.source
    x0 = {x: 0.0 for x in ss.state_names}
    res = ss.simulate(3.0, x0=x0, params=values, inputs={ss.inputs[0]: 1.0}, rtol=1e-10,
                      atol=1e-12, t_eval=np.linspace(0, 3, 31))
    # against SciPy on the same first-order model, evaluated from the symbolic equations
    from scipy.integrate import solve_ivp

    E, phi = ss.implicit
    sub = {**values, ss.inputs[0]: 1.0}
    f = sp.lambdify([ss.states], sp.Matrix(E).subs(sub).LUsolve(sp.Matrix(phi).subs(sub)))
    ref = solve_ivp(lambda t, x: np.ravel(f(x)), (0, 3), np.zeros(len(ss.states)),
                    rtol=1e-11, atol=1e-13, t_eval=np.linspace(0, 3, 31))
    np.testing.assert_allclose(res.states, ref.y.T, atol=1e-8)


def test_large_equations_in_their_own_unit_give_the_same_motion(monkeypatch):
    ss, values = chain(5)
    x0 = {x: 0.0 for x in ss.state_names}
    opts = dict(x0=x0, params=values, inputs={ss.inputs[0]: 1.0}, rtol=1e-9, atol=1e-12,
                t_eval=np.linspace(0, 2, 41))
    inline = ss.simulate(2.0, **opts)
    assert codegen.generate(contract_of(ss), [], {}).equations_source == ""
    monkeypatch.setattr(codegen, "SPLIT_EQUATIONS", 0)
    code = codegen.generate(contract_of(ss), [], {})
    assert "void model_phi" in code.equations_source
    split, _ = chain(5)  # a new model: a new compiled library
    res = split.simulate(2.0, **opts)
    assert res.stats["compile_cached"] is False
    # the same model: -O1 and -O2 (no contraction, no fast-math) may round a last digit
    # apart (libm calls, inlining), which the step-size control can amplify; the motions
    # agree to the tolerance (each build is itself deterministic)
    np.testing.assert_allclose(res.states, inline.states, rtol=1e-6, atol=1e-9)
