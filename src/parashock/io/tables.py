"""Output tables: extraction tables and force-time histories (CSV, units in brackets).

Both start with a ``# parashock <kind> v1`` line and ``# key: value`` header lines
(the conditions, fit diagnostics or summary), then a CSV table whose headers carry
their units. ``units="imperial"`` writes ft, lbf, ft/s, slug, deg; ``"si"`` writes
m, N, m/s, kg, deg.
"""

from __future__ import annotations

import io
import math

import numpy as np

from parashock.forward.results import HISTORY_COLUMNS
from parashock.units import STANDARD_GRAVITY, from_si, unit_table

__all__ = [
    "format_extraction",
    "format_history",
    "format_table",
    "unit_table",
    "quantity_text",
    "condition_lines",
]


def quantity_text(value_si: float, kind: str, units: str, digits: int = 8) -> str:
    """``"28 ft"``: an SI value written in the unit of ``kind`` for ``units``."""
    unit = unit_table(units)[kind]
    if value_si is None or (isinstance(value_si, float) and math.isnan(value_si)):
        return ""
    number = from_si(value_si, unit, kind)
    return f"{number:.{digits}g} {unit}".strip()


def _cell(value, digits: int | None = None) -> str:
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    if isinstance(value, str):
        return value if "," not in value else '"' + value.replace('"', '""') + '"'
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return repr(float(value)) if digits is None else f"{float(value):.{digits}g}"


HISTORY_DIGITS = 8
"""Significant digits of a written force-time history: the reference solver is
exact to about 1e-9 relative (rtol 1e-10), the batch solver to 1e-7, so further
digits would only write the solvers' round-off. [-]"""


def format_table(
    magic: str,
    header: dict[str, str],
    columns: dict[str, np.ndarray],
    digits: int | None = None,
) -> str:
    """A ``# parashock ...`` CSV text: header lines, then labelled columns.

    ``digits``: significant digits of the numbers (default: every digit, the
    shortest text that reads back to the same float).
    """
    out = io.StringIO()
    out.write(f"# parashock {magic} v1\n")
    for key, value in header.items():
        out.write(f"# {key}: {' '.join(str(value).split())}\n")
    names = list(columns)
    out.write(",".join(names) + "\n")
    arrays = [np.asarray(columns[n]) for n in names]
    for row in zip(*arrays, strict=True):
        out.write(
            ",".join(_cell(v.item() if hasattr(v, "item") else v, digits) for v in row)
            + "\n"
        )
    return out.getvalue()


def condition_lines(conditions, units: str) -> dict[str, str]:
    """Header lines describing a case's conditions."""
    c = conditions
    lines = {
        "nominal_diameter": quantity_text(c.nominal_diameter, "length", units),
        "suspension_line_length": quantity_text(c.line_length, "length", units),
        "suspended_weight": quantity_text(c.suspended_weight, "force", units),
        "parachute_weight": quantity_text(
            c.parachute_mass * STANDARD_GRAVITY, "force", units
        ),
        "snatch_velocity": quantity_text(c.snatch_velocity, "velocity", units),
        "air_density": quantity_text(c.air_density, "density", units),
        "trajectory_angle": quantity_text(c.trajectory_angle, "angle", units),
        "trajectory": c.trajectory,
        "load_drag_area": quantity_text(c.load_drag_area, "area", units),
        "drag_coefficient": f"{c.drag_coefficient:.6g}",
    }
    if c.altitude is not None:
        lines["altitude"] = quantity_text(c.altitude, "length", units)
    if c.filling_time is not None:
        lines["filling_time"] = quantity_text(c.filling_time, "time", units)
    return lines


