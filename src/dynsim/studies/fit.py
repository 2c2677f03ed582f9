"""Parameter estimation: the least-squares fit of a model's parameters to measured data.

Given samples y_i(t_k) of outputs (or states) with standard deviations sigma_i, ``fit``
minimizes the weighted residual sum

    chi^2(p) = sum_i sum_k ((y_i(t_k; p) - data_i(t_k)) / sigma_i)^2

with scipy.optimize.least_squares (trust-region reflective, bounds allowed), the residuals'
Jacobian from the model's forward sensitivities (:mod:`dynsim.studies.sensitivity`; exact up to
the integration tolerance, one augmented run per iteration instead of one run per parameter).

At the optimum the covariance of the estimates is the Gauss-Newton one, C = s^2 (J^T J)^-1
with J the weighted Jacobian and s^2 = chi^2 / (N - m) (N residuals, m parameters; when the
sigmas are the true ones s^2 is about 1, and it rescales them when they are not), and the
confidence interval of p_j at level 1 - alpha is p_j +- t_{1 - alpha/2, N - m} sqrt(C_jj)
(Seber & Wild, *Nonlinear Regression*, ch. 2). J^T J is decomposed by SVD; a parameter the
data cannot determine (a singular value below 1e-10 of the largest) is reported by name,
never given a finite interval.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from ..contract.model import key_name
from ..core.errors import ModelError
from ..form.statespace import StateSpace
from ..run.simulate import SimulationError
from .sensitivity import sensitivities, sensitivity_model


class ByName(dict):
    """A dict keyed by parameter name that the parameter's symbol looks up too
    (``r.values[k]`` and ``r.values["k"]``; an initial value by "x0:<state>")."""

    def __getitem__(self, key):
        return super().__getitem__(_name(key))

    def __contains__(self, key) -> bool:
        return super().__contains__(_name(key))

    def get(self, key, default=None):
        return super().get(_name(key), default)


def _name(key):
    return key_name(key) if isinstance(key, str | sp.Basic) else key


@dataclass
class FitResult:
    """What ``fit`` found: the estimates, their standard errors, confidence intervals and
    covariance (in the order of ``names``), and how the optimizer ended. ``values``,
    ``stderr`` and ``interval`` are keyed by name, and a parameter's symbol finds its entry."""

    names: list[str]
    values: dict[str, float]
    stderr: dict[str, float]
    interval: dict[str, tuple[float, float]]
    covariance: np.ndarray
    level: float
    chi2: float
    dof: int
    scale: float                 # s^2 = chi2 / dof
    success: bool
    message: str
    nfev: int
    njev: int
    unidentifiable: list[str] = field(default_factory=list)

    def __str__(self) -> str:
        rows = [f"fit: {self.message} ({self.nfev} runs, {self.njev} with sensitivities); "
                f"chi^2 = {self.chi2:.6g} for {self.dof} degrees of freedom"]
        pct = f"{100 * self.level:g} %"
        rows.append(f"{'parameter':>12} {'estimate':>14} {'std error':>12}  {pct} interval")
        for n in self.names:
            lo, hi = self.interval[n]
            rows.append(f"{n:>12} {self.values[n]:>14.8g} {self.stderr[n]:>12.4g}  "
                        f"[{lo:.8g}, {hi:.8g}]")
        if self.unidentifiable:
            rows.append("not determined by the data: " + ", ".join(self.unidentifiable))
        return "\n".join(rows)


