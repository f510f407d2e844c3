"""Outputs written whole or not at all, and never over an input.

Every file parashock writes goes to a temporary file in the destination's folder
first and is renamed into place only when complete (``os.replace`` is atomic on one
file system). A set of files for one folder is staged completely before the first
one is moved in.

:func:`watch_outputs` lets a caller (the command line) hear of every run's outputs
once they are in place: the files given one by one, and each folder with the files
moved into it; writes nested inside a writer (a writer that itself writes whole or
not at all, to its temporary path) are not reported.
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path

from parashock.exceptions import OutputError
from parashock.interrupts import check as check_interrupt

__all__ = [
    "commit_outputs",
    "watch_outputs",
    "atomic_write_text",
    "atomic_write",
    "write_files",
    "check_not_input",
]


_WATCHERS: contextvars.ContextVar[tuple] = contextvars.ContextVar("watchers", default=())
_DEPTH: contextvars.ContextVar[int] = contextvars.ContextVar("depth", default=0)


@contextlib.contextmanager
def watch_outputs(report: Callable[[list[Path], dict[Path, list[Path]]], None]):
    """Call ``report(files, folders)`` after every run of outputs written here.

    Parameters
    ----------
    report : callable
        Called once a run's outputs are all in place, with the files written one by
        one and ``{folder: files moved into it}``.
    """
    token = _WATCHERS.set((*_WATCHERS.get(), report))
    try:
        yield
    finally:
        _WATCHERS.reset(token)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _checked_parent(path: Path) -> Path:
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise OutputError(
            f"expected an existing folder for the output, found none at '{parent}'",
            source=str(path),
        )
    return parent


def commit_outputs(
    files: dict[Path, Callable[[Path], None]] | None = None,
    folders: dict[Path, dict[str, Callable[[Path], None]]] | None = None,
) -> list[Path]:
    """Write every output of a run, all staged first, then moved in together.

    Each file is written to a temporary path beside its destination (with the
    destination's suffix, for writers that go by it), each folder's files to a
    temporary folder beside it; only when every writer has succeeded are they
    renamed into place (``os.replace``, atomic per file). A failing writer leaves
    nothing of the run behind.

    Parameters
    ----------
    files : dict, optional
        Destination file -> function writing its complete content to a path.
    folders : dict, optional
        Destination folder (created if missing; its parent must exist) ->
        ``{file name: writer}``.

    Returns
    -------
    list of pathlib.Path
        Every file written.
    """
    files = {Path(k): v for k, v in (files or {}).items()}
    folders = {Path(k): v for k, v in (folders or {}).items()}
    staged: list[tuple[Path, Path]] = []
    stages: list[Path] = []
    depth = _DEPTH.set(_DEPTH.get() + 1)
    try:
        for path, write in files.items():
            if path.is_dir():
                raise OutputError("expected a file, found a folder", source=str(path))
            parent = _checked_parent(path)
            fd, name = tempfile.mkstemp(
                prefix=f".{path.name}.", suffix=f".part{path.suffix}", dir=parent
            )
            os.close(fd)
            staged.append((Path(name), path))
            write(Path(name))
        for folder, writers in folders.items():
            if folder.exists() and not folder.is_dir():
                raise OutputError("expected a folder, found a file", source=str(folder))
            parent = _checked_parent(folder)
            stage = Path(
                tempfile.mkdtemp(prefix=f".{folder.name}.", suffix=".part", dir=parent)
            )
            stages.append(stage)
            for name, write in writers.items():
                write(stage / name)
                staged.append((stage / name, folder / name))
        check_interrupt()  # a Ctrl-C dropped on its way (interrupts.py): none lands
        mode = 0o666 & ~_umask()  # mkstemp makes 0600; outputs get the usual mode
        for folder in folders:
            folder.mkdir(exist_ok=True)
        for tmp, path in staged:
            os.chmod(tmp, mode)
            os.replace(tmp, path)
        written = [path for _, path in staged]
        if depth.old_value in (0, contextvars.Token.MISSING):  # not inside a writer
            into = {f: [p for p in written if p.parent == f] for f in folders}
            for report in _WATCHERS.get():
                report([p for p in written if p in files], into)
        return written
    finally:
        _DEPTH.reset(depth)
        for tmp, _ in staged:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
        for stage in stages:
            shutil.rmtree(stage, ignore_errors=True)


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
    return commit_outputs({Path(path): write})[0]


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
    return commit_outputs(folders={Path(folder): files})
