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
    folder = "usaf-realistic" if name.endswith(("RA", "RB")) else "usaf-synthetic"
    return ps.read_record(find_dataset(folder) / f"{name}.csv")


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


def _imported(flight, record, path):
    """The flight written as a serial IMU's log at ``path``, imported with the sheet of
    ``record`` (as a vertical drop)."""
    log = write_serial_imu(flight, path)
    sheet = _sheet(path.parent, record)
    return import_test(log, conditions=sheet, acceleration_column=AXES_IMU, details=True)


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
    captured = capsys.readouterr()
    assert "time zero (log clock)" in captured.out  # the table, on stdout
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and "--event N" in err[0]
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
    result = _imported(flight, records[0], tmp_path / "spiky.txt")
    assert len(result.log.events) == 1
    _check_against_truth(result, flight)


def test_a_log_that_starts_in_free_fall(records, tmp_path):
    flight = simulate_flight(records[1], seed=6, start_in_free_fall=True, free_fall=1.5)
    result = _imported(flight, records[1], tmp_path / "falling.txt")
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
    flight = simulate_flight(records[1], seed=8, bias=bias)
    log = write_serial_imu(flight, tmp_path / "biased.txt")
    sheet = _sheet(tmp_path, records[1])
    tared = import_test(
        log, conditions=sheet, acceleration_column=AXES_IMU, tare=True, details=True
    )
    found = re.findall(r"([-+]\d\.\d+) g", tared.record.header["tare"])
    offsets = [float(x) for x in found[:3]]
    # the first 0.3 s of the fall from rest: 150 samples of sigma 0.004 g (5 sigma /
    # sqrt(150) = 1.6e-3 g) and the load's drag there, (g t / v_t)^2 averaged, 1e-3 g
    np.testing.assert_allclose(offsets, bias, atol=2.6e-3)
    _check_against_truth(tared, flight)
    # without --tare the bias shows: the force is off by up to |bias| m_l g
    plain = import_test(log, conditions=sheet, acceleration_column=AXES_IMU, details=True)
    weight = records[1].conditions.suspended_mass * STANDARD_GRAVITY
    t_true, f_true = flight.truth_force(0)
    f = plain.record.force_trace()[1]
    assert np.max(np.abs(f - f_true[: f.size])) > 0.02 * weight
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
    flight = box[0]
    # the peak of the noiseless truth over the event, to the sensor's noise
    t, f = flight.truth_force(0)
    assert e.peak == pytest.approx(float(np.max(f[t <= e.duration])), rel=0.01)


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


# ------------------------------------------------ hand-written fixtures, per dialect

RAW = Path(__file__).parent / "data" / "raw"


@pytest.mark.parametrize(
    ("name", "axes", "clock"),
    [
        # Latin-1, CRLF, a units row with a logger's own units, epoch + counter
        ("sensor_box.csv", "AccX,AccY,AccZ", "'Time' + 'Fraction' at 100 samples/s"),
        # a preamble, a PC clock repeating its stamps, the chip's clock, ax(g)...
        ("serial_imu.txt", "ax,ay,az", "'ChipTime'"),
    ],
)
def test_dialect_fixtures_give_the_expected_record(name, axes, clock):
    # the numbers of tests/data/raw/expected.csv as specific force on its 10 lbf
    # load: |f| = F / (10 lbf) g on two axes (0.6 and -0.8 of it)
    expected = ps.read_record(RAW / "expected.csv")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = import_test(
            RAW / name, conditions=RAW / "fixture.toml", acceleration_column=axes,
            details=True,
        )  # fmt: skip
    if name == "sensor_box.csv":
        assert any("'Pressure' [mPA]" in str(w.message) for w in caught)
    assert result.log.clock.name == clock
    t, f = result.record.force_trace()
    t_exp, f_exp = expected.force_trace()
    np.testing.assert_allclose(t, t_exp, rtol=0, atol=1e-9)
    # 4 decimals of g times 10 lbf, and 0.6^2 + 0.8^2 = 1 to rounding: 1e-9 lbf
    np.testing.assert_allclose(f, f_exp, rtol=0, atol=1e-9 * 4.4482216152605)
    assert result.pre_trigger_rows == 5
    for key, value in expected.header.items():
        assert result.record.header[key] == value, key


def test_a_header_whose_last_name_is_a_unit_is_no_units_row(tmp_path):
    log = tmp_path / "t.csv"
    rows = "\n".join(f"{0.01 * k:.2f},{f},1" for k, f in enumerate(F_FIXTURE))
    log.write_text(f"Logger: ACME 3000\ntime [s],force [lbf],T\n{rows}\n")
    table = ps.read_log(log)
    assert list(table.columns) == ["time", "force", "T"]
    assert table.preamble == {"Logger": "ACME 3000"}


