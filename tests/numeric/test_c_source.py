"""The generated C is clean C99: no compiler warning under -Wall -Wextra, so a warning that
does appear (an implicit declaration, a conversion) points at a real defect."""

from __future__ import annotations

import shutil
import subprocess

import pytest
import sympy as sp

import dynsim as ds
from dynsim.numeric import build, codegen


def models():
    x, y = sp.symbols("x y", real=True)
    u = ds.inputs("u")
    h = ds.coordinates("h")
    g = ds.parameters("g")
    falling = ds.Lagrangian(h.diff(ds.t)**2 / 2, g * h).equations().state_space()
    bounce = ds.Event(h, direction=-1, reset={"h_dot": -0.5 * h.diff(ds.t)}, name="impact")
    return {
        "one state, nothing else": (ds.StateSpace([-x], [x]), (), {}),
        "modes, an input and an output": (
            ds.StateSpace([-sp.sign(x) + u, x - y], [x, y], inputs=[u],
                          outputs={"a": sp.Abs(x)}),
            (), {0: ds.signals.step(1.0, at=0.5)}),
        "an event with a reset": (falling, [bounce], {}),
    }


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
@pytest.mark.parametrize("name", list(models()))
def test_generated_c_compiles_without_warnings(name, tmp_path):
    model, events, signals = models()[name]
    code = codegen.generate(model, events, signals)
    for unit, text in (("model.c", code.source), ("jacobian.c", code.jacobian_source)):
        path = tmp_path / unit
        path.write_text(text)
        proc = subprocess.run(["gcc", *build.CFLAGS, "-O0", "-Wall", "-Wextra", "-Werror",
                               "-c", "-o", str(tmp_path / "out.o"), str(path)],
                              capture_output=True, text=True)
        assert proc.returncode == 0, f"{name}, {unit}:\n{proc.stderr[-3000:]}"
