"""A model's compiled code as the runner calls it: the integrators' entry points with the
model's descriptor bound first.

Two builds serve a model (see csrc/solvers.c's head):

- **shared** (the default): the integrators are one library per installation, the shared
  runtime (:func:`runtime`, built on first use and cached and verified like a model), and
  each model compiles only its own functions and descriptor (``codegen.model_unit``): a
  new model costs one small compile, about a tenth of the whole unit's;
- **specialized**: the model's unit with the integrators inside it, every size a constant,
  which the compiler specializes to the model (``codegen.generate``'s ``source``).

Both compute the same expressions in the same order with the same flags (no FP
contraction, no fast math), so they give the same steps and the same digits; the
specialized one only saves the runtime's loads of the sizes and its indirect calls of the
model's functions. ``DYNSIM_BUILD=specialized`` (or ``build=`` of :func:`load_model`)
chooses it; ``shared`` the runtime only; unset (``auto``), a model starts in the runtime
and is specialized in the background once its runs have taken long enough to repay the
compile (run/compiled.SPECIALIZE_AFTER).

Before a model runs in the runtime, the two must agree on the descriptor's layout byte
for byte (``dynsim_model_layout``: its size and every field's offset), like the ``Run``
struct's (build.py).
"""

from __future__ import annotations

import ctypes
import functools
import os
import threading

from ..core.errors import CompileError
from . import build, codegen
from .abi import MODEL_FIELDS, model_layout_source

#: The entry points, each taking the model's descriptor first (csrc/solvers.c).
ENTRY_POINTS = ("dynsim_simulate", "dynsim_batch", "dynsim_fixed", "dynsim_signals",
                "dynsim_signals_batch", "dynsim_rates", "dynsim_rhs", "dynsim_nx")
BUILDS = ("auto", "shared", "specialized")
#: A Jacobian this small (characters of C) joins the model's own unit in the shared build.
SMALL_JACOBIAN = 30_000
#: What the runtime's dynsim_abi reports for the shape of a model: it has none.
_NO_SHAPE = {k: -1 for k in ("nx", "nu", "np", "ny", "ng", "nev")}
_runtime: list[tuple[ctypes.CDLL, list[int]]] = []  # (the library, its descriptor layout)
_lock = threading.Lock()


class Library:
    """The entry points of ``entry`` (the runtime, or a specialized model library) with the
    descriptor of ``model`` (a model's library) bound as their first argument, and
    ``dynsim_free``. Holds both libraries, so neither is unloaded while it is in use."""

    def __init__(self, entry: ctypes.CDLL, model: ctypes.CDLL, build_kind: str):
        self.entry, self.model, self.build = entry, model, build_kind
        self.descriptor = model.dynsim_model()
        for name in ENTRY_POINTS:
            setattr(self, name, functools.partial(getattr(entry, name), self.descriptor))
        self.dynsim_free = entry.dynsim_free
        self.dynsim_run_size = entry.dynsim_run_size


def build_kind(requested: str | None = None) -> str:
    """The build asked for (``requested``, else ``$DYNSIM_BUILD``, else auto), checked.
    auto: the shared runtime first, the specialized unit too for a model that runs long
    (run/compiled.SPECIALIZE_AFTER); shared or specialized: that build only."""
    kind = requested or os.environ.get("DYNSIM_BUILD", "").strip() or "auto"
    if kind not in BUILDS:
        raise CompileError(f"unknown build {kind!r} (from DYNSIM_BUILD or build=): choose "
                           + ", ".join(BUILDS[:-1]) + " or " + BUILDS[-1])
    return kind


def runtime() -> ctypes.CDLL:
    """The shared runtime of the integrators: built once per installation (per source,
    compiler and flags, like any model), verified and loaded once per process."""
    return _loaded_runtime()[0]


def _loaded_runtime() -> tuple[ctypes.CDLL, list[int]]:
    with _lock:
        if not _runtime:
            lib, _cached = build.load(codegen.runtime_source() + model_layout_source(), "",
                                      _NO_SHAPE, what="the shared integrators (once)",
                                      prefix="runtime")
            _runtime.append((lib, _layout(lib)))
        return _runtime[0]


def _layout(lib: ctypes.CDLL) -> list[int]:
    n = len(MODEL_FIELDS)
    buf = (ctypes.c_long * (n + 2))()
    lib.dynsim_model_layout.argtypes = [ctypes.c_void_p]
    lib.dynsim_model_layout.restype = None
    lib.dynsim_model_layout(buf)
    return list(buf)


def model_sources(code, build_kind_: str = "shared") -> tuple[str, str, str]:
    """The units ``build.load`` compiles for ``code`` in that build: (main, Jacobian,
    equations). The shared build's main unit is the model's own functions and descriptor,
    with a small Jacobian in it (one compiler run, no separate link: a first result's
    largest cost)."""
    if build_kind_ == "specialized":
        return code.source, code.jacobian_source, code.equations_source
    unit, jacobian = codegen.model_unit(code.source) + model_layout_source(), code.jacobian_source
    if len(jacobian) < SMALL_JACOBIAN and not code.equations_source:
        unit, jacobian = unit + codegen.jacobian_function(jacobian), ""
    return unit, jacobian, code.equations_source


def load_model(code, build_kind_: str | None = None) -> tuple[Library, bool]:
    """The compiled model of ``code`` (a codegen.ModelCode) and whether it was cached."""
    kind = build_kind(build_kind_)
    unit, jacobian, equations = model_sources(code, kind)
    if kind == "specialized":
        lib, cached = build.load(unit, jacobian, code.abi, equations)
        return Library(lib, lib, kind), cached
    entry, expected = _loaded_runtime()
    lib, cached = build.load(unit, jacobian, code.abi, equations)
    found = _layout(lib)
    if found != expected:
        raise CompileError(
            "the model's library and the shared runtime disagree on the layout of the model "
            f"descriptor ({found[:2]} against {expected[:2]}: fields, size). "
            "This is a dynsim bug (the descriptor is printed from numeric/abi.MODEL_FIELDS), "
            "please report it")
    return Library(entry, lib, "shared"), cached  # (auto starts in the shared runtime)
