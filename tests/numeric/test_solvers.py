"""The compiled integrators: their tables agree with Python's, input edges are integrated
exactly, Radau matches SciPy's step count on a stiff problem, the methods agree with the
matrix exponential, a large model runs on a small stack, and Ctrl-C stops a long run."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import textwrap
import time
from importlib import resources

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

import dynsim as ds
from dynsim.numeric import abi, build, codegen, integrators
from dynsim.numeric.abi import SurfaceKind
from dynsim.numeric.status import Status

SOLVERS_C = resources.files("dynsim.numeric").joinpath("csrc/solvers.c").read_text()
METHODS = ["RK45", "DOP853", "Radau", "auto"]


HEADER = abi.c_header()


def test_solvers_c_defines_none_of_the_shared_tables():
    """Every table Python and C share is printed from numeric/abi.py: solvers.c has no
    copy of its own to fall out of step (the review's F6: four tables kept by hand)."""
    for own in (r"enum Status\s*\{", r"enum SurfaceKind\s*\{", r"enum MethodId\s*\{",
                r"enum FixedScheme\s*\{", r"METHODS\[\]\s*=", r"\}\s*Run;",
                r"typedef double \(\*input_cb\)"):
        assert not re.search(own, SOLVERS_C), own
        assert re.search(own, HEADER), own
    x = sp.Symbol("x", real=True)
    assert HEADER in codegen.generate(ds.StateSpace([-x], [x])).source


def test_the_header_prints_the_python_tables():
    """The enums' members and values, the method rows and the Run fields in order are the
    Python tables' (read back from the printed C)."""
    def enum(name, prefix):
        body = re.search(rf"enum {name} \{{(.*?)\}};", HEADER, re.S).group(1)
        return {k: int(v) for k, v in re.findall(rf"{prefix}(\w+)\s*=\s*(-?\d+)", body)}

    assert enum("Status", "ST_") == {s.name: int(s) for s in Status}
    assert enum("SurfaceKind", "SK_") == {k.name: int(k) for k in SurfaceKind}
    assert enum("FixedScheme", "FS_") == {m.name.upper(): m.id for m in integrators.FIXED}
    ids = enum("MethodId", "M_")
    rows = re.findall(r'\[M_(\w+)\]\s*=\s*\{"(\w+)",\s*(\d+),\s*(\d+),\s*(\d+),\s*(\d+),'
                      r'\s*(\d)\}', HEADER)
    assert len(rows) == len(integrators.INTEGRATORS)
    for enum_name, name, order, err, stages, dense, implicit in rows:
        m = integrators.get(name)
        assert ids[enum_name] == m.id and m.kind == "adaptive"
        assert (m.order, m.error_order, m.stages, m.dense_order, m.implicit) == (
            int(order), int(err), int(stages), int(dense), bool(int(implicit)))
    struct = re.search(r"typedef struct \{\n((?:    .*\n)*)\} Run;", HEADER).group(1)
    names = re.findall(r"(\w+);", re.sub(r"/\*.*?\*/", "", struct, flags=re.S))
    assert names == [f[0] for f in abi.RUN_FIELDS] == [f[0] for f in build.Run._fields_]


def test_one_row_type_for_every_method():
    """The adaptive, fixed-step and exact methods are rows of one type, and the views
    simulate reads (SYMPLECTIC, EXACT) are those rows."""
    rows = (*integrators.INTEGRATORS, *integrators.FIXED, integrators.EXPM)
    assert all(isinstance(m, integrators.Integrator) for m in rows)
    assert {m.kind for m in rows} == {"adaptive", "fixed", "exact"}
    assert integrators.SYMPLECTIC["symplectic"] == integrators.SYMPLECTIC["gauss6"]
    assert [v[0] for k, v in integrators.SYMPLECTIC.items() if k != "symplectic"] == [0, 1, 2]
    assert integrators.EXACT[0] == "expm"


def test_the_ctypes_run_mirror_has_the_c_size():
    import ctypes

    x = sp.Symbol("x", real=True)
    code = codegen.generate(ds.StateSpace([-x], [x]))
    lib, _ = build.load(code.source, code.jacobian_source)
    lib.dynsim_run_size.restype = ctypes.c_long
    assert lib.dynsim_run_size() == ctypes.sizeof(build.Run)
    assert build._run_layout_problem(lib) == ""


def test_a_run_struct_whose_fields_are_swapped_in_c_is_refused_though_its_size_agrees():
    """Python would write the first step where C reads the maximum step (code review F6):
    every field's offset is compared, not only the struct's size (a library built from
    another header than this Python's, e.g. a stale cache entry, fails here)."""
    x = sp.Symbol("x", real=True)
    code = codegen.generate(ds.StateSpace([-3 * x], [x]))
    h0 = re.search(r"    double h0;.*\n", code.source).group(0)
    hmax = re.search(r"    double hmax;.*\n", code.source).group(0)
    swapped = code.source.replace(h0 + hmax, hmax + h0)
    assert swapped != code.source
    with pytest.raises(build.CompileError, match=r"field h0 at byte \d+, build.Run at"):
        build.load(swapped, code.jacobian_source)


def test_unknown_method_error_lists_the_registry():
    with pytest.raises(ds.ModelError, match="use one of auto, RK45, DOP853, Radau") as info:
        integrators.get("euler")
    assert "Radau IIA" in str(info.value)
    assert integrators.get("dopri5") is integrators.RK45


@pytest.fixture(scope="module")
def integrator():
    """x' = u: the state is the running integral of the input."""
    x = sp.Symbol("x", real=True)
    u = ds.inputs("u")
    return ds.StateSpace([u], [x], inputs=[u]), x, u


@pytest.mark.parametrize("method", METHODS)
def test_pure_integrator_of_a_30_Hz_pulse_is_exact_with_one_step_per_segment(integrator, method):
    # The integral of a square wave is piecewise linear: each method is exact on every
    # segment if its stages see the segment's own input value (the right-hand limit after
    # an edge, the left-hand one before it), so x(10) equals the on-time to rounding.
    ss, x, u = integrator
    sig = ds.signals.pulse(1.0, period=1 / 30, duty=0.5)
    res = ss.simulate(10, x0={x: 0.0}, inputs={u: sig}, method=method)
    edges = sig.breakpoints(0.0, 10.0)
    starts = sig.at + np.arange(0, 301) * sig.period
    on_time = sum(max(0.0, min(s + sig.on_time, 10.0) - s) for s in starts if s < 10.0)
    assert res["x"][-1] == pytest.approx(on_time, abs=1e-13)
    assert len(edges) == 599
    assert res.stats["steps"] <= len(edges) + 1 + 10  # one per segment, a few to start


@pytest.mark.parametrize("method", METHODS)
def test_an_input_segment_shorter_than_the_smallest_step_is_taken(integrator, method):
    # A step at t = 5e-324 (the smallest double) makes a first segment of one ulp: it ends
    # a step, it is not a step-size failure; x' = 1 afterwards gives x(1) = 1.
    ss, x, u = integrator
    res = ss.simulate(1.0, x0={x: 0.0}, inputs={u: ds.signals.step(1.0, at=5e-324)},
                      method=method, t_eval=[1.0])
    assert res["x"][-1] == pytest.approx(1.0, abs=1e-12)
    assert res.stats["steps"] < 20


def test_radau_takes_scipys_steps_on_robertson():
    # Robertson's chemical kinetics (Hairer & Wanner II, IV.1), stiff over 11 decades of t.
    # SciPy's Radau is the reference implementation of the same method and controller.
    from scipy.integrate import solve_ivp

    y1, y2, y3 = sp.symbols("y1 y2 y3", real=True)
    k1, k2, k3 = sp.Rational(4, 100), 10**4, 3 * 10**7
    ss = ds.StateSpace([-k1 * y1 + k2 * y2 * y3, k1 * y1 - k2 * y2 * y3 - k3 * y2**2,
                        k3 * y2**2], [y1, y2, y3])
    T = 1e11
    res = ss.simulate(T, x0={y1: 1.0, y2: 0.0, y3: 0.0}, method="Radau", rtol=1e-10,
                      atol=1e-18, t_eval=[1.0, 1e4, T])

    def f(t, y):
        return [-0.04 * y[0] + 1e4 * y[1] * y[2],
                0.04 * y[0] - 1e4 * y[1] * y[2] - 3e7 * y[1] ** 2, 3e7 * y[1] ** 2]

    def jac(t, y):
        return [[-0.04, 1e4 * y[2], 1e4 * y[1]],
                [0.04, -1e4 * y[2] - 6e7 * y[1], -1e4 * y[1]], [0.0, 6e7 * y[1], 0.0]]

    ref = solve_ivp(f, (0, T), [1.0, 0.0, 0.0], method="Radau", rtol=1e-10, atol=1e-18,
                    jac=jac, dense_output=True)
    scipy_steps = len(ref.t) - 1
    assert res.stats["steps"] <= 1.5 * scipy_steps, (res.stats["steps"], scipy_steps)
    np.testing.assert_allclose(res.states, ref.sol(res.t).T, rtol=1e-6, atol=1e-16)
    np.testing.assert_allclose(res.states.sum(axis=1), 1.0, atol=1e-9)  # mass is conserved


def test_radau_takes_scipys_steps_on_van_der_pol_mu_1000():
    # Hairer's VDPOL: the relaxation oscillator with eps = 1/mu^2 = 1e-6, over [0, 2].
    from scipy.integrate import solve_ivp

    y1, y2 = sp.symbols("y1 y2", real=True)
    ss = ds.StateSpace([y2, ((1 - y1**2) * y2 - y1) * 10**6], [y1, y2])
    res = ss.simulate(2.0, x0={y1: 2.0, y2: -0.66}, method="Radau", rtol=1e-8, atol=1e-10,
                      t_eval=[0.5, 2.0])
    ref = solve_ivp(lambda _, y: [y[1], ((1 - y[0] ** 2) * y[1] - y[0]) * 1e6], (0, 2.0),
                    [2.0, -0.66], method="Radau", rtol=1e-8, atol=1e-10, dense_output=True,
                    jac=lambda _, y: [[0.0, 1.0], [(-2 * y[0] * y[1] - 1) * 1e6,
                                                   (1 - y[0] ** 2) * 1e6]])
    assert res.stats["steps"] <= 1.5 * (len(ref.t) - 1), (res.stats["steps"], len(ref.t) - 1)
    np.testing.assert_allclose(res.states, ref.sol(res.t).T, rtol=1e-6, atol=1e-8)


N_LIN = 3
_a = sp.symbols(f"a0:{N_LIN * N_LIN}", real=True)


@pytest.fixture(scope="module")
def linear_model():
    xs = sp.symbols(f"z0:{N_LIN}", real=True)
    A = sp.Matrix(N_LIN, N_LIN, _a)
    return ds.StateSpace(list(A * sp.Matrix(xs)), list(xs)), xs


@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.floats(-3, 3), min_size=N_LIN * N_LIN, max_size=N_LIN * N_LIN),
       st.lists(st.floats(-2, 2), min_size=N_LIN, max_size=N_LIN),
       st.floats(0.1, 2.0))
