"""The planned tests of the manufactured datasets: their conditions, in file order.

Owns :class:`Plan` and the plans of ``datasets/usaf-synthetic`` (:data:`PLANS`, the
peak-only matrix :data:`MATRIX_PLANS`) and of ``datasets/usaf-realistic``
(:data:`REALISTIC_PLANS`, with the offset of their random streams).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

__all__ = ["Plan", "PLANS", "MATRIX_PLANS", "REALISTIC_PLANS", "REALISTIC_INDEX"]


@dataclass(frozen=True)
class Plan:
    """One planned test.

    Attributes
    ----------
    test_id : str
    diameter_ft, weight_lbf, velocity_fps, altitude_ft : float
        D0 [ft], W [lbf], v_s [ft/s], altitude [ft].
    kind : {"wind_tunnel", "field"}
        Wind tunnel: guided horizontal load (``trajectory: fixed``), sea level.
        Field: aircraft deployment, horizontal at snatch, free trajectory.
    parachute : str
        Description for the header.
    notes : str
        What the test stands for (Table 1 condition, test 44, repeat...).
    """

    test_id: str
    diameter_ft: float
    weight_lbf: float
    velocity_fps: float
    altitude_ft: float
    kind: str
    parachute: str
    notes: str = ""


def _parachute(d0: float) -> str:
    names = {3: "3 ft model", 28: "C-9, 28 ft", 64: "G-12, 64 ft", 100: "G-11, 100 ft"}
    return f"{names.get(int(d0), f'{d0:g} ft')} solid flat circular"


def _plan(d0, w, v, alt, kind="field", notes="", letter="A") -> Plan:
    test_id = f"{int(d0):03d}ft-{w:g}lb-{int(v):03d}fps-{letter}"
    return Plan(
        test_id, float(d0), float(w), float(v), float(alt), kind, _parachute(d0), notes
    )


def _plans() -> list[Plan]:
    wt, t1, t44 = "wind_tunnel", "Table 1 condition", "USAF test 44 conditions"
    heavy = "heavy load (infinite-mass condition)"
    out = []
    for letter in "ABC":
        out.append(_plan(3, 0.5, 50, 0, wt, t1, letter))
    for letter in "ABC":
        out.append(_plan(3, 0.5, 70, 0, wt, t1, letter))
    for letter in "AB":
        out.append(_plan(3, 0.5, 85, 0, wt, t1, letter))
    out += [_plan(3, 1.0, 60, 0, wt), _plan(3, 1.0, 100, 0, wt), _plan(3, 2.0, 120, 0, wt)]
    for letter in "AB":
        out.append(_plan(28, 200, 225, 5000, notes=t1, letter=letter))
    for letter in "AB":
        out.append(_plan(28, 200, 306, 5000, notes=t1, letter=letter))
    for letter in "ABC":
        out.append(_plan(28, 439, 225, 6075, notes=t44, letter=letter))
    out += [
        _plan(28, 300, 150, 3000),
        _plan(28, 250, 360, 8000, notes="upper end of the velocity range"),
        _plan(28, 439, 180, 6075),
        _plan(35, 500, 250, 4000),
        _plan(24, 300, 300, 2000),
        _plan(16, 150, 200, 1500),
        _plan(12, 2000, 300, 3000, notes=heavy),
        _plan(12, 1500, 250, 1000, notes=heavy),
        _plan(8, 1000, 250, 2000, notes=heavy),
        _plan(5, 300, 200, 1000, notes=heavy),
        _plan(20, 1000, 330, 5000),
    ]
    for letter in "AB":
        out.append(_plan(64, 2200, 205, 1500, notes=t1, letter=letter))
    for letter in "AB":
        out.append(_plan(64, 2200, 240, 1500, notes=t1, letter=letter))
    out += [
        _plan(64, 1500, 180, 1000),
        _plan(64, 2200, 150, 1000),
        _plan(48, 1000, 200, 2500),
        _plan(80, 3500, 180, 2000),
    ]
    for letter in "AB":
        out.append(_plan(100, 4550, 184, 2000, notes=t1, letter=letter))
    for letter in "AB":
        out.append(_plan(100, 5410, 156, 2000, notes=t1, letter=letter))
    out += [_plan(100, 5400, 200, 3000), _plan(100, 3500, 170, 2000)]
    return out


def _matrix_plans() -> list[Plan]:
    wt = "wind_tunnel"
    rows = [
        (3, 0.5, 60, 0, wt),
        (3, 0.5, 80, 0, wt),
        (3, 1.0, 70, 0, wt),
        (28, 200, 250, 5000),
        (28, 200, 280, 5000),
        (28, 439, 200, 6075),
        (28, 439, 250, 6075),
        (28, 300, 200, 3000),
        (35, 400, 220, 4000),
        (64, 2200, 180, 1500),
        (64, 2200, 220, 1500),
        (64, 1800, 200, 1000),
        (100, 5000, 170, 2000),
        (100, 4550, 200, 2000),
        (100, 5410, 180, 2000),
        (12, 1800, 280, 3000),
        (24, 250, 280, 2000),
        (48, 1200, 220, 2500),
        (80, 3000, 190, 2000),
        (16, 120, 240, 1500),
    ]
    return [_plan(*row[:4], *(row[4:] or ("field",)), letter="M") for row in rows]


PLANS = _plans()
"""The records of ``datasets/usaf-synthetic`` (in file order)."""

MATRIX_PLANS = _matrix_plans()
"""The peak-only tests of ``datasets/usaf-synthetic/peak-only.csv``."""

REALISTIC_INDEX = 1000
"""Realistic record ``i`` draws from the streams of test ``REALISTIC_INDEX + i``:
its truth is independent of every shipped record's (out of sample for the tables
derived from those)."""


def _realistic_plans() -> list[Plan]:
    """Field drops of 28-100 ft canopies (long fills) and of 5-12 ft ones (short)."""
    chosen = [p for p in PLANS if p.kind == "field" and p.diameter_ft >= 5]
    return [
        replace(p, test_id=p.test_id[:-1] + "R" + p.test_id[-1], notes="realistic")
        for p in chosen
    ]


REALISTIC_PLANS = _realistic_plans()
"""The records of ``datasets/usaf-realistic``: the shipped field drops' conditions,
each with its own truth and the departures of :data:`REALISTIC`."""