F_FIXTURE = [0, 0, 0, 0, 5, 10, 8, 4, 6, 12, 20, 15]


# ------------------------------------------------------------ harder flights


@pytest.mark.parametrize(
    "name",
    [
        "064ft-2200lb-150fps-A",  # a long dip after the snatch
        "100ft-3500lb-170fps-A",  # t_f 6 s
        "028ft-300lb-150fps-RA",  # a snatch of 0.48 W, below the low level
    ],
)
def test_large_canopies_and_small_snatches(name, tmp_path):
    record = _record(name)
    flight = simulate_flight([record, record], seed=13, descent=40.0)
    log = write_serial_imu(flight, tmp_path / "drop.txt")
    sheet = _sheet(tmp_path, record)
    results = import_events(log, sheet, acceleration_column=AXES_IMU)
    assert len(results) == 2
    for k, result in enumerate(results):
        _check_against_truth(result, flight, k)


def test_without_a_filling_time_the_crop_still_holds_the_opening(records, tmp_path):
    flight = simulate_flight(records[0], seed=14, descent=30.0)
    log = write_serial_imu(flight, tmp_path / "drop.txt")
    header = {k: v for k, v in records[0].header.items() if k != "filling_time"}
    sheet = tmp_path / "no-tf.toml"
    sheet.write_text(
        "".join(
            f'{k} = "{v}"\n' for k, v in {**header, "trajectory_angle": "0 deg"}.items()
        )
    )
    result = import_test(log, conditions=sheet, acceleration_column=AXES_IMU, details=True)
    assert any("force-only" in n for n in result.notices)
    assert result.event.filling_time_source == "signal"
    t = result.record.force_trace()[0]
    assert t[-1] >= 3 * records[0].conditions.filling_time  # the true t_f: 0.97 s
    assert flight.snatch[0] + t[-1] < flight.landing - 1.0
    assert abs(result.time_zero - flight.snatch[0]) <= 0.5 / flight.rate


def test_a_waking_sensor_and_a_dropout_on_the_ground_are_no_openings(records, tmp_path):
    flight = simulate_flight(records[0], seed=15)
    f = flight.specific_force.copy()
    f[0] = 0.0  # the first row before the sensor is up
    ground = (flight.time > 1.0) & (flight.time < 1.3)
    f[ground] = 0.0  # 0.3 s of a dropout, then handling on the ground
    flight.specific_force = f
    result = _imported(flight, records[0], tmp_path / "glitches.txt")
    assert len(result.log.events) == 1
    _check_against_truth(result, flight)


def test_a_longer_free_fall(records, tmp_path):
    # 3.5 s from rest at 55 m/s terminal speed: the load's drag reads 0.36 g at line
    # stretch, still below the low level (half the weight)
    flight = simulate_flight(records[0], seed=16, free_fall=3.5)
    result = _imported(flight, records[0], tmp_path / "long-fall.txt")
    _check_against_truth(result, flight)


def test_the_shipped_whole_flight_logs_against_their_truth():
    import json

    folder = find_dataset("whole-flight")
    truth = json.loads((folder / "truth.json").read_text())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", exc.DataWarning)
        box = scan_log(folder / "sensor-box.csv", folder / "drop.toml",
                       acceleration_column=AXES_BOX)  # fmt: skip
        imu = scan_log(folder / "serial-imu.txt", folder / "drop.toml",
                       acceleration_column=AXES_IMU)  # fmt: skip
    for scanned, name in ((box, "sensor-box.csv"), (imu, "serial-imu.txt")):
        found = [e.time_zero for e in scanned.events]
        np.testing.assert_allclose(found, truth[name]["snatch [s]"], atol=1e-3)
        assert all(e.end_time < truth[name]["landing [s]"] for e in scanned.events)


def test_time_zero_keep_on_an_epoch_clock(box):
    _, log, sheet = box
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", exc.DataWarning)
        kept = import_test(
            log, conditions=sheet, acceleration_column=AXES_BOX, time_zero="keep"
        )
    t = kept.force_trace()[0]
    # relative to the log's first sample (never 1.6e9 s), the crop's start onwards
    assert 11.0 < t[0] < 12.0 and t[-1] < 20.0
    assert "2020-12-21 14:33:54.000 UTC" in kept.header["time_zero"]
    assert "Unix time" in kept.header["clock"]


