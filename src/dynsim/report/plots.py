"""Plots of simulated trajectories with matplotlib (an optional dependency)."""

from __future__ import annotations

from ..model import state_name


def _pyplot():
    try:
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - optional dependency
        raise ImportError("plotting needs matplotlib: pip install 'dynsim[plot]'") from exc
    return plt


def plot_trajectory(res, phase=None, ax=None):
    """States (and outputs that are not states) against t, one axis each; or a phase
    portrait of two named quantities. Returns the matplotlib Figure."""
    plt = _pyplot()
    if phase is not None:
        a, b = phase
        if ax is None:
            fig, ax = plt.subplots(figsize=(5, 5))
        else:
            fig = ax.figure
        ax.plot(res[a], res[b])
        ax.set_xlabel(_label(a))
        ax.set_ylabel(_label(b))
        ax.set_title("phase portrait")
        ax.grid(True, alpha=0.3)
        return fig
    names = list(res.state_names) + [n for n in res.output_names if n not in res.state_names]
    fig, axes = plt.subplots(len(names), 1, sharex=True, figsize=(7, 1.8 * len(names) + 0.6),
                             squeeze=False)
    for axis, name in zip(axes[:, 0], names, strict=True):
        axis.plot(res.t, res[name])
        axis.set_ylabel(name)
        axis.grid(True, alpha=0.3)
        for ev in getattr(res, "events", []):
            axis.axvline(ev.t, color="0.7", lw=0.8, ls=":")
    axes[-1, 0].set_xlabel("t")
    fig.tight_layout()
    return fig


def _label(key) -> str:
    return key if isinstance(key, str) else state_name(key)
