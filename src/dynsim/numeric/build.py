"""Compile generated C once per distinct source and load it with ctypes, failing closed.

The cache (folder ``$DYNSIM_CACHE``, else ``$XDG_CACHE_HOME/dynsim`` or ``~/.cache/dynsim``)
holds, per model, two files::

    model_<key>_<cc>.so     the shared library
    model_<key>_<cc>.json   its record: size and SHA-256 of the .so, the key, the shape

``key`` is the SHA-256 of both C sources, every compiler flag, the target (machine, OS,
pointer size) and the ABI version; ``cc`` hashes the compiler's identity (its ``-v`` report:
version and target triple). So the cache key includes everything that decides what the
library computes, and a changed model, flag or compiler can never load stale code.

Why two parts: with a compiler on the machine, dynsim asks for it exactly (one compiler's
results are reproducible: another compiler gets its own build). Without one, any library
built from the same source, flags and target is the same program, so any verified
``model_<key>_*.so`` runs: a cached model needs no compiler, and identifying the compiler
never requires more than running ``cc -v`` once per process.

Nothing is loaded unverified. Before ``dlopen`` the file's size and hash must equal its
record (a truncated library makes the dynamic loader die with SIGBUS, a replaced one would
run another model); after it, the library's own ``dynsim_key()`` and ``dynsim_abi()`` (sizes
compiled into it) must equal the key and the shape Python expects, ``sizeof(Run)`` included.
A library that fails is rebuilt. Libraries are built in a private temporary folder inside
the cache and installed by rename, so a killed compile never leaves a partial library under
a key. Folders another user can write are refused: their libraries could be anyone's code.

Environment: ``$DYNSIM_CACHE`` (the cache folder), ``$CC`` (the compiler command, split
like a shell word list: ``CC='ccache gcc'`` works; one that does not exist is an error, never
silently replaced), ``$DYNSIM_COMPILE_TIMEOUT`` (seconds, default 300: a compiler that takes
longer is killed, with its children, and reported). Build folders older than twice that
(plus ten minutes), left by killed processes, are removed by the next build.

Compiler flags: ``-O2 -ffp-contract=off -fno-fast-math`` and no ``-march=native``. Fused
multiply-add contraction and CPU-specific vectorization change rounding, which the stiff
integrators amplify (230,000 Radau steps instead of 5,000 on Robertson's problem at rtol
1e-10); without them results are bit-identical on every x86-64 (and aarch64) CPU.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import platform
import re
import shlex
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from ..core.errors import CompileError
from ..core.progress import announce_compile
from . import codegen
from .abi import Run

# -std=gnu99: the integrators use C99; -fno-math-errno only drops errno writes (same values);
# -Werror=implicit-function-declaration: a function the C library lacks never links lazily
# into a cached library (a second line of defence behind codegen's whitelist).
CFLAGS = ["-std=gnu99", "-O2", "-fno-fast-math", "-ffp-contract=off", "-fno-math-errno",
          "-fPIC", "-Werror=implicit-function-declaration"]
DEFAULT_TIMEOUT = 300.0  # seconds; $DYNSIM_COMPILE_TIMEOUT overrides
MAX_TIMEOUT = 1e6  # seconds (11 days): any larger limit is this one
_loaded: dict[str, ctypes.CDLL] = {}
_building: dict[str, threading.Lock] = {}
_identities: dict[tuple, str] = {}
_lock = threading.Lock()


# ------------------------------------------------------------------------ the folders --
def cache_dir() -> Path:
    root = os.environ.get("DYNSIM_CACHE")
    if root:
        return Path(root)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "dynsim"


def _uid() -> int | None:
    return os.getuid() if hasattr(os, "getuid") else None  # None: no POSIX owners


def fallback_dir() -> Path:
    """A private folder for when the cache folder cannot be written (a read-only home)."""
    uid = _uid()
    return Path(tempfile.gettempdir()) / f"dynsim-cache-{uid if uid is not None else 'user'}"


def _unsafe(folder: Path, private: bool) -> str | None:
    """Why libraries in ``folder`` cannot be trusted, or None when they can.

    A folder is safe when nobody but this user (and root, who can do anything anyway) can
    write it. The fallback folder in the shared temporary directory must moreover be ours:
    another user could have made it first to plant a library.
    """
    st = os.lstat(folder) if private else os.stat(folder)
    uid = _uid()
    if uid is None:  # Windows: the folder's ACL, not POSIX bits, decides (not checked)
        return None
    if private and stat.S_ISLNK(st.st_mode):
        return "it is a symbolic link"
    if not stat.S_ISDIR(st.st_mode):
        return "it is not a folder"
    if private and st.st_uid != uid:
        return f"it belongs to user id {st.st_uid}, not to you (user id {uid})"
    if st.st_uid not in (uid, 0):
        return f"it belongs to user id {st.st_uid}, not to you (user id {uid}) or root"
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        return f"other users can write it (mode {stat.S_IMODE(st.st_mode):o})"
    return None


def _check_safe(folder: Path, private: bool) -> None:
    why = _unsafe(folder, private)
    if why:
        fix = (f"remove it (rm -rf {folder}) so that dynsim can make a private one"
               if private else f"run 'chmod go-w {folder}' if it is yours")
        raise CompileError(
            f"the compile cache folder {folder} is not safe to run compiled models from: "
            f"{why}. Use a private folder: {fix}, or set DYNSIM_CACHE to a folder only you "
            "can write"
        )


def _make_fallback() -> Path:
    folder = fallback_dir()
    try:
        folder.mkdir(mode=0o700)
        os.chmod(folder, 0o700)  # whatever the umask
    except FileExistsError:
        pass
    except OSError as exc:
        raise CompileError(f"cannot make the private compile cache folder {folder}: {exc}; "
                           "set DYNSIM_CACHE to a writable folder") from exc
    _check_safe(folder, private=True)
    return folder


def _can_write(folder: Path) -> bool:
    try:
        # 0700 whatever the umask (002 would make it group-writable, and then refused)
        folder.parent.mkdir(parents=True, exist_ok=True)
        try:
            folder.mkdir(mode=0o700)
            os.chmod(folder, 0o700)
        except FileExistsError:
            pass
        fd, probe = tempfile.mkstemp(prefix=".write-test-", dir=folder)
        os.close(fd)
        os.unlink(probe)
        return True
    except OSError:
        return False


def _writable(folder: Path) -> Path:
    """The folder to compile into: ``folder`` if it can be written, else the private
    fallback folder (compiled models are then kept for this machine's session)."""
    if _can_write(folder):
        return folder
    return _make_fallback()


def _read_folders() -> list[tuple[Path, bool]]:
    """(folder, private) pairs to look for a compiled model in, each checked safe."""
    out = []
    primary = cache_dir()
    if primary.is_dir():
        _check_safe(primary, private=False)
        out.append((primary, False))
    fb = fallback_dir()
    if fb != primary and os.path.lexists(fb):
        if _unsafe(fb, private=True) is None:
            out.append((fb, True))
    return out


# ------------------------------------------------------------------------ the compiler --
def timeout() -> float:
    raw = os.environ.get("DYNSIM_COMPILE_TIMEOUT")
    if not raw:
        return DEFAULT_TIMEOUT
    try:
        value = float(raw)
    except ValueError:
        value = float("nan")
    if not value > 0 or value == float("inf"):
        raise CompileError(f"DYNSIM_COMPILE_TIMEOUT={raw!r} must be a positive number of "
                           "seconds, e.g. 600")
    # (a limit meant as "none", 1e12, is held to 11 days: the waits overflow beyond 2e6 s,
    # poll's milliseconds in a C int)
    return min(value, MAX_TIMEOUT)


def compiler() -> list[str]:
    """The C compiler command: ``$CC`` (split like a shell word list) or cc, gcc, clang."""
    cc = os.environ.get("CC")
    if cc is not None and cc.strip():
        try:
            words = shlex.split(cc)
        except ValueError as exc:
            raise CompileError(f"CC={cc!r} cannot be read as a command ({exc})") from exc
        path = shutil.which(words[0])
        if path is None:
            raise CompileError(
                f"CC={cc!r} names a C compiler that does not exist ({words[0]} is not an "
                "executable file nor found on PATH): fix CC, or unset it to use cc, gcc or clang"
            )
        return [path, *words[1:]]
    for cand in ("cc", "gcc", "clang"):
        path = shutil.which(cand)
        if path:
            return [path]
    raise CompileError(
        "simulation compiles the model to C, and no C compiler was found (looked for $CC, "
        "cc, gcc, clang): install one, e.g. 'apt-get install gcc' or Xcode's command line tools"
    )


def _shown(cc: list[str]) -> str:
    return shlex.join(cc)


def identity(cc: list[str]) -> str:
    """What the compiler says it is (``cc -v``: version and target), once per process."""
    key = tuple(cc)
    if key not in _identities:
        try:
            proc = subprocess.run([*cc, "-v"], stdin=subprocess.DEVNULL, capture_output=True,
                                  text=True, errors="replace", timeout=timeout())
        except subprocess.TimeoutExpired as exc:
            raise CompileError(
                f"the C compiler {_shown(cc)} did not answer 'cc -v' within {timeout():g} s "
                "(DYNSIM_COMPILE_TIMEOUT): is it a C compiler, and is it working?") from exc
        except OSError as exc:
            raise CompileError(f"the C compiler {_shown(cc)} cannot be run: {exc}") from exc
        text = proc.stdout + proc.stderr
        lines = [ln.strip() for ln in text.splitlines()
                 if re.search(r"version|target", ln, re.IGNORECASE)]
        _identities[key] = "\n".join(lines or text.splitlines()[:20]) + f"\nrc={proc.returncode}"
    return _identities[key]


def _target() -> str:
    return f"{sys.platform} {platform.machine()} {ctypes.sizeof(ctypes.c_void_p) * 8}-bit"


def _jac_flags(jacobian_source: str) -> list[str]:
    # -O1 costs seconds on the thousands of statements of a large Jacobian; -O0 compiles
    # them in a fraction of that, for a function evaluated a few times per stiff run
    return ["-O1"] if len(jacobian_source) < 30_000 else ["-O0"]


def _equations_flags(equations_source: str) -> list[str]:
    # the equations run at every step (unlike the Jacobian): -O1 keeps most of -O2's speed
    # at about half its compile time on a function of tens of thousands of statements
    return ["-O1"]


def source_key(source: str, jacobian_source: str, equations_source: str = "") -> str:
    """The part of the cache key fixed by what is compiled and how, not by whom."""
    parts = [source, jacobian_source, *CFLAGS, "jac", *_jac_flags(jacobian_source), _target(),
             f"abi {codegen.ABI_VERSION}"]
    if equations_source:  # (a model without that unit keeps the key it always had)
        parts += ["equations", equations_source, *_equations_flags(equations_source)]
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()[:32]


# ------------------------------------------------------------------------ the struct --
INPUT_CB = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.c_int, ctypes.c_double)


