"""Plots people trust (issue 12): the curves are the dense output of the run's own steps,
variables are chosen by name, ax= is honoured, events are marked, batches are fans."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import dynsim as ds

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")


def oscillator():
    x, v = sp.symbols("x v")
    return ds.StateSpace([v, -x], [x, v])


def test_the_plot_draws_the_dense_output_not_lines_between_steps():
    """x'' = -x from x = 1: RK45 at rtol 1e-6 takes steps of about 0.3 s, between which a
    straight line misses cos(t) by up to 1e-2; the plotted curve is cos(t) to 1e-5."""
    ss = oscillator()
    res = ss.simulate(10.0, x0={"x": 1.0, "v": 0.0}, method="RK45")
    assert len(res.t) < 100
    fig = res.plot("x")
    line = fig.axes[0].lines[0]
    t, y = np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
    assert len(t) >= 2000
    assert np.max(np.abs(y - np.cos(t))) < 1e-5
    chords = np.interp(t, res.t, res["x"])
    assert np.max(np.abs(chords - np.cos(t))) > 1e-3  # what straight lines would draw
    import matplotlib.pyplot as plt
    plt.close(fig)


def test_names_ax_legend_and_event_marks():
    import matplotlib.pyplot as plt

    ss = oscillator()
    x = ss.states[0]
    res = ss.simulate(5.0, x0={"x": 1.0, "v": 0.0}, events=[ds.Event(x, name="crossing")])
    fig, ax = plt.subplots()
    out = res.plot("x", "v", ax=ax)
    assert out is fig and len(ax.lines) >= 2
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["x", "v"]
    marks = [ln for ln in ax.lines if ln.get_linestyle() == ":"]
    assert len(marks) == len(res.events) == 2  # x = 0 at pi/2 and 3 pi/2
    with pytest.raises(KeyError, match="not a state, output or input"):
        res.plot("speed")
    phase = res.plot(phase=("x", "v"))
    xs, vs = phase.axes[0].lines[0].get_xdata(), phase.axes[0].lines[0].get_ydata()
    np.testing.assert_allclose(np.hypot(xs, vs), 1.0, atol=1e-5)  # a circle, not a polygon
    plt.close("all")


def test_a_batch_plots_as_a_fan_of_quantiles():
    import matplotlib.pyplot as plt

    ss = oscillator()
    res = ss.simulate(3.0, x0={"x": np.linspace(0.5, 1.5, 21), "v": 0.0},
                      t_eval=np.linspace(0, 3, 61))
    fig = res.plot("x")
    ax = fig.axes[0]
    assert len(ax.collections) == 2  # the 5-95 % and 25-75 % bands
    median = ax.lines[0].get_ydata()
    np.testing.assert_allclose(median, np.cos(np.linspace(0, 3, 61)), atol=1e-5)
    plt.close(fig)


def test_a_model_files_units_label_the_axes():
    from pathlib import Path

    import matplotlib.pyplot as plt

    model = ds.load(Path(__file__).resolve().parents[2] / "examples" / "pendulum.toml")
    res = model.simulate(t_end=1.0)
    assert res.units["theta"] == "rad" and res.units["theta_dot"] == "(rad)/s"
    assert res.units["tau"] == "N*m"
    fig = res.plot("theta", "theta_dot")
    assert [a.get_ylabel() for a in fig.axes] == ["theta [rad]", "theta_dot [(rad)/s]"]
    assert fig.axes[-1].get_xlabel() == "t [s]"
    plt.close(fig)


def test_the_phase_portrait_draws_the_field_and_finds_the_equilibria():
    """A damped pendulum theta'' = -sin(theta) - 0.3 theta' from 2.5 rad: the field is the
    model's own rates, and the rest points at theta = 0 and (in view) pi are marked."""
    import matplotlib.pyplot as plt

    from dynsim.report.plots import phase_field

    th, w = sp.symbols("th w")
    ss = ds.StateSpace([w, -sp.sin(th) - 0.3 * w], [th, w])
    res = ss.simulate(20.0, x0={"th": 2.5, "w": 1.0})
    X, Y, U, V, eqs = phase_field(res, "th", "w", (-1.0, 4.0), (-2.0, 2.0))
    np.testing.assert_allclose(U, Y, atol=1e-12)
    np.testing.assert_allclose(V, -np.sin(X) - 0.3 * Y, atol=1e-12)
    found = sorted(round(float(p[0]), 9) for p in eqs)
    assert found == [0.0, round(np.pi, 9)]
    fig = res.plot(phase=("th", "w"), field=True)
    ax = fig.axes[0]
    assert len(ax.collections) == 1  # the quiver
    marked = [ln for ln in ax.lines if ln.get_marker() == "s"]
    assert len(marked) >= 1
    plt.close(fig)
