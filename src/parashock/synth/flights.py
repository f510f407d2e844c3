"""Whole flights as loggers on the load record them, with openings whose truth is known.

:func:`simulate_flight` strings the phases of a drop test together, as the specific
force an accelerometer on the load reads (in g, three axes): the ground (1 g, with
handling spikes that can exceed the opening), the ride under the carrier (1 g with
vibration), the free fall (the load's own drag over its weight, near 0 g, with a
deployment bump), line stretch and the opening (the riser force of a record over
the load's weight: ``|f| = F / (m_l g)`` with no load drag), the descent (settling to
1 g, swinging), optionally a cut-away and a second opening, and the landing (a spike,
then 1 g on the ground). The opening's force and the log-clock time of its snatch
are the truth that the import tests compare with.

Two loggers' dialects write a flight:

- :func:`write_sensor_box`: semicolon CSV in Latin-1 with CRLF line ends, a units
  row under the header (some of its units are no pint unit: ``°/1e7``, ``°/10``,
  ``°C/10``, ``mPA``, ``Gauss``), and a clock of epoch seconds ``Time`` plus a
  sample counter ``Fraction`` within the second;
- :func:`write_serial_imu`: tab text with a ``StartTime:`` preamble, the PC's receive
  clock ``Time(s)`` (``HH:MM:SS.fff``, one stamp repeated over a batch of samples),
  the chip's clock ``ChipTime`` (``YYYY-MM-DD HH:MM:SS.fff``, strictly increasing)
  and ``ax(g) ay(g) az(g)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np

from parashock.units import STANDARD_GRAVITY

__all__ = [
    "Flight",
    "simulate_flight",
    "write_sensor_box",
    "write_serial_imu",
    "write_example",
    "LOAD_DRAG_FADE",
]

LOAD_DRAG_FADE = 0.5
"""The load's own drag at line stretch fades with this time constant as the canopy
slows the load. [s]"""


@dataclass
class Flight:
    """A whole flight's specific force and its truth.

    Attributes
    ----------
    time : numpy.ndarray
        Log-clock time of each sample, from 0. [s]
    specific_force : numpy.ndarray
        ``(n, 3)`` specific force on the sensor's axes, noise included. [g]
    truth : numpy.ndarray
        The noiseless magnitude ``|f|``. [g]
    rate : float
        Samples per second. [1/s]
    snatch : list of float
        Log-clock time of each opening's snatch peak (the record's t = 0). [s]
    records : list of TestRecord
        The record behind each opening.
    phases : list of tuple
        ``(name, start, end)`` log-clock times of each phase. [s]
    landing : float or None
        Log-clock time of the landing spike's peak. [s]
    noise : float
        Standard deviation of each axis's noise. [g]
    """

    time: np.ndarray
    specific_force: np.ndarray
    truth: np.ndarray
    rate: float
    snatch: list[float]
    records: list
    phases: list[tuple[str, float, float]] = field(default_factory=list)
    landing: float | None = None
    noise: float = 0.0

    def truth_force(self, k: int = 0):
        """What opening ``k`` puts on the load, on the log's samples from its snatch.

        Returns ``(t, force)``: record time (from the snatch) and ``m_l g |f|`` of
        the noiseless signal, the riser force of the record plus the load's own drag
        (which fades over :data:`LOAD_DRAG_FADE` from its free-fall value): what the
        importer gives for a sheet without ``load_drag_area``. [s], [N]
        """
        t0 = self.snatch[k]
        keep = self.time >= t0 - 1e-9
        m = self.records[k].conditions.suspended_mass
        return self.time[keep] - t0, m * STANDARD_GRAVITY * self.truth[keep]


def _samples(duration: float, rate: float) -> int:
    return max(1, int(round(duration * rate)))


def simulate_flight(
    records,
    *,
    rate: float = 500.0,
    seed: int = 0,
    ground: float = 4.0,
    handling_spikes: int = 3,
    handling_peak: float = 3.0,
    hang: float = 6.0,
    free_fall: float = 2.0,
    descent: float = 12.0,
    between: float = 2.0,
    landing_factor: float = 1.4,
    start_in_free_fall: bool = False,
    noise: float = 0.004,
    terminal_speed: float = 55.0,
    deployment_bump: float = 0.0,
    bias=(0.0, 0.0, 0.0),
) -> Flight:
    """A whole flight with one opening per record.

    Parameters
    ----------
    records : TestRecord or list of TestRecord
        The openings, in flight order; each record's force from its snatch peak
        (t = 0) becomes ``|f| = F / W``. A second record is a second opening after a
        cut-away (``between`` seconds of free fall).
    rate : float, optional
        Samples per second; the record's force is taken at its own samples when
        ``rate`` divides its sample rate (else interpolated). [1/s]
    seed : int, optional
        Seeds the noise, the spikes and the swinging.
    ground, hang, free_fall, descent : float, optional
        Lengths of the phases. [s]
    handling_spikes : int, optional
        Spikes on the ground before the flight, each ``handling_peak`` g at most.
    between : float, optional
        Free fall between a cut-away and the next opening. [s]
    landing_factor : float, optional
        The landing spike's peak over the largest opening peak. [-]
    start_in_free_fall : bool, optional
        The log starts in free fall (no ground, no carrier).
    noise : float, optional
        Standard deviation of each axis's noise. [g]
    terminal_speed : float, optional
        The load's own terminal speed: in free fall from rest it reads its drag over
        its weight, ``(v / v_t)^2`` g with ``v = v_t tanh(g t / v_t)`` (0.13 g after
        2 s at 55 m/s; ``inf`` for a true 0 g). [m/s]
    deployment_bump : float, optional
        A bump of this much (the deployment bag stripping off), 20 ms long, 40 % into
        each free fall. [g]
    bias : sequence of 3 float, optional
        Zero-g offset of each axis, added to what it reads. [g]

    Returns
    -------
    Flight
    """
    if not isinstance(records, list | tuple):
        records = [records]
    rng = np.random.default_rng(seed)
    dt = 1.0 / rate
    pieces: list[np.ndarray] = []
    phases: list[tuple[str, float, float]] = []
    snatch: list[float] = []
    clock = 0.0

    def add(name, values):
        nonlocal clock
        values = np.asarray(values, dtype=float)
        pieces.append(values)
        phases.append((name, clock, clock + values.size * dt))
        clock += values.size * dt

    if not start_in_free_fall:
        n = _samples(ground, rate)
        g = np.ones(n)
        for centre in rng.uniform(0.1, 0.9, handling_spikes) * n:
            width = max(3, int(0.03 * rate))
            k = np.arange(n)
            g += (
                rng.uniform(0.5, 1.0)
                * (handling_peak - 1)
                * np.exp(-0.5 * ((k - centre) / (width / 3)) ** 2)
            )
        add("ground", g)
        n = _samples(hang, rate)
        k = np.arange(n)
        add("carrier", 1.0 + 0.03 * np.sin(2 * np.pi * 18.0 * k * dt))
    peaks = []
    for j, record in enumerate(records):
        fall = free_fall if j == 0 else between
        n = _samples(fall, rate)
        tau = np.arange(n) * dt
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.tanh(STANDARD_GRAVITY * tau / terminal_speed)
        ff = np.nan_to_num(ratio) ** 2  # drag / weight of the load falling from rest
        bump = int(0.4 * n)
        ff[bump : bump + max(2, int(0.02 * rate))] += deployment_bump
        add("free fall" if j == 0 else "cut-away", ff)
        t_rec, f_rec = record.force_trace()
        weight = record.conditions.suspended_mass * STANDARD_GRAVITY
        times = np.arange(0.0, t_rec[-1] + 1e-9, dt)
        # a riser cannot push: the record's negative samples are its load cell's noise
        opening = np.maximum(np.interp(times, t_rec, f_rec), 0.0) / weight
        # the load's own drag goes on under the riser force, fading as the canopy
        # slows the load: |f| = (F + D_load) / W
        opening = opening + ff[-1] * np.exp(-times / LOAD_DRAG_FADE)
        # line stretch: the rise from the free fall to the snatch peak
        rise = ff[-1] + (opening[0] - ff[-1]) * np.arange(1, 7) / 7
        add("line stretch", rise)
        snatch.append(clock)
        add(f"opening {j + 1}", opening)
        peaks.append(float(np.max(opening)))
        n = _samples(descent if j == len(records) - 1 else 0.5 * descent, rate)
        tau = np.arange(1, n + 1) * dt
        period = rng.uniform(2.0, 3.0)
        settle = 1.0 + (opening[-1] - 1.0) * np.exp(-tau / 0.4)
        swing = 0.04 * np.exp(-tau / 4.0) * np.sin(2 * np.pi * tau / period)
        add("descent", settle + swing)
    landing = None
    width = max(5, int(0.04 * rate))
    k = np.arange(4 * width)
    spike = 1.0 + (landing_factor * max(peaks) - 1.0) * np.exp(
        -0.5 * ((k - 2 * width) / (width / 4)) ** 2
    )
    landing = clock + 2 * width * dt
    add("landing", spike)
    add("ground", np.ones(_samples(2.0, rate)))
    truth = np.concatenate(pieces)
    time = np.arange(truth.size) * dt
    # the box tilts as the load swings: the same magnitude on turning axes
    tilt = 0.35 + 0.25 * np.sin(2 * np.pi * time / 7.0)
    turn = 0.2 * np.cos(2 * np.pi * time / 11.0)
    axes = np.column_stack(
        [np.sin(tilt) * np.cos(turn), np.sin(tilt) * np.sin(turn), np.cos(tilt)]
    )
    measured = truth[:, None] * axes + rng.normal(0.0, noise, axes.shape)
    measured = measured + np.asarray(bias, dtype=float)
    return Flight(
        time, measured, truth, rate, snatch, list(records), phases, landing, noise
    )


def write_sensor_box(flight: Flight, path, *, epoch: float = 1608561234.0) -> Path:
    """The flight as a sensor box writes it (semicolon CSV, Latin-1, CRLF, units row).

    The clock is ``Time`` (whole epoch seconds, UTC) and ``Fraction`` (the sample's
    number within that second, 0 to rate - 1); the first sample falls ``epoch``'s
    fraction into its second. Position, heading, temperature, pressure and the
    magnetometer ride along in units of the box's own.

    Parameters
    ----------
    flight : Flight
    path : str or pathlib.Path
        The file to write.
    epoch : float, optional
        Unix time of the first sample. [s]

    Returns
    -------
    pathlib.Path
    """
    path = Path(path)
    rate = int(round(flight.rate))
    n = flight.time.size
    first = int(round((epoch % 1.0) * rate))
    counter = first + np.arange(n)
    whole = int(epoch) + counter // rate
    fraction = counter % rate
    rng = np.random.default_rng(7)
    header = [
        "Time", "Fraction", "Lat", "Lon", "Alt", "Heading", "Temp", "Pressure",
        "AccX", "AccY", "AccZ", "MagX", "MagY", "MagZ",
    ]  # fmt: skip
    units = [
        "s", "", "°/1e7", "°/1e7", "cm", "°/10", "°C/10", "mPA",
        "g", "g", "g", "Gauss", "Gauss", "Gauss",
    ]  # fmt: skip
    lat = np.round(514789000 + np.cumsum(rng.normal(0, 3, n))).astype(np.int64)
    lon = np.round(-1234567 + np.cumsum(rng.normal(0, 3, n))).astype(np.int64)
    alt = np.round(np.linspace(120000, 0, n)).astype(np.int64)
    heading = np.round(1800 + 300 * np.sin(flight.time / 9.0)).astype(np.int64)
    temp = np.full(n, 213)
    pressure = np.round(101325000 - alt * 120).astype(np.int64)
    mag = 0.4 + 0.01 * rng.normal(size=(n, 3))
    acc = flight.specific_force
    lines = [";".join(header), ";".join(units)]
    for i in range(n):
        lines.append(
            f"{whole[i]};{fraction[i]};{lat[i]};{lon[i]};{alt[i]};{heading[i]};{temp[i]};"
            f"{pressure[i]};{acc[i, 0]:.4f};{acc[i, 1]:.4f};{acc[i, 2]:.4f};"
            f"{mag[i, 0]:.3f};{mag[i, 1]:.3f};{mag[i, 2]:.3f}"
        )
    path.write_bytes(("\r\n".join(lines) + "\r\n").encode("latin-1"))
    return path


def write_serial_imu(
    flight: Flight, path, *, start: str = "2020-11-16 12:46:12.268", batch: int = 10
) -> Path:
    """The flight as a serial IMU's PC program writes it (tab text, two clocks).

    ``ChipTime`` is the chip's own clock (ms, strictly increasing); ``Time(s)`` is
    the PC's receive clock, one stamp for each batch of ``batch`` samples, the time
    the batch arrived (a few ms after its last sample).

    Parameters
    ----------
    flight : Flight
    path : str or pathlib.Path
        The file to write.
    start : str, optional
        The date-time of the first sample (``StartTime:``).
    batch : int, optional
        Samples a stamp of the PC's clock covers.

    Returns
    -------
    pathlib.Path
    """
    path = Path(path)
    origin = datetime.fromisoformat(start).replace(tzinfo=UTC)
    n = flight.time.size
    rng = np.random.default_rng(11)
    acc = flight.specific_force
    gyro = rng.normal(0, 2.0, (n, 3))
    angle = np.degrees(np.column_stack([0.3 * np.sin(flight.time / 7.0)] * 3))
    lines = [f"StartTime: {start}"]
    lines.append(
        "\t".join(
            [
                "Time(s)",
                "ChipTime",
                "ax(g)",
                "ay(g)",
                "az(g)",
                "wx(deg/s)",
                "wy(deg/s)",
                "wz(deg/s)",
                "AngleX(deg)",
                "AngleY(deg)",
                "AngleZ(deg)",
                "T(°)",
            ]  # fmt: skip
        )
    )
    for i in range(n):
        chip = origin + timedelta(milliseconds=round(1000 * float(flight.time[i])))
        last = min(n - 1, (i // batch + 1) * batch - 1)
        arrived = origin + timedelta(
            milliseconds=round(1000 * float(flight.time[last])) + 4
        )
        lines.append(
            "\t".join(
                [
                    arrived.strftime("%H:%M:%S.%f")[:-3],
                    chip.strftime("%Y-%m-%d %H:%M:%S.%f")[:-3],
                    f"{acc[i, 0]:.4f}",
                    f"{acc[i, 1]:.4f}",
                    f"{acc[i, 2]:.4f}",
                    f"{gyro[i, 0]:.3f}",
                    f"{gyro[i, 1]:.3f}",
                    f"{gyro[i, 2]:.3f}",
                    f"{angle[i, 0]:.3f}",
                    f"{angle[i, 1]:.3f}",
                    f"{angle[i, 2]:.3f}",
                    "21.30",
                ]
            )
        )
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def write_example(folder) -> list[Path]:
    """The shipped whole-flight example (``datasets/whole-flight``).

    A sensor box's log of one drop (the 28 ft record ``028ft-439lb-225fps-A`` as a
    vertical drop) and a serial IMU's log of a drop with a cut-away and a second
    opening (the same, then ``016ft-150lb-200fps-A``), each with the test sheet of
    its first opening and a ``truth.json`` of the snatch times.
    """
    import json

    from parashock.data import find_dataset
    from parashock.io.record_csv import read_record

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    source = find_dataset("usaf-synthetic")
    main = read_record(source / "028ft-439lb-225fps-A.csv")
    second = read_record(source / "016ft-150lb-200fps-A.csv")
    written = []
    truth = {}
    for name, records, seed, writer in (
        ("sensor-box.csv", [main], 1, write_sensor_box),
        ("serial-imu.txt", [main, second], 2, write_serial_imu),
    ):
        flight = simulate_flight(records, seed=seed)
        written.append(writer(flight, folder / name))
        truth[name] = {
            "snatch [s]": [round(t, 6) for t in flight.snatch],
            "landing [s]": round(flight.landing, 6),
            "records": [r.test_id for r in records],
            "phases": [[p, round(a, 6), round(b, 6)] for p, a, b in flight.phases],
        }
    header = {**main.header, "trajectory_angle": "0 deg"}
    sheet = folder / "drop.toml"
    sheet.write_text("".join(f'{k} = "{v}"\n' for k, v in header.items()), encoding="utf-8")
    (folder / "truth.json").write_text(json.dumps(truth, indent=1) + "\n", encoding="utf-8")
    return [*written, sheet, folder / "truth.json"]


if __name__ == "__main__":  # python -m parashock.synth.flights datasets/whole-flight
    import sys

    for path in write_example(
        sys.argv[1] if len(sys.argv) > 1 else "datasets/whole-flight"
    ):
        print(path)
