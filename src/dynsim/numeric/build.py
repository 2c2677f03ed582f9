"""Compile generated C once per distinct source and load it with ctypes.

The shared library is cached under ``$DYNSIM_CACHE`` (default ``~/.cache/dynsim``), named
by the SHA-256 of the source, the compiler and its flags: the same model loads in
milliseconds in a later process, and a changed model can never load stale code (the
pitfall of caches keyed by a file name rather than by what was compiled).
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
import threading
from pathlib import Path

from ..errors import ModelError

CFLAGS = ['-O3', '-march=native', '-fno-math-errno', '-std=gnu99', '-shared', '-fPIC']
_loaded: dict[str, ctypes.CDLL] = {}
_lock = threading.Lock()


class CompileError(ModelError):
    """The C compiler failed or is missing; the message says what to install or report."""


def cache_dir() -> Path:
    root = os.environ.get("DYNSIM_CACHE")
    if root:
        return Path(root)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "dynsim"


def _writable(folder: Path) -> Path:
    """The cache folder, or a private one in the temporary directory when it cannot be
    written (a read-only home): compiled models are then kept for this machine's session."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / ".write-test"
        probe.touch()
        probe.unlink()
        return folder
    except OSError:
        user = getattr(os, "getuid", lambda: "user")()
        fallback = Path(tempfile.gettempdir()) / f"dynsim-cache-{user}"
        fallback.mkdir(parents=True, exist_ok=True)
        return fallback


def compiler() -> str:
    for cand in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if cand and shutil.which(cand):
            return shutil.which(cand)
    raise CompileError(
        "simulation compiles the model to C, and no C compiler was found (looked for $CC, "
        "cc, gcc, clang): install one, e.g. 'apt-get install gcc' or Xcode's command line tools"
    )


class Run(ctypes.Structure):
    """Mirror of ``Run`` in csrc/solvers.c (same field order and types)."""

    _fields_ = [
        ("method", ctypes.c_int), ("rtol", ctypes.c_double), ("atol", ctypes.c_void_p),
        ("h0", ctypes.c_double), ("hmax", ctypes.c_double), ("max_steps", ctypes.c_long),
        # inputs are plain addresses (numpy's .ctypes.data): cheap to set per call
        ("t_eval", ctypes.c_void_p), ("n_eval", ctypes.c_long), ("x_eval", ctypes.c_void_p),
        ("breaks", ctypes.c_void_p), ("n_breaks", ctypes.c_long),
        ("p", ctypes.c_void_p), ("sp", ctypes.c_void_p), ("cb", ctypes.c_void_p),
        ("ev_dir", ctypes.c_void_p), ("ev_terminal", ctypes.c_void_p),
        ("record_steps", ctypes.c_int),
        ("n_eval_done", ctypes.c_long),
        ("ts", ctypes.POINTER(ctypes.c_double)), ("xs", ctypes.POINTER(ctypes.c_double)),
        ("n_rec", ctypes.c_long), ("cap_rec", ctypes.c_long),
        ("ev_t", ctypes.POINTER(ctypes.c_double)), ("ev_k", ctypes.POINTER(ctypes.c_int)),
        ("ev_xb", ctypes.POINTER(ctypes.c_double)), ("ev_xa", ctypes.POINTER(ctypes.c_double)),
        ("n_ev", ctypes.c_long), ("cap_ev", ctypes.c_long),
        ("nsteps", ctypes.c_long), ("nrej", ctypes.c_long), ("nfev", ctypes.c_long),
        ("njev", ctypes.c_long), ("nlu", ctypes.c_long),
        ("status", ctypes.c_int), ("t_fail", ctypes.c_double),
        ("x_fail", ctypes.c_void_p), ("method_used", ctypes.c_int),
        ("t_switch", ctypes.c_double), ("saw_nonfinite", ctypes.c_int),
        ("stop", ctypes.c_void_p),
    ]


