"""Package data: the unique area and inflow functions shipped with parashock.

One table per forward mode, each derived from ``datasets/usaf-synthetic`` by the
``fit`` method in that mode (the pair a mode uses best)::

    python -m parashock.data datasets/usaf-synthetic

``predict`` and ``validate`` use the table of their ``--mode`` when no
``--functions`` is given. :func:`find_dataset` locates the repository's datasets
(``datasets/``), for notebooks and scripts run from any working directory.
"""

from __future__ import annotations

from pathlib import Path

from parashock.exceptions import OptionsError

__all__ = ["SHIPPED_FUNCTIONS", "SHIPPED_METHOD", "shipped_functions_path", "find_dataset"]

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


def find_dataset(name: str = "usaf-synthetic") -> Path:
    """The folder of a dataset of the repository, found from anywhere.

    Looked for, in order: under ``$PARASHOCK_DATASETS``; in the ``datasets/`` folder
    of the source tree this package is installed from (an editable install or a
    checkout); in ``datasets/`` of the working directory or any folder above it.

    Parameters
    ----------
    name : str, optional
        The dataset's folder name.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    FileFormatError
        No such folder in any of those places (the message lists them).
    """
    import os

    from parashock.exceptions import FileFormatError

    places = []
    if os.environ.get("PARASHOCK_DATASETS"):
        places.append(Path(os.environ["PARASHOCK_DATASETS"]))
    places.append(_HERE.parents[2] / "datasets")  # src/parashock/data -> repository
    cwd = Path.cwd().resolve()
    places += [folder / "datasets" for folder in (cwd, *cwd.parents)]
    for place in places:
        if (place / name).is_dir():
            return place / name
    raise FileFormatError(
        f"expected a dataset folder '{name}', found none in "
        f"{', '.join(str(p) for p in places[:3])} or the folders above the working "
        "directory (set PARASHOCK_DATASETS to the folder holding it)",
        source=name,
    )
