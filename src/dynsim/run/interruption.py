"""Ctrl-C during compiled runs: the C loop polls a stop flag every step, which SIGINT sets
(:class:`_SigintWatch`, through the wakeup fd); a batch's main thread waits for its workers
and sets the flag on KeyboardInterrupt. The run then returns what it computed.
"""

from __future__ import annotations

import os
import signal
import threading
from concurrent.futures import ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout

import numpy as np


class _SigintWatch:
    """Ctrl-C (SIGINT from a terminal, another process or this one) during C runs.

    While C runs, no thread can run Python's SIGINT handler for it; but that handler's C
    part writes the signal's number to the wakeup fd (signal.set_wakeup_fd) at once, in
    whichever thread the signal lands. A watcher thread blocked on that pipe sets the stop
    flag of every run in progress (each C loop polls its flag every step); a run on the
    main thread then gets the KeyboardInterrupt as usual once its call returns. The byte
    is passed on to any wakeup fd that was set before (an asyncio loop's).

    The wakeup fd can only be set from the main thread: a main-thread run sets it for the
    call's duration, and :meth:`install` sets it for good where nothing else holds it, so
    that runs in other threads (a thread pool, a GUI's worker) are stopped too. A process
    that ignores SIGINT (SIG_IGN: started with nohup, or in the background of a shell
    without job control) never sees the signal, here as in pure Python.
    """

    def __init__(self):
        self.read_fd, self.write_fd = os.pipe()
        os.set_blocking(self.write_fd, False)
        self.stops: dict[int, np.ndarray] = {}
        self.lock = threading.Lock()
        self.forward = -1
        threading.Thread(target=self._watch, name="dynsim-sigint", daemon=True).start()

    def _watch(self):
        while True:
            data = os.read(self.read_fd, 64)
            if not data:
                return
            if signal.SIGINT in data:
                with self.lock:
                    for stop in self.stops.values():
                        stop[0] = 1
            if self.forward not in (-1, self.write_fd):
                try:
                    os.write(self.forward, data)
                except OSError:
                    pass

    def install(self) -> None:
        """Hold the wakeup fd from now on if no one else does (main thread only)."""
        try:
            old = signal.set_wakeup_fd(self.write_fd, warn_on_full_buffer=False)
        except (ValueError, OSError):
            return
        if old not in (-1, self.write_fd):  # someone else's: leave it to them
            signal.set_wakeup_fd(old)

    def run(self, call, stop: np.ndarray) -> None:
        """``call`` with ``stop`` set by a SIGINT; on the main thread the wakeup fd is ours
        for the call's duration."""
        with self.lock:
            self.stops[id(stop)] = stop
        try:
            if threading.current_thread() is not threading.main_thread():
                call()
                return
            try:
                forward = signal.set_wakeup_fd(self.write_fd, warn_on_full_buffer=False)
            except (ValueError, OSError):  # no pipes as wakeup fd here
                call()
                return
            if forward != self.write_fd:
                self.forward = forward
            try:
                call()
            finally:
                signal.set_wakeup_fd(forward)
        finally:
            with self.lock:
                self.stops.pop(id(stop), None)


_watch: _SigintWatch | None = None
_watch_lock = threading.Lock()


def _watcher() -> _SigintWatch:
    global _watch
    with _watch_lock:
        if _watch is None:
            _watch = _SigintWatch()
            if threading.current_thread() is threading.main_thread():
                _watch.install()
    return _watch


def _forget_watcher_after_fork() -> None:
    # the child has no watcher thread: a pipe nobody reads would swallow its Ctrl-C
    global _watch
    if _watch is not None:
        try:
            old = signal.set_wakeup_fd(-1)
            if old != _watch.write_fd:  # pragma: no cover - someone else's: put it back
                signal.set_wakeup_fd(old)
        except (ValueError, OSError):  # pragma: no cover - forked from another thread
            pass
    _watch = None


os.register_at_fork(after_in_child=_forget_watcher_after_fork)
if threading.current_thread() is threading.main_thread() and \
        signal.getsignal(signal.SIGINT) not in (signal.SIG_IGN, signal.SIG_DFL, None):
    _watcher()  # runs started later from other threads are stopped by Ctrl-C too


def _interruptibly(calls, stop: np.ndarray, pool: ThreadPoolExecutor | None = None) -> bool:
    """Run the C calls (each polls stop[0] every step) so that Ctrl-C stops them; returns
    whether it did. A single call runs under :class:`_SigintWatch` in this thread; the
    calls of a batch run in its pool while this thread waits, under the watch too (on the
    main thread a KeyboardInterrupt also sets the flag and waits for the loops to
    return).
    """
    watch = _watcher()
    if pool is None:
        try:
            for call in calls:
                watch.run(call, stop)
            # the KeyboardInterrupt of a Ctrl-C is raised as soon as the call returns
        except KeyboardInterrupt:
            stop[0] = 1
        return bool(stop[0])

    def wait():
        futures = [pool.submit(call) for call in calls]
        for fut in futures:
            while True:
                try:
                    fut.result(timeout=0.05)
                    break
                except FutureTimeout:
                    continue
                except KeyboardInterrupt:
                    stop[0] = 1

    watch.run(wait, stop)
    return bool(stop[0])
