"""Controller design on a linearized model, through python-control, returning dynsim
controllers ready to connect to the nonlinear plant.

``lqr`` minimizes J = integral of (dx' Q dx + du' R du) dt for dx' = A dx + B du (python-
control's ``lqr``: the stabilizing solution of the algebraic Riccati equation, K = R^-1 B' S);
``place`` puts the eigenvalues of A - B K at the given poles (python-control's ``place``,
Kautsky-Nichols-Van Dooren); ``observer_gain`` places those of A - L C by duality. The gain
acts about the linearization's operating point: u = u0 - K (x - x0).
Reference: Franklin, Powell & Emami-Naeini, Feedback Control of Dynamic Systems, ch. 7.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from .controllers import StateFeedback
from .errors import ModelError
from .interconnect import Static

__all__ = ["lqr", "place", "observer_gain"]


def _control():
    try:
        import control
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ImportError("controller design needs python-control: pip install "
                          "'dynsim[control]'") from exc
    return control


def _weights(W, names: list[str], what: str) -> np.ndarray:
    """A weight matrix: a square array, or a dict by name for a diagonal one."""
    n = len(names)
    if isinstance(W, Mapping):
        out = np.zeros((n, n))
        for key, v in W.items():
            if key not in names:
                raise ModelError(f"{what} weights {key!r}, which is not one of "
                                 f"{', '.join(names)}")
            out[names.index(key), names.index(key)] = float(v)
        return out
    out = np.atleast_2d(np.asarray(W, dtype=float))
    if out.shape == (1, 1) and n != 1:
        out = out[0, 0] * np.eye(n)
    if out.shape != (n, n):
        raise ModelError(f"{what} must be {n} x {n} (one row per {', '.join(names)}), not "
                         f"{out.shape[0]} x {out.shape[1]}")
    return out


def lqr(lin, Q, R, name: str = "K") -> Static:
    """The LQR state feedback of the linear model ``lin``; Q (states) and R (inputs) are
    matrices or dicts of diagonal weights by name."""
    A, B, _, _ = lin.arrays()
    Qm = _weights(Q, list(lin.state_names), "Q")
    Rm = _weights(R, list(lin.input_names), "R")
    K, _, _ = _control().lqr(A, B, Qm, Rm)
    return StateFeedback(np.asarray(K), list(lin.state_names), list(lin.input_names),
                         x0=lin.x0, u0=lin.u0, name=name)


def place(lin, poles: Sequence[complex], name: str = "K") -> Static:
    """The state feedback that puts the closed-loop eigenvalues of ``lin`` at ``poles``
    (one per state; complex ones in conjugate pairs)."""
    A, B, _, _ = lin.arrays()
    if len(poles) != A.shape[0]:
        raise ModelError(f"place needs {A.shape[0]} poles (one per state), not {len(poles)}")
    K = _control().place(A, B, list(poles))
    return StateFeedback(np.asarray(K), list(lin.state_names), list(lin.input_names),
                         x0=lin.x0, u0=lin.u0, name=name)


def observer_gain(lin, poles: Sequence[complex]) -> np.ndarray:
    """L (n x p) with the eigenvalues of A - L C at ``poles``, for
    :func:`dynsim.controllers.observer`."""
    A, _, C, _ = lin.arrays()
    if len(poles) != A.shape[0]:
        raise ModelError(f"observer_gain needs {A.shape[0]} poles, not {len(poles)}")
    return np.asarray(_control().place(A.T, C.T, list(poles))).T
