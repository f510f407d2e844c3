"""Raw acquisition files written from records, the way loggers and film readers do.

:func:`write_raw_test` turns a record into the three files a test produces: a force
(or acceleration) log whose clock starts before the snatch, with a load-cell offset
and the line-stretch rise to the snatch peak; a film table in frame numbers with two
diameter readings per frame; and a TOML test sheet with the record's header keys.
The import tests read them back (:func:`parashock.ingest.import_test`) and compare
with the record; the shipped raw campaign (``datasets/raw-campaign``) is made by it.

Styles of log (``style``):

- ``comma``: comma-delimited, ``time [s]``, force in N;
- ``tab``: tab-delimited, preamble lines, ``Time (s)``, ``Load (lbf)``;
- ``semicolon``: semicolon-delimited, decimal commas, force in counts, an empty
  trailing column;
- ``xlsx``: a workbook, units in a row of their own under the header;
- ``tdms``: NI TDMS, a waveform channel with ``unit_string`` lbf;
- ``accel``: comma-delimited ``ax(g)``, what an accelerometer on the load reads along
  the riser (specific force, ``F / (m_l g)``: gravity does not show);
- ``accel-kinematic``: the same file holding the load's dv/dt along the path instead
  (``g cos(theta) - F / m_l``, in g), as tracking gives it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from parashock.units import STANDARD_GRAVITY, from_si, to_si

__all__ = ["RawTest", "write_raw_test", "STYLES", "COUNTS_SCALE"]

STYLES = ("comma", "tab", "semicolon", "xlsx", "tdms", "accel", "accel-kinematic")

COUNTS_SCALE = 0.0125
"""Force per count of the ``semicolon`` style's load cell. [lbf]"""

_LINE_STRETCH_SAMPLES = 6
"""Samples of the rise from the offset to the snatch peak."""


@dataclass
class RawTest:
    """The files of one test and what reading them back needs.

    Attributes
    ----------
    log, film, sheet : pathlib.Path
    options : dict
        Keyword arguments of :func:`~parashock.ingest.import_test` for this style.
    pre_trigger : float
        Time on the log's clock of the snatch peak (record t = 0). [s]
    offset : float
        Load-cell offset added to the force. [lbf]
    frame_rate : float
        Frames per second of the film. [1/s]
    """

    log: Path
    film: Path | None
    sheet: Path
    options: dict
    pre_trigger: float
    offset: float
    frame_rate: float


def _sheet_text(header: dict[str, str]) -> str:
    lines = []
    for key, value in header.items():
        escaped = value.replace("\\", "\\\\").replace('"', '\\"')
        lines.append(f'{key} = "{escaped}"')
    return "\n".join(lines) + "\n"


def write_raw_test(
    record,
    folder,
    *,
    style: str = "comma",
    seed: int = 0,
    fps: float | None = None,
    drop_filling_time: bool = False,
) -> RawTest:
    """Write a record's raw files (log, film, sheet) into ``folder``.

    Parameters
    ----------
    record : TestRecord
        A record with force and area samples; its t = 0 is the snatch peak.
    folder : str or pathlib.Path
        Where to write (created if missing).
    style : str, optional
        One of :data:`STYLES`.
    seed : int, optional
        Seeds the pre-trigger length (0.2-0.5 s), the offset and the frame rate.
    fps : float, optional
        Frame rate (default drawn from 24-64 frames/s).
    drop_filling_time : bool, optional
        Leave ``filling_time`` out of the sheet (the film then gives it).

    Returns
    -------
    RawTest
    """
    if style not in STYLES:
        raise ValueError(f"style: expected one of {STYLES}, found {style!r}")
    rng = np.random.default_rng(seed)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    name = record.test_id
    t = record.data["time"].to_numpy()
    force_lbf = from_si(record.data["force"].to_numpy(), "lbf", "force")
    keep = np.isfinite(force_lbf)
    t, force_lbf = t[keep], force_lbf[keep]
    dt = float(np.median(np.diff(t)))
    pre = float(rng.uniform(0.2, 0.5))
    n_pre = int(round(pre / dt))
    pre = n_pre * dt
    offset = float(rng.uniform(0.005, 0.02) * np.max(force_lbf))
    rise = (
        force_lbf[0] * np.arange(1, _LINE_STRETCH_SAMPLES + 1) / (_LINE_STRETCH_SAMPLES + 1)
    )
    before = np.zeros(n_pre)
    before[n_pre - _LINE_STRETCH_SAMPLES :] = rise
    clock = np.r_[np.arange(n_pre) * dt, pre + t]
    force = np.r_[before, force_lbf] + offset
    header = dict(record.header)
    if drop_filling_time:
        header.pop("filling_time", None)
    sheet = folder / f"{name}.toml"
    sheet.write_text(_sheet_text(header), encoding="utf-8")
    log, options = _write_log(style, folder / name, clock, force, record, offset)
    fps = float(fps if fps is not None else round(rng.uniform(24, 64), 2))
    film = folder / f"{name}-film.csv"
    frame_zero = _write_film(record, film, fps, pre)
    options.update(
        frame_rate=f"{fps!r} fps", frame_zero=frame_zero, tare=not style.startswith("accel")
    )
    return RawTest(log, film, sheet, options, pre, offset, fps)


