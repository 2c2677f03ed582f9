"""Progress of the stages that take long on a large model (issue 10).

Everything goes to the ``"dynsim"`` logger. A stage (derivation, state space, C
generation) that took longer than ``SLOW`` seconds is reported at INFO with its time. A
compilation is announced before it starts, with its size and an estimate of its time, at
INFO, or at WARNING when the estimate exceeds ``LONG_COMPILE`` seconds. Python shows
warnings without any set-up, so a user waiting on a large model knows it is compiling and
for about how long; ``logging.basicConfig(level=logging.INFO)`` shows the rest.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from .errors import ModelError

logger = logging.getLogger("dynsim")

#: A stage that took longer than this (s) is reported.
SLOW = 1.0
#: A compilation expected to take longer than this (s) is announced as a warning.
LONG_COMPILE = 10.0
#: gcc's time per kB of generated C: split blocks keep it about linear in the size. On the
#: reference machine (x86_64, gcc 12.2) the 40-link pendulum's 186 kB equations unit took
#: about 2.3 s at -O1 and the 2000-state chain's 253 kB about 1.9 s: 8 to 12 ms/kB.
SECONDS_PER_KB = 0.012
#: The runner (csrc/solvers.c) in the model unit: about 100 kB, compiled in about 0.6 s.
RUNNER_KB, RUNNER_SECONDS = 100.0, 0.6


@contextmanager
def stage(what: str) -> Iterator[None]:
    """Time the block; report it when it took longer than SLOW."""
    t0 = time.perf_counter()
    yield
    elapsed = time.perf_counter() - t0
    if elapsed > SLOW:
        logger.info("%s: %.1f s", what, elapsed)


def compile_estimate(sizes: dict[str, int]) -> float:
    """Seconds to compile units of these sizes (bytes; "model" holds the runner) in
    parallel: the units share the cores, so the total over the cores, and never less than
    the largest unit alone."""
    if not sizes:
        return 0.0
    cores = max(1, min(os.cpu_count() or 1, len(sizes)))
    kb = [max(n / 1000 - (RUNNER_KB if name == "model" else 0.0), 0.0)
          for name, n in sizes.items()]
    return RUNNER_SECONDS + SECONDS_PER_KB * max(max(kb), sum(kb) / cores)


def announce_compile(what: str, sizes: dict[str, int]) -> float:
    """Say that ``what`` is being compiled, with its size and the estimate; the estimate."""
    est = compile_estimate(sizes)
    total = sum(sizes.values()) / 1000
    level = logging.WARNING if est > LONG_COMPILE else logging.INFO
    logger.log(level, "compiling %s: %.0f kB of C in %d unit(s), about %.0f s on this "
               "machine (a compiled model is cached: the next run loads it at once)",
               what, total, len(sizes), est)
    return est


# ------------------------------------------------------------------ the progress bar --
#: A run shows its bar once it has taken this long (s): short runs never draw one.
DELAY = 2.0
#: How often (s) the bars are redrawn from what the runs report.
POLL = 0.1


class Tracker:
    """The progress of one long computation, read by polling (the C loop writes how far it
    got, which this thread reads while the loop runs with the GIL released).

    ``poll()`` returns the work done so far, in the units of ``total``; ``show`` is the
    ``progress=`` of simulate, simulate_batch and sweep: True (a bar at once), None (a bar
    once the run has taken DELAY seconds), False (none), or a function f(done, total) called
    instead of a bar (here from the polling thread, every POLL seconds while the work
    advances, and once more at the end). The bar is tqdm's (tqdm.auto: a widget in Jupyter,
    text on a terminal); without tqdm installed there is no bar and nothing else changes.
    """

    def __init__(self, desc: str, total: float, poll, unit: str = "",
                 show: bool | Callable | None = None, integer: bool = False):
        self.desc, self.total, self.poll, self.unit = desc, float(total), poll, unit
        self.integer = integer
        self.report = show if callable(show) else None
        self.delay = 0.0 if show else DELAY
        self.start = time.perf_counter()
        self.started = time.time()  # tqdm's clock: its rate and ETA count from the run's start
        self.bar = None
        self.told = None  # (what the function was last told: it hears each change once)
        self.dead = False
        self.lock = threading.Lock()  # the monitor and the closing run both refresh

    def refresh(self) -> None:
        with self.lock:
            if self.dead:
                return
            if self.report is not None:
                self._tell()
                return
            if self.bar is None:
                if time.perf_counter() - self.start < self.delay:
                    return  # (a run that ends before DELAY never draws a bar)
                self.bar = _new_bar(self)
                if self.bar is None:
                    self.dead = True
                    return
            try:
                done = min(float(self.poll()), self.total)
            except Exception:  # a display must never stop the run it shows
                return
            self.bar.n = int(done) if self.integer else done
            self.bar.refresh()

    def _tell(self) -> None:
        try:
            done = min(float(self.poll()), self.total)
            done = int(done) if self.integer else done
            if done != self.told:
                self.told = done
                self.report(done, int(self.total) if self.integer else self.total)
        except Exception as exc:  # (nor a progress function: it is told no more)
            self.dead = True
            logger.warning("%s: the progress function failed (%s: %s); it is not called "
                           "again, and the run goes on", self.desc, type(exc).__name__, exc)

    def close(self) -> None:
        self.refresh()
        with self.lock:
            if self.bar is not None:
                self.bar.close()
            self.dead = True


def check_progress(progress, who: str) -> None:
    """``progress=`` is None, True, False or a function f(done, total)."""
    if not (progress is None or isinstance(progress, bool) or callable(progress)):
        raise ModelError(f"{who}: progress={progress!r}; it is None (a bar once the work has "
                         "taken 2 s), True (a bar at once), False (none) or a function "
                         "f(done, total) called instead of a bar")


def _new_bar(tr: Tracker):
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None
    # simulated time is a float: show it to 4 digits, with its unit, instead of a count
    fmt = None if tr.integer else ("{l_bar}{bar}| {n:.4g}/{total:.4g} " + tr.unit +
                                   " [{elapsed}<{remaining}]")
    bar = tqdm(total=int(tr.total) if tr.integer else tr.total, desc=tr.desc,
               unit=tr.unit or "it", bar_format=fmt, leave=True, dynamic_ncols=True)
    bar.start_t = tr.started
    return bar


class _Monitor:
    """One daemon thread for all the bars: it wakes every POLL seconds while any tracker is
    open and sleeps on a condition otherwise, so a run costs a list append, not a thread."""

    def __init__(self):
        self.cond = threading.Condition()
        self.open: list[Tracker] = []
        threading.Thread(target=self._loop, name="dynsim-progress", daemon=True).start()

    def _loop(self):
        while True:
            with self.cond:
                while not self.open:
                    self.cond.wait()
                live = list(self.open)
            for tr in live:
                tr.refresh()
            time.sleep(POLL)

    def add(self, tr: Tracker) -> None:
        with self.cond:
            self.open.append(tr)
            self.cond.notify()

    def remove(self, tr: Tracker) -> None:
        with self.cond:
            if tr in self.open:
                self.open.remove(tr)


_monitor: _Monitor | None = None
_monitor_lock = threading.Lock()


@contextmanager
def track(desc: str, total: float, poll, unit: str = "", show: bool | Callable | None = None,
          integer: bool = False) -> Iterator[Tracker | None]:
    """Show the progress of the block: ``poll()`` is read every POLL seconds (see Tracker).
    ``show=False`` does nothing at all."""
    global _monitor
    check_progress(show, desc)
    if show is False or not total > 0:
        yield None
        return
    tr = Tracker(desc, total, poll, unit, show, integer)
    with _monitor_lock:
        if _monitor is None:
            _monitor = _Monitor()
    _monitor.add(tr)
    try:
        yield tr
    finally:
        _monitor.remove(tr)
        tr.close()
