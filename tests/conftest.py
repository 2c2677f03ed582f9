"""Test-session set-up: a private compile cache, so that the compiler path runs in every
session (CI included) and no test reads a library another session left behind."""

from __future__ import annotations

import os
import tempfile

import pytest


@pytest.fixture(scope="session", autouse=True)
def _private_compile_cache():
    # A folder of our own: the cache refuses folders other users can write.
    folder = tempfile.mkdtemp(prefix="dynsim-test-cache-")
    old = os.environ.get("DYNSIM_CACHE")
    os.environ["DYNSIM_CACHE"] = folder
    yield folder
    if old is None:
        os.environ.pop("DYNSIM_CACHE", None)
    else:
        os.environ["DYNSIM_CACHE"] = old
