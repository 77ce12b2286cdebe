"""The one source of fdi's version: pyproject.toml reads it, ``fdi.__version__`` re-exports it."""

__version__ = "0.2.0"
