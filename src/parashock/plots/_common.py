"""Shared plotting helpers: unit scaling of axes, whole-file saving.

The library never chooses a matplotlib backend: in a notebook the figures show
inline; the command line, which only writes files, asks for the headless ``Agg``
backend itself (unless ``MPLBACKEND`` says otherwise).
"""

from __future__ import annotations

import matplotlib.pyplot as plt

from parashock.units import from_si, unit_table

__all__ = ["plt", "unit_of", "scaled", "save", "finish"]


def unit_of(kind: str, units: str) -> str:
    """The unit written for a kind of quantity in ``units`` (imperial or si)."""
    return unit_table(units)[kind]


def scaled(values, kind: str, units: str):
    """SI values converted to the unit of ``kind`` in ``units``."""
    return from_si(values, unit_of(kind, units), kind)


def save(fig, path) -> None:
    """Write a figure whole (temporary file, then rename) and close it."""
    from pathlib import Path

    from parashock.io.atomic import atomic_write

    path = Path(path)
    suffix = path.suffix.lstrip(".") or "png"
    atomic_write(path, lambda tmp: fig.savefig(tmp, format=suffix, dpi=120))
    plt.close(fig)


def finish(fig, path=None, *, tight: bool = True):
    """Lay a figure out, write it when ``path`` is given, and return it.

    ``tight=False`` keeps the figure's own subplot parameters: figures drawn by the
    dozen (one per test) set them once instead of a tight layout, which draws the
    figure an extra time.
    """
    if tight:
        fig.tight_layout()
    if path is not None:
        save(fig, path)
    return fig
