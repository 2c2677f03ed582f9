"""The two builds of the integrators (numeric/library.py): the shared runtime, which reads a
model's sizes, tables and functions from its descriptor, and the specialized unit, which
has them as constants. The same C text computes the same expressions in the same order in
both, so they must take the same steps and give the same bits, on every path of the loop:
band and sparse Newton matrices, mass-matrix blocks, sliding friction, impacts, events.
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dynsim as ds
from dynsim import examples
from dynsim.contract.model import contract_of
from dynsim.core.errors import CompileError
from dynsim.core.symbols import t
from dynsim.numeric import library
from dynsim.numeric.abi import MODEL_FIELDS

_COUNTS = ("steps", "rejected_steps", "rhs_evaluations", "jacobian_evaluations",
           "lu_decompositions", "method", "methods")


def _both(monkeypatch, run):
    """run() under each build: (shared result, specialized result)."""
    out = []
    for kind in ("shared", "specialized"):
        monkeypatch.setenv("DYNSIM_BUILD", kind)
        out.append(run())
    return out


def _assert_same_bits(a, b):
    assert a.status == b.status
    assert {k: a.stats.get(k) for k in _COUNTS} == {k: b.stats.get(k) for k in _COUNTS}
    assert np.array_equal(np.asarray(a.t), np.asarray(b.t))
    assert np.asarray(a.states).tobytes() == np.asarray(b.states).tobytes()
    for name in [*a.output_names, *a.input_names]:
        assert np.asarray(a[name]).tobytes() == np.asarray(b[name]).tobytes()
    for kind in ("events", "switches"):
        assert ([(e.t, e.name) for e in getattr(a, kind)]
                == [(e.t, e.name) for e in getattr(b, kind)])


def test_the_runner_uses_the_build_asked_for(monkeypatch):
    """The default is the shared runtime; DYNSIM_BUILD=specialized the model's own unit; a
    model compiled in one build is not reused for the other (the memo holds the build)."""
    x = sp.Symbol("x", real=True)
    ss = ds.StateSpace([-3 * x], [x])
    seen = []
    for kind in ("", "specialized", "shared"):
        monkeypatch.setenv("DYNSIM_BUILD", kind)
        res = ss.simulate(1.0, x0={x: 1.0}, rtol=1e-10, atol=1e-12)
        assert abs(res.states[-1][0] - np.exp(-3.0)) < 1e-9  # the closed form
        libs = [v.lib for v in contract_of(ss).cache["compiled"].values()]
        seen.append({lib.build for lib in libs})
    assert seen == [{"shared"}, {"shared", "specialized"}, {"shared", "specialized"}]


def test_an_unknown_build_is_refused_by_name(monkeypatch):
    monkeypatch.setenv("DYNSIM_BUILD", "fast")
    with pytest.raises(CompileError, match="unknown build 'fast'.*shared or specialized"):
        library.build_kind()


def test_a_descriptor_the_runtime_reads_otherwise_is_refused(monkeypatch):
    """The model's library and the runtime must agree on every offset of DynModel, else
    the runtime would read one field where the model wrote another: refused, never run."""
    x = sp.Symbol("x", real=True)
    ss = ds.StateSpace([-2 * x], [x])
    real = library._layout
    runtime = library.runtime()

    def shifted(lib):
        out = real(lib)
        return out if lib is runtime else [*out[:-1], out[-1] + 8]

    monkeypatch.setattr(library, "_layout", shifted)
    with pytest.raises(CompileError, match="disagree on the layout of the model descriptor"):
        ss.simulate(1.0, x0={x: 1.0})


def test_the_descriptor_has_every_field_once():
    names = [name for name, _c, _why in MODEL_FIELDS]
    assert len(names) == len(set(names))
    layout = library._layout(library.runtime())
    assert layout[0] == len(MODEL_FIELDS)
    offsets = layout[2:]
    assert offsets == sorted(offsets) and len(set(offsets)) == len(offsets)
    assert layout[1] >= offsets[-1] + ctypes.sizeof(ctypes.c_void_p)


_CHAIN = examples.mass_chain(20)  # 40 states: banded Newton matrices, diagonal mass block


@pytest.mark.slow
@settings(max_examples=4, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(scale=st.floats(0.01, 100.0), force=st.floats(0.1, 10.0))
def test_a_stiff_chain_takes_the_same_radau_and_auto_steps_in_both_builds(monkeypatch, scale,
                                                                          force):
    ex = _CHAIN
    ss = ex.net.state_space()
    params = {**ex.values, ex.k: ex.values[ex.k] * scale}
    x0 = {s: 0.0 for s in ss.state_names}
    for method in ("Radau", "auto"):
        a, b = _both(monkeypatch, lambda m=method: ss.simulate(
            1.0, x0=x0, params=params, inputs={ex.F: force}, method=m, rtol=1e-8,
            progress=False))
        assert a.stats["steps"] > 10
        _assert_same_bits(a, b)


@pytest.mark.slow
def test_the_sparse_lu_path_gives_the_same_bits(monkeypatch):
    ex = examples.star_network(40)  # the sparse LU (JSPARSE)
    ss = ex.net.state_space()
    a, b = _both(monkeypatch, lambda: ss.simulate(
        0.2, x0={x: 0.0 for x in ss.state_names}, params=ex.values, inputs={ex.F: 1.0},
        method="Radau", rtol=1e-8, atol=1e-12, progress=False))
    assert a.stats["lu_decompositions"] > 0
    _assert_same_bits(a, b)


@pytest.mark.slow
@pytest.mark.parametrize(("belt", "restitution"), [(0.1, 0.8), (0.13, 0.5)])
def test_sliding_friction_and_impacts_take_the_same_steps_in_both_builds(monkeypatch, belt,
                                                                         restitution):
    """Filippov sliding (stick-slip on a belt) and a bouncing contact: the surfaces, the
    slide solve and the impact law read the model's tables through the descriptor."""
    m, k, Fc, Fs, c = ds.parameters("m k F_c F_s b")
    x = ds.coordinates("x")
    v = x.diff(t)
    vb = ds.inputs("v_b")
    fr = ds.friction(v - vb, Fc=Fc, Fs=Fs, viscous=c)
    ss = ds.Newton([sp.Eq(m * x.diff(t, 2), -k * x - fr)], [x]).equations().state_space(
        outputs={"fr": fr})
    a, b = _both(monkeypatch, lambda: ss.simulate(
        25, x0={x: 0.0, v: 0.0}, params={m: 1.0, k: 1.0, Fc: 0.3, Fs: 0.6, c: 0.02},
        inputs={vb: belt}, rtol=1e-10, atol=1e-12, progress=False))
    assert len(a.events) > 2  # it sticks and slips (sliding begins and ends)
    _assert_same_bits(a, b)
    ball = ds.Network("ball")
    ball.add(ds.Mass(1.0, "h", gravity=-9.81),
             ds.Stop("h", lower=0, restitution=restitution, name="floor"))
    bs = ball.state_space(outputs=["floor.force"])
    a, b = _both(monkeypatch, lambda: bs.simulate(3, x0={"h": 1.0, "h_dot": 0.0},
                                                  progress=False))
    assert len(a.events) + len(a.switches) > 2  # it bounces
    _assert_same_bits(a, b)


