"""Output sensitivities (dynsim/sensitivity.py): dy/dp = dg/dx s + dg/dp (+ dg/du du/dp, with
du/dp = 0 for a given input signal) for every output, an input-driven one and one that is a
state under another name included; against the closed form of a first-order lag driven by a
step, and against central finite differences of the simulated output."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import dynsim as ds
from dynsim.core.errors import ModelError
from dynsim.studies.sensitivity import sensitivities

T_STEP = 0.35                      # the input steps from 0 to 1 here (not on a sample)
TIMES = np.linspace(0, 2, 21)
x = sp.Symbol("x", real=True)
a, b, c, d = sp.symbols("a b c d", real=True)
u = ds.inputs("u")
WRT = [a, b, c, d, "x0:x"]


@pytest.fixture(scope="module")
def lag():
    """x' = -a x + b u, y = c x + d u (input-driven), z = x (a state by another name)."""
    return ds.StateSpace([-a * x + b * u], [x], inputs=[u], outputs={"y": c * x + d * u, "z": x})


def closed_form() -> dict:
    """(output, wrt) -> d output / d wrt (t, a, b, c, d, x0) for the lag's step response
    (u = step at T_STEP, x(0) = x0), by SymPy from the closed form, before and after the
    step."""
    t, x0 = sp.symbols("t x0", real=True)
    before = x0 * sp.exp(-a * t)
    after = b / a + (before.subs(t, T_STEP) - b / a) * sp.exp(-a * (t - T_STEP))
    forms = {"y": (c * before, c * after + d), "z": (before, after)}
    args = (t, a, b, c, d, x0)
    return {(out, w): [sp.lambdify(args, e.diff(x0 if w == "x0:x" else w)) for e in pair]
            for out, pair in forms.items() for w in WRT}


DERIVATIVES = closed_form()


def reference(output: str, wrt, v: dict) -> np.ndarray:
    """d output / d wrt from the closed form at TIMES (v: the values of a, b, c, d and
    "x0")."""
    before, after = (np.broadcast_to(f(TIMES, v[a], v[b], v[c], v[d], v["x0"]), TIMES.shape)
                     for f in DERIVATIVES[(output, wrt)])
    return np.where(TIMES >= T_STEP, after, before)


def run(lag, values, **options):
    return sensitivities(lag, 2.0, WRT, x0={x: values["x0"]}, t_eval=TIMES,
                         inputs={u: ds.signals.step(1.0, at=T_STEP)},
                         params={p: values[p] for p in (a, b, c, d)}, **options)


@settings(max_examples=12, deadline=None)
@given(st.floats(0.2, 3.0), st.floats(-2, 2), st.floats(-2, 2), st.floats(-2, 2),
       st.floats(-1, 1))
def test_output_sensitivities_are_the_closed_form_derivatives(lag, av, bv, cv, dv, x0v):
    """dy/da, dy/db, dy/dc, dy/dd, dy/dx0 and dz/d. of the lag agree with the derivatives
    of its closed-form step response to 1e-9 (relative to the sensitivity's size), with the
    sensitivities in the error control at rtol 1e-10; dy/dd is u itself."""
    values = {a: av, b: bv, c: cv, d: dv, "x0": x0v}
    S = run(lag, values, rtol=1e-10, atol=1e-12, error_control=True)
    for output in ("y", "z"):
        for w in WRT:
            ref = reference(output, w, values)
            err = np.abs(S.of(output, w) - ref).max()
            assert err <= 1e-9 * (1 + np.abs(ref).max()), (output, w, err)
    np.testing.assert_array_equal(S.of("y", d), (TIMES >= T_STEP).astype(float))
    np.testing.assert_array_equal(S.of("z", a), S.of("x", a))


