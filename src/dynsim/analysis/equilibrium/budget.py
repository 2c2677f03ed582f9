"""The time budget of the symbolic search: on the main thread a SIGALRM timer over the whole
search (limits nest, the nearest deadline rings); elsewhere (another thread, or a timer
already in use) each solve runs in a fresh Python process that is ended at the limit (about a
second more for its start-up), and the other stages check the budget between steps.
Comparisons of numbers with a kink are decided at 50 digits first, so they rarely need
SymPy's simplify, whose minpoly can run for minutes."""

from __future__ import annotations

import time
from contextlib import contextmanager

import sympy as sp

from ...core.errors import EquilibriumError


class _Timeout(BaseException):
    """The time budget ran out. A BaseException, so that no ``except Exception`` inside
    SymPy swallows it and carries on past the budget."""


#: the deadlines (time.monotonic) of the limits now armed on the main thread, outermost first
_ARMED: list[float] = []
#: after a deadline, SIGALRM rings again this often until the limit is left, in case some
#: code caught the first _Timeout and went on
_RING_AGAIN = 0.25


def _ring(signum, frame):
    raise _Timeout


def _arm(deadline: float) -> None:
    import signal

    signal.setitimer(signal.ITIMER_REAL, max(deadline - time.monotonic(), 1e-3), _RING_AGAIN)


@contextmanager
def _limit(deadline: float | None):
    """Raise :class:`_Timeout` in the block at ``deadline``, whatever code it is in.

    On the main thread this is a SIGALRM timer; limits nest (the nearest deadline rings).
    Yields True when armed, False when no timer can be used here (another thread, or the
    process's own SIGALRM timer in use): then only :func:`_solve_with_budget` keeps the
    budget, by solving in a child process, and the other stages check it between steps.
    """
    import signal
    import threading

    if deadline is None:
        yield bool(_ARMED)
        return
    outermost = not _ARMED
    usable = (hasattr(signal, "setitimer")
              and threading.current_thread() is threading.main_thread()
              and (not outermost or signal.getitimer(signal.ITIMER_REAL)[0] == 0))
    if not usable:
        yield False
        return
    previous = signal.signal(signal.SIGALRM, _ring) if outermost else None
    _ARMED.append(deadline)
    try:
        _arm(min(_ARMED))
        yield True
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        _ARMED.pop()
        if outermost:
            signal.signal(signal.SIGALRM, previous)
        else:
            _arm(min(_ARMED))


def _remaining(deadline) -> float | None:
    if deadline is None:
        return None
    left = deadline - time.monotonic()
    if left <= 0:
        raise _Timeout
    return left


def _solve_with_budget(eqs, unknowns, timeout):
    """sympy.solve(eqs, unknowns, dict=True), stopped after ``timeout`` seconds."""
    if timeout is None:
        return sp.solve(eqs, unknowns, dict=True)
    with _limit(time.monotonic() + timeout) as armed:
        if armed:
            return sp.solve(eqs, unknowns, dict=True)
    return _solve_in_child(eqs, unknowns, timeout)


def _solve_in_child(eqs, unknowns, timeout):
    """The solve in a fresh Python process (safe from any thread), ended at the limit.

    A plain subprocess, not multiprocessing: its "spawn" start re-imports the user's main
    script in the child (running it again), and "fork" is unsafe from a threaded process.
    The child is its own main thread, so it keeps the budget with SIGALRM; the parent
    allows a minute more for the child's start-up (importing SymPy) before ending it.
    """
    import os
    import pickle
    import subprocess
    import sys

    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
    code = "from dynsim.analysis.equilibrium.budget import _child_main; _child_main()"
    try:
        done = subprocess.run([sys.executable, "-c", code],
                              input=pickle.dumps((eqs, unknowns, timeout)),
                              capture_output=True, timeout=timeout + 60, env=env, check=False)
    except subprocess.TimeoutExpired:
        raise _Timeout from None
    try:
        kind, payload = pickle.loads(done.stdout)
    except Exception:  # noqa: BLE001 - the child died before it could answer
        tail = done.stderr.decode(errors="replace").strip().splitlines()[-1:] or ["no output"]
        raise EquilibriumError(
            f"equilibria: the process solving f(x, u) = 0 failed ({tail[0]}); use "
            ".trim(guess=...) to find an equilibrium numerically") from None
    if kind == "timeout":
        raise _Timeout
    if kind == "error":
        raise NotImplementedError(payload)
    return payload


def _child_main():  # pragma: no cover - runs in the child process
    import pickle
    import sys

    eqs, unknowns, timeout = pickle.loads(sys.stdin.buffer.read())
    try:
        answer = ("ok", _solve_with_budget(eqs, unknowns, timeout))
    except _Timeout:
        answer = ("timeout", None)
    except (NotImplementedError, sp.PolynomialError) as exc:
        answer = ("error", str(exc))
    sys.stdout.buffer.write(pickle.dumps(answer))
    sys.stdout.buffer.flush()
