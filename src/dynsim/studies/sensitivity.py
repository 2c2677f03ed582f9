"""Forward sensitivities of a model's states and outputs to its parameters and initial state.

For a model E(x, p, t) x' = phi(x, u, p, t), y = g(x, u, p, t), the sensitivity of the state
to a parameter p_j, s_j = dx/dp_j, satisfies the variational equation (the model
differentiated with respect to p_j along its own solution; Hairer, Norsett & Wanner,
*Solving ODEs I*, section I.14, and the forward method of CVODES):

    E s_j' + K_j x' = (dphi/dx) s_j + dphi/dp_j,   K_j = sum_k (dE/dx_k) s_jk + dE/dp_j,

with s_j(t0) = 0, and to the initial value x_k(t0), s = dx/dx_k(t0), the same equation
without dphi/dp_j (and no dE/dp_j), with s(t0) = e_k. The output sensitivities follow by
the chain rule through the output map,

    dy/dp_j = (dg/dx) s_j + dg/dp_j + (dg/du) du/dp_j,

in which du/dp_j = 0: the input signals are given as functions of time alone, not of the
model's parameters or initial state (so y = c x + d u has dy/dd = u and dy/dc = x +
c s_c). An output that is a state under another name (y = x, v = x') has that state's
sensitivity. Every output has its own sensitivity column, so a fit can use any output.

The K_j x' term is kept on the left: the augmented model (x, s_1, ..., s_m) is again a
descriptor model, E_aug z' = phi_aug, with E_aug block lower triangular (E on its diagonal),
so the compiled integrators solve it as they solve any model (no symbolic inverse), and the
Jacobians dphi/dx, dphi/dp, dE/dx, dE/dp are exact (symbolic). The sensitivities take part
in the error control only when asked (``error_control=True``); by default they do not, as
CVODES' errconS by default (see ``sensitivities``).

``sensitivity_model`` builds that model (once per model and set of names; it is cached on
the model); ``sensitivities`` simulates it and returns the trajectory with the
sensitivities beside it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp

from ..contract.model import key_name
from ..core.errors import ModelError
from ..core.printing import text
from ..form.statespace import StateSpace
from ..run.options import DEFAULT_ATOL, DEFAULT_RTOL
from ..run.simulate import RTOL_FLOOR, _atol


@dataclass(frozen=True)
class SensitivityModel:
    """The augmented model and where each sensitivity lives in it."""

    model: StateSpace            # states: the original's, then s_j for each name in wrt
    base: StateSpace
    wrt: tuple[str, ...]         # parameter names and initial-state names ("x0:theta")
    state_names: tuple[str, ...]  # the original states
    output_names: tuple[str, ...]  # the original outputs
    # (state or output, wrt) -> the augmented model's state or output that holds its
    # sensitivity: "x__d__a" as a rule, made unique against every name the model has (a
    # user's output "y__d__a" is not overwritten by dy/da)
    columns: Mapping[tuple[str, str], str]

    def state_sensitivity(self, state: str, wrt: str) -> str:
        return self.columns[(state, wrt)]

    def output_sensitivity(self, output: str, wrt: str) -> str:
        return self.columns[(output, wrt)]


def _wrt_names(ss: StateSpace, wrt) -> tuple[list[sp.Symbol], list[int], tuple[str, ...]]:
    """The parameters and initial states asked for: ``wrt`` lists parameters (symbols or
    names) and, as "x0:<state>" or ("x0", state), initial values."""
    if isinstance(wrt, str | sp.Basic):
        wrt = [wrt]
    params = {p.name: p for p in ss.parameters}
    ps, ks, names = [], [], []
    for w in wrt:
        if isinstance(w, tuple) and len(w) == 2 and w[0] == "x0":
            w = f"x0:{key_name(w[1])}"
        name = key_name(w) if not isinstance(w, str) else w
        if name.startswith("x0:"):
            state = name[3:]
            if state not in ss.state_names:
                raise ModelError(f"sensitivities: {name!r} names the initial value of "
                                 f"{state!r}, which is not a state; the states are "
                                 f"{', '.join(ss.state_names)}")
            ks.append(ss.state_names.index(state))
        elif name in params:
            ps.append(params[name])
        else:
            raise ModelError(f"sensitivities: {name!r} is not a parameter of the model; its "
                             f"parameters are {', '.join(sorted(params)) or 'none'} (an "
                             "initial value is named 'x0:<state>')")
        if name in names:
            raise ModelError(f"sensitivities: {name!r} is asked for twice")
        names.append(name)
    if not names:
        raise ModelError("sensitivities: give at least one parameter or initial value")
    return ps, ks, tuple(names)


def sensitivity_model(model: StateSpace, wrt) -> SensitivityModel:
    """The model augmented with the sensitivities to ``wrt`` (see the module docstring)."""
    _refuse_unsupported(model)
    ps, ks, names = _wrt_names(model, wrt)
    memo = model.contract.cache.setdefault("sensitivity_models", {})
    if names in memo:
        return memo[names]
    E, phi = model.implicit
    states = list(model.states)
    n = len(states)
    X = sp.symbols(f"_sx0:{n}", real=True)
    to_sym = dict(zip(states, X))  # (xreplace meets q'(t) before the q(t) inside it)
    back = dict(zip(X, states))
    Es, phis = E.xreplace(to_sym), phi.xreplace(to_sym)
    if any(isinstance(a, sp.Derivative) for a in (Es.atoms(sp.Derivative)
                                                   | phis.atoms(sp.Derivative))):
        raise ModelError("sensitivities: the model holds a derivative that is not a state")
    J = phis.jacobian(X)
    dE = [Es.diff(x) for x in X] if any(Es.has(x) for x in X) else None
    outputs = {k: sp.sympify(v).xreplace(to_sym) for k, v in model.outputs.items()}
    alias = _output_states(model, outputs, X)
    G = sp.Matrix(list(outputs.values())).jacobian(X) if outputs else None
    m = len(names)
    column = _column_namer(model)
    columns: dict[tuple[str, str], str] = {}
    for w in names:
        for state in model.state_names:
            columns[(state, w)] = column(state, w)
    S = [[sp.Symbol(columns[(model.state_names[k], w)], real=True) for k in range(n)]
         for w in names]
    big_E = sp.zeros(n * (1 + m), n * (1 + m))
    big_E[:n, :n] = Es
    rows = list(phis)
    out_aug = dict(outputs)
    pi = 0
    for j, w in enumerate(names):
        s = sp.Matrix(S[j])
        is_param = not w.startswith("x0:")
        p = ps[pi] if is_param else None
        K = _mass_rate(Es, dE, s, p if is_param else None)
        lo = n * (1 + j)
        big_E[lo:lo + n, :n] = K
        big_E[lo:lo + n, lo:lo + n] = Es
        rhs = J * s + (phis.diff(p) if is_param else sp.zeros(n, 1))
        rows.extend(rhs)
        _output_sensitivities(outputs, alias, G, s, p if is_param else None, w, column,
                              columns, out_aug)
        if is_param:
            pi += 1
    aug_states = [*states, *[x for row in S for x in row]]
    back_all = {**back}
    aug = StateSpace.from_implicit(
        big_E.xreplace(back_all), [r.xreplace(back_all) for r in rows], aug_states,
        inputs=model.inputs, outputs={k: v.xreplace(back_all) for k, v in out_aug.items()}
        if out_aug else None, name=model.name)
    out = SensitivityModel(aug, model, names, tuple(model.state_names),
                           tuple(model.output_names), columns)
    memo[names] = out
    return out


def _refuse_unsupported(model: StateSpace) -> None:
    """Sensitivities of a smooth model only, without samples or events of its own."""
    if not isinstance(model, StateSpace):
        raise ModelError("sensitivities need a StateSpace (eom.state_space() or "
                         "ds.StateSpace(...))")
    if model.contract.samples:
        raise ModelError("sensitivities of a model with sampled (discrete) states are not "
                         "available: the samples' updates are not differentiated")
    if model.events:
        raise ModelError("sensitivities of a model with events of its own ("
                         f"{', '.join(e.label for e in model.events)}) are not available: the "
                         "jumps of its state are not differentiated")
    surfaces = model.contract.switching_surfaces
    if surfaces:
        first = text(model.contract.table.to_sympy(surfaces[0]))
        raise ModelError(f"sensitivities of a model with non-smooth terms (it switches where "
                         f"{first} = 0: a sign, Abs, friction, saturation or switch) are not "
                         "available: at a switch the sensitivities jump, and those jump "
                         "conditions are not computed; a smooth model only")


def _mass_rate(Es: sp.Matrix, dE, s: sp.Matrix, p) -> sp.Matrix:
    """K_j = sum_k dE/dx_k s_jk + dE/dp_j (``p`` None for an initial value): the rate of
    the mass matrix along a sensitivity, kept on the left."""
    n = Es.shape[0]
    K = sp.zeros(n, n)
    if dE is not None:
        for k in range(n):
            if any(dE[k]):
                K += dE[k] * s[k]
    if p is not None and Es.has(p):
        K += Es.diff(p)
    return K


def _output_sensitivities(outputs: Mapping, alias: dict, G, s: sp.Matrix, p, w: str,
                          column, columns: dict, out_aug: dict) -> None:
    """Each output's sensitivity to ``w`` (``p`` its parameter, None for an initial value)
    as an output of the augmented model, named in ``columns``."""
    for i, (oname, g) in enumerate(outputs.items()):
        if oname in alias:  # a state (y = x): the state's own sensitivity
            columns[(oname, w)] = columns[(alias[oname], w)]
            continue
        # dy/dw = dg/dx s + dg/dp (+ dg/du du/dp, which is 0: see the module docstring)
        dg = (G[i, :] * s)[0, 0] + (sp.diff(g, p) if p is not None else 0)
        columns[(oname, w)] = column(oname, w)
        out_aug[columns[(oname, w)]] = dg


def _output_states(model: StateSpace, outputs: Mapping, X) -> dict[str, str]:
    """output name -> the state it is, for the outputs that are a state (y = x, v = x').
    An output that bears a state's name must be that state: a run's column of that name
    is the state, so its sensitivity could not be told apart from the state's."""
    state_of = {x: name for x, name in zip(X, model.state_names)}
    alias = {}
    for oname, g in outputs.items():
        if g in state_of:
            alias[oname] = state_of[g]
        elif oname in model.state_names:
            raise ModelError(f"sensitivities: the output {oname!r} has the name of a state "
                             f"but is {text(model.outputs[oname])}, not that state; "
                             "give the output another name")
    return alias


def _column_namer(model: StateSpace):
    """A function (state or output, wrt) -> a new name for its sensitivity, "x__d__a" (an
    initial value "x0:x" as "x0_x"), with "_2", "_3", ... added where that name is taken
    already: by a state, output, input or parameter of the model or by another
    sensitivity (a parameter "x0_x" beside the initial value "x0:x")."""
    taken = {*model.state_names, *model.output_names, *(u.name for u in model.inputs),
             *(p.name for p in model.parameters)}

    def column(of: str, wrt: str) -> str:
        base = name = f"{of}__d__{wrt.replace(':', '_')}"
        k = 2
        while name in taken:
            name, k = f"{base}_{k}", k + 1
        taken.add(name)
        return name

    return column


@dataclass
class Sensitivities:
    """A run and its sensitivities: ``trajectory`` is the augmented run (the original's
    states and outputs by their names), ``of(name, wrt)`` the sensitivity of a state or
    output to a parameter or initial value over the run's times, and ``matrix(names)``
    the array (times, len(names), len(wrt))."""

    trajectory: object
    smodel: SensitivityModel

    @property
    def wrt(self) -> tuple[str, ...]:
        return self.smodel.wrt

    @property
    def t(self) -> np.ndarray:
        return self.trajectory.t

    def __getitem__(self, key):
        """A state, output or input of the run by name; ``S[name, wrt]`` the sensitivity
        ``of(name, wrt)``."""
        if isinstance(key, tuple) and len(key) == 2:
            return self.of(*key)
        return self.trajectory[key]

    def of(self, name, wrt) -> np.ndarray:
        name, w = key_name(name), _wrt_key(wrt)
        if w not in self.wrt:
            raise ModelError(f"no sensitivity to {w!r} was computed; those computed are "
                             f"{', '.join(self.wrt)}")
        sm = self.smodel
        if (name, w) in sm.columns:
            return self.trajectory[sm.columns[(name, w)]]
        raise ModelError(f"{name!r} is not a state or output of the model; they are "
                         f"{', '.join([*sm.state_names, *sm.output_names])}")

    def matrix(self, names: Sequence) -> np.ndarray:
        return np.stack([np.stack([self.of(n, w) for w in self.wrt], axis=-1)
                         for n in names], axis=1)


def _is_real(v) -> bool:
    """A real number to scale (anything else simulate refuses in its own words)."""
    return isinstance(v, int | float | np.number) and not isinstance(v, bool | complex)


def _wrt_key(w) -> str:
    if isinstance(w, tuple) and len(w) == 2 and w[0] == "x0":
        return f"x0:{key_name(w[1])}"
    return w if isinstance(w, str) else key_name(w)


def sensitivities(model: StateSpace, t_span, wrt, x0: Mapping | None = None,
                  inputs: Mapping | None = None, params: Mapping | None = None,
                  error_control: bool = False, rtol: float = DEFAULT_RTOL,
                  atol=DEFAULT_ATOL,
                  **options) -> Sensitivities:
    """Simulate ``model`` with the sensitivities of its states and outputs to ``wrt``
    (parameters, and initial values as "x0:<state>"); options as for simulate.

    error_control: whether the sensitivities take part in the step-size control. By
    default they do not (CVODES' default, errconS false): the steps are those of the model
    alone, to the digit, and the sensitivities are integrated on them by the same method.
    (The error norm is the RMS over all states; the states' tolerances are scaled by
    sqrt(n / N), n of N states, and the sensitivities' made inert, which leaves the norm of
    the model's own error unchanged.)"""
    sm = sensitivity_model(model, wrt)
    if options.get("events"):
        raise ModelError("sensitivities with events are not available: a reset or a terminal "
                         "event makes the sensitivities jump, which is not computed")
    # (the user's atol read, and refused, in the model's own terms, then given to each
    # sensitivity from its state)
    per_state = dict(zip(sm.state_names, _atol(model.contract, atol)))
    n, N = len(sm.state_names), len(sm.model.state_names)
    f = (n / N) ** 0.5
    if not error_control and _is_real(rtol) and rtol * f >= RTOL_FLOOR:  # (else: all)
        rtol = rtol * f
        atol = {**{name: a * f for name, a in per_state.items()},
                **{name: 1e300 for name in sm.model.state_names[n:]}}
    else:
        atol = {**per_state, **{sm.columns[(state, w)]: per_state[state]
                                for w in sm.wrt for state in sm.state_names}}
    x0 = dict(x0 or {})
    start = {}
    for w in sm.wrt:
        for state in sm.state_names:
            one = w.startswith("x0:") and w[3:] == state
            start[sm.state_sensitivity(state, w)] = 1.0 if one else 0.0
    res = sm.model.simulate(t_span, x0={**x0, **start}, inputs=inputs, params=params,
                            rtol=rtol, atol=atol, **options)
    return Sensitivities(res, sm)


__all__ = ["sensitivity_model", "sensitivities", "SensitivityModel", "Sensitivities"]
