"""The public API is deliberate: every exported name is documented, the user's documented
keyword names are the same at every stage, and the stages load when first used."""

from __future__ import annotations

import inspect
import subprocess
import sys

import pytest

import dynsim as ds


def test_every_public_name_has_a_docstring():
    missing = [name for name in ds.__all__
               if not isinstance(getattr(ds, name), str | int)
               and not (inspect.getdoc(getattr(ds, name)) or "").strip()]
    assert missing == []


def test_keyword_names_agree_across_stages():
    for fn in (ds.StateSpace.equilibria, ds.StateSpace.trim, ds.StateSpace.linearize,
               ds.StateSpace.simulate, ds.StateSpace.simulate_batch):
        assert "params" in inspect.signature(fn).parameters, fn.__name__
    for fn in (ds.StateSpace.linearize, ds.StateSpace.simulate, ds.StateSpace.simulate_batch):
        assert "x0" in inspect.signature(fn).parameters, fn.__name__


def test_import_loads_no_stage_until_it_is_used():
    """``import dynsim`` loads the errors and the symbols only (issue 26 item 5): no stage,
    no SciPy, no sympy.physics.units, no SymEngine, until a name of the API is used; then
    every public name resolves to its module's object (PEP 562, dynsim._LAZY)."""
    code = ("import sys, dynsim as ds\n"
            "mods = set(sys.modules)\n"
            "stages = sorted(m for m in mods if m.startswith('dynsim.') and m not in "
            "('dynsim.core', 'dynsim.core.errors', 'dynsim.core.symbols', 'dynsim.version'))\n"
            "heavy = sorted(m for m in ('scipy', 'sympy.physics.units', 'symengine', "
            "'numpy') if m in mods)\n"
            "print(stages, heavy)\n"
            "ds.StateSpace, ds.simulate\n"
            "print('dynsim.run.simulate' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.splitlines()
    assert out == ["[] []", "True"]
    for name in ds.__all__:
        assert getattr(ds, name) is not None, name
    assert set(ds._LAZY) <= set(ds.__all__)
    assert set(ds.__all__) <= set(ds._LAZY) | set(vars(ds))
    with pytest.raises(AttributeError, match="no attribute 'simulat'"):
        ds.simulat  # noqa: B018


def test_the_layers_packages_are_attributes_too():
    """``ds.analysis``, ``ds.numeric`` (the layers' packages) resolve on first use, as they
    did when the package imported them eagerly."""
    for layer in ds._LAYERS:
        assert getattr(ds, layer).__name__ == f"dynsim.{layer}"
