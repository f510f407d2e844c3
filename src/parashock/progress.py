"""Progress bars of the long calls: whether to show one, and the bar itself.

Every long call of the analyst's path (:func:`~parashock.extraction.extract_many`,
:func:`~parashock.averaging.derive`, :func:`~parashock.validation.validate`,
:func:`~parashock.validation.leave_one_out`, :func:`~parashock.sweeps.sweep`) and
every command takes ``progress``:

- ``"auto"`` (the default): a bar when stderr is a terminal or the code runs in a
  Jupyter kernel, none otherwise (a pipe, a log file, CI, pytest's capture);
- ``True`` or ``False``: always, or never.

The bars are :mod:`tqdm.auto`'s (a widget in Jupyter when ipywidgets is installed,
text on stderr otherwise). They only show progress: no result depends on them.
"""

from __future__ import annotations

import sys

from parashock.exceptions import OptionsError

__all__ = ["PROGRESS_CHOICES", "show_progress", "progress_bar"]

PROGRESS_CHOICES = (True, False, "auto")
"""What ``progress`` takes: always, never, or when someone is watching."""


def _stderr_is_terminal() -> bool:
    """Whether ``sys.stderr`` is a terminal (False for none, a pipe, a closed file)."""
    stream = sys.stderr
    try:
        return bool(stream is not None and stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


def _in_jupyter_kernel() -> bool:
    """Whether this process is a Jupyter kernel (an IPython shell of ipykernel)."""
    ipython = sys.modules.get("IPython")
    if ipython is None or "ipykernel" not in sys.modules:
        return False
    try:
        shell = ipython.get_ipython()
        return shell is not None and "IPKernelApp" in shell.config
    except (AttributeError, TypeError):
        return False


def show_progress(progress: bool | str = "auto") -> bool:
    """Whether to show a progress bar.

    Parameters
    ----------
    progress : {"auto", True, False}, optional
        ``True`` or ``False`` as given; ``"auto"``: when stderr is a terminal or the
        code runs in a Jupyter kernel.

    Returns
    -------
    bool

    Raises
    ------
    OptionsError
        Anything else.
    """
    if isinstance(progress, bool):
        return progress
    if progress == "auto":
        return _stderr_is_terminal() or _in_jupyter_kernel()
    raise OptionsError(f"progress: expected True, False or 'auto', found {progress!r}")


def progress_bar(progress: bool | str = "auto", **options):
    """A :mod:`tqdm.auto` bar, disabled (silent, its updates free) when not shown.

    Parameters
    ----------
    progress : {"auto", True, False}, optional
        Whether to show it (:func:`show_progress`).
    **options
        tqdm's keywords (``total``, ``desc``, ``unit``, ``leave``...).

    Returns
    -------
    tqdm.tqdm
    """
    shown = show_progress(progress)
    import warnings

    with warnings.catch_warnings():
        # a Jupyter kernel without ipywidgets: tqdm.auto falls back to the text bar,
        # with a warning the analyst can do nothing about here
        warnings.filterwarnings("ignore", message="IProgress not found")
        from tqdm.auto import tqdm

    return tqdm(disable=not shown, **options)
