"""Options objects, plain records and typed function tables (the renovated core)."""

import json

import numpy as np
import pytest

import parashock as ps
from parashock.data import shipped_functions_path
from parashock.exceptions import FunctionTableError, OptionsError
from parashock.extraction.fullopen import with_full_open_area
from parashock.functions import BAND_COLUMNS, FunctionBand, InputFunctions
from parashock.intervals import Calibration
from parashock.io.tables import format_functions, parse_functions, read_functions
from parashock.options import (
    APPARENT_MASS_NAMES,
    CAP_NAMES,
    DEFAULT_GRID,
    BandOptions,
    ExtractionOptions,
    extraction_options,
)
from parashock.physics.geometry import CAPS
from parashock.physics.masses import APPARENT_MASS_MODELS
from tests.conftest import REPO

RECORD = REPO / "datasets" / "usaf-realistic" / "028ft-200lb-225fps-RA.csv"


def test_the_options_name_what_the_physics_implements():
    assert CAP_NAMES == tuple(CAPS)
    assert APPARENT_MASS_NAMES == APPARENT_MASS_MODELS


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"method": "magic"}, "method"),
        ({"velocity": "guess"}, "velocity"),
        ({"force_degree": -1}, "force_degree"),
        ({"force_degree": "best"}, "force_degree"),
        ({"max_degree": 0}, "max_degree"),
        ({"area_monotone": "yes"}, "area_monotone"),
        ({"blend_below": 1.0}, "blend_below"),
        ({"blend_below": 5e-5}, "blend_below"),  # its slope's probe would be below 0
        ({"max_area_start": 0.0}, "max_area_start"),
        ({"grid": [0.0, 0.5, 0.4, 1.0]}, "grid"),
        ({"grid": [0.1, 1.0]}, "grid"),
        ({"bands": 0.9}, "bands"),
    ],
)
def test_extraction_options_are_validated(changes, field):
    with pytest.raises(OptionsError, match=f"^{field}"):
        ExtractionOptions(**changes)


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"level": 1.0}, "band_level"),
        ({"level": True}, "band_level"),
        ({"resamples": 1}, "resamples"),
        ({"resamples": 2.5}, "resamples"),
        ({"filling_time_error": -0.1}, "filling_time_error"),
    ],
)
def test_band_options_are_validated(changes, field):
    with pytest.raises(OptionsError, match=f"^{field}"):
        BandOptions(**changes)


def test_keywords_are_the_options_passed_whole():
    default = ExtractionOptions()
    assert np.array_equal(default.grid_array, DEFAULT_GRID)
    assert default.method == "joint" and default.bands is None
    # bands=True gives the default bands; band_level and resamples change them
    banded = extraction_options(None, bands=True, band_level=0.5, resamples=50)
    assert banded.bands == BandOptions(level=0.5, resamples=50)
    # a level without bands asks for nothing (as extract's keywords always did)
    assert extraction_options(None, band_level=0.5).bands is None
    # keywords change an object passed whole, which stays as it was (frozen)
    base = ExtractionOptions(method="paper", blend_below=0.1)
    changed = extraction_options(base, bands=True)
    assert changed.method == "paper" and changed.blend_below == 0.1
    assert base.bands is None and changed.bands == BandOptions()
    assert extraction_options(changed, bands=False).bands is None
    assert extraction_options(None, grid=None, method=None) == default
    with pytest.raises(OptionsError, match="unknown keyword 'degree'"):
        extraction_options(None, degree=3)
    with pytest.raises(OptionsError, match="expected ExtractionOptions"):
        extraction_options({"method": "paper"})


def test_extract_takes_the_options_whole_or_as_keywords():
    record = ps.read_record(RECORD)
    whole = ps.extract(
        record, ExtractionOptions(method="paper", bands=BandOptions(resamples=40))
    )
    keywords = ps.extract(record, method="paper", bands=True, resamples=40)
    assert whole.extraction == keywords.extraction
    for column in whole.table.columns:
        np.testing.assert_array_equal(whole.table[column], keywords.table[column])
    assert whole.settings == keywords.settings and whole.settings["band_level"] == 0.9