def fit(model: StateSpace, data: Mapping, t, params: Mapping, x0: Mapping | None = None,
        inputs: Mapping | None = None, fixed: Mapping | None = None,
        sigma: Mapping | float | None = None, bounds: Mapping | None = None,
        level: float = 0.95, t0: float = 0.0, rtol: float = 1e-8, atol: float = 1e-10,
        method: str = "auto", max_nfev: int | None = None, **options) -> FitResult:
    """Fit ``params`` (name or symbol -> initial guess; "x0:<state>" fits an initial value)
    so that the model's states and outputs match ``data`` (name -> samples at the times
    ``t``; any state or output, one that holds an input included: its Jacobian is the
    output's sensitivity, see :mod:`dynsim.studies.sensitivity`).

    fixed: the other parameters' values (every parameter is fitted or fixed); x0: the
    initial state (the fitted initial values replace theirs); sigma: the samples' standard
    deviation, one number or one per data name (default 1: then the intervals rest on the
    residuals' own scatter); bounds: name -> (low, high), low < high (-inf, inf for none);
    level: the confidence of the intervals, in (0, 1). The runs start at t0 (at most t[0])
    with tolerances rtol and atol; options go to scipy.optimize.least_squares. Bad input is
    refused (ModelError) before any run.
    """
    from scipy import optimize

    if not isinstance(model, StateSpace):
        raise ModelError("fit needs a StateSpace (eom.state_space() or ds.StateSpace(...))")
    if not _is_number(level) or not 0 < float(level) < 1:
        raise ModelError(f"fit: level must be in (0, 1), not {_shown(level)} (the confidence of "
                         "the intervals: 0.95 for 95 %)")
    level = float(level)
    t = _sample_times(t)
    if not params:
        raise ModelError("fit: give params, the parameters to fit with their initial guesses")
    names = [key_name(k) for k in params]
    guesses = np.array([_guess(n, v) for n, v in zip(names, params.values())])
    sensitivity_model(model, names)  # (checks the names, and builds the model once)
    _check_fixed(model, names, fixed)
    _check_data_names(model, data, sigma)
    series, weights = _weighted_series(data, t, sigma)
    lo, hi = _bounds(model, names, guesses, bounds)
    base_params = dict(fixed or {})
    base_x0 = {key_name(k): v for k, v in dict(x0 or {}).items()}  # (by name: a fitted
    # initial value replaces the given one whatever key named it)
    if t[0] < t0:
        raise ModelError(f"fit: the first sample (t = {t[0]:g}) is before t0 = {t0:g}")
    counts = {"nfev": 0, "njev": 0}
    memo: dict = {}

    def run(p):
        key = p.tobytes()
        if key in memo:
            return memo[key]
        values, start = dict(base_params), dict(base_x0)
        for n, v in zip(names, p):
            if n.startswith("x0:"):
                start[n[3:]] = v
            else:
                values[n] = v
        try:
            res = sensitivities(model, (t0, t[-1]), names, x0=start, inputs=inputs,
                                params=values, t_eval=t, rtol=rtol, atol=atol, method=method)
        except SimulationError as exc:
            raise ModelError(f"fit: the model failed at {_show(names, p)}: {exc}") from exc
        counts["nfev"] += 1
        r = np.concatenate([w * (res[n] - y) for (n, y), w in zip(series, weights)])
        J = np.concatenate([w * res.matrix([n])[:, 0, :] for (n, _), w in
                            zip(series, weights)])
        memo.clear()
        memo[key] = (r, J)
        return r, J

    def jac(p):
        counts["njev"] += 1
        return run(p)[1]

    out = optimize.least_squares(lambda p: run(p)[0], guesses, jac=jac, bounds=(lo, hi),
                                 x_scale="jac", max_nfev=max_nfev, **options)
    r, J = run(out.x)
    return _estimates(names, out, r, J, level, counts)


def _check_data_names(model: StateSpace, data: Mapping, sigma) -> None:
    """The data name states or outputs, each once; a sigma per name names data."""
    known = [*model.state_names, *model.output_names]
    data_names = [key_name(k) for k in data]
    for name in data_names:
        if name not in known:
            raise ModelError(f"fit: data gives {name!r}, which is not a state or output of "
                             f"the model; those are {', '.join(known)}")
        if data_names.count(name) > 1:
            raise ModelError(f"fit: data gives {name!r} twice (by its name and by its "
                             "symbol): give it once")
    if isinstance(sigma, Mapping):
        for key in sigma:
            if key_name(key) not in data_names:
                raise ModelError(f"fit: sigma gives {key_name(key)!r}, which has no data; "
                                 f"the data are {', '.join(data_names) or 'none'}")