INPUT_CB = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.c_int, ctypes.c_double)


def load(source: str, jacobian_source: str) -> tuple[ctypes.CDLL, bool]:
    """The compiled library of the two translation units and whether it was cached."""
    cc = compiler()
    key = hashlib.sha256("\0".join([source, jacobian_source, cc, *CFLAGS, *_jac_flags(
        jacobian_source)]).encode()).hexdigest()[:32]
    with _lock:
        if key in _loaded:
            return _loaded[key], True
        folder = _writable(cache_dir())
        lib_path = folder / f"model_{key}.so"
        cached = lib_path.exists()
        if not cached:
            _compile(cc, source, jacobian_source, lib_path)
        lib = ctypes.CDLL(str(lib_path))
        _declare(lib)
        _loaded[key] = lib
        return lib, cached


def _jac_flags(jacobian_source: str) -> list[str]:
    # -O1 costs seconds on the thousands of statements of a large Jacobian; -O0 compiles
    # them in a fraction of that, for a function evaluated a few times per stiff run
    return ["-O1"] if len(jacobian_source) < 30_000 else ["-O0"]


def _compile(cc: str, source: str, jacobian_source: str, lib_path: Path) -> None:
    flags = [f for f in CFLAGS if f != "-shared"]
    with tempfile.TemporaryDirectory(dir=lib_path.parent) as tmp:
        tmp = Path(tmp)
        (tmp / "model.c").write_text(source)
        (tmp / "jacobian.c").write_text(jacobian_source)
        jac_flags = [f for f in flags if not f.startswith("-O")] + _jac_flags(jacobian_source)
        procs = [  # two units, two cores
            subprocess.Popen([cc, *flags, "-c", "-o", str(tmp / "model.o"), str(tmp / "model.c")],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True),
            subprocess.Popen([cc, *jac_flags, "-c", "-o", str(tmp / "jacobian.o"),
                              str(tmp / "jacobian.c")],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True),
        ]
        errors = [p.communicate()[1] for p in procs]
        out = tmp / "model.so"
        if all(p.returncode == 0 for p in procs):
            link = subprocess.run([cc, "-shared", "-o", str(out), str(tmp / "model.o"),
                                   str(tmp / "jacobian.o"), "-lm"], capture_output=True, text=True)
            errors.append(link.stderr)
        if not out.exists():
            kept = lib_path.with_suffix(".failed.c")
            kept.write_text(source + "\n/* ---- jacobian unit ---- */\n" + jacobian_source)
            raise CompileError(
                f"the C compiler rejected the generated model code (kept at {kept}); this is "
                "a dynsim bug, please report it with that file:\n"
                + "\n".join(e for e in errors if e)[-2000:]
            )
        os.replace(out, lib_path)  # atomic: a concurrent process sees all or nothing


def _declare(lib: ctypes.CDLL) -> None:
    # arrays are passed as plain addresses (numpy's .ctypes.data): cheaper than pointers
    vp = ctypes.c_void_p
    lib.dynsim_simulate.argtypes = [ctypes.POINTER(Run), ctypes.c_double, ctypes.c_double, vp]
    lib.dynsim_simulate.restype = ctypes.c_int
    lib.dynsim_batch.argtypes = [ctypes.POINTER(Run), ctypes.c_long, ctypes.c_double,
                                 ctypes.c_double, vp, vp, ctypes.c_long, vp, vp, vp]
    lib.dynsim_batch.restype = None
    lib.dynsim_free.argtypes = [ctypes.POINTER(Run)]
    lib.dynsim_free.restype = None
    lib.dynsim_signals.argtypes = [ctypes.c_long, vp, vp, vp, vp, vp, vp, vp]
    lib.dynsim_signals.restype = None
    lib.dynsim_rhs.argtypes = [ctypes.c_double, vp, vp, vp, vp, vp, vp]
    lib.dynsim_rhs.restype = ctypes.c_int
