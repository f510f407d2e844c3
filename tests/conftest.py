import os
from pathlib import Path

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

DATA = Path(__file__).parent / "data"

# predict USAF test 44's conditions (add --functions, --json...)
PREDICT_44 = [
    "predict",
    "--nominal-diameter",
    "28 ft",
    "--suspended-weight",
    "439 lbf",
    "--snatch-velocity",
    "225 ft/s",
    "--altitude",
    "6075 ft",
]
REPO = Path(__file__).resolve().parents[1]

# a Monte Carlo dispersion of four conditions, one of each distribution but lognormal
DISPERSION = """
[vary.suspended_weight]
distribution = "normal"
std = "30 lbf"

[vary.snatch_velocity]
distribution = "uniform"
low = "220 ft/s"
high = "280 ft/s"

[vary.altitude]
distribution = "triangular"
low = "3000 ft"
mode = "5000 ft"
high = "8000 ft"

[vary.nominal_diameter]
distribution = "list"
values = ["33 ft", "35 ft"]
weights = [1, 3]
"""


def pytest_configure(config):
    """Compile the batch solver's kernel once, before the test workers start.

    Each worker would otherwise compile it (numba caches it on disk, but two
    workers starting together both miss the cache).
    """
    if hasattr(config, "workerinput"):  # a worker: the controller compiled it
        return
    from parashock.forward.batch import compile_kernel

    compile_kernel()


@pytest.fixture
def data_dir() -> Path:
    return DATA


def _truth_pair():
    """A plausible pair: phi falling from 1; a(T) from a continuity run with it."""
    import numpy as np

    from parashock.forward.reference import solve
    from parashock.functions import InputFunctions
    from parashock.options import ModelOptions

    T = np.round(np.linspace(0, 1, 101), 12)
    phi = 0.15 + 0.85 * (1 - T) ** 1.6
    seed = InputFunctions(T, 0.012 + 0.988 * T**2, phi)
    run = solve(seed, USAF44, ModelOptions(mode="continuity"), t_eval=lambda tf: tf * T)
    return InputFunctions(T, run.history["area_ratio"].to_numpy(), phi)


def _usaf44():
    from parashock.conditions import Conditions

    # C-9, D0 = 28 ft, W = 439 lbf, v_s = 225 ft/s, 6075 ft (1.02164 kg/m^3)
    return Conditions(
        nominal_diameter=28 * 0.3048,
        suspended_mass=439 * 4.4482216152605 / 9.80665,
        snatch_velocity=225 * 0.3048,
        air_density=1.0216378,
        filling_time=0.93,
    )


USAF44 = _usaf44()


@pytest.fixture(scope="session")
def reefed_extractions():
    """The extractions of the reefed dataset's usable records (a worker's once)."""
    from parashock.extraction import extract_many
    from parashock.io import read_dataset

    records = read_dataset([REPO / "datasets" / "usaf-reefed"], skip_bad=True).records
    out = extract_many(records, errors="report", progress=False)
    return [e for e in out if not isinstance(e, Exception)]


@pytest.fixture(scope="session")
def usaf44():
    return USAF44


@pytest.fixture(scope="session")
def truth_pair():
    return _truth_pair()


@pytest.fixture
def stalling_case():
    """Deployed straight up at 10 m/s: gravity and drag stop the load within a second."""
    import math

    from parashock.conditions import Conditions

    return Conditions(
        nominal_diameter=3.0,
        suspended_mass=20.0,
        snatch_velocity=10.0,
        air_density=1.2,
        trajectory_angle=math.pi,
        trajectory="fixed",
    )