def test_methods_agree_with_the_matrix_exponential(linear_model, entries, x0, margin):
    # x' = A x has x(t) = expm(A t) x0; A is shifted to be stable (every eigenvalue's real
    # part at most -margin), so that errors do not grow along the run.
    ss, xs = linear_model
    M = np.array(entries).reshape(N_LIN, N_LIN)
    A = M - (max(np.linalg.eigvals(M).real) + margin) * np.eye(N_LIN)
    params = dict(zip([a.name for a in _a], A.ravel()))
    te = np.array([0.5, 1.0, 3.0])
    exact = np.array([expm(A * tk) @ np.array(x0) for tk in te])
    for method in ("RK45", "DOP853", "Radau"):
        res = ss.simulate(3.0, x0=dict(zip(xs, x0)), params=params, method=method, rtol=1e-9,
                          atol=1e-12, t_eval=te)
        np.testing.assert_allclose(res.states, exact, rtol=1e-6, atol=1e-8 * (1 + max(
            map(abs, x0)))), method


def _run_script(code: str, timeout: float = 120, **popen):
    return subprocess.Popen([sys.executable, "-c", textwrap.dedent(code)], text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, **popen)


@pytest.mark.slow
def test_forty_coupled_masses_run_in_a_thread_with_a_32_KiB_stack():
    # The 40 x 40 mass block (12.8 KB) used to sit on the C stack in several nested frames,
    # which overflowed a small thread stack (musl's default is 128 KiB): a segfault. It now
    # lives in the heap-allocated work space. In a subprocess, so a crash cannot take pytest.
    proc = _run_script("""
        import threading
        import dynsim as ds
        N = 40
        q = ds.coordinates(" ".join(f"q{i}" for i in range(N)))
        m = ds.parameters(" ".join(f"m{i}" for i in range(N)))
        k = ds.parameters("k")
        v = [qi.diff(ds.t) for qi in q]
        T = sum(mi * vi**2 / 2 for mi, vi in zip(m, v)) + k * sum(v) ** 2 / 2
        V = sum(k * (q[i + 1] - q[i]) ** 2 / 2 for i in range(N - 1)) + k * q[0] ** 2 / 2
        ss = ds.Lagrangian(T, V).equations().state_space()
        params = {**{mi: 1.0 + 0.01 * i for i, mi in enumerate(m)}, k: 1.0}
        x0 = {**{qi: 0.0 for qi in q}, **{f"q{i}_dot": 0.0 for i in range(N)}, q[0]: 1.0}
        ss.simulate(0.1, x0=x0, params=params, t_eval=[0.1])  # compile on the main thread
        out = {}
        threading.stack_size(32 * 1024)
        th = threading.Thread(target=lambda: out.update(r=ss.simulate(
            1.0, x0=x0, params=params, method="Radau", t_eval=[1.0])))
        th.start(); th.join()
        print(out["r"].status)
    """)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err[-2000:]
    assert out.strip() == "ok"


