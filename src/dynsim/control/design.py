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

from ..core.errors import ModelError
from .controllers import StateFeedback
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


def _definite(W: np.ndarray, names: list[str], what: str, strict: bool) -> None:
    """W symmetric and positive semidefinite (``strict``: definite), in the user's terms:
    the weight or direction that is negative (or zero) is named."""
    if not np.all(np.isfinite(W)):
        raise ModelError(f"{what} holds NaN or an infinity: give finite weights")
    scale = max(1.0, float(np.max(np.abs(W)))) if W.size else 1.0
    if np.max(np.abs(W - W.T), initial=0.0) > 1e-12 * scale:
        raise ModelError(f"{what} must be symmetric (the cost weighs x' {what} x, which only "
                         f"sees (W + W')/2): give {what} = ({what} + {what}')/2")
    values, vectors = np.linalg.eigh(W)
    k = int(np.argmin(values))
    low = float(values[k])
    bad = low <= 1e-12 * scale if strict else low < -1e-12 * scale
    if not bad:
        return
    kind = "positive definite" if strict else "positive semidefinite"
    v = vectors[:, k]
    along = _direction(v, names)
    why = ("an input that costs nothing has no optimal value" if strict else
           "a negative weight rewards the motion it should penalize")
    raise ModelError(f"{what} must be {kind} ({why}): it has the eigenvalue {low:.6g} "
                     f"along {along}")


def _direction(v: np.ndarray, names: list[str]) -> str:
    """A vector over named coordinates in words: the one name where it points along a
    coordinate axis, else its significant components (normalized, largest first)."""
    v = np.asarray(v)
    v = v / v[np.argmax(np.abs(v))]
    big = [i for i in np.argsort(-np.abs(v)) if abs(v[i]) >= 1e-6]
    if len(big) == 1:
        return names[big[0]]
    terms = []
    for i in big:
        c = v[i].real if np.isreal(v[i]) else v[i]
        terms.append(f"{c:.3g} {names[i]}")
    return " + ".join(terms).replace("+ -", "- ")


def _uncontrollable(A: np.ndarray, B: np.ndarray) -> list[tuple[complex, np.ndarray]]:
    """The modes of A that B cannot move (Popov-Belevitch-Hautus test: rank [A - lam I, B]
    < n), each with its left eigenvector w (w' A = lam w', w' B = 0): the state
    combination no input reaches. One per conjugate pair."""
    n = A.shape[0]
    scale = max(1.0, float(np.linalg.norm(A, 2)), float(np.linalg.norm(B, 2)) if B.size
                else 0.0)
    out = []
    for lam in np.linalg.eigvals(A):
        if lam.imag < 0 or any(abs(lam - m) <= 1e-9 * scale for m, _ in out):
            continue
        pencil = np.hstack([A - lam * np.eye(n), B])
        U, sv, _ = np.linalg.svd(pencil)
        if sv[-1] <= 1e-9 * scale:
            out.append((complex(lam), U[:, -1].conj()))
    return out


def _mode(lam: complex) -> str:
    return f"{lam.real:.6g}" if abs(lam.imag) <= 1e-12 * max(1.0, abs(lam)) else \
        f"{lam.real:.6g} +- {abs(lam.imag):.6g}j"


def _placeable(A: np.ndarray, B: np.ndarray, poles: list, states: list[str],
               inputs: list[str], what: str, signal: str, action: str) -> None:
    """The poles can be placed with B: none is asked more often than B has independent
    columns (a pole of multiplicity k needs k independent inputs), and every mode B cannot
    move is among them (it stays where it is whatever the gain). ``signal``: "input" or,
    for the dual observer problem, "output"; ``action``: "controllable from" or
    "observable from"."""
    poles = [complex(p) for p in poles]
    if any(not np.isfinite(p) for p in poles):
        raise ModelError(f"{what}: the poles must be finite numbers, not {poles}")
    for p in poles:
        if abs(p.imag) > 0 and not any(abs(q - p.conjugate()) <= 1e-9 * max(1.0, abs(p))
                                       for q in poles):
            raise ModelError(f"{what}: the pole {p} has no conjugate {p.conjugate()} among "
                             "the poles: a real gain places complex poles in pairs")
    rank = int(np.linalg.matrix_rank(B)) if B.size else 0
    for p in poles:
        count = sum(abs(q - p) <= 1e-9 * max(1.0, abs(p)) for q in poles)
        if count > rank:
            shown = f"{p.real:g}" if p.imag == 0 else f"{p:g}"
            plural = "s" if rank != 1 else ""
            raise ModelError(
                f"{what}: the pole {shown} is asked for {count} times, but the model has "
                f"{rank} independent {signal}{plural} ({', '.join(inputs)}), and a gain "
                f"can put one pole at most {rank} time{plural} (its multiplicity needs as "
                f"many independent {signal}s): spread the poles (e.g. {shown}, "
                f"{p.real * 1.1:g}, {p.real * 1.2:g}, ...) or use lqr")
    for lam, w in _uncontrollable(A, B):
        if not any(abs(q - lam) <= 1e-6 * max(1.0, abs(lam)) for q in poles):
            raise ModelError(
                f"{what}: {_subject(w, states)} is not {action} {signal} "
                f"{', '.join(inputs) or '(none)'}: its mode at s = {_mode(lam)} stays "
                "there whatever the gain; include that pole among the poles (it is not "
                f"moved), or add an {signal} that reaches it")


