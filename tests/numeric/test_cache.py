"""The compile cache fails closed: a library that is truncated, random, another model's or
half-written is rebuilt and never executed; folders other users can write are refused; a
broken, missing, hung or killed compiler gets an error that says so.

Each fault runs in a fresh Python process (a truncated library loaded by mistake kills its
process with SIGBUS: here that would fail the test, not kill pytest), with its own cache
folder and temporary folder.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import shutil
import stat
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

import dynsim as ds
from dynsim.core.errors import ModelError
from dynsim.numeric import build

# the fault scripts below are POSIX shell wrappers around gcc (truncate, kill, setpriv)
pytestmark = pytest.mark.skipif(sys.platform != "linux" or shutil.which("gcc") is None,
                                reason="the fault scripts need Linux and gcc")

SRC = str(Path(ds.__file__).resolve().parents[1])
ROOT = hasattr(os, "getuid") and os.getuid() == 0
NOBODY = 65534

SCRIPT = """
import json, sys
import sympy as sp
import dynsim as ds
tag = float(sys.argv[1])
x = ds.coordinates("x"); k = ds.parameters("k")
# x'' = -k x - 4 tag x^3: tag makes a distinct model (and cache key) per experiment
ss = ds.Lagrangian(x.diff(ds.t)**2/2, k*x**2/2 + sp.Float(tag)*x**4).equations().state_space()
try:
    r = ss.simulate(1.0, x0={x: 1.0, "x_dot": 0.0}, params={"k": 1.0}, t_eval=[1.0],
                    rtol=1e-10, atol=1e-12)
    print(json.dumps({"ok": True, "x": float(r["x"][-1]), "cached": r.stats["compile_cached"]}))
except Exception as e:
    print(json.dumps({"ok": False, "type": type(e).__name__, "msg": str(e)}))
"""


@pytest.fixture
def lab():
    """A world-readable scratch folder (so that user nobody can run the script too)."""
    folder = Path(tempfile.mkdtemp(prefix="dynsim-cache-test-"))
    os.chmod(folder, 0o755)
    (folder / "sim.py").write_text(SCRIPT)
    os.chmod(folder / "sim.py", 0o644)
    # dynsim itself is copied in: another user (nobody) must read it wherever the checkout
    # lies, and no test may depend on the checkout's own folders' modes
    shutil.copytree(Path(SRC) / "dynsim", folder / "src" / "dynsim",
                    ignore=shutil.ignore_patterns("__pycache__"))
    for path in (folder / "src").rglob("*"):
        os.chmod(path, 0o755 if path.is_dir() else 0o644)
    os.chmod(folder / "src", 0o755)
    (folder / "tmp").mkdir(mode=0o1777)
    os.chmod(folder / "tmp", 0o1777)
    yield folder
    shutil.rmtree(folder, ignore_errors=True)


def run(lab: Path, tag: float, cache, user: int | None = None, umask: int = 0o022,
        **env) -> dict:
    """Simulate model ``tag`` in a new process; its JSON answer (the process must not die)."""
    environment = dict(os.environ, DYNSIM_CACHE=str(cache), TMPDIR=str(lab / "tmp"),
                       PYTHONPATH=str(lab / "src"), HOME=str(lab))
    environment.pop("CC", None)
    environment.update({k: str(v) for k, v in env.items()})
    cmd = [sys.executable, str(lab / "sim.py"), str(tag)]
    if user is not None:
        cmd = ["setpriv", f"--reuid={user}", f"--regid={user}", "--clear-groups", *cmd]
    proc = subprocess.run(cmd, env=environment, capture_output=True, text=True, timeout=180,
                          umask=umask)
    assert proc.returncode == 0, f"the process died (rc {proc.returncode}):\n{proc.stderr[-3000:]}"
    return json.loads(proc.stdout.strip().splitlines()[-1])


def private(folder: Path) -> Path:
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    return folder


def library(cache: Path) -> Path:
    (so,) = cache.glob("model_*.so")
    return so


def script(lab: Path, name: str, text: str) -> Path:
    path = lab / name
    path.write_text("#!/bin/sh\n" + text)
    path.chmod(0o755)
    return path


# ------------------------------------------------------------------ corrupt libraries --
@pytest.mark.slow
def test_a_damaged_library_is_rebuilt_and_never_loaded(lab):
    cache = private(lab / "cache")
    ref = run(lab, 1.0, cache)
    assert ref["ok"] and not ref["cached"]
    so = library(cache)
    data = so.read_bytes()
    # 4096 bytes (what a killed linker leaves) made the loader die with SIGBUS before
    for damaged in (b"", data[:4096], data[: len(data) // 2], os.urandom(len(data))):
        so.write_bytes(damaged)
        assert run(lab, 1.0, cache) == {**ref, "cached": False}
        assert so.read_bytes() == data  # rebuilt, bit-identical: same source and flags


@pytest.mark.slow
def test_another_models_library_under_this_key_is_rebuilt(lab):
    """Even with a record that matches the planted file, the library's own key differs."""
    cache, other = private(lab / "cache"), private(lab / "other")
    ref, wrong = run(lab, 1.0, cache), run(lab, 2.0, other)
    assert ref["x"] != wrong["x"]
    so, record_path = library(cache), library(cache).with_suffix(".json")
    foreign = library(other).read_bytes()
    record = json.loads(record_path.read_text())
    so.write_bytes(foreign)
    record.update(size=len(foreign), sha256=hashlib.sha256(foreign).hexdigest())
    record_path.write_text(json.dumps(record))
    assert run(lab, 1.0, cache) == {**ref, "cached": False}