def test_output_sensitivities_are_the_finite_difference_derivatives(lag):
    """Against central differences of the simulated outputs (h = 1e-5, rtol 1e-13): 1e-7
    relative, with the default step control (the model's states only)."""
    values = {a: 1.3, b: 0.7, c: 2.0, d: 0.5, "x0": 0.4}
    S = run(lag, values, rtol=1e-11, atol=1e-13)
    h = 1e-5

    def simulate(shift):
        v = {**values, **shift}
        return lag.simulate(2.0, x0={x: v["x0"]}, inputs={u: ds.signals.step(1.0, at=T_STEP)},
                            params={p: v[p] for p in (a, b, c, d)}, t_eval=TIMES,
                            rtol=1e-13, atol=1e-14)

    for w in WRT:
        key = "x0" if w == "x0:x" else w
        up, down = simulate({key: values[key] + h}), simulate({key: values[key] - h})
        for output in ("y", "z"):
            fd = (up[output] - down[output]) / (2 * h)
            err = np.abs(S.of(output, w) - fd).max()
            assert err <= 1e-7 * (1 + np.abs(fd).max()), (output, w, err)


def test_sensitivity_columns_never_take_a_name_the_model_uses():
    """A user's output "y__d__a" keeps its values (it was overwritten by dy/da), and a
    parameter x0_x beside the initial value "x0:x" gets its own sensitivity (their columns
    had the same name). x' = -a x + x0_x: dx/dx0 = e^(-a t), dx/dx0_x = (1 - e^(-a t))/a."""
    a_, p = ds.parameters("a x0_x")
    model = ds.StateSpace([-a_ * x + p], [x], outputs={"y": 2 * x, "y__d__a": 5 * x})
    t = np.linspace(0, 1, 6)
    S = sensitivities(model, 1.0, [a_, p, "x0:x"], x0={x: 1.0}, params={a_: 1.5, p: 0.5},
                      t_eval=t, rtol=1e-11, atol=1e-13)
    e = np.exp(-1.5 * t)
    xs = 0.5 / 1.5 + (1 - 0.5 / 1.5) * e
    np.testing.assert_allclose(S["y__d__a"], 5 * xs, rtol=1e-9)
    np.testing.assert_allclose(S.of("x", "x0:x"), e, rtol=1e-9)
    np.testing.assert_allclose(S.of("y", "x0:x"), 2 * e, rtol=1e-9)
    np.testing.assert_allclose(S.of("y", p), 2 * (1 - e) / 1.5, rtol=1e-9, atol=1e-14)
    np.testing.assert_allclose(S.of("y__d__a", "x0:x"), 5 * e, rtol=1e-9)


def test_an_output_named_like_a_state_but_not_that_state_is_refused():
    """A run's column "x" is the state; an output x = 2 x beside it would have a sensitivity
    no one could tell from the state's."""
    a_ = ds.parameters("a")
    # refused where the model is formed, before any sensitivity is asked of it
    with pytest.raises(ModelError, match="output x is named like the state x but is another "
                                         "quantity"):
        ds.StateSpace([-a_ * x], [x], outputs={"x": 2 * x})


def test_a_sensitivity_is_read_as_S_of_or_S_name_wrt_and_atol_is_read_by_state(lag):
    """S["y", a] is S.of("y", a) (SE01); an atol naming no state, or with one value too many,
    is refused in the model's own states, not the augmented model's."""
    values = {a: 1.3, b: 0.7, c: 2.0, d: 0.5, "x0": 0.4}
    S = run(lag, values, rtol=1e-8, atol={x: 1e-10})
    np.testing.assert_array_equal(S["y", a], S.of("y", a))
    np.testing.assert_array_equal(S["z", "x0:x"], S.of("x", "x0:x"))
    with pytest.raises(ModelError, match="atol key 'w' is not a state of this model; its "
                                         "states are x$"):
        run(lag, values, atol={"w": 1e-9})
    with pytest.raises(ModelError, match=r"sequence of 1 values \(one per state x\)"):
        run(lag, values, atol=[1e-9, 1e-9])