def _run_layout_source() -> str:
    """C that reports where the compiler put each field of ``Run``, in :class:`Run`'s order.

    Appended to every model's source: a library whose struct differs from the ctypes mirror
    in the order, type or padding of any field (not only in its size) is refused at load,
    since Python would write one field where C reads another.
    """
    rows = "\n".join(f"    out[{i + 1}] = (long)offsetof(Run, {name});"
                     for i, (name, _type) in enumerate(Run._fields_))
    return ("\n#include <stddef.h>\nvoid dynsim_run_layout(long *out) {\n"
            f"    out[0] = {len(Run._fields_)};\n{rows}\n}}\n")


def _run_layout_problem(lib: ctypes.CDLL) -> str:
    """Why the library's ``Run`` is laid out otherwise than :class:`Run`, or ""."""
    n = len(Run._fields_)
    buf = (ctypes.c_long * (n + 1))()
    lib.dynsim_run_layout.argtypes = [ctypes.c_void_p]
    lib.dynsim_run_layout.restype = None
    lib.dynsim_run_layout(buf)
    if buf[0] != n:
        return f"its Run struct has {buf[0]} fields, build.Run {n}"
    for i, (name, _type) in enumerate(Run._fields_):
        if buf[i + 1] != getattr(Run, name).offset:
            return (f"its Run struct has field {name} at byte {buf[i + 1]}, build.Run at "
                    f"{getattr(Run, name).offset}")
    return ""


