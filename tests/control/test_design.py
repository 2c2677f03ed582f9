"""Controller design (dynsim/design.py): the weights' and poles' conditions are checked in
dynsim's words (which state, input or pole), and a legal design matches its definition
(eig(A - B K) at the requested poles; the Riccati gain of python-control)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import dynsim as ds
from dynsim.analysis.linear import LinearModel
from dynsim.core.errors import ModelError


def linear(A, B, C=None, states=None, inputs=None, outputs=None) -> LinearModel:
    A, B = np.atleast_2d(A).astype(float), np.atleast_2d(B).astype(float)
    n, m = B.shape
    C = np.eye(n) if C is None else np.atleast_2d(C).astype(float)
    states = states or [f"x{k + 1}" for k in range(n)]
    inputs = inputs or [f"u{k + 1}" for k in range(m)]
    outputs = outputs or [f"y{k + 1}" for k in range(C.shape[0])]
    return LinearModel(sp.Matrix(A), sp.Matrix(B), sp.Matrix(C),
                       sp.zeros(C.shape[0], m), tuple(states), tuple(inputs),
                       tuple(outputs), {}, {}, {})


SERVO = linear([[0, 1], [0, -10]], [[0], [100]], states=["theta", "theta_dot"],
               inputs=["tau"])


def closed_loop_poles(lin, K) -> np.ndarray:
    A, B, _, _ = lin.arrays()
    by_name = {str(v): v for v in K.inputs}
    gain = np.array([[float(K.outputs[u].diff(by_name[f"{K.name}.{x}"]))
                      for x in lin.state_names] for u in lin.input_names])
    return np.sort_complex(np.linalg.eigvals(A + B @ gain))


def test_q_negative_definite_is_refused_as_not_semidefinite():
    """CT21: Q = -I gave SciPy's 'Hamiltonian pencil has eigenvalues too close to the
    imaginary axis'; a negative weight is named."""
    with pytest.raises(ModelError, match="Q must be positive semidefinite.*-1"):
        ds.design.lqr(SERVO, Q=-np.eye(2), R=[[1]])


def test_r_zero_is_refused_as_not_definite():
    """CT22: R = 0 gave 'Matrix r is numerically singular'."""
    with pytest.raises(ModelError, match="R must be positive definite.*tau"):
        ds.design.lqr(SERVO, Q=np.eye(2), R=[[0]])


@settings(max_examples=8, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=2, max_size=2), st.floats(0.01, 3))
def test_any_q_with_a_negative_eigenvalue_is_refused(eig, angle):
    """Q = V diag(eig) V' with a rotation V: refused when an eigenvalue is < 0; with both
    eigenvalues clearly positive the gain stabilizes the loop."""
    c, s = np.cos(angle), np.sin(angle)
    V = np.array([[c, -s], [s, c]])
    Q = V @ np.diag(eig) @ V.T
    Q = (Q + Q.T) / 2
    if min(eig) < -1e-9:
        with pytest.raises(ModelError, match="Q must be positive semidefinite"):
            ds.design.lqr(SERVO, Q=Q, R=[[1.0]])
    elif min(eig) > 0.05:
        K = ds.design.lqr(SERVO, Q=Q, R=[[1.0]])
        assert np.all(closed_loop_poles(SERVO, K).real < 0)


def test_a_pole_repeated_beyond_the_inputs_is_refused_naming_it():
    """CT26: [-1, -1] for a one-input plant gave SciPy's 'repeated more than rank(B)
    times'; dynsim names the pole, its count and the inputs."""
    with pytest.raises(ModelError, match=r"pole -1 is asked for 2 times.*1 independent "
                                         r"input \(tau\)"):
        ds.design.place(SERVO, [-1.0, -1.0])


def test_an_uncontrollable_state_is_named():
    """CT28: x1' = -x1 + u, x2' = -2 x2: x2 is out of u's reach, its mode -2 stays."""
    lin = linear([[-1, 0], [0, -2]], [[1], [0]], inputs=["u"])
    with pytest.raises(ModelError, match="state x2 is not controllable from input u.*-2"):
        ds.design.place(lin, [-3.0, -4.0])
    K = ds.design.place(lin, [-3.0, -2.0])  # the fixed mode asked where it is: placed
    assert np.allclose(closed_loop_poles(lin, K), [-3.0, -2.0])


def test_an_uncontrollable_combination_is_named_as_a_combination():
    """Two identical states driven by one input: x1 - x2 is out of reach (a mode at -1)."""
    lin = linear([[-1, 0], [0, -1]], [[1], [1]], inputs=["u"])
    with pytest.raises(ModelError, match="state combination 1 x1 - 1 x2"):
        ds.design.place(lin, [-3.0, -1.0 + 0.5])


def test_lqr_refuses_an_unstable_mode_out_of_reach():
    """x1' = x1 (unstable), x2' = -2 x2 + u: no feedback stabilizes x1."""
    lin = linear([[1, 0], [0, -2]], [[0], [1]], inputs=["u"])
    with pytest.raises(ModelError, match="state x1 is not controllable.*not stable"):
        ds.design.lqr(lin, Q=np.eye(2), R=[[1.0]])


def test_an_unobservable_state_is_named_for_the_observer():
    """By duality: y = x1 does not see x2; observer_gain names it."""
    lin = linear([[-1, 0], [0, -2]], [[0], [0]], C=[[1, 0]], inputs=["u"], outputs=["y"])
    with pytest.raises(ModelError, match="state x2 is not observable from output y"):
        ds.design.observer_gain(lin, [-5.0, -6.0])


@settings(max_examples=15, deadline=None)
@given(st.lists(st.floats(-2, 2), min_size=4, max_size=4),
       st.lists(st.floats(0.5, 8), min_size=2, max_size=2, unique=True))
def test_distinct_poles_on_a_controllable_plant_are_placed(a, poles):
    """Companion-form plants (always controllable): eig(A - B K) are the requested poles."""
    A = np.array([[0, 1], [a[0], a[1]]])
    lin = linear(A, [[0], [1]])
    poles = sorted(-p for p in poles)
    if abs(poles[0] - poles[1]) < 1e-3:
        return
    K = ds.design.place(lin, poles)
    assert np.allclose(closed_loop_poles(lin, K).real, poles, atol=1e-6)
