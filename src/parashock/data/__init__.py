"""Package data: the unique area and inflow functions shipped with parashock."""

from __future__ import annotations

from pathlib import Path

__all__ = ["shipped_functions_path", "SHIPPED_FUNCTIONS"]

SHIPPED_FUNCTIONS = Path(__file__).with_name("unique_functions.csv")


def shipped_functions_path() -> Path | None:
    """The shipped unique function table, or ``None`` if this installation has none."""
    return SHIPPED_FUNCTIONS if SHIPPED_FUNCTIONS.is_file() else None
