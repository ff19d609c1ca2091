"""The installed version of feeddrive (``0.0.0`` when run from a source tree)."""

from importlib.metadata import PackageNotFoundError, version

__all__ = ["__version__"]

try:
    __version__ = version("feeddrive")
except PackageNotFoundError:  # running from a source tree
    __version__ = "0.0.0"