def _write_log(style, stem: Path, clock, force_lbf, record, offset):
    if style == "comma":
        path = stem.with_suffix(".csv")
        newton = to_si(force_lbf, "lbf", "force")
        _write_rows(path, ["time [s]", "force [N]"], [clock, newton], ",", ".")
        return path, {}
    if style == "tab":
        path = stem.with_suffix(".txt")
        preamble = ["StartTime: 2020-11-16 12:46:12.268", "Channels: 1", "Logger: DAQ-4"]
        _write_rows(
            path, ["Time (s)", "Load (lbf)"], [clock, force_lbf], "\t", ".", preamble
        )
        return path, {}
    if style == "semicolon":
        path = stem.with_suffix(".csv")
        counts = np.round(force_lbf / COUNTS_SCALE)
        _write_rows(
            path, ["Zeit [s]", "Kraft [counts]", ""], [clock, counts, None], ";", ","
        )
        return path, {
            "time_column": "Zeit",
            "force_column": "Kraft",
            "force_scale": f"{COUNTS_SCALE} lbf",
        }
    if style == "xlsx":
        import pandas as pd

        path = stem.with_suffix(".xlsx")
        frame = pd.DataFrame({"Time": ["[s]", *clock], "Force": ["[lbf]", *force_lbf]})
        frame.to_excel(path, index=False, sheet_name="Run 1")
        return path, {}
    if style == "tdms":
        from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter

        path = stem.with_suffix(".tdms")
        dt = float(clock[1] - clock[0])
        channel = ChannelObject(
            "Loads",
            "Riser",
            force_lbf,
            properties={"unit_string": "lbf", "wf_increment": dt, "wf_start_offset": 0.0},
        )
        with TdmsWriter(path) as writer:
            writer.write_segment([RootObject(), GroupObject("Loads"), channel])
        return path, {"force_column": "Loads/Riser"}
    path = stem.with_suffix(".csv")
    c = record.conditions
    force_n = to_si(force_lbf - offset, "lbf", "force")
    if c.load_drag_area:
        raise ValueError("the accel styles write loads without drag (load_drag_area)")
    if style == "accel":
        reading = force_n / c.suspended_mass / STANDARD_GRAVITY
        _write_rows(path, ["t [s]", "ax(g)"], [clock, reading], ",", ".")
        return path, {"acceleration_column": "ax"}
    g_cos = STANDARD_GRAVITY * math.cos(c.trajectory_angle)
    acceleration = (g_cos - force_n / c.suspended_mass) / STANDARD_GRAVITY
    _write_rows(path, ["t [s]", "ax(g)"], [clock, acceleration], ",", ".")
    return path, {"acceleration_column": "ax", "acceleration_kind": "kinematic"}


def _write_rows(path, labels, columns, delimiter, decimal, preamble=()):
    rows = [repr(float(v)) for v in columns[0]]
    cells = [rows]
    for column in columns[1:]:
        if column is None:
            cells.append([""] * len(rows))
        else:
            cells.append([f"{v:.10g}" for v in column])
    with path.open("w", encoding="utf-8") as out:
        for line in preamble:
            out.write(line + "\n")
        out.write(delimiter.join(labels) + "\n")
        for row in zip(*cells, strict=True):
            text = delimiter.join(row)
            if decimal == ",":
                text = text.replace(".", ",")
            out.write(text + "\n")


def _write_film(record, path: Path, fps: float, pre: float) -> int:
    """Film frames at ``fps``, two diameter readings in inches; returns frame zero."""
    t_area, area = record.area_trace()
    frame_zero = 1000
    first = math.ceil((pre + t_area[0]) * fps) + frame_zero
    last = math.floor((pre + t_area[-1]) * fps) + frame_zero
    frames = np.arange(first, last + 1)
    tau = (frames - frame_zero) / fps - pre
    truth = np.interp(tau, t_area, area)
    diameter = from_si(np.sqrt(4 * truth / np.pi), "in", "length")
    skew = 0.03 * np.sin(frames)  # the canopy is not round: readings across two axes
    with path.open("w", encoding="utf-8") as out:
        out.write("frame,projected_diameter_1 [in],projected_diameter_2 [in]\n")
        for n, d, e in zip(frames, diameter, skew, strict=True):
            out.write(f"{n},{float(d * (1 + e))!r},{float(d * (1 - e))!r}\n")
    return frame_zero


#: The shipped raw campaign: three tests, each in another logger's format.
CAMPAIGN = {
    "028ft-439lb-225fps-A": "tab",
    "028ft-439lb-225fps-B": "semicolon",
    "028ft-200lb-225fps-A": "tdms",
}


def write_campaign(folder, dataset=None) -> Path:
    """Write the raw files of :data:`CAMPAIGN` and their manifest ``tests.csv``.

    Parameters
    ----------
    folder : str or pathlib.Path
        Where to write (``datasets/raw-campaign`` for the shipped one).
    dataset : str or pathlib.Path, optional
        The records' folder (default: the shipped ``usaf-synthetic``).

    Returns
    -------
    pathlib.Path
        The manifest.
    """
    from parashock.data import find_dataset
    from parashock.io.record_csv import read_record

    folder = Path(folder)
    source = Path(dataset) if dataset is not None else find_dataset("usaf-synthetic")
    options = ("frame_rate", "frame_zero", "force_column", "force_scale", "time_column")
    rows = ["log,film,conditions,tare," + ",".join(options)]
    for seed, (test_id, style) in enumerate(CAMPAIGN.items()):
        record = read_record(source / f"{test_id}.csv")
        raw = write_raw_test(record, folder, style=style, seed=seed)
        cells = [raw.log.name, raw.film.name, raw.sheet.name, "true"]
        cells += [str(raw.options.get(k, "")) for k in options]
        rows.append(",".join(cells))
    manifest = folder / "tests.csv"
    manifest.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return manifest


if __name__ == "__main__":  # python -m parashock.synth.rawlogs datasets/raw-campaign
    import sys

    print(write_campaign(sys.argv[1] if len(sys.argv) > 1 else "datasets/raw-campaign"))
