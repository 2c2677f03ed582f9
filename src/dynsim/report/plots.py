"""Plots of simulated trajectories with matplotlib (an optional dependency).

A run without ``t_eval`` holds only the integrator's steps; straight lines between them
would misdraw the motion (a bouncing ball flat between impacts, a polygonal phase
portrait). The plots therefore draw the dense output on a fine grid, Simulink's "refine":
``Trajectory.refined`` reruns the same model with the same options and ``t_eval`` on that
grid, which the compiled runner fills from each step's own interpolant without changing
the steps (the run is deterministic), so the curve is the solution's, not a sketch.
"""

from __future__ import annotations

import numpy as np

from ..contract.model import state_name

#: points of the dense grid a plot draws (plus the events' instants)
REFINE_POINTS = 2000


def _pyplot():
    try:
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - optional dependency
        raise ImportError("plotting needs matplotlib: pip install 'dynsim[plot]'") from exc
    return plt


def _label(key) -> str:
    return key if isinstance(key, str) else state_name(key)


def _with_unit(res, name: str) -> str:
    """The axis label of ``name``: with its unit in brackets when the run knows it."""
    unit = getattr(res, "units", {}).get(name, "")
    return f"{name} [{unit}]" if unit else name


def _dense(res, refine: bool):
    if refine and getattr(res, "refined", None) is not None:
        return res.refined(REFINE_POINTS)
    return res


def plot_trajectory(res, *names, phase=None, ax=None, refine: bool = True,
                    marks: bool = True, field: bool = False):
    """The named states, outputs or inputs against t (by default every state and every
    output that is not a state), one axis each, or all on ``ax`` with a legend; or the
    phase portrait ``phase=(a, b)`` with its start (o) and end (x). Events are marked by
    dotted lines, mode switches by dashed ones. Returns the matplotlib Figure."""
    plt = _pyplot()
    src = _dense(res, refine)
    if phase is not None:
        a, b = phase
        fig, ax = (plt.subplots(figsize=(5, 5)) if ax is None else (ax.figure, ax))
        x, y = src[a], src[b]
        ax.plot(x, y, lw=1.2)
        ax.plot(x[:1], y[:1], "o", color="C0", label="start")
        ax.plot(x[-1:], y[-1:], "x", color="C0", label="end")
        ax.set_xlabel(_with_unit(res, _label(a)))
        ax.set_ylabel(_with_unit(res, _label(b)))
        ax.set_title("phase portrait")
        if field:
            _field(res, a, b, ax)
        ax.legend(loc="best", fontsize="small")
        ax.grid(True, alpha=0.3)
        return fig
    if not names:
        names = tuple(res.state_names) + tuple(n for n in res.output_names
                                               if n not in res.state_names)
    names = [_label(n) for n in names]
    for n in names:
        src[n]  # an unknown name fails here, in the Trajectory's own words
    if ax is None:
        fig, axes = plt.subplots(len(names), 1, sharex=True,
                                 figsize=(7, 1.8 * len(names) + 0.6), squeeze=False)
        axes = list(axes[:, 0])
    else:
        fig, axes = ax.figure, [ax] * len(names)
    for k, (axis, name) in enumerate(zip(axes, names, strict=True)):
        axis.plot(src.t, src[name], label=_with_unit(res, name),
                  color=f"C{k % 10}" if ax is not None else "C0")
        if ax is None:
            axis.set_ylabel(_with_unit(res, name))
        axis.grid(True, alpha=0.3)
    if marks:
        for axis in dict.fromkeys(axes):
            for ev in getattr(res, "events", []):
                axis.axvline(ev.t, color="0.5", lw=0.8, ls=":")
            for sw in getattr(res, "switches", []):
                axis.axvline(sw.t, color="0.8", lw=0.6, ls="--")
    if ax is not None and len(names) > 1:
        ax.legend(loc="best", fontsize="small")
    axes[-1].set_xlabel("t [s]")
    if ax is None:
        fig.tight_layout()
    return fig


