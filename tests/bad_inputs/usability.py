"""Rows from the usability study (reviews/usability/REPORT.md, stumbles 16-20): what a
student coming from solve_ivp or from plain SymPy tries first."""

from __future__ import annotations

import numpy as np
import sympy as sp

import dynsim as ds
from tests.bad_inputs import Case

t = ds.t
ME = ds.ModelError


def _pendulum(tau=None):
    th = ds.coordinates("theta")
    m, l, g, c = ds.parameters("m l g c")
    tau = ds.inputs("tau") if tau is None else tau
    w = th.diff(t)
    return ds.Lagrangian(T=m * l**2 * w**2 / 2, V=-m * g * l * sp.cos(th), D=c * w**2 / 2,
                         forces={th: tau}).equations().state_space(), tau


P = {"m": 1.0, "l": 0.5, "g": 9.81, "c": 0.2}


def _run(**kw):
    ss, tau = _pendulum()
    return ss.simulate(1.0, inputs={tau: 0.0}, **kw)


def _plain_symbol_input():
    ss, tau = _pendulum(sp.Symbol("tau"))
    return ss.simulate(1.0, x0={"theta": 1.0, "theta_dot": 0.0}, inputs={tau: 1.0}, params=P)


def _no_equilibria_latex():
    x = sp.Symbol("x", real=True)
    return ds.StateSpace([x**2 + 1], [x]).equilibria()._repr_latex_()


def _latex_check(out):
    # the sentence is typeset as text (its spaces kept), not as one italic symbol
    assert out.startswith(r"$\text{no equilibria: f(x, u) = 0 has no real solution"), out


X0 = {"theta": 1.0, "theta_dot": 0.0}
ROWS = [
    Case("U16a", "x0 as a list in state order, as solve_ivp takes it",
         lambda: _run(x0=[1.0, 0.0], params=P), ME,
         r"x0 must be a dict keyed by name, not a list: write x0=\{'theta': 1.0, "
         r"'theta_dot': 0.0\}"),
    Case("U16b", "x0 as a NumPy array", lambda: _run(x0=np.array([1.0, 0.0]), params=P), ME,
         r"x0 must be a dict keyed by name, not a ndarray: write x0=\{'theta': 1.0"),
    Case("U16c", "params as a list", lambda: _run(x0=X0, params=[1.0, 0.5, 9.81, 0.2]), ME,
         r"params must be a dict keyed by name, not a list: write params=\{'c': 1.0"),
    Case("U17a", "dense_output=True, as solve_ivp takes it",
         lambda: _run(x0=X0, params=P, dense_output=True), ME,
         r"no option 'dense_output'; instead of dense_output= use t_eval="),
    Case("U17b", "args=(...) for the parameters", lambda: _run(x0=X0, params=P, args=(1,)),
         ME, r"no option 'args'; instead of args= use params="),
    Case("U19", "a plain sympy Symbol used as the applied torque, then given as an input",
         _plain_symbol_input, ME,
         r"tau is a parameter of this model .*ds.inputs\('tau'\)"),
    Case("U20", "LaTeX of 'no equilibria'", _no_equilibria_latex, check=_latex_check),
]


def _batch():
    x = sp.Symbol("x", real=True)
    return ds.StateSpace([-x], [x]).simulate(1.0, x0={x: np.array([1.0, 2.0])})


ROWS += [
    Case("V01", "t_end=True", lambda: ds.StateSpace([-sp.Symbol("x", real=True)],
                                                    [sp.Symbol("x", real=True)]).simulate(
        True, x0={"x": 1.0}), ME, r"end time t_end must be a number, not True"),
    Case("V02", "iterating over a batch result", lambda: list(_batch()), TypeError,
         r"a BatchTrajectory is read by name"),
]

ROWS += [
    Case("V03", "a batch given as a list of x0 dicts",
         lambda: _pendulum()[0].simulate_batch(1.0, x0=[X0, X0], inputs={"tau": 0.0},
                                               params=P), ME,
         r"x0 is a list of 2 dicts; a batch takes one dict whose values are arrays"),
]
