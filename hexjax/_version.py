"""hexjax's release: the package metadata's version (pyproject.toml reads it here) and what a
run's manifest records."""

__version__ = "0.1.0"
