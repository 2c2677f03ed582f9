"""Test-session set-up.

- Every installed dependency must be inside the range pyproject.toml declares for it (read back
  from the installed distribution's metadata, so the ranges have one source): a suite run
  against an untested release fails at once, naming the dependency, instead of failing later
  in ways that look like dynsim's defects.
- A private compile cache, so that the compiler path runs in every session (CI included) and
  no test reads a library another session left behind.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from importlib import metadata

import pytest
from packaging.requirements import Requirement
from packaging.version import Version

#: the extras `make test` installs
_TESTED_EXTRAS = ("dev", "control", "plot")


def dependency_problems() -> list[str]:
    """One sentence for each declared dependency that is missing or outside its range."""
    problems = []
    for text in metadata.requires("dynsim") or []:
        req = Requirement(text)
        base = req.marker is None or req.marker.evaluate({"extra": ""})
        wanted = base or any(req.marker.evaluate({"extra": e}) for e in _TESTED_EXTRAS)
        if not wanted:
            continue
        try:
            installed = metadata.version(req.name)
        except metadata.PackageNotFoundError:
            problems.append(f"{req.name} is not installed (pyproject.toml asks for {req})")
            continue
        if req.specifier and not req.specifier.contains(Version(installed), prereleases=True):
            problems.append(f"{req.name} {installed} is installed, but dynsim is tested with "
                            f"{req.name}{req.specifier} (pyproject.toml)")
    return problems


def pytest_configure(config):
    if hasattr(config, "workerinput"):  # a pytest-xdist worker: its controller checked
        return
    problems = dependency_problems()
    if problems:
        pytest.exit("dependencies outside the tested ranges:\n  " + "\n  ".join(problems)
                    + "\nreinstall with `make clean test`, or widen the range in pyproject.toml "
                    "after testing the new release", returncode=3)
    # A folder of our own (the cache refuses folders other users can write), made by the
    # controller so that the xdist workers, which inherit its environment, share it: a model
    # two workers need is compiled once (the cache is safe for concurrent processes).
    config._dynsim_cache_before = os.environ.get("DYNSIM_CACHE")
    os.environ["DYNSIM_CACHE"] = tempfile.mkdtemp(prefix="dynsim-test-cache-")


def pytest_unconfigure(config):
    if hasattr(config, "workerinput") or not hasattr(config, "_dynsim_cache_before"):
        return
    shutil.rmtree(os.environ["DYNSIM_CACHE"], ignore_errors=True)
    if config._dynsim_cache_before is None:
        os.environ.pop("DYNSIM_CACHE", None)
    else:
        os.environ["DYNSIM_CACHE"] = config._dynsim_cache_before