def test_a_library_reporting_another_shape_is_not_used(tmp_path):
    """A 4-state library under a 2-state model's key (or a changed Run struct) is refused:
    dynsim_abi() reports the shape and sizeof(Run) compiled into it."""
    x = ds.coordinates("x")
    ss = ds.Lagrangian(x.diff(ds.t)**2 / 2, 3 * x**2 / 2 + 0.123 * x**4).equations().state_space()
    ss.simulate(0.1, x0={x: 1.0, "x_dot": 0.0})  # compiles into the session cache
    from dynsim.numeric import codegen
    from dynsim.numeric.library import model_sources

    code = codegen.generate(ss)
    # build.load keys the source as compiled: with the Run layout report appended
    unit, jac, eqs = model_sources(code)  # what the runner compiles
    key = build.source_key(unit + build._run_layout_source(), jac, eqs)
    (path,) = build.cache_dir().glob(f"model_{key}_*.so")
    good = build._abi_record(code.abi)
    assert good[-1] == ctypes.sizeof(build.Run)
    assert build._open(path, key, good)[0] is not None
    lib, why = build._open(path, key, build._abi_record({**code.abi, "nx": 4}))
    assert lib is None and why == "states: the library has 2, Python expects 4"
    lib, why = build._open(path, key, [*good[:-1], good[-1] + 8])  # another Run layout
    assert lib is None and "sizeof(Run)" in why
    lib, why = build._open(path, "0" * 32, good)  # another model's library
    assert lib is None and "built for the model with key" in why


@pytest.mark.slow
def test_a_link_killed_half_way_leaves_no_library(lab):
    cache = private(lab / "cache")
    cc = script(lab, "cc_link_killed", (
        'out=""; prev=""; compile=0\n'
        'for a in "$@"; do [ "$prev" = "-o" ] && out="$a"; [ "$a" = "-c" ] && compile=1; '
        'prev="$a"; done\n'
        'if [ "$1" != "-v" ] && [ $compile = 0 ]; then\n'
        '  gcc "$@" || exit $?; truncate -s 8192 "$out"; kill -9 $$\nfi\nexec gcc "$@"\n'))
    failed = run(lab, 7.0, cache, CC=cc)
    assert failed["type"] == "CompileError" and "killed by SIGKILL" in failed["msg"]
    assert not list(cache.glob("*.so")) and not list(cache.glob(".build-*"))
    later = run(lab, 7.0, cache)
    assert later["ok"] and not later["cached"]