def _abi_record(abi: dict | None) -> list[int] | None:
    """What ``dynsim_abi`` must report: version, nx, nu, np, ny, ng, nev, sizeof(Run)."""
    if abi is None:
        return None
    return [codegen.ABI_VERSION, abi["nx"], abi["nu"], abi["np"], abi["ny"], abi["ng"],
            abi["nev"], ctypes.sizeof(Run)]


def _shape_of(source: str) -> dict:
    """The shape a source defines (its #define lines), when the caller gave none."""
    found = dict(re.findall(r"^#define (NX|NU|NP|NY|NG|NEV) (\d+)$", source, re.MULTILINE))
    return {k.lower(): int(v) for k, v in found.items()}


# ------------------------------------------------------------------------ loading --
def load(source: str, jacobian_source: str, abi: dict | None = None,
         equations_source: str = "", what: str | None = None,
         prefix: str = "model") -> tuple[ctypes.CDLL, bool]:
    """The compiled library of the translation units (the model and solvers, the Jacobian,
    and a large model's equations) and whether it was cached.

    ``abi`` is the shape the caller expects (ModelCode.abi); by default the source's own.
    ``what`` names it in the compile's announcement (default: a model of its states);
    ``prefix`` starts its files' names in the cache (the shared runtime's: "runtime").
    """
    expect = _abi_record(abi if abi is not None else _shape_of(source))
    source = source + _run_layout_source()
    key = source_key(source, jacobian_source, equations_source)
    with _lock:
        if key in _loaded:
            return _loaded[key], True
        # one build per key at a time; other keys build meanwhile (a model specialized in
        # the background must not hold up another model's first compile)
        key_lock = _building.setdefault(key, threading.Lock())
    with key_lock:
        if key in _loaded:
            return _loaded[key], True
        no_compiler = None
        try:
            cc = compiler()
        except CompileError as exc:
            if os.environ.get("CC", "").strip():
                raise  # the compiler the user named is broken: say so, never ignore it
            cc, no_compiler = None, exc
        # the compiler's identity and the words $CC adds to it ('gcc -m32' is another target)
        ccid = None if cc is None else hashlib.sha256(
            "\0".join([identity(cc), *cc[1:]]).encode()).hexdigest()[:12]
        lib = _load_cached(key, ccid, expect, prefix)
        if lib is not None:
            _loaded[key] = lib
            return lib, True
        if no_compiler is not None:
            raise no_compiler  # nothing cached, and nothing to build with
        lib = _build_and_load(cc, ccid, key, (source, jacobian_source, equations_source),
                              expect, what or f"a model of {_states(source)} states", prefix)
        _loaded[key] = lib
        return lib, False


