"""The public API is deliberate: every exported name is documented, and the user's
documented keyword names are the same at every stage."""

from __future__ import annotations

import inspect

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