@pytest.mark.slow
def test_two_processes_compiling_one_model_at_once_both_succeed(lab):
    cache = private(lab / "cache")
    environment = dict(os.environ, DYNSIM_CACHE=str(cache), TMPDIR=str(lab / "tmp"),
                       PYTHONPATH=str(lab / "src"), HOME=str(lab))
    procs = [subprocess.Popen([sys.executable, str(lab / "sim.py"), "16.0"], env=environment,
                              stdout=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [json.loads(p.communicate(timeout=180)[0].strip().splitlines()[-1]) for p in procs]
    assert all(o["ok"] for o in outs) and outs[0]["x"] == outs[1]["x"]
    # one model and one shared runtime, each built once
    assert len(list(cache.glob("model_*.so"))) == 1 and not list(cache.glob(".build-*"))
    assert len(list(cache.glob("runtime_*.so"))) == 1
    assert run(lab, 16.0, cache)["cached"]


@pytest.mark.slow
def test_a_process_killed_while_compiling_leaves_no_library(lab):
    cache = private(lab / "cache")
    slow = script(lab, "cc_slow", '[ "$1" = "-v" ] || sleep 3\nexec gcc "$@"\n')
    environment = dict(os.environ, DYNSIM_CACHE=str(cache), TMPDIR=str(lab / "tmp"),
                       PYTHONPATH=str(lab / "src"), CC=str(slow))
    p = subprocess.Popen([sys.executable, str(lab / "sim.py"), "17.0"], env=environment,
                         stdout=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while not list(cache.glob(".build-*")) and time.monotonic() < deadline:
        time.sleep(0.02)
    p.kill()
    p.wait()
    assert not list(cache.glob("*.so"))
    out = run(lab, 17.0, cache)
    assert out["ok"] and not out["cached"]


# ------------------------------------------------------------------ the compiler --
@pytest.mark.slow
def test_a_cached_model_runs_without_a_compiler(lab):
    cache = private(lab / "cache")
    ref = run(lab, 3.0, cache)
    assert run(lab, 3.0, cache, PATH="/nonexistent") == {**ref, "cached": True}
    missing = run(lab, 4.0, cache, PATH="/nonexistent")
    assert missing["type"] == "CompileError" and "no C compiler was found" in missing["msg"]


@pytest.mark.parametrize("cc, says", [
    ("exit 1\n", "does not work as a C compiler"),
    ("kill -9 $$\n", "killed by SIGKILL"),
    ("python3", "does not work as a C compiler"),
    ("g++", "does not work as a C compiler"),  # C++ rejects C; it is not "a dynsim bug"
    ("/nonexistent/cc", "CC='/nonexistent/cc' names a C compiler that does not exist"),
])
def test_a_broken_compiler_is_named_with_what_it_did(lab, cc, says):
    if cc.endswith("\n"):
        cc = script(lab, "cc", cc)
    elif cc == "python3":
        cc = sys.executable
    elif shutil.which(cc) is None and not cc.startswith("/"):
        pytest.skip(f"{cc} is not installed")
    cache = private(lab / "cache")
    out = run(lab, 5.0, cache, CC=cc)
    assert out["type"] == "CompileError" and says in out["msg"], out
    assert "dynsim bug" not in out["msg"]
    assert not list(cache.glob("*.so"))


@pytest.mark.slow
def test_cc_with_flags_is_split_and_used(lab):
    cache = private(lab / "cache")
    plain = run(lab, 6.0, cache)
    with_flags = run(lab, 6.0, private(lab / "cache2"), CC="gcc -O0")
    assert with_flags == plain
    # 'gcc -O0' is another compiler command, with its own library next to gcc's
    assert run(lab, 6.0, cache, CC="gcc -O0")["cached"] is False
    assert len(list(cache.glob("model_*.so"))) == 2


@pytest.mark.slow
def test_a_hung_compiler_is_stopped_by_the_time_out(lab):
    cc = script(lab, "cc_slow", '[ "$1" = "-v" ] && exec gcc -v\nsleep 60\n')
    start = time.monotonic()
    out = run(lab, 8.0, private(lab / "cache"), CC=cc, DYNSIM_COMPILE_TIMEOUT=1)
    assert time.monotonic() - start < 30
    assert out["type"] == "CompileError" and "did not finish within 1 s" in out["msg"]
    assert "DYNSIM_COMPILE_TIMEOUT" in out["msg"]


def test_an_implicit_declaration_is_a_compile_error_not_a_cached_library(tmp_path):
    source, jac = "double dynsim_bad(double x) { return not_a_c_function(x); }\n", "\n"
    with pytest.raises(build.CompileError, match="rejected the generated model code"):
        build.load(source, jac, abi={"nx": 1, "nu": 0, "np": 0, "ny": 0, "ng": 0, "nev": 0})
    key = build.source_key(source + build._run_layout_source(), jac)  # as build.load keys it
    assert not list(build.cache_dir().glob(f"model_{key}_*.so"))


# ------------------------------------------------------------------ folders --
@pytest.mark.slow
@pytest.mark.skipif(not ROOT, reason="needs root to give a folder to another user")
def test_a_fallback_folder_owned_by_another_user_is_refused(lab):
    (lab / "afile").write_text("")  # DYNSIM_CACHE below a file: the fallback is used
    fallback = lab / "tmp" / f"dynsim-cache-{os.getuid()}"
    fallback.mkdir(mode=0o700)
    os.chown(fallback, NOBODY, NOBODY)
    out = run(lab, 9.0, lab / "afile" / "cache")
    assert out["type"] == "CompileError" and f"belongs to user id {NOBODY}" in out["msg"]
    os.chown(fallback, 0, 0)
    fallback.chmod(0o770)
    out = run(lab, 9.0, lab / "afile" / "cache")
    assert out["type"] == "CompileError" and "other users can write it" in out["msg"]
    shutil.rmtree(fallback)
    assert run(lab, 9.0, lab / "afile" / "cache")["ok"]
    assert stat.S_IMODE(fallback.stat().st_mode) == 0o700


@pytest.mark.slow
def test_a_new_cache_folder_is_private_whatever_the_umask(lab):
    cache = lab / "new" / "dynsim"
    assert run(lab, 15.0, cache, umask=0o002)["ok"]
    assert stat.S_IMODE(cache.stat().st_mode) == 0o700
    assert run(lab, 15.0, cache, umask=0o002)["cached"]


def test_a_cache_folder_others_can_write_is_refused(lab):
    cache = private(lab / "cache")
    cache.chmod(0o777)
    out = run(lab, 10.0, cache)
    assert out["type"] == "CompileError" and "other users can write it (mode 777)" in out["msg"]
    assert not list(cache.glob("*.so"))


def _nobody_can_run_python(lab: Path) -> str | None:
    """Why user nobody cannot run this Python with dynsim's dependencies, or None.

    dynsim itself is copied into the world-readable lab (see :func:`run`), but the
    interpreter and its site-packages stay where they are: a checkout below a private
    folder (mktemp -d makes them 0700) hides them from another user.
    """
    proc = subprocess.run(["setpriv", f"--reuid={NOBODY}", f"--regid={NOBODY}",
                           "--clear-groups", sys.executable, "-c",
                           "import numpy, sympy, symengine"],
                          capture_output=True, text=True, timeout=120, cwd=lab)
    if proc.returncode == 0:
        return None
    return (f"user nobody cannot run {sys.executable} with numpy, sympy and symengine "
            f"(the folders above it are private?): {proc.stderr.strip()[-300:]}")


@pytest.mark.slow
@pytest.mark.skipif(not ROOT or not shutil.which("setpriv"), reason="needs root and setpriv")
def test_a_read_only_cache_holding_the_model_is_used_as_it_is(lab):
    if (why := _nobody_can_run_python(lab)) is not None:
        pytest.skip(why)
    cache = lab / "ro"
    cache.mkdir(mode=0o755)
    ref = run(lab, 11.0, cache)  # root fills it
    cache.chmod(0o555)
    assert run(lab, 11.0, cache, user=NOBODY) == {**ref, "cached": True}
    assert not (lab / "tmp" / f"dynsim-cache-{NOBODY}").exists()  # nothing recompiled
    new = run(lab, 12.0, cache, user=NOBODY)  # a new model goes to nobody's private folder
    assert new["ok"] and not new["cached"]
    assert (lab / "tmp" / f"dynsim-cache-{NOBODY}").stat().st_uid == NOBODY


@pytest.mark.slow
@pytest.mark.skipif(not ROOT, reason="needs root to mount a small file system")
def test_a_full_cache_disk_falls_back_to_the_private_folder(lab):
    full = lab / "full"
    full.mkdir(mode=0o700)
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4k,mode=700", "tmpfs", str(full)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    try:
        first = run(lab, 13.0, full)
        assert first["ok"] and not first["cached"]
        assert run(lab, 13.0, full) == {**first, "cached": True}  # found in the fallback
        assert not list(full.glob("*.so"))
    finally:
        subprocess.run(["umount", str(full)], check=True)


@pytest.mark.slow
def test_build_folders_left_by_killed_processes_are_cleaned(lab):
    cache = private(lab / "cache")
    old, young = cache / ".build-killed", cache / ".build-running"
    for folder in (old, young):
        folder.mkdir()
        (folder / "model.c").write_text("/* left behind */")
    hours_ago = time.time() - 3 * 3600
    os.utime(old, (hours_ago, hours_ago))
    assert run(lab, 14.0, cache)["ok"]
    assert not old.exists() and young.exists()


# ------------------------------------------------------------------ flags and key --
def test_flags_keep_results_bit_stable_across_cpus():
    """No CPU-specific code and no fused multiply-add: the rounding is IEEE's, everywhere."""
    assert "-ffp-contract=off" in build.CFLAGS and "-fno-fast-math" in build.CFLAGS
    assert not any(f.startswith(("-march", "-mtune", "-Ofast", "-ffast-math"))
                   for f in build.CFLAGS)
    assert "-Werror=implicit-function-declaration" in build.CFLAGS


def test_every_flag_is_part_of_the_key(monkeypatch):
    before = build.source_key("int a;", "int b;")
    monkeypatch.setattr(build, "CFLAGS", [*build.CFLAGS, "-funroll-loops"])
    assert build.source_key("int a;", "int b;") != before


def test_a_compile_error_is_not_a_model_error():
    assert not issubclass(build.CompileError, ModelError)
    assert issubclass(build.CompileError, RuntimeError)


def test_a_compile_limit_meant_as_none_is_held_to_what_the_waits_can_take(monkeypatch):
    """DYNSIM_COMPILE_TIMEOUT=1e12 ("no limit") compiles and runs; beyond about 2e6 s the
    waits' clocks overflow (OverflowError from poll and the timer), so the limit is held
    to build.MAX_TIMEOUT."""
    monkeypatch.setenv("DYNSIM_COMPILE_TIMEOUT", "1e12")
    assert build.timeout() == build.MAX_TIMEOUT
    x = ds.coordinates("x")
    ss = ds.Lagrangian(x.diff(ds.t)**2 / 2, 0.987 * x**2 / 2).equations().state_space()
    res = ss.simulate(1.0, x0={x: 1.0, "x_dot": 0.0}, rtol=1e-10, atol=1e-12)
    assert abs(res.states[-1][0] - np.cos(np.sqrt(0.987))) < 1e-8