def phase_field(res, a, b, xlim, ylim, n: int = 21):
    """(X, Y, U, V, equilibria) of the run's vector field in the plane of states a and b
    (the other states at their final values, the inputs at the final time): the rates at
    an n x n grid, and the points where both rates vanish, found by Newton's method from
    the grid's smallest rates (kept when |f| < 1e-9 and inside the view)."""
    rate = res.__dict__.get("_rate")
    if rate is None:
        raise ValueError("the vector field needs the run's model: a batch or a loaded "
                         "result has none")
    names = list(res.state_names)
    ia, ib = names.index(_label(a)), names.index(_label(b))
    base = np.array(res.states[-1], dtype=float)
    t_end = float(res.t[-1])

    def f(p):
        x = base.copy()
        x[ia], x[ib] = p
        r = rate(t_end, x)
        return np.array([r[ia], r[ib]])

    X, Y = np.meshgrid(np.linspace(*xlim, n), np.linspace(*ylim, n))
    UV = np.array([[f((x, y)) for x, y in zip(xr, yr, strict=True)]
                   for xr, yr in zip(X, Y, strict=True)])
    U, V = UV[..., 0], UV[..., 1]
    speed = np.hypot(U, V)
    found = []
    for k in np.argsort(speed, axis=None)[:8]:
        p = np.array([X.flat[k], Y.flat[k]])
        for _ in range(30):  # Newton with a difference Jacobian
            r = f(p)
            h = 1e-7 * (1 + np.abs(p))
            J = np.column_stack([(f(p + np.eye(2)[j] * h[j]) - r) / h[j] for j in range(2)])
            try:
                step = np.linalg.solve(J, r)
            except np.linalg.LinAlgError:
                break
            p = p - step
            if np.linalg.norm(step) < 1e-12 * (1 + np.linalg.norm(p)):
                break
        ok = np.all(np.isfinite(p)) and np.linalg.norm(f(p)) < 1e-9
        inside = xlim[0] <= p[0] <= xlim[1] and ylim[0] <= p[1] <= ylim[1]
        if ok and inside and not any(np.allclose(p, q, atol=1e-6 * (1 + np.abs(q)).max())
                                     for q in found):
            found.append(p)
    return X, Y, U, V, found


def _field(res, a, b, ax) -> None:
    xlim, ylim = ax.get_xlim(), ax.get_ylim()
    X, Y, U, V, eqs = phase_field(res, a, b, xlim, ylim)
    ax.quiver(X, Y, U, V, color="0.6", angles="xy", width=0.002)
    for k, p in enumerate(eqs):
        ax.plot(p[0], p[1], "s", color="C3", label="equilibrium" if k == 0 else None)
    ax.set_xlim(xlim)
    ax.set_ylim(ylim)


def plot_batch(res, name, ax=None, quantiles=(0.05, 0.25, 0.5, 0.75, 0.95)):
    """A batch's ``name`` against t as a fan: the median and the bands between the outer
    and inner quantiles (5-95 %, 25-75 % by default), over the members that did not
    fail. Returns the Figure."""
    plt = _pyplot()
    fig, ax = (plt.subplots(figsize=(7, 3)) if ax is None else (ax.figure, ax))
    values = np.asarray(res[name], dtype=float)
    ok = [b for b in range(values.shape[0]) if b not in set(res.failed)]
    if not ok:
        raise ValueError(f"every member of the batch failed: nothing to plot for {name}")
    q = np.nanquantile(values[ok], quantiles, axis=0)
    n = len(quantiles)
    for k in range(n // 2):
        ax.fill_between(res.t, q[k], q[n - 1 - k], color="C0", alpha=0.15 + 0.15 * k, lw=0,
                        label=f"{100 * quantiles[k]:g}-{100 * quantiles[n - 1 - k]:g} %")
    if n % 2:
        ax.plot(res.t, q[n // 2], color="C0", lw=1.4, label="median")
    ax.set_xlabel("t")
    ax.set_ylabel(_label(name))
    ax.set_title(f"{len(ok)} members" + (f", {len(res.failed)} failed" if res.failed
                                         else ""))
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, alpha=0.3)
    return fig
