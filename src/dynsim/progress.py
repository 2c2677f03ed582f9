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
import time
from collections.abc import Iterator
from contextlib import contextmanager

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