def _candidates(folder: Path, key: str, ccid: str | None, prefix: str) -> list[Path]:
    if ccid is not None:
        path = folder / f"{prefix}_{key}_{ccid}.so"
        return [path] if path.exists() else []
    # no compiler here: any build of this source, flags and target is the same program
    found = []
    for path in folder.glob(f"{prefix}_{key}_*.so"):
        try:
            found.append((-path.stat().st_mtime, path))
        except OSError:  # removed meanwhile
            continue
    return [p for _, p in sorted(found)]


def _load_cached(key: str, ccid: str | None, expect, prefix: str) -> ctypes.CDLL | None:
    for folder, _private in _read_folders():
        for path in _candidates(folder, key, ccid, prefix):
            if not _verified_file(path, key):
                continue
            lib, _why = _open(path, key, expect)
            if lib is not None:
                return lib
    return None


def _verified_file(path: Path, key: str) -> bool:
    """The library's bytes equal its record (checked BEFORE dlopen: see the module doc)."""
    try:
        record = json.loads(path.with_suffix(".json").read_text())
        st = os.stat(path)
        if _uid() is not None and (st.st_uid not in (_uid(), 0)
                                   or st.st_mode & (stat.S_IWGRP | stat.S_IWOTH)):
            return False
        if record.get("key") != key or record.get("size") != st.st_size:
            return False
        return hashlib.sha256(path.read_bytes()).hexdigest() == record.get("sha256")
    except (OSError, ValueError, AttributeError):
        return False


