"""The generated C: coefficients equal SciPy's, sources are deterministic, modes appear."""

from __future__ import annotations

import subprocess
import sys
from importlib import resources
from pathlib import Path

import pytest
import sympy as sp

import dynsim as ds
from dynsim.numeric import codegen

t = ds.t
SRC = str(Path(ds.__file__).resolve().parents[1])  # the dynsim under test, not an install


def test_tableaux_header_equals_scipy_coefficients():
    header = resources.files("dynsim.numeric").joinpath("csrc/tableaux.h").read_text()
    assert codegen.tableaux() in header


@pytest.mark.slow
def test_generated_source_does_not_depend_on_the_hash_seed():
    script = (
        "import hashlib\n"
        "from dynsim.examples import n_link_pendulum\n"
        "from dynsim.numeric import codegen\n"
        "ss = n_link_pendulum(2).model.equations().state_space()\n"
        "code = codegen.generate(ss)\n"
        "print(hashlib.sha256((code.source + code.jacobian_source).encode()).hexdigest())\n"
    )
    outs = {
        subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       env={"PYTHONHASHSEED": seed, "PATH": "", "PYTHONPATH": SRC},
                       check=True).stdout
        for seed in ("1", "2")
    }
    assert len(outs) == 1


def test_nonsmooth_functions_become_held_modes_with_switching_surfaces():
    x = ds.coordinates("x")
    M, K, Fc = ds.parameters("M K F_c")
    v = x.diff(t)
    ss = ds.Newton([M * x.diff(t, 2) + K * x + Fc * sp.sign(v) + sp.Abs(v) * v
                    + sp.Max(x, 0)], [x]).equations().state_space()
    code = codegen.generate(ss)
    assert code.ng == 2  # the surfaces v = 0 (sign and Abs share it) and x = 0 (Max)
    assert "m[0]" in code.source and "m[1]" in code.source
    assert "fabs" not in code.source.split("model_phi")[1].split("model_jrhs")[0]


def test_an_unwritable_cache_folder_falls_back_to_a_temporary_one(tmp_path):
    from dynsim.numeric import build

    blocked = tmp_path / "file-not-folder"
    blocked.write_text("")  # a file where the cache folder should be: mkdir must fail
    folder = build._writable(blocked / "dynsim")
    assert folder.exists() and folder != blocked / "dynsim"
