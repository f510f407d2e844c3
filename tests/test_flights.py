"""Whole-flight logs: openings found, timed from their own snatch, cropped, and the
force of an accelerometer read as the specific force it is.

The flights are made by the package's generator (parashock.synth.flights) from
shipped records whose snatch peak is their first sample: the ground with handling
spikes, the ride under the carrier at 1 g, a free fall, the opening (the record's
force over the load's weight), a swinging descent that settles to 1 g and a landing
spike 1.4 times the opening's peak. The truth (the log-clock time of each snatch, the
noiseless force) is the generator's, independent of the importer's detection. The
logs are written in two loggers' dialects: a sensor box (semicolon CSV in Latin-1
with CRLF, a units row with units of the box's own, epoch seconds plus a counter) and
a serial IMU (tab text, a preamble, a PC receive clock that repeats its stamps and a
strictly increasing chip clock).
"""

import math
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import parashock as ps
from parashock import exceptions as exc
from parashock.cli import main
from parashock.data import find_dataset
from parashock.ingest import import_events, import_test, scan_log
from parashock.ingest.events import MAX_FILLING_TIMES, PRE_TRIGGER_MARGIN
from parashock.synth.flights import simulate_flight, write_sensor_box, write_serial_imu
from parashock.units import STANDARD_GRAVITY

pytestmark = pytest.mark.xdist_group("flights")

AXES_BOX = "AccX,AccY,AccZ"
AXES_IMU = "ax,ay,az"


def _record(name):
    return ps.read_record(find_dataset("usaf-synthetic") / f"{name}.csv")


@pytest.fixture(scope="module")
def records():
    # a 28 ft canopy (11 g peak, a long dip after the snatch) and a 16 ft one (17 g)
    return _record("028ft-439lb-225fps-A"), _record("016ft-150lb-200fps-A")


def _sheet(folder: Path, record, **changes) -> Path:
    header = {**record.header, "trajectory_angle": "0 deg", **changes}  # a vertical drop
    path = folder / f"{record.test_id}.toml"
    path.write_text("".join(f'{k} = "{v}"\n' for k, v in header.items()), encoding="utf-8")
    return path


def _tolerance(flight) -> float:
    """|f| of three axes with independent noise sigma, written to 4 decimals: within
    5 sqrt(3) sigma + 2e-4 g of the noiseless magnitude. [g]"""
    return 5 * math.sqrt(3) * flight.noise + 2e-4


def _check_against_truth(result, flight, k=0):
    record = result.record
    t, f = record.force_trace()
    t_true, f_true = flight.truth_force(k)
    weight = record.conditions.suspended_mass * STANDARD_GRAVITY
    dt = 1.0 / flight.rate
    # time zero on the true snatch (the generator's, to the sample)
    assert abs(result.time_zero - flight.snatch[k]) <= 0.5 * dt
    np.testing.assert_allclose(t, t_true[: t.size], rtol=0, atol=1e-6)
    # the force: specific force times the mass, never 1 g too high on a vertical drop
    assert np.max(np.abs(f - f_true[: t.size])) <= _tolerance(flight) * weight
    # the crop: at least 3 filling times, settled, before the landing and never the
    # rest of the flight
    tf = record.conditions.filling_time
    assert t[-1] >= 3 * tf
    assert t[-1] <= MAX_FILLING_TIMES * tf
    assert flight.snatch[k] + t[-1] < (flight.landing - 1.0)
    if k + 1 < len(flight.snatch):
        assert flight.snatch[k] + t[-1] < flight.snatch[k + 1]
    assert result.event.settled
    # the margin before line stretch, and the 6 samples of the rise to the snatch
    assert 0 < result.pre_trigger_rows <= PRE_TRIGGER_MARGIN * flight.rate + 7


# ------------------------------------------------------------------------ dialects


@pytest.fixture(scope="module")
def box(records, tmp_path_factory):
    folder = tmp_path_factory.mktemp("box")
    flight = simulate_flight(records[0], seed=1)
    return flight, write_sensor_box(flight, folder / "box.csv"), _sheet(folder, records[0])


