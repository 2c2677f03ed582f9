"""method="auto" (csrc/solvers.c, auto_decide): it runs the explicit method where that is
cheaper and Radau where the problem is stiff, switching both ways inside the compiled loop;
its answers agree with RK45's and Radau's to the tolerance; the stats say which method ran
from when; and it decides without eigenvalues (no dense decomposition of the Jacobian)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import dynsim as ds


def _time_in(res, name: str, t1: float) -> float:
    """The share of [0, t1] over which method ``name`` ran (from stats['methods'])."""
    spans = res.stats["methods"] + [(t1, None)]
    return sum(b[0] - a[0] for a, b in zip(spans, spans[1:]) if a[1] == name) / t1


@pytest.fixture(scope="module")
def rober():
    y = sp.symbols("y1:4", real=True)
    k1, k2, k3 = sp.Rational(4, 100), 10**4, 3 * 10**7
    rhs = [-k1 * y[0] + k2 * y[1] * y[2], k1 * y[0] - k2 * y[1] * y[2] - k3 * y[1] ** 2,
           k3 * y[1] ** 2]
    return ds.StateSpace(rhs, list(y)), list(y)


@pytest.fixture(scope="module")
def vdpol():
    y = sp.symbols("y1:3", real=True)
    return ds.StateSpace([y[1], ((1 - y[0] ** 2) * y[1] - y[0]) * 10**6], list(y)), list(y)


@pytest.fixture(scope="module")
def relaxation():
    """x' = -k (x - cos t): stiff for k >> 1 (the rate k against the forcing's 1)."""
    x, k = sp.symbols("x k", real=True)
    return ds.StateSpace([-k * (x - sp.cos(ds.t))], [x]), x, k


def test_rober_auto_runs_radau_and_agrees_with_radau(rober):
    """Robertson's kinetics (stiff after t ~ 1e-3): auto hands over to Radau early and keeps
    it for nearly all of [0, 1e5]; its final state agrees with Radau's and the published
    solution's behaviour (mass conservation y1 + y2 + y3 = 1)."""
    ss, y = rober
    opts = dict(x0={y[0]: 1.0, y[1]: 0.0, y[2]: 0.0}, rtol=1e-8, atol=1e-14,
                t_eval=[1e5], progress=False)
    a = ss.simulate(1e5, method="auto", **opts)
    r = ss.simulate(1e5, method="Radau", **opts)
    assert a.stats["methods"][0] == (0.0, "RK45")
    times = [m[0] for m in a.stats["methods"]]
    names = [m[1] for m in a.stats["methods"]]
    assert times == sorted(times) and all(n != m for n, m in zip(names, names[1:]))
    assert a.stats["switched_to_radau_at"] == next(t for t, n in a.stats["methods"]
                                                   if n == "Radau") < 1.0
    assert _time_in(a, "Radau", 1e5) > 0.99
    assert a.stats["method"] == "Radau"
    for s in y:
        np.testing.assert_allclose(a[str(s)][-1], r[str(s)][-1], rtol=1e-6, atol=1e-13)
    assert abs(sum(a[str(s)][-1] for s in y) - 1.0) < 1e-8
    # about Radau's work, not the explicit method's (which needs > 10^6 steps here)
    assert a.stats["steps"] < 1.5 * r.stats["steps"]