def format_extraction(result, units: str = "imperial") -> str:
    """The per-test extraction table (docs: "Record formats", "Extraction tables")."""
    table = result.table
    u = unit_table(units)
    diag = result.diagnostics()
    header = {
        "test_id": result.test_id,
        "record": result.record.source or "",
        "filling_time": quantity_text(result.settings["filling_time"], "time", units),
        "force_fit_degree": str(diag["force_fit_degree"]),
        "force_fit_criterion": diag["force_fit_criterion"],
        "force_fit_rms": quantity_text(diag["force_fit_rms"], "force", units),
        "force_fit_samples": str(diag["force_fit_samples"]),
        "force_fit_cap": str(diag["force_fit_cap"]),
        "force_fit_at_cap": "true" if diag["force_fit_at_cap"] else "false",
        "area_fit_rms": quantity_text(diag["area_fit_rms"], "area", units),
        "area_fit_samples": str(diag["area_fit_samples"]),
        "area_fit_edf": f"{diag['area_fit_edf']:.3g}",
        "area_fit_noise": f"{diag['area_fit_noise']:.3g}",
        "area_fit_exact": "true" if diag["area_fit_exact"] else "false",
        "area_fit_monotone": "true" if diag["area_fit_monotone"] else "false",
        "full_open_area_ratio": f"{diag['full_open_area_ratio']:.4f}",
        "full_open_area_source": diag["full_open_area_source"],
        "extraction": result.settings.get("extraction", "paper"),
        "area_at_fill": quantity_text(diag["area_at_fill"], "area", units),
        "velocity_method": diag["velocity_method"],
        "blend_below": f"{diag['blend_below']:g}",
        "cap": result.options.cap,
    }
    if "band_level" in result.settings:
        header["band_level"] = f"{result.settings['band_level']:g}"
    if result.settings.get("extraction") == "joint":
        header["joint_filling_time"] = quantity_text(
            result.settings["joint_filling_time"], "time", units
        )
        header["joint_drag_factor"] = f"{result.settings['joint_drag_factor']:.4f}"
    columns = {
        "T": table["T"].to_numpy(),
        f"force [{u['force']}]": from_si(table["force"].to_numpy(), u["force"], "force"),
        "velocity_ratio": table["velocity_ratio"].to_numpy(),
        "projected_area_ratio": table["projected_area_ratio"].to_numpy(),
        "area_ratio": table["area_ratio"].to_numpy(),
        "inlet_diameter_ratio": table["inlet_diameter_ratio"].to_numpy(),
        "inlet_area_ratio": table["inlet_area_ratio"].to_numpy(),
        "volume_ratio": table["volume_ratio"].to_numpy(),
        "volume_rate": table["volume_rate"].to_numpy(),
        "inflow_ratio": table["inflow_ratio"].to_numpy(),
        "blended": table["blended"].to_numpy(),
    }
    for name in BAND_COLUMNS:
        if name in table:
            columns[name] = table[name].to_numpy()
    return format_table("extraction", header, columns)


#: Band columns an extraction table carries when its bands were computed.
BAND_COLUMNS = (
    "area_ratio_low",
    "area_ratio_high",
    "velocity_ratio_low",
    "velocity_ratio_high",
    "inflow_ratio_low",
    "inflow_ratio_high",
)


def format_history(result, units: str = "imperial", extra: dict | None = None) -> str:
    """A force-time history with its summary in the header (``predict --out``)."""
    u = unit_table(units)
    header = {
        "mode": result.options.mode,
        **condition_lines(result.conditions, units),
        "max_force": quantity_text(result.max_force, "force", units),
        "peak_time": quantity_text(result.peak_time, "time", units),
        "filling_time_computed": quantity_text(result.filling_time, "time", units),
        "velocity_at_fill": quantity_text(result.velocity_at_fill, "velocity", units),
        "opening_force_factor": f"{result.opening_force_factor:.6g}",
        **(extra or {}),
    }
    columns = {}
    for name, kind in HISTORY_COLUMNS.items():
        values = result.history[name].to_numpy()
        unit = u[kind]
        label = f"{name} [{unit}]" if unit else name
        columns[label] = from_si(values, unit, kind) if unit else values
    return format_table("history", header, columns, digits=HISTORY_DIGITS)