def test_a_record_as_read_holds_only_what_its_file_says():
    record = ps.read_record(RECORD)
    assert "full_open_area" not in record.header
    assert record.conditions.full_open_area_ratio is None
    assert record.full_open_area_source is None
    measured = with_full_open_area(record)
    assert measured is not record and measured.full_open_area_source == "film"
    assert record.conditions.full_open_area_ratio is None  # the record read is unchanged
    assert measured == record  # the same data (records are equal by their contents)
    # a peak-only row's max_force is read with its header, in SI
    matrix = ps.read_matrix(REPO / "datasets" / "usaf-synthetic" / "peak-only.csv")
    row = matrix.records[0]
    assert row.stated_max_force == row.max_force and row.max_force > 0


def test_a_table_carries_its_band_and_calibration_typed():
    path = shipped_functions_path("prescribed_area")
    text = path.read_text()
    table = parse_functions(text, source=str(path))
    assert table.calibration is not None and table.calibration.groups == 30
    assert "intervals" not in table.metadata
    assert not any(c.startswith("fold_") for c in table.extra.columns)
    calibration = Calibration.from_table(table)
    assert calibration.test_ids == table.calibration.test_ids
    # written back: the same header lines and columns, value for value
    again = format_functions(table).splitlines()
    original = text.splitlines()
    keep = [k for k, line in enumerate(original) if not line.startswith("# created")]
    assert [again[k] for k in keep] == [original[k] for k in keep]


def test_a_band_is_read_from_its_columns_and_written_back(tmp_path):
    T = np.linspace(0, 1, 11)
    area = 0.05 + 0.95 * T**2
    inflow = 1 - 0.5 * T
    band = FunctionBand(area - 0.01, area + 0.01, inflow - 0.02, inflow + 0.02, "90% test")
    pair = InputFunctions(T, area, inflow, metadata={"method": "mean"}, band=band)
    path = ps.write_functions(pair, tmp_path / "pair.csv")
    text = path.read_text()
    assert "# bands: 90% test\n" in text
    header = [line for line in text.splitlines() if not line.startswith("#")][0]
    assert header.split(",")[3:] == list(BAND_COLUMNS)
    back = read_functions(path)
    assert back.band.description == "90% test" and len(back.extra.columns) == 0
    np.testing.assert_array_equal(back.band.inflow_high, band.inflow_high)
    h5 = read_functions(ps.write_functions(pair, tmp_path / "pair.h5"))
    np.testing.assert_array_equal(h5.band.area_low, band.area_low)
    assert h5.band.description == "90% test"


def test_a_damaged_calibration_is_refused_where_the_table_is_read():
    path = shipped_functions_path("continuity")
    lines = path.read_text().splitlines()
    k = next(i for i, line in enumerate(lines) if line.startswith("# intervals:"))
    record = json.loads(lines[k].partition(":")[2])
    record["fold_of"] = record["fold_of"][:-1]
    lines[k] = "# intervals: " + json.dumps(record)
    with pytest.raises(FunctionTableError, match="intervals.*folds of"):
        parse_functions("\n".join(lines), source="damaged.csv")


def test_bands_accept_any_truth_value():
    assert extraction_options(None, bands=np.True_).bands == BandOptions()
    assert extraction_options(None, bands=1).bands == BandOptions()
    assert extraction_options(ExtractionOptions(bands=BandOptions()), bands=0).bands is None


def test_derive_from_records_as_read_takes_their_film_full_open_area():
    records = ps.read_dataset(REPO / "datasets" / "usaf-realistic").records[:5]
    extractions = ps.extract_many(records, method="paper")
    # the records passed as read (no Sp_max in their conditions) are measured first:
    # the pair is the one derived from the extractions' own (measured) records
    own = ps.derive(extractions, "select")
    given = ps.derive(extractions, "select", records=records)
    # every candidate's RMS F_max deviation, to the bit: the same Sp_max of each test
    assert given.details["candidates"] == own.details["candidates"]
    np.testing.assert_array_equal(own.functions.area_ratio, given.functions.area_ratio)


def test_a_damaged_fold_column_is_named_with_its_file():
    path = shipped_functions_path("prescribed_area")
    lines = path.read_text().splitlines()
    header = next(k for k, line in enumerate(lines) if not line.startswith("#"))
    column = lines[header].split(",").index("fold_03_area_ratio")
    row = lines[header + 5].split(",")
    row[column] = "-0.5"
    lines[header + 5] = ",".join(row)
    with pytest.raises(FunctionTableError, match="fold 3: expected a positive area") as err:
        parse_functions("\n".join(lines), source="damaged.csv")
    assert err.value.source == "damaged.csv" and err.value.field == "fold_03_area_ratio"