def test_load_drag_on_a_vertical_drop_against_an_independent_integration(records, tmp_path):
    # the riser force F of the record on a vertical drop, the load's drag added as an
    # accelerometer feels it: |f| = (F + 1/2 rho v^2 S) / m with dv/dt = g - |f|,
    # integrated here by explicit Euler on a grid 20 times finer than the log's
    record = records[1]
    c = record.conditions
    s_load = 0.6  # [m^2]
    rate, fine = 500.0, 20
    t_rec, f_rec = record.force_trace()
    t = np.arange(0.0, t_rec[-1], 1.0 / (rate * fine))
    force = np.maximum(np.interp(t, t_rec, f_rec), 0.0)
    v = np.empty_like(t)
    reading = np.empty_like(t)
    v[0] = c.snatch_velocity
    for k in range(t.size):
        reading[k] = (
            force[k] + 0.5 * c.air_density * v[k] ** 2 * s_load
        ) / c.suspended_mass
        if k + 1 < t.size:
            v[k + 1] = v[k] + (t[1] - t[0]) * (STANDARD_GRAVITY - reading[k])
    pre = np.zeros(int(0.5 * rate))  # a free fall of 0.5 s before line stretch
    g_axis = np.r_[pre, reading[::fine] / STANDARD_GRAVITY]
    time = np.arange(g_axis.size) / rate
    log = tmp_path / "drag.csv"
    log.write_text(
        "t [s],ax(g)\n"
        + "\n".join(f"{a:.4f},{b:.9f}" for a, b in zip(time, g_axis, strict=True))
        + "\n"
    )
    sheet = _sheet(tmp_path, record, load_drag_area=f"{s_load} m^2")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", exc.DataWarning)
        result = import_test(log, conditions=sheet, acceleration_column="ax", details=True)
    t_imp, f_imp = result.record.force_trace()
    truth = force[::fine][: t_imp.size]
    weight = c.suspended_mass * STANDARD_GRAVITY
    # Euler against the importer's trapezoids at the log's rate: the speeds differ by
    # O(dt) of the deceleration, the drag by 2 q dv/v: within 0.5 % of the weight
    drag = 0.5 * c.air_density * c.snatch_velocity**2 * s_load
    assert drag > 0.3 * weight  # the drag matters here
    np.testing.assert_allclose(f_imp, truth, rtol=0, atol=5e-3 * weight)
    # read as a dv/dt (the old importer's reading) on this vertical path, the same
    # file gives m_l g more at every sample (without the drag term, exactly)
    plain = _sheet(tmp_path, record)
    specific = import_test(log, conditions=plain, acceleration_column="ax")
    kinematic = import_test(
        log, conditions=plain, acceleration_column="-ax", acceleration_kind="kinematic"
    )
    difference = kinematic.force_trace()[1] - specific.force_trace()[1]
    np.testing.assert_allclose(difference, weight, rtol=1e-12)


@pytest.mark.filterwarnings("ignore::parashock.exceptions.DataWarning")
def test_the_command_line_options_of_a_whole_flight(box, tmp_path, capsys):
    flight, log, sheet = box
    base = ["import", "--force", str(log), "--conditions", str(sheet),
            "--acceleration-column", AXES_BOX]  # fmt: skip
    out = tmp_path / "r.csv"
    figure = tmp_path / "r.png"
    argv = [*base, "--window", "11", "20", "--duration", "2 s", "--plot", str(figure)]
    assert main([*argv, "--out", str(out)]) == 0
    record = ps.read_record(out)
    assert record.force_trace()[0][-1] == pytest.approx(2.0, abs=2.0 / flight.rate)
    assert figure.read_bytes()[:4] == b"\x89PNG"
    capsys.readouterr()
    # a counter named by option, the kinematic kind: both reach the record
    out2 = tmp_path / "k.csv"
    assert main([*base, "--counter-column", "Fraction", "--time-column", "Time",
                 "--acceleration-kind", "kinematic", "--out", str(out2)]) == 0  # fmt: skip
    assert "dv/dt" in ps.read_record(out2).header["notes"]


# ------------------------------------------------- what the fuzzing of import found


@pytest.mark.filterwarnings("ignore::parashock.exceptions.DataWarning")
@pytest.mark.parametrize(
    ("extra", "word"),
    [
        (["--plot", "{tmp}/F"], "--plot"),  # no suffix: the format is unknown
        (["--plot", "{tmp}/F.csv"], "--plot"),
        (["--line-stretch-level", "nan"], "--line-stretch-level"),
        (["--line-stretch-level", "-1"], "--line-stretch-level"),
        (["--line-stretch-level", "inf"], "--line-stretch-level"),
        (["--duration", "0.001 s"], "--duration"),  # shorter than two samples
        (["--duration", "1e400 s"], "--duration"),
    ],
)
def test_bad_options_of_a_whole_flight_are_one_line(box, tmp_path, capsys, extra, word):
    _, log, sheet = box
    out = tmp_path / "r.csv"
    argv = ["import", "--force", str(log), "--conditions", str(sheet),
            "--acceleration-column", AXES_BOX, "--out", str(out)]  # fmt: skip
    argv += [a.replace("{tmp}", str(tmp_path)) for a in extra]
    assert main(argv) == 2
    err = [x for x in capsys.readouterr().err.splitlines() if ": warning:" not in x]
    assert len(err) == 1 and word in err[0] and "Traceback" not in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == []


