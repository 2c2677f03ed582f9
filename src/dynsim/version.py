"""dynsim's version (one place: the package, its results' metadata and pyproject.toml)."""

__version__ = "0.1.0"