def _subject(w: np.ndarray, states: list[str]) -> str:
    along = _direction(w, states)
    return f"state {along}" if along in states else f"the state combination {along}"


def lqr(lin, Q, R, name: str = "K") -> Static:
    """The LQR state feedback of the linear model ``lin``; Q (states) and R (inputs) are
    matrices or dicts of diagonal weights by name. Q must be symmetric positive
    semidefinite and R symmetric positive definite; every mode that the inputs cannot move
    must be stable (stabilizable), else no gain minimizes J."""
    A, B, _, _ = lin.arrays()
    states, inputs = list(lin.state_names), list(lin.input_names)
    Qm = _weights(Q, states, "Q")
    Rm = _weights(R, inputs, "R")
    _definite(Qm, states, "Q", strict=False)
    _definite(Rm, inputs, "R", strict=True)
    for lam, w in _uncontrollable(A, B):
        if lam.real >= 0:
            raise ModelError(
                f"lqr: {_subject(w, states)} is not controllable from input "
                f"{', '.join(inputs) or '(none)'}, and its mode at s = {_mode(lam)} is not "
                "stable: no feedback stabilizes it, so J has no minimum; add an input "
                "that reaches it or change the plant")
    try:
        K, _, _ = _control().lqr(A, B, Qm, Rm)
    except (ValueError, np.linalg.LinAlgError) as exc:
        # the remaining case: a mode on the imaginary axis that Q does not see
        raise ModelError(
            f"lqr found no stabilizing solution of the Riccati equation ({exc}): a mode of "
            "A on the imaginary axis (an undamped oscillation, a free integrator) that Q "
            "does not weigh makes it ill-posed; weigh those states in Q") from exc
    return StateFeedback(np.asarray(K), list(lin.state_names), list(lin.input_names),
                         x0=lin.x0, u0=lin.u0, name=name)


def place(lin, poles: Sequence[complex], name: str = "K") -> Static:
    """The state feedback that puts the closed-loop eigenvalues of ``lin`` at ``poles``
    (one per state; complex ones in conjugate pairs)."""
    A, B, _, _ = lin.arrays()
    if len(poles) != A.shape[0]:
        raise ModelError(f"place needs {A.shape[0]} poles (one per state), not {len(poles)}")
    _placeable(A, B, list(poles), list(lin.state_names), list(lin.input_names), "place",
               "input", "controllable from")
    K = _control().place(A, B, list(poles))
    return StateFeedback(np.asarray(K), list(lin.state_names), list(lin.input_names),
                         x0=lin.x0, u0=lin.u0, name=name)


def observer_gain(lin, poles: Sequence[complex]) -> np.ndarray:
    """L (n x p) with the eigenvalues of A - L C at ``poles``, for
    :func:`dynsim.control.controllers.observer`."""
    A, _, C, _ = lin.arrays()
    if len(poles) != A.shape[0]:
        raise ModelError(f"observer_gain needs {A.shape[0]} poles, not {len(poles)}")
    # by duality: the modes C cannot see are those C' cannot move in A'
    _placeable(A.T, C.T, list(poles), list(lin.state_names), list(lin.output_names),
               "observer_gain", "output", "observable from")
    return np.asarray(_control().place(A.T, C.T, list(poles))).T