def test_vdpol_stiff_auto_runs_radau_and_matches_scipy(vdpol):
    """Van der Pol with mu = 1000 (scaled, eps = 1e-6): stiff on its slow branches; auto runs
    Radau over most of the span and matches SciPy's Radau at rtol 1e-10."""
    ss, y = vdpol
    te = np.linspace(0, 0.8, 5)
    a = ss.simulate(0.8, x0={y[0]: 2.0, y[1]: -0.66}, rtol=1e-6, atol=1e-6, t_eval=te,
                    progress=False)
    assert _time_in(a, "Radau", 0.8) > 0.9

    def f(_t, z):
        return [z[1], ((1 - z[0] ** 2) * z[1] - z[0]) * 1e6]

    def jac(_t, z):
        return [[0.0, 1.0], [(-2 * z[0] * z[1] - 1) * 1e6, (1 - z[0] ** 2) * 1e6]]

    ref = solve_ivp(f, (0, 0.8), [2.0, -0.66], method="Radau", jac=jac, rtol=1e-10,
                    atol=1e-10, t_eval=te)
    np.testing.assert_allclose(a["y1"], ref.y[0], rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize(("rtol", "explicit"), [(1e-6, "RK45"), (1e-10, "DOP853")])
def test_non_stiff_oscillator_auto_stays_explicit_and_matches_the_closed_form(rtol, explicit):
    """x'' = -x over 10 periods: not stiff, so auto keeps the explicit method (RK45, DOP853
    at rtol <= 1e-9) for nearly all of the span (a trial of Radau may run but must lose) and
    its answer is that method's: the closed form to about the tolerance."""
    q, p = sp.symbols("q p", real=True)
    ss = ds.StateSpace([p, -q], [q, p])
    te = np.linspace(0, 20 * np.pi, 41)
    opts = dict(x0={q: 1.0, p: 0.0}, rtol=rtol, atol=rtol, t_eval=te, progress=False)
    a = ss.simulate(20 * np.pi, **opts)
    assert a.stats["methods"][0] == (0.0, explicit)
    assert _time_in(a, explicit, 20 * np.pi) > 0.95
    assert a.stats["methods"][-1][1] == explicit
    alone = ss.simulate(20 * np.pi, method=explicit, **opts)
    np.testing.assert_allclose(a["q"], np.cos(te), atol=1e4 * rtol)
    np.testing.assert_allclose(a["q"], alone["q"], atol=1e4 * rtol)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(log_k=st.floats(min_value=-1.0, max_value=6.0))
def test_auto_follows_the_closed_form_over_stiffness_ratios(relaxation, log_k):
    """x' = -k (x - cos t), x(0) = 2, for k from 0.1 to 1e6: auto agrees with the closed form
    x = (k^2 cos t + k sin t)/(1 + k^2) + C e^{-kt} as well as Radau does, whichever method
    it picks, and for k >= 1e4 (stiffness ratio 1e4 over the span) it ends in Radau."""
    ss, x, k = relaxation
    kv = 10.0**log_k
    te = np.linspace(0, 5, 11)
    a = ss.simulate(5, x0={x: 2.0}, params={k: kv}, rtol=1e-8, atol=1e-10, t_eval=te,
                    progress=False)
    c = 2.0 - kv**2 / (1 + kv**2)
    exact = (kv**2 * np.cos(te) + kv * np.sin(te)) / (1 + kv**2) + c * np.exp(-kv * te)
    r = ss.simulate(5, x0={x: 2.0}, params={k: kv}, rtol=1e-8, atol=1e-10, t_eval=te,
                    method="Radau", progress=False)
    # Radau's own error grows with k at this rtol (3.8e-6 at k = 1e5, 5.5e-4 at 1e6): auto
    # is held to the better of 1e-6 and a small multiple of it
    err_radau = np.max(np.abs(r["x"] - exact))
    assert np.max(np.abs(a["x"] - exact)) <= max(1e-6, 5 * err_radau)
    if kv >= 1e4:
        assert a.stats["methods"][-1][1] == "Radau"
        assert _time_in(a, "Radau", 5.0) > 0.9


def test_auto_is_reproducible(vdpol):
    """auto's choices come from a work model, not a clock: two runs take the same steps."""
    ss, y = vdpol
    runs = [ss.simulate(0.5, x0={y[0]: 2.0, y[1]: -0.66}, rtol=1e-6, atol=1e-6,
                        progress=False) for _ in range(2)]
    assert runs[0].stats["methods"] == runs[1].stats["methods"]
    np.testing.assert_array_equal(runs[0]["y1"], runs[1]["y1"])


def test_auto_takes_the_same_steps_with_or_without_t_eval():
    """Output between steps is no work of the method: DOP853's three extra stages for its
    dense output were counted, so the dc motor's run with t_eval handed over to Radau at
    t = 0.926 instead of 1.028 and ended 3e-14 away. The switches and the end state are
    now identical."""
    from pathlib import Path

    mf = ds.load(Path(__file__).parents[2] / "examples" / "dc_motor.toml")
    plain = mf.simulate(rtol=1e-10, atol=1e-12, progress=False)
    dense = mf.simulate(rtol=1e-10, atol=1e-12, progress=False,
                        t_eval=np.linspace(0, 3, 301))
    assert len(plain.stats["methods"]) > 2  # (it hands over both ways)
    assert plain.stats["methods"] == dense.stats["methods"]
    np.testing.assert_array_equal(plain.states[-1], dense.states[-1])


@pytest.mark.slow
def test_large_sparse_model_auto_decides_without_eigenvalues(monkeypatch):
    """A 1000-state stiff diffusion chain (band Jacobian): auto computes no eigenvalues (the
    old test decomposed the dense 1000 x 1000 Jacobian before every run, O(n^3)), runs Radau
    for nearly all of the span and evaluates no more Jacobians than Radau plus one per
    switch; its answer is Radau's."""
    n = 1000
    u = sp.symbols(f"u0:{n}", real=True)
    c = 1e4
    rhs = [c * ((u[i - 1] if i else 0) - 2 * u[i] + (u[i + 1] if i < n - 1 else 1))
           + sp.Rational(1, 10) * (1 - u[i] ** 2) for i in range(n)]
    ss = ds.StateSpace(rhs, list(u))
    x0 = {s: 0.0 for s in u}
    opts = dict(x0=x0, rtol=1e-6, atol=1e-8, t_eval=[1.0], progress=False)
    r = ss.simulate(1.0, method="Radau", **opts)

    def refuse(*_a, **_k):
        raise AssertionError("auto must not compute eigenvalues")

    for name in ("eig", "eigvals", "eigh", "eigvalsh"):
        monkeypatch.setattr(np.linalg, name, refuse)
    a = ss.simulate(1.0, method="auto", **opts)
    switches = len(a.stats["methods"])
    assert _time_in(a, "Radau", 1.0) > 0.99
    assert a.stats["jacobian_evaluations"] <= r.stats["jacobian_evaluations"] + switches
    np.testing.assert_allclose(a["u500"], r["u500"], rtol=1e-4)