@pytest.mark.slow
def test_ctrl_c_stops_a_long_run_and_keeps_what_was_computed():
    proc = _run_script("""
        import sys
        import sympy as sp
        import dynsim as ds
        x = sp.Symbol("x", real=True)
        ss = ds.StateSpace([-x], [x])
        ss.simulate(1.0, x0={x: 1.0})  # compile first
        print("ready", flush=True)
        try:  # 1e10 steps: hours, unless interrupted
            ss.simulate(1e6, x0={x: 1.0}, max_step=1e-4, max_steps=10**11, t_eval=[1e6])
        except KeyboardInterrupt as exc:
            assert isinstance(exc, ds.SimulationError), type(exc)
            part = exc.result
            print("interrupted", part.status, "at" in str(exc), flush=True)
            sys.exit(0)
        print("not interrupted")
    """)
    assert proc.stdout.readline().strip() == "ready"
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err[-2000:]
    assert out.strip() == "interrupted interrupted True"


@pytest.mark.slow
def test_ctrl_c_stops_a_long_batch():
    proc = _run_script("""
        import sys
        import numpy as np
        import sympy as sp
        import dynsim as ds
        x = sp.Symbol("x", real=True)
        ss = ds.StateSpace([-x], [x])
        ss.simulate_batch(1.0, x0={x: np.array([1.0, 2.0])})  # compile first
        print("ready", flush=True)
        try:
            ss.simulate_batch(1e6, x0={x: np.array([1.0, 2.0])}, max_step=1e-4,
                              max_steps=10**11, t_eval=[0.0, 1e6])
        except KeyboardInterrupt as exc:
            print("interrupted", exc.result.status, flush=True)
            sys.exit(0)
        print("not interrupted")
    """)
    assert proc.stdout.readline().strip() == "ready"
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err[-2000:]
    assert out.strip() == "interrupted ['interrupted', 'interrupted']"


@settings(max_examples=25, deadline=None)
@given(exponent=st.floats(-320.0, 2.0))
def test_a_state_far_below_atol_is_integrated_by_every_method(exponent):
    """x' = -x/10 from x0 = 10^e for e down to the subnormal numbers, at rtol 1e-10 and
    atol 1e-12: every method finishes with x(20) = x0 e^-2 to within atol (DOP853's error
    sums underflowed there, e5 + e3/100 = 0, and 0/0 stopped the run; SciPy's DOP853 has
    the same defect)."""
    x = sp.Symbol("x", real=True)
    ss = ds.StateSpace([-x / 10], [x])
    x0 = 10.0**exponent
    for method in ("auto", "RK45", "DOP853", "Radau"):
        res = ss.simulate(20, x0={x: x0}, rtol=1e-10, atol=1e-12, method=method)
        assert res.status == "ok"
        assert abs(res.states[-1][0] - x0 * np.exp(-2.0)) <= 1e-12 + 1e-9 * x0