_ABI_FIELDS = ["ABI version", "states", "inputs", "parameters", "outputs",
               "switching surfaces", "events", "sizeof(Run)"]


def _open(path: Path, key: str, expect) -> tuple[ctypes.CDLL | None, str]:
    """dlopen a verified file: (library, "") or (None, why it is not the one expected)."""
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as exc:
        return None, str(exc)
    try:
        lib.dynsim_key.restype = ctypes.c_char_p
        lib.dynsim_key.argtypes = []
        got_key = lib.dynsim_key().decode()
        # room for more fields than this version writes: a library of a later version
        # must not write past the end before its version number is compared
        buf = (ctypes.c_long * 64)()
        lib.dynsim_abi.argtypes = [ctypes.c_void_p]
        lib.dynsim_abi.restype = None
        lib.dynsim_abi(buf)
        out = list(buf)[:len(_ABI_FIELDS)]
        why = ""
        if got_key != key:
            why = f"it was built for the model with key {got_key}, not {key}"
        elif expect is not None and out != expect:
            why = "; ".join(f"{name}: the library has {got}, Python expects {want}"
                            for name, got, want in zip(_ABI_FIELDS, out, expect, strict=True)
                            if got != want)
        else:
            why = _run_layout_problem(lib)
    except AttributeError:  # not a dynsim library of this version
        why = "it has no dynsim_key/dynsim_abi/dynsim_run_layout"
    if why:
        _unload(lib)
        return None, why
    _declare(lib)
    return lib, ""


def _unload(lib: ctypes.CDLL) -> None:
    # dlopen answers a later request for the same path with this handle: close it, so a
    # rebuilt library at that path is really loaded
    try:
        import _ctypes

        _ctypes.dlclose(lib._handle)
    except (ImportError, AttributeError, OSError):
        pass


def _build_and_load(cc, ccid, key, sources, expect, what: str, prefix: str) -> ctypes.CDLL:
    primary = cache_dir()
    folder = _writable(primary)
    if folder == primary:
        _check_safe(folder, private=False)
    try:
        path = _compile(cc, key, ccid, sources, folder, what, prefix)
    except _CannotWrite as exc:
        fb = _make_fallback()
        fix = "free some disk space, or set DYNSIM_CACHE to a writable folder"
        if fb == folder:
            raise CompileError(f"the compiled model cannot be written into the cache folder "
                               f"{folder} ({exc}): {fix}") from None
        try:
            path = _compile(cc, key, ccid, sources, fb, what, prefix)
        except _CannotWrite as again:
            raise CompileError(
                f"the compiled model cannot be written into the cache folder {folder} "
                f"({exc}) nor into {fb} ({again}): {fix}") from None
    lib, why = _open(path, key, expect)
    if lib is None:
        raise CompileError(
            f"the freshly compiled library {path} is not the one expected: {why}. This is a "
            "dynsim bug (the Run struct is printed from numeric/abi.RUN_FIELDS), please report it"
        )
    return lib


# ------------------------------------------------------------------------ compiling --
class _CannotWrite(Exception):
    """The cache folder is full (ENOSPC) or refuses writes: try the fallback folder."""