def _weighted_series(data: Mapping, t: np.ndarray, sigma) -> tuple[list, list]:
    """([(name, samples)], [1 / sigma]) of the data, each checked against t."""
    series, weights = [], []
    for key, values in data.items():
        name = key_name(key)
        y = _numbers(values, f"data[{name!r}]")
        if y.shape != t.shape:
            raise ModelError(f"fit: data[{name!r}] has shape {y.shape}, but t has {t.shape}")
        if not np.all(np.isfinite(y)):
            bad = int(np.flatnonzero(~np.isfinite(y))[0])
            raise ModelError(f"fit: data[{name!r}] holds NaN or infinite values (the first "
                             f"at t = {t[bad]:g}): leave such samples out of t and the data")
        s = sigma.get(key, sigma.get(name, 1.0)) if isinstance(sigma, Mapping) else (
            1.0 if sigma is None else sigma)
        if not _is_number(s) or not 0 < float(s) < np.inf:
            raise ModelError(f"fit: sigma of {name!r} must be one positive finite number "
                             f"(the samples' standard deviation), not {_shown(s)}")
        series.append((name, y))
        weights.append(1.0 / float(s))
    if not series:
        raise ModelError("fit: data is empty: give samples of at least one state or output")
    return series, weights


def _bounds(model: StateSpace, names: list[str], guesses: np.ndarray,
            bounds: Mapping | None) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of every fitted parameter, the guesses inside."""
    lo = np.full(len(names), -np.inf)
    hi = np.full(len(names), np.inf)
    symbols = {p.name: p for p in model.parameters}
    for j, n in enumerate(names):  # a parameter declared positive stays positive
        sym = symbols.get(n)
        if sym is not None and (sym.is_positive or sym.is_nonnegative):
            lo[j] = 0.0
            if not guesses[j] > 0:
                raise ModelError(f"fit: {n} is declared positive; its initial guess "
                                 f"{guesses[j]:g} must be too")
    for key, pair in dict(bounds or {}).items():
        name = key_name(key)
        if name not in names:
            raise ModelError(f"fit: bounds give {name!r}, which is not being fitted; those "
                             f"fitted are {', '.join(names)}")
        a, b = _pair(name, pair)
        j = names.index(name)
        if lo[j] == 0.0 and b <= 0:
            raise ModelError(f"fit: the bounds of {name} have high {b:g}, but {name} is "
                             "declared positive: give a high bound above 0")
        lo[j], hi[j] = max(lo[j], a), b
        if not lo[j] < guesses[j] < hi[j]:
            raise ModelError(f"fit: the initial guess of {name}, {guesses[j]:g}, is not "
                             f"inside its bounds ({lo[j]:g}, {hi[j]:g})")
    return lo, hi


def _estimates(names: list[str], out, r: np.ndarray, J: np.ndarray, level: float,
               counts: dict) -> FitResult:
    """The Gauss-Newton covariance s^2 (J^T J)^-1 at the optimum (by SVD, the parameters
    the data do not determine named), standard errors and Student-t intervals."""
    from scipy import stats

    n_res, m = r.size, len(names)
    dof = n_res - m
    chi2 = float(r @ r)
    scale = chi2 / dof if dof > 0 else np.nan
    _, sv, vt = np.linalg.svd(J, full_matrices=False)
    good = sv > 1e-10 * sv[0] if sv.size else np.zeros(0, bool)
    inv = (vt[good].T / sv[good] ** 2) @ vt[good]
    cov = inv * scale
    lost = [names[j] for j in range(m) if not good.all() and
            np.abs(vt[~good][:, j]).max() > 1e-3]
    q = stats.t.ppf(0.5 + level / 2, dof) if dof > 0 else np.inf
    stderr = ByName({n: (float(np.sqrt(cov[j, j])) if n not in lost else np.inf)
                     for j, n in enumerate(names)})
    values = ByName({n: float(v) for n, v in zip(names, out.x)})
    interval = ByName({n: (values[n] - q * stderr[n], values[n] + q * stderr[n])
                       for n in names})
    return FitResult(names, values, stderr, interval, cov, level, chi2, dof, scale,
                     bool(out.success), str(out.message), counts["nfev"], counts["njev"],
                     lost)


def _is_number(v) -> bool:
    """One real number (a Python, NumPy or SymPy one; not a bool, an array or text)."""
    if isinstance(v, bool | np.bool_ | str | bytes) or np.ndim(v) != 0:
        return False
    try:
        float(v)
    except (TypeError, ValueError):
        return False
    return True


def _shown(v) -> str:
    """A value as a message shows it: an array by its shape, not its contents."""
    return f"an array of shape {np.shape(v)}" if np.ndim(v) else repr(v)


def _numbers(values, what: str) -> np.ndarray:
    try:
        return np.asarray(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ModelError(f"fit: {what} must be numbers ({exc})") from None


def _sample_times(t) -> np.ndarray:
    t = _numbers(t, "t")
    if t.ndim != 1 or t.size < 2:
        raise ModelError(f"fit: t must be a list of sample times, at least two; it has shape "
                         f"{t.shape}")
    if not np.all(np.isfinite(t)):
        k = int(np.flatnonzero(~np.isfinite(t))[0])
        raise ModelError(f"fit: t[{k}] is {t[k]}: every sample time must be a finite number")
    if np.any(np.diff(t) <= 0):
        k = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1
        raise ModelError(f"fit: the sample times must increase, but t[{k}] = {t[k]:g} follows "
                         f"t[{k - 1}] = {t[k - 1]:g}: sort the samples (with their data) and "
                         "give each time once")
    return t


def _guess(name: str, value) -> float:
    if not _is_number(value) or not np.isfinite(float(value)):
        raise ModelError(f"fit: the initial guess of {name} must be a finite number, "
                         f"not {_shown(value)}")
    return float(value)


def _pair(name: str, pair) -> tuple[float, float]:
    """(low, high) of a parameter's bounds: numbers (-inf and inf for none), low < high."""
    if (not isinstance(pair, tuple | list) or len(pair) != 2
            or not all(_is_number(v) and not np.isnan(float(v)) for v in pair)):
        raise ModelError(f"fit: the bounds of {name} must be a pair (low, high) of numbers "
                         f"(-np.inf or np.inf for no bound), not {_shown(pair)}")
    a, b = float(pair[0]), float(pair[1])
    if not a < b:
        raise ModelError(f"fit: the bounds of {name} have low {a:g} "
                         f"{'=' if a == b else '>'} high {b:g}: give (low, high) with "
                         "low < high (fix a parameter by fixed= instead)")
    return a, b


def _check_fixed(model: StateSpace, names: list[str], fixed: Mapping | None) -> None:
    """Every parameter of the model is either fitted or given in ``fixed``, once."""
    known = {p.name for p in model.parameters}
    given = [key_name(k) for k in dict(fixed or {})]
    for n in given:
        if n not in known:
            raise ModelError(f"fit: fixed gives {n!r}, which is not a parameter of the model; "
                             f"its parameters are {', '.join(sorted(known)) or 'none'}")
        if n in names:
            raise ModelError(f"fit: {n} is both fitted (in params) and fixed: give it in one")
    missing = sorted(known - set(given) - set(names))
    if missing:
        raise ModelError(f"fit: no value for {', '.join(missing)}: give each parameter that "
                         "is not fitted a value in fixed={...}")


def _show(names, p) -> str:
    return ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, p))


__all__ = ["fit", "FitResult"]