@pytest.fixture(scope="module")
def imu(records, tmp_path_factory):
    folder = tmp_path_factory.mktemp("imu")
    flight = simulate_flight(list(records), seed=2)
    return flight, write_serial_imu(flight, folder / "imu.txt"), _sheet(folder, records[0])


def test_sensor_box_log_imports_as_it_is(box):
    flight, log, sheet = box
    raw = log.read_bytes()
    assert b"\r\n" in raw and "°/1e7".encode("latin-1") in raw  # the dialect
    with pytest.warns(
        exc.DataWarning, match=r"'Pressure' \[mPA\] \(units row \(line 2\)\)"
    ):
        result = import_test(
            log, conditions=sheet, acceleration_column=AXES_BOX, details=True
        )
    assert result.log.clock.name.startswith("'Time' + 'Fraction' at 500")
    assert result.log.clock.epoch == pytest.approx(1608561234.0)
    _check_against_truth(result, flight)
    header = result.record.header
    assert "2020-12-21 14:34:06.012 UTC" in header["time_zero"]  # ms, not 1.60856e+09
    assert "specific force" in header["notes"] and "1 of 1" in header["event"]


def test_serial_imu_log_takes_the_chip_clock(imu):
    flight, log, _ = imu
    sheet = _sheet(log.parent, flight.records[1])  # the second opening's load
    result = import_test(
        log, conditions=sheet, acceleration_column=AXES_IMU, event=2, details=True
    )
    assert result.log.clock.name == "'ChipTime'"
    assert any("took the clock 'ChipTime'" in n and "'Time'" in n for n in result.notices)
    _check_against_truth(result, flight, k=1)
    assert result.record.header["event"].startswith("2 of 2")


def test_the_pc_clock_alone_is_refused_with_a_pointer(imu):
    _, log, sheet = imu
    with pytest.raises(exc.TableError, match="--time-column.*--counter-column"):
        import_test(log, conditions=sheet, acceleration_column=AXES_IMU, time_column="Time")


