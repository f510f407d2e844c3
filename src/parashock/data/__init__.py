"""Package data: the unique area and inflow functions shipped with parashock.

One table per forward mode, each derived from ``datasets/usaf-synthetic`` by the
``fit`` method in that mode (the pair a mode uses best)::

    python -m parashock.data datasets/usaf-synthetic

``predict`` and ``validate`` use the table of their ``--mode`` when no
``--functions`` is given.
"""

from __future__ import annotations

from pathlib import Path

from parashock.exceptions import OptionsError

__all__ = ["SHIPPED_FUNCTIONS", "SHIPPED_METHOD", "shipped_functions_path"]

_HERE = Path(__file__).parent

SHIPPED_FUNCTIONS = {
    "prescribed_area": _HERE / "unique_functions.csv",
    "continuity": _HERE / "unique_functions_continuity.csv",
}
"""The shipped table of each forward mode."""

SHIPPED_METHOD = "fit"
"""The averaging method the shipped tables were derived with."""


def shipped_functions_path(mode: str = "prescribed_area") -> Path | None:
    """The shipped unique function table of a forward mode (``None`` if absent)."""
    path = SHIPPED_FUNCTIONS.get(mode)
    if path is None:
        raise OptionsError(
            f"mode: expected one of {', '.join(SHIPPED_FUNCTIONS)}, found {mode!r}"
        )
    return path if path.is_file() else None