_STALE_PREFIX = ".build-"


def _clean_stale(folder: Path) -> None:
    """Remove build folders left by killed processes (older than any live build can be)."""
    limit = time.time() - (2 * timeout() + 600)
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return
    for entry in entries:
        try:
            if entry.stat(follow_symlinks=False).st_mtime >= limit:
                continue
            if entry.name.startswith(".write-test-") and entry.is_file(follow_symlinks=False):
                os.unlink(entry.path)
                continue
            # tmpXXXX: the build folders of dynsim 0.1
            legacy = entry.name.startswith("tmp") and os.path.exists(
                os.path.join(entry.path, "model.c"))
            if ((entry.name.startswith(_STALE_PREFIX) or legacy)
                    and entry.is_dir(follow_symlinks=False)):
                shutil.rmtree(entry.path, ignore_errors=True)
        except OSError:
            continue


def _compile(cc, key, ccid, sources, folder: Path, what: str, prefix: str) -> Path:
    """Compile into ``folder``, verify and install atomically; the installed path."""
    source, jacobian_source, equations_source = sources
    _clean_stale(folder)
    stem = f"{prefix}_{key}_{ccid}"
    try:
        tmp = Path(tempfile.mkdtemp(prefix=_STALE_PREFIX, dir=folder))
    except OSError as exc:
        raise _CannotWrite(str(exc)) from exc
    try:
        try:
            (tmp / "model.c").write_text(source)
            if jacobian_source:
                (tmp / "jacobian.c").write_text(jacobian_source)
            if equations_source:
                (tmp / "equations.c").write_text(equations_source)
        except OSError as exc:
            raise _CannotWrite(str(exc)) from exc
        announce_compile(what, {
            "model": len(source), "jacobian": len(jacobian_source),
            "equations": len(equations_source)})
        flags = [*CFLAGS, f'-DDYNSIM_KEY="{key}"']
        jac_flags = [f for f in flags if not f.startswith("-O")] + _jac_flags(jacobian_source)
        deadline = time.monotonic() + timeout()
        units = [[*flags, "-c", "-o", str(tmp / "model.o"), str(tmp / "model.c")]]
        objects = [str(tmp / "model.o")]
        if jacobian_source:  # (none for a library of the explicit methods only)
            units.append([*jac_flags, "-c", "-o", str(tmp / "jacobian.o"),
                          str(tmp / "jacobian.c")])
            objects.append(str(tmp / "jacobian.o"))
        if equations_source:
            eq_flags = ([f for f in flags if not f.startswith("-O")]
                        + _equations_flags(equations_source))
            units.insert(1, [*eq_flags, "-c", "-o", str(tmp / "equations.o"),
                             str(tmp / "equations.c")])
            objects.append(str(tmp / "equations.o"))
        if len(units) == 1:  # one unit: compiled and linked by one compiler run
            units = [[*flags, "-shared", "-o", str(tmp / "model.so"), str(tmp / "model.c"),
                      "-lm"]]
        results = _run_all(cc, units, tmp, deadline)
        if len(objects) > 1 and all(rc == 0 for rc, _ in results):
            results.append(_run_all(cc, [["-shared", "-o", str(tmp / "model.so"), *objects,
                                          "-lm"]], tmp, deadline, first=len(units))[0])
        out = tmp / "model.so"
        if any(rc != 0 for rc, _ in results) or not out.is_file() or out.stat().st_size == 0:
            _fail(cc, results, source, jacobian_source + (
                "\n/* ---- equations unit ---- */\n" + equations_source
                if equations_source else ""), folder, stem, tmp)
        data = out.read_bytes()
        record = {"key": key, "size": len(data), "sha256": hashlib.sha256(data).hexdigest(),
                  "compiler": _shown(cc), "identity": identity(cc), "flags": CFLAGS,
                  "target": _target(), "abi_version": codegen.ABI_VERSION}
        try:
            (tmp / "model.json").write_text(json.dumps(record, indent=1))
            os.chmod(tmp / "model.json", 0o644)
            os.chmod(out, 0o755)
            # atomic: a concurrent process sees the old file or the new, never a part; the
            # record goes second, and a library without its matching record is not loaded
            os.replace(out, folder / f"{stem}.so")
            os.replace(tmp / "model.json", folder / f"{stem}.json")
        except OSError as exc:
            raise _CannotWrite(str(exc)) from exc
        return folder / f"{stem}.so"
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _states(source: str) -> str:
    m = re.search(r"#define NX (\d+)", source)
    return m.group(1) if m else "?"


