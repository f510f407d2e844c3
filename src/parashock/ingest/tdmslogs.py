"""NI TDMS files read as raw log tables.

Owns the TDMS reader (:func:`read_tdms`): one column per channel, ``GROUP/CHANNEL``,
with the unit of its ``unit_string`` property and the time of its waveform
properties; npTDMS's own complaints about a damaged file silenced, one named error
instead.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from parashock.exceptions import FileFormatError, InputError, TableError
from parashock.ingest.rawtables import RawColumn, RawTable, check_finite

__all__ = ["read_tdms"]


def read_tdms(path: Path) -> RawTable:
    """An NI TDMS file as a table, one column per channel of the first length."""
    from nptdms import TdmsFile

    source = str(path)
    try:
        with _quiet_nptdms():
            return _tdms_table(TdmsFile.read(path), source)
    except InputError:
        raise
    except Exception as exc:  # npTDMS raises ValueError, KeyError... on a broken file
        raise FileFormatError(
            "expected an NI TDMS file, found one it cannot read "
            f"({exc.__class__.__name__})",
            source=source,
        ) from None


def _quiet_nptdms():
    """The npTDMS log silenced while it reads.

    It logs its complaints about a damaged file to stderr; the one named error here
    says it instead.
    """
    import contextlib
    import logging

    @contextlib.contextmanager
    def quiet():
        names = ["nptdms", "nptdms.reader", "nptdms.tdms", "nptdms.tdms_segment"]
        names += [n for n in logging.root.manager.loggerDict if n.startswith("nptdms")]
        loggers = [logging.getLogger(n) for n in dict.fromkeys(names)]
        before = [(x.disabled, x.level) for x in loggers]
        for logger in loggers:
            logger.disabled = True
            logger.setLevel(logging.CRITICAL + 1)
        try:
            yield
        finally:
            for logger, (disabled, level) in zip(loggers, before, strict=True):
                logger.disabled, logger.level = disabled, level

    return quiet()


def _tdms_table(tdms, source: str) -> RawTable:
    columns: dict[str, RawColumn] = {}
    time = None
    length = None
    for group in tdms.groups():
        for channel in group.channels():
            data = np.asarray(channel[:], dtype=float)
            if length is None:
                length = data.size
            if data.size != length:
                continue  # channels at another rate: not this table's
            unit = channel.properties.get("unit_string") or None
            name = f"{group.name}/{channel.name}"
            check_finite(data, name, np.arange(1, data.size + 1), source)
            columns[name] = RawColumn(name, unit, data, "channel properties")
            if time is None and "wf_increment" in channel.properties:
                with np.errstate(all="ignore"):
                    time = np.asarray(channel.time_track(), dtype=float)
                if not np.isfinite(time).all():
                    raise TableError(
                        "expected a finite time base (wf_increment, wf_start_offset), "
                        f"found {channel.properties.get('wf_increment')!r}, "
                        f"{channel.properties.get('wf_start_offset')!r}",
                        source=source,
                        field=name,
                    )
    if not columns:
        raise TableError("expected channels of samples, found none", source=source)
    return RawTable(source, columns, np.arange(1, length + 1), {}, "sample", time)
