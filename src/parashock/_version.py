"""The package's version, at the bottom of the layers (any module may import it)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("parashock")
except PackageNotFoundError:  # pragma: no cover - running from a bare source tree
    __version__ = "0+unknown"

__all__ = ["__version__"]