def test_the_builtin_converters_and_a_mass_matrix_run_the_same_in_both_builds(monkeypatch):
    """Ideal diodes and a switch under PWM (held modes, input edges) and the double
    pendulum's 2 x 2 mass block, with the examples' own values."""
    half = examples.half_wave_rectifier()
    hs = half.net.state_space()
    boost = examples.boost()
    bs = boost.net.state_space(outputs=["out.v", "D.i"])
    pend = examples.n_link_pendulum(2)
    ps = pend.model.equations().state_space()
    runs = [
        lambda: hs.simulate(0.05, x0={n: 0.0 for n in hs.state_names}, params=half.values,
                            inputs={half.s: ds.signals.sine(10.0, frequency=50.0)},
                            progress=False),
        lambda: bs.simulate(20 * 5e-5, x0={"L.i": 4.8, "C.v": 24.0}, params=boost.values,
                            inputs={boost.s: ds.signals.pulse(1.0, period=5e-5, duty=0.5)},
                            progress=False),
    ]
    for run in runs:
        a, b = _both(monkeypatch, run)
        assert a.stats["steps"] >= 40  # the input's edges and the diodes' switchings
        _assert_same_bits(a, b)
    x0 = {s: 0.5 for s in ps.state_names}
    a, b = _both(monkeypatch, lambda: ps.simulate(3.0, x0=x0, params=pend.values,
                                                  progress=False))
    _assert_same_bits(a, b)


def test_a_model_that_runs_long_is_specialized_in_the_background(monkeypatch):
    """Under the automatic build a model starts in the shared runtime; once its runs have
    taken SPECIALIZE_AFTER seconds of loop time, its specialized unit is built in a thread
    and later runs take it: the same steps and bits, before and after the switch."""
    from dynsim.run import compiled

    monkeypatch.delenv("DYNSIM_BUILD", raising=False)
    monkeypatch.setattr(compiled, "SPECIALIZE_AFTER", 0.0)
    q = ds.coordinates("q")
    g = ds.parameters("g", positive=True)
    ss = ds.Lagrangian(q.diff(t) ** 2 / 2, -g * sp.cos(q)).equations().state_space()
    run = dict(x0={q: 2.0, "q_dot": 0.0}, params={g: 9.81}, rtol=1e-10, atol=1e-12)
    first = ss.simulate(5.0, **run)
    (prep,) = contract_of(ss).cache["compiled"].values()
    assert prep.build == "auto" and prep.lib.build == "shared"
    prep._specializing.join(timeout=120)
    assert prep.lib.build == "specialized"
    second = ss.simulate(5.0, **run)
    _assert_same_bits(first, second)
    # the pendulum's energy, q'^2/2 - g cos q, is kept to the run's tolerance
    e = np.asarray(second["q_dot"]) ** 2 / 2 - 9.81 * np.cos(np.asarray(second["q"]))
    assert np.ptp(e) < 1e-7


def test_a_shared_only_build_is_never_specialized(monkeypatch):
    from dynsim.run import compiled

    monkeypatch.setenv("DYNSIM_BUILD", "shared")
    monkeypatch.setattr(compiled, "SPECIALIZE_AFTER", 0.0)
    x = sp.Symbol("x", real=True)
    ss = ds.StateSpace([-x], [x])
    for _ in range(2):
        ss.simulate(1.0, x0={x: 1.0})
    (prep,) = contract_of(ss).cache["compiled"].values()
    assert prep._specializing is None and prep.lib.build == "shared"