@pytest.mark.parametrize("rate", ["1e400 Hz", "5e-324", "1e-300 Hz", "1e308 kHz"])
def test_a_sample_rate_beyond_any_logger_is_refused(rate, tmp_path):
    log = tmp_path / "no-clock.csv"
    log.write_text("force [lbf]\n" + "\n".join(str(f) for f in F_FIXTURE) + "\n")
    with pytest.raises(exc.OptionsError, match="--sample-rate: expected a rate from"):
        import_test(log, conditions=RAW / "fixture.toml", sample_rate=rate)


def test_readings_beyond_any_accelerometer_are_refused(tmp_path):
    log = tmp_path / "wild.csv"
    rows = [f"{0.01 * k:.2f},{f / 10}" for k, f in enumerate(F_FIXTURE)]
    rows[7] = "0.07,1e300"
    log.write_text("t [s],ax(g)\n" + "\n".join(rows) + "\n")
    with pytest.raises(exc.ValueRangeError, match="within") as info:
        import_test(log, conditions=RAW / "fixture.toml", acceleration_column="ax")
    assert info.value.line == 9 and info.value.field == "ax"


def test_a_short_duration_invents_no_second_opening(box):
    flight, log, sheet = box
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", exc.DataWarning)
        scanned = scan_log(log, sheet, acceleration_column=AXES_BOX, duration="0.05 s")
    assert len(scanned.events) == 1
    assert scanned.events[0].duration == pytest.approx(0.05, abs=1.0 / flight.rate)


def test_a_long_test_id_makes_a_file_name_within_limits(imu, tmp_path):
    _, log, _ = imu
    sheet = _sheet(tmp_path, _record("028ft-439lb-225fps-A"), test_id="x" * 300)
    folder = tmp_path / "events"
    argv = ["import", "--force", str(log), "--conditions", str(sheet),
            "--acceleration-column", AXES_IMU, "--event", "all",
            "--out", str(folder)]  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", exc.DataWarning)
        assert main(argv) == 0
    names = sorted(p.name for p in folder.iterdir())
    assert len(names) == 2 and all(len(n) <= 124 for n in names)
    assert ps.read_record(folder / names[0]).test_id == "x" * 300 + "-1"


def test_options_of_the_wrong_type_are_the_package_s_errors(box):
    _, log, sheet = box
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", exc.DataWarning)
        # (a column by its 1-based number is fine: time_column=1 is 'Time')
        for options in ({"counter_column": 0}, {"time_column": 99},
                        {"line_stretch_level": "abc"}, {"event": 1.7},
                        {"event": True}, {"event": "all"}):  # fmt: skip
            with pytest.raises(exc.InputError):
                import_test(log, conditions=sheet, acceleration_column=AXES_BOX, **options)


def test_a_bad_clock_cell_deep_in_a_log_is_named(tmp_path):
    lines = [
        f"12:46:{12 + k // 1000:02d}.{k % 1000:03d},{F_FIXTURE[k % 12]}"
        for k in range(3000)
    ]
    lines[2500] = "12:46:14.5x0,0"
    log = tmp_path / "clock.csv"
    log.write_text("Clock,Force [lbf]\n" + "\n".join(lines) + "\n")
    with pytest.raises(exc.TableError, match="12:46:14.5x0") as info:
        import_test(log, conditions=RAW / "fixture.toml")
    assert info.value.line == 2502


def test_film_frames_are_cropped_to_the_event(box, tmp_path):
    flight, log, sheet = box
    # frames at 50 fps on the log's clock from before the snatch to the landing
    frames = np.arange(11.5, 25.0, 0.02)
    film = tmp_path / "film.csv"
    film.write_text(
        "time [s],projected_area [ft^2]\n"
        + "\n".join(f"{t:.2f},{250 + 0.1 * t:.3f}" for t in frames)
        + "\n"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", exc.DataWarning)
        result = import_test(
            log, film, conditions=sheet, acceleration_column=AXES_BOX, details=True
        )
    record = result.record
    t_area, _ = record.area_trace()
    t_force, _ = record.force_trace()
    assert t_area[-1] <= t_force[-1] + 1e-9  # no frame past the crop
    after = int(np.sum(frames > flight.snatch[0] + t_force[-1] + 1e-9))
    before = int(np.sum(frames < flight.snatch[0] - 1e-9))
    assert after > 0 and record.header["frames_after_crop"] == str(after)
    assert record.header["pre_trigger_frames"] == str(before)
