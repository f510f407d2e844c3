"""Outputs written whole or not at all, and never over an input.

Every file parashock writes goes to a temporary file in the destination's folder
first and is renamed into place only when complete (``os.replace`` is atomic on one
file system). A set of files for one folder is staged completely before the first
one is moved in.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path

from parashock.exceptions import OutputError

__all__ = [
    "atomic_write_text",
    "atomic_write",
    "write_files",
    "check_not_input",
]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: Path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp)`` on a temporary path beside ``path``, then rename it.

    Parameters
    ----------
    path : pathlib.Path
        Final destination.
    write : callable
        Writes the complete output to the path it is given.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise OutputError(
            f"expected an existing folder for the output, found none at '{parent}'",
            source=str(path),
        )
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; outputs get the usual mode
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise
    return path


def atomic_write_text(path: Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` whole or not at all."""
    return atomic_write(Path(path), lambda tmp: tmp.write_text(text, encoding="utf-8"))


def check_not_input(outputs: Iterable[Path], inputs: Iterable[Path]) -> None:
    """Refuse to write an output over an input file or into an input folder.

    Parameters
    ----------
    outputs : iterable of pathlib.Path
        Paths about to be written (files or a folder).
    inputs : iterable of pathlib.Path
        Every input file and folder of the command.

    Raises
    ------
    OutputError
        If an output resolves to an input.
    """
    resolved_inputs = {Path(p).resolve() for p in inputs}
    for out in outputs:
        target = Path(out).resolve()
        if target in resolved_inputs:
            raise OutputError(
                "expected an output path that is not an input, found an input "
                "(parashock never writes over its inputs)",
                source=str(out),
            )


def write_files(folder: Path, files: dict[str, Callable[[Path], None]]) -> list[Path]:
    """Write several files into ``folder``: all staged first, then moved in.

    Parameters
    ----------
    folder : pathlib.Path
        Destination folder (created if missing; its parent must exist).
    files : dict
        File name -> function writing that file's complete content to a path.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise OutputError("expected a folder, found a file", source=str(folder))
    parent = folder.parent if str(folder.parent) else Path(".")
    if not parent.is_dir():
        raise OutputError(
            f"expected an existing parent folder, found none at '{parent}'",
            source=str(folder),
        )
    stage = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", suffix=".part", dir=parent))
    try:
        for name, write in files.items():
            write(stage / name)
        folder.mkdir(exist_ok=True)
        written = []
        for name in files:
            os.chmod(stage / name, 0o666 & ~_umask())
            os.replace(stage / name, folder / name)
            written.append(folder / name)
        return written
    finally:
        shutil.rmtree(stage, ignore_errors=True)