def _run_all(cc, commands, tmp: Path, deadline: float, first: int = 0):
    """Run compiler commands in parallel under the deadline: [(returncode, output)]."""
    procs = []
    try:
        for i, args in enumerate(commands):
            try:
                log = open(tmp / f"cc{first + i}.log", "w+b")  # noqa: SIM115 (closed below)
            except OSError as exc:
                raise _CannotWrite(str(exc)) from exc
            try:
                p = subprocess.Popen([*cc, *args], stdin=subprocess.DEVNULL, stdout=log,
                                     stderr=subprocess.STDOUT, start_new_session=True)
            except OSError as exc:
                log.close()
                raise CompileError(f"the C compiler {_shown(cc)} cannot be run: {exc}") from exc
            procs.append((p, log))
        results = []
        for p, log in procs:
            if not _wait(p, deadline):
                raise CompileError(
                    f"the C compiler {_shown(cc)} did not finish within {timeout():g} s: a "
                    "very large model, or a hung compiler. Raise the limit with "
                    "DYNSIM_COMPILE_TIMEOUT=<seconds>, or simplify the model "
                    "(e.g. fewer terms)") from None
            log.seek(0)
            results.append((p.returncode, log.read().decode(errors="replace")))
        return results
    finally:
        for p, log in procs:
            if p.poll() is None:
                _kill(p)
            log.close()


def _wait(p: subprocess.Popen, deadline: float) -> bool:
    """Wait for p to exit; False (p killed) if it is still running at the deadline.

    A blocking wait, woken the moment the compiler exits (Popen.wait with a timeout polls,
    sleeping up to 50 ms past the exit: a third of a small model's compile), with a timer
    that kills the compiler's process group at the deadline."""
    expired = threading.Event()

    def expire():
        if p.returncode is None:  # (not yet reaped: its group is still the compiler's)
            expired.set()
            _kill_group(p)

    timer = threading.Timer(max(deadline - time.monotonic(), 0.01), expire)
    timer.daemon = True
    timer.start()
    try:
        p.wait()
    finally:
        timer.cancel()
    return not expired.is_set()


def _kill_group(p: subprocess.Popen) -> bool:
    """SIGKILL the compiler's process group (the driver and its cc1/as/ld children)."""
    try:
        os.killpg(p.pid, signal.SIGKILL)
    except OSError:
        return False
    return True


def _kill(p: subprocess.Popen) -> None:
    if not _kill_group(p):
        p.kill()
    p.wait()


def _fail(cc, results, source, jacobian_source, folder, stem, tmp):
    """Raise the CompileError that says what went wrong, with the compiler's own words."""
    output = "\n".join(o for _, o in results if o).strip()
    tail = output[-2000:] if output else "(the compiler printed nothing)"
    killed = [rc for rc, _ in results if rc < 0]
    if killed:
        try:
            name = signal.Signals(-killed[0]).name
        except ValueError:
            name = f"signal {-killed[0]}"
        raise CompileError(
            f"the C compiler {_shown(cc)} was killed by {name} while compiling the model "
            "(the out-of-memory killer does this: a model too large for this machine's "
            f"memory?); nothing was cached. Its output:\n{tail}")
    if re.search(r"No space left on device|Disk quota exceeded", output):
        raise _CannotWrite(tail)
    if not _works(cc, tmp):
        raise CompileError(
            f"{_shown(cc)} does not work as a C compiler: it fails even on a one-line C "
            "file (is CC set to a C compiler? is it installed completely?); nothing was "
            f"cached. Its output on the model:\n{tail}")
    if all(rc == 0 for rc, _ in results):
        raise CompileError(
            f"the C compiler {_shown(cc)} reported success but wrote no library; nothing was "
            f"cached. Its output:\n{tail}")
    kept = folder / f"{stem}.failed.c"
    try:
        kept.write_text(source + "\n/* ---- jacobian unit ---- */\n" + jacobian_source)
        where = f" (kept at {kept})"
    except OSError:
        where = ""
    raise CompileError(
        f"the C compiler {_shown(cc)} rejected the generated model code{where}; this is a "
        f"dynsim bug, please report it with that file. The compiler said:\n{tail}")