def test_a_counter_column_by_name(box, tmp_path):
    flight, log, sheet = box
    text = log.read_bytes().decode("latin-1").replace("Time;Fraction;", "Sec;Sub;", 1)
    renamed = tmp_path / "renamed.csv"
    renamed.write_bytes(text.encode("latin-1"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", exc.DataWarning)
        with pytest.raises(exc.MissingFieldError, match="time column"):
            import_test(renamed, conditions=sheet, acceleration_column=AXES_BOX)
        result = import_test(
            renamed,
            conditions=sheet,
            acceleration_column=AXES_BOX,
            time_column="Sec",
            counter_column="Sub",
            details=True,
        )
    _check_against_truth(result, flight)


def test_a_unit_the_import_needs_names_the_units_row(box, tmp_path):
    _, log, sheet = box
    text = log.read_bytes().decode("latin-1").replace(";g;g;g;", ";g;mG/7;g;", 1)
    bad = tmp_path / "bad.csv"
    bad.write_bytes(text.encode("latin-1"))
    with pytest.raises(exc.UnitError, match=r"'mG/7' \(from the units row \(line 2\)\)"):
        import_test(bad, conditions=sheet, acceleration_column=AXES_BOX)


# ------------------------------------------------------------------ the detection


def test_two_openings_are_listed_chosen_and_all_imported(imu, tmp_path, capsys):
    flight, log, sheet = imu
    with pytest.raises(exc.EventChoiceError) as info:
        import_test(log, conditions=sheet, acceleration_column=AXES_IMU)
    assert "found 2" in str(info.value) and info.value.table.count("\n") == 2
    results = import_events(log, sheet, acceleration_column=AXES_IMU)
    assert [r.record.test_id for r in results] == [
        "028ft-439lb-225fps-A-1",
        "028ft-439lb-225fps-A-2",
    ]
    _check_against_truth(results[0], flight, 0)
    # the second opening carries another load than the sheet's: its time zero only
    assert abs(results[1].time_zero - flight.snatch[1]) <= 0.5 / flight.rate
    # the command line: exit 2 with the table and nothing written; --list-events
    # writes nothing; --event all writes both records and the figure
    out = tmp_path / "r.csv"
    base = ["import", "--force", str(log), "--conditions", str(sheet),
            "--acceleration-column", AXES_IMU]  # fmt: skip
    assert main([*base, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "time zero (log clock)" in err and "--event N" in err.splitlines()[-1]
    assert not out.exists()
    assert main([*base, "--list-events"]) == 0
    assert "12:46:24.280" in capsys.readouterr().out
    assert list(tmp_path.iterdir()) == []
    folder, figure = tmp_path / "events", tmp_path / "log.png"
    assert main([*base, "--event", "all", "--out", str(folder), "--plot", str(figure)]) == 0
    assert sorted(p.name for p in folder.iterdir()) == [
        "028ft-439lb-225fps-A-1.csv",
        "028ft-439lb-225fps-A-2.csv",
    ]
    assert figure.read_bytes()[:4] == b"\x89PNG"
    assert ps.read_record(folder / "028ft-439lb-225fps-A-2.csv") == results[1].record


def test_window_crops_before_the_detection(imu):
    flight, log, sheet = imu
    for window in ((15.0, 30.0), ("12:46:27", "12:46:42")):  # seconds, clock readings
        result = import_test(
            log, conditions=sheet, acceleration_column=AXES_IMU, window=window, details=True
        )
        assert abs(result.time_zero - flight.snatch[1]) <= 0.5 / flight.rate
    with pytest.raises(exc.TableError, match="found none in 5.000 s"):
        import_test(log, conditions=sheet, acceleration_column=AXES_IMU, window=(0, 5))


def test_landing_and_handling_spikes_larger_than_the_opening_are_not_openings(
    records, tmp_path
):
    # the 28 ft opening peaks at 11 g; the handling spikes reach 14 g, the landing 15 g
    flight = simulate_flight(records[0], seed=5, handling_peak=14.0, handling_spikes=4)
    assert flight.truth[: int(4 * flight.rate)].max() > 11.1
    log = write_serial_imu(flight, tmp_path / "spiky.txt")
    result = import_test(
        log, conditions=_sheet(tmp_path, records[0]), acceleration_column=AXES_IMU,
        details=True,
    )  # fmt: skip
    assert len(result.log.events) == 1
    _check_against_truth(result, flight)


def test_a_log_that_starts_in_free_fall(records, tmp_path):
    flight = simulate_flight(records[1], seed=6, start_in_free_fall=True, free_fall=1.5)
    log = write_serial_imu(flight, tmp_path / "falling.txt")
    result = import_test(
        log, conditions=_sheet(tmp_path, records[1]), acceleration_column=AXES_IMU,
        details=True,
    )  # fmt: skip
    _check_against_truth(result, flight)


def test_a_log_with_no_opening_says_what_it_found(records, tmp_path):
    flight = simulate_flight(records[0], seed=7)
    keep = flight.time < 9.0  # the ground and the carrier only
    flight.time, flight.specific_force = flight.time[keep], flight.specific_force[keep]
    log = write_serial_imu(flight, tmp_path / "ground.txt")
    with pytest.raises(exc.TableError, match=r"found none in 8.99\d s of log: \|f\| runs"):
        import_test(
            log, conditions=_sheet(tmp_path, records[0]), acceleration_column=AXES_IMU
        )


# ----------------------------------------------------------- kinds of acceleration


def test_specific_force_does_not_depend_on_the_trajectory_angle(box, records, tmp_path):
    flight, log, _ = box
    forces = {}
    for angle in ("0 deg", "60 deg", "90 deg"):
        sheet = _sheet(tmp_path, records[0], trajectory_angle=angle)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", exc.DataWarning)
            forces[angle] = import_test(
                log, conditions=sheet, acceleration_column=AXES_BOX
            ).force_trace()[1]
            if angle != "90 deg":
                continue
            kinematic = import_test(
                log,
                conditions=sheet,
                acceleration_column=AXES_BOX,
                acceleration_kind="kinematic",
            ).force_trace()[1]
    np.testing.assert_array_equal(forces["0 deg"], forces["60 deg"])
    np.testing.assert_array_equal(forces["0 deg"], forces["90 deg"])
    # read as a dv/dt on a horizontal path, the magnitude is a deceleration: the
    # same force; on a vertical one the kinematic reading adds m_l g (the old error)
    np.testing.assert_allclose(kinematic, forces["90 deg"], rtol=1e-12)


def test_tare_of_an_accelerometer_comes_from_a_free_fall_only(records, tmp_path):
    bias = (0.03, -0.02, 0.05)  # zero-g offsets [g]
    flight = simulate_flight(records[1], seed=8, fall_drag=0.0, bias=bias)
    log = write_serial_imu(flight, tmp_path / "biased.txt")
    sheet = _sheet(tmp_path, records[1])
    tared = import_test(
        log, conditions=sheet, acceleration_column=AXES_IMU, tare=True, details=True
    )
    offsets = [
        float(x) for x in re.findall(r"([-+]\d\.\d+) g", tared.record.header["tare"])
    ]
    assert len(offsets) >= 3
    offsets = offsets[:3]
    # the mean of 250 samples with sigma 0.004 g: within 5 sigma / sqrt(250) = 1.3e-3 g
    np.testing.assert_allclose(offsets, bias, atol=1.3e-3)
    _check_against_truth(tared, flight)
    # hanging still under the carrier and then the opening, no free fall: refused
    hanging = simulate_flight(records[1], seed=9, free_fall=0.0)
    log = write_serial_imu(hanging, tmp_path / "hanging.txt")
    with pytest.raises(exc.TableError, match="only a free fall gives"):
        import_test(log, conditions=sheet, acceleration_column=AXES_IMU, tare=True)


# --------------------------------------------------------------- force columns


def test_force_words_inside_a_column_name(tmp_path):
    sheet = Path(__file__).parent / "data" / "raw" / "fixture.toml"
    rows = "\n".join(
        f"{0.01 * k:.2f},{f}"
        for k, f in enumerate([0, 0, 0, 0, 5, 10, 8, 4, 6, 12, 20, 15])
    )
    log = tmp_path / "riser.csv"
    log.write_text(f"t [s],Riser load [lbf]\n{rows}\n")
    record = import_test(log, conditions=sheet)
    assert record.force_trace()[1][0] == pytest.approx(10 * 4.4482216152605)
    two = tmp_path / "two.csv"
    two.write_text("t [s],Riser load [lbf],Zugkraft [lbf]\n" + rows.replace(",", ",1,", 0))
    two.write_text(
        "t [s],Riser load [lbf],Zugkraft [lbf]\n"
        + "\n".join(f"{r},{r.split(',')[1]}" for r in rows.splitlines())
        + "\n"
    )
    with pytest.raises(exc.InputError, match="'Riser load', 'Zugkraft': take one with"):
        import_test(two, conditions=sheet)


def test_scan_log_lists_what_the_table_prints(box):
    _, log, sheet = box
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", exc.DataWarning)
        scanned = scan_log(log, sheet, acceleration_column=AXES_BOX)
    assert len(scanned.events) == 1
    text = scanned.table_text()
    assert "12.012 s (2020-12-21 14:34:06.012 UTC)" in text
    e = scanned.events[0]
    assert e.peak_factor == pytest.approx(e.peak / scanned.weight)


def test_a_ten_minute_log_with_a_two_second_fall(records):
    # 288,000 samples of which the free fall is 0.35 %: the floor is the fall's level
    from parashock.ingest import find_events

    flight = simulate_flight(records[0], seed=10, ground=120.0, hang=300.0, descent=150.0)
    m = records[0].conditions.suspended_mass
    force = m * STANDARD_GRAVITY * np.linalg.norm(flight.specific_force, axis=1)
    events = find_events(
        flight.time, force, m * STANDARD_GRAVITY,
        filling_time=records[0].conditions.filling_time,
    )  # fmt: skip
    assert len(events) == 1
    assert abs(events[0].time_zero - flight.snatch[0]) <= 0.5 / flight.rate
    assert events[0].end_time < flight.landing - 100.0


def test_line_stretch_time_zero_and_a_set_duration(box):
    flight, log, sheet = box
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", exc.DataWarning)
        line = import_test(
            log, conditions=sheet, acceleration_column=AXES_BOX, time_zero="line-stretch",
            duration="2 s", details=True,
        )  # fmt: skip
    # the generator's rise to the snatch: 6 samples from the fall's level to the
    # peak, of which the first at or above 10 % of the rise is the first one
    dt = 1.0 / flight.rate
    assert line.time_zero == pytest.approx(flight.snatch[0] - 6 * dt, abs=0.5 * dt)
    t = line.record.force_trace()[0]
    assert t[-1] == pytest.approx(2.0 + 6 * dt, abs=dt)


def test_a_load_cell_flight_with_a_slack_riser(records, tmp_path):
    # a load cell in the riser reads its offset while the riser is slack (under the
    # carrier, in free fall, after the landing): the same detection, and --tare
    # takes the offset from just before line stretch
    flight = simulate_flight(records[1], seed=12)
    weight = records[1].conditions.suspended_mass * STANDARD_GRAVITY
    slack = np.ones(flight.time.size, dtype=bool)
    for name, a, b in flight.phases:
        if name.startswith(("opening", "descent", "line stretch")):
            slack[(flight.time >= a - 1e-9) & (flight.time < b - 1e-9)] = False
    offset = 37.5  # [N]
    newton = np.where(slack, 0.0, flight.truth * weight) + offset
    log = tmp_path / "loadcell.csv"
    log.write_text(
        "time [s],Riser load [N]\n"
        + "\n".join(f"{t:.3f},{f:.6f}" for t, f in zip(flight.time, newton, strict=True))
        + "\n"
    )
    result = import_test(
        log, conditions=_sheet(tmp_path, records[1]), tare=True, details=True
    )
    assert result.tare_offset == pytest.approx(offset, abs=1e-5)
    t, f = result.record.force_trace()
    t_true, f_true = flight.truth_force(0)
    assert abs(result.time_zero - flight.snatch[0]) <= 0.5 / flight.rate
    np.testing.assert_allclose(f, f_true[: f.size], rtol=0, atol=1e-5)  # to 6 decimals


def test_the_command_line_says_no_opening_in_one_line(records, tmp_path, capsys):
    flight = simulate_flight(records[0], seed=7)
    keep = flight.time < 9.0
    flight.time, flight.specific_force = flight.time[keep], flight.specific_force[keep]
    log = write_serial_imu(flight, tmp_path / "ground.txt")
    sheet = _sheet(tmp_path, records[0])
    argv = ["import", "--force", str(log), "--conditions", str(sheet),
            "--acceleration-column", AXES_IMU]  # fmt: skip
    for extra in (["--list-events"], ["--out", str(tmp_path / "r.csv")]):
        assert main([*argv, *extra]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "expected an opening" in err[0]
    assert not (tmp_path / "r.csv").exists()


def test_a_manifest_row_names_its_event(imu, tmp_path):
    _, log, sheet = imu
    manifest = tmp_path / "tests.csv"
    manifest.write_text(
        f'log,conditions,acceleration_column,event\n{log},{sheet},"{AXES_IMU}",1\n'
    )
    with pytest.warns(exc.DataWarning, match="took the clock 'ChipTime'"):
        records, failures = ps.import_campaign(manifest)
    assert not failures and records[0].test_id == "028ft-439lb-225fps-A"
    assert records[0].header["event"].startswith("1 of 2")