def _works(cc, tmp: Path) -> bool:
    """Whether ``cc`` compiles a trivial C file with our flags (a working C compiler)."""
    probe = tmp / "probe.c"
    try:
        # (void *) to int * converts implicitly in C only: a C++ compiler fails the probe
        probe.write_text("#include <math.h>\nstatic int c_only(void) { int *p = (void *)0; "
                         "return p == 0; }\ndouble dynsim_probe(double x) { "
                         "return sin(x) + c_only(); }\n")
        proc = subprocess.run([*cc, *CFLAGS, "-c", "-o", str(tmp / "probe.o"), str(probe)],
                              stdin=subprocess.DEVNULL, capture_output=True, timeout=60,
                              start_new_session=True)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return proc.returncode == 0 and (tmp / "probe.o").exists()


def _declare(lib: ctypes.CDLL) -> None:
    # arrays are passed as plain addresses (numpy's .ctypes.data): cheaper than pointers;
    # every entry point takes the model's descriptor (DynModel) first
    vp = ctypes.c_void_p
    if hasattr(lib, "dynsim_model"):
        lib.dynsim_model.argtypes = []
        lib.dynsim_model.restype = vp
    if not hasattr(lib, "dynsim_simulate"):
        return  # a model's own functions, run by the shared runtime
    lib.dynsim_simulate.argtypes = [vp, ctypes.POINTER(Run), ctypes.c_double, ctypes.c_double,
                                    vp]
    lib.dynsim_simulate.restype = ctypes.c_int
    lib.dynsim_batch.argtypes = [vp, ctypes.POINTER(Run), ctypes.c_long, ctypes.c_double,
                                 ctypes.c_double, vp, vp, ctypes.c_long, vp, vp, vp]
    lib.dynsim_batch.restype = None
    lib.dynsim_free.argtypes = [ctypes.POINTER(Run)]
    lib.dynsim_free.restype = None
    lib.dynsim_signals.argtypes = [vp, ctypes.c_long, vp, vp, vp, vp, vp, vp, vp, vp]
    lib.dynsim_signals.restype = None
    lib.dynsim_signals_batch.argtypes = [vp, ctypes.c_long, ctypes.c_long, vp, vp, vp, vp,
                                         ctypes.c_long, vp, vp, vp, vp]
    lib.dynsim_signals_batch.restype = None
    lib.dynsim_rates.argtypes = [vp, ctypes.c_long, vp, vp, vp, vp, vp, vp, vp, vp]
    lib.dynsim_rates.restype = None
    lib.dynsim_fixed.argtypes = [vp, ctypes.POINTER(Run), ctypes.c_double, ctypes.c_double,
                                 vp, ctypes.c_long, ctypes.c_int]
    lib.dynsim_fixed.restype = ctypes.c_int
    lib.dynsim_rhs.argtypes = [vp, ctypes.c_double, vp, vp, vp, vp, vp, vp]
    lib.dynsim_rhs.restype = ctypes.c_int
    lib.dynsim_nx.argtypes = [vp]
    lib.dynsim_nx.restype = ctypes.c_int
    lib.dynsim_run_size.argtypes = []
    lib.dynsim_run_size.restype = ctypes.c_long
