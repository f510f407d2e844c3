"""The input functions of the opening-shock model: area a(T) and inflow phi(T).

An :class:`InputFunctions` is a table of a(T) = Sp/Sp_max and phi(T) = v_in*/v on a
grid of T from 0 to 1, with an interpolant and the interpolant's own derivative da/dT,
never finite differences of the table. The area table is interpolated by a
monotonicity-preserving cubic (the cubic spline's knot slopes through Hyman's filter,
:func:`area_interpolant`): a monotone table gives a monotone a(T), so da/dT >= 0
wherever the table does not decrease, which a C2 cubic spline does not guarantee (it
overshoots between steep and flat parts). The inflow table, which is not monotone, is
interpolated by a C2 cubic spline.
Beyond T = 1 the canopy is fully open: a = 1, da/dT = 0, and phi keeps its value at
T = 1.

Function tables are read and written in the ``# parashock functions v1`` format
(CSV; or HDF5 for an ``.h5`` path)::

    # parashock functions v1
    # method: mean
    # tests: USAF-44, ...
    # parashock_version: ...
    T,area_ratio,inflow_ratio,area_ratio_std,inflow_ratio_std
    0.0,...
"""

from __future__ import annotations

import datetime as _dt
import io
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.interpolate import CubicHermiteSpline, CubicSpline

from parashock.exceptions import FileFormatError, FunctionTableError

__all__ = [
    "FUNCTIONS_MAGIC",
    "InputFunctions",
    "area_interpolant",
    "inflow_interpolant",
    "read_functions",
    "write_functions",
    "format_functions",
    "parse_functions",
]

FUNCTIONS_MAGIC = "# parashock functions v1"
_REQUIRED = ("T", "area_ratio", "inflow_ratio")


def area_interpolant(T, area_ratio) -> CubicHermiteSpline:
    """The interpolant of an area table: a monotonicity-preserving cubic.

    The C2 cubic spline's slopes at the knots, limited where they would let the
    interpolant leave the data's shape (the Hyman filter): at every knot where
    the data are monotone, the slope takes the sign of the data and at most three
    times the smaller neighbouring secant slope, which keeps each piece monotone
    (Fritsch and Carlson's sufficient condition); where the data are flat or turn,
    the slope is zero. Where no slope is limited the interpolant is the cubic
    spline itself (fourth-order accurate); everywhere it is C1 with da/dT its own.

    Parameters
    ----------
    T : array_like
        Grid of T. [-]
    area_ratio : array_like
        a(T) on the grid, shape (m,), or several tables as columns, (m, n). [-]

    Returns
    -------
    scipy.interpolate.CubicHermiteSpline
        Monotone between monotone data; its ``derivative()`` is da/dT.

    References
    ----------
    .. [1] J. M. Hyman, "Accurate monotonicity preserving cubic interpolation",
       SIAM J. Sci. Stat. Comput. 4(4), 645-654, 1983.
    .. [2] F. N. Fritsch and R. E. Carlson, "Monotone piecewise cubic
       interpolation", SIAM J. Numer. Anal. 17(2), 238-246, 1980.
    """
    x = np.asarray(T, dtype=float)
    y = np.asarray(area_ratio, dtype=float)
    slopes = CubicSpline(x, y, axis=0).derivative()(x)
    shape = (-1,) + (1,) * (y.ndim - 1)
    secant = np.diff(y, axis=0) / np.diff(x).reshape(shape)
    left = np.concatenate([secant[:1], secant], axis=0)  # secant before each knot
    right = np.concatenate([secant, secant[-1:]], axis=0)  # secant after it
    monotone = left * right > 0
    bound = 3.0 * np.minimum(np.abs(left), np.abs(right))
    limited = np.sign(right) * np.clip(np.sign(right) * slopes, 0.0, bound)
    slopes = np.where(monotone, limited, 0.0)
    return CubicHermiteSpline(x, y, slopes, axis=0)


def inflow_interpolant(T, inflow_ratio) -> CubicSpline:
    """The interpolant of an inflow table: a C2 cubic spline (not-a-knot ends).

    Parameters
    ----------
    T : array_like
        Grid of T. [-]
    inflow_ratio : array_like
        phi(T) on the grid, shape (m,), or several tables as columns, (m, n). [-]

    Returns
    -------
    scipy.interpolate.CubicSpline
    """
    return CubicSpline(T, inflow_ratio, axis=0)


AREA_RATIO_MAX = 3.0
"""The largest area ratio Sp/Sp_max a table may hold: an overinflation beyond three
times the full-open area is no canopy's. [-]"""

AREA_MONOTONE_TOLERANCE = 1e-9
"""A function table's area ratio never falls by more than this fraction from one
grid point to the next (the derived tables' areas grow monotonically to 1). [-]"""

INFLOW_RATIO_MAX = 100.0
"""The largest magnitude of the inflow ratio a table may hold (the derived tables lie
within 0 to 1). [-]"""


@dataclass(eq=False)
class InputFunctions:
    """A tabulated pair of area and inflow functions on 0 <= T <= 1.

    Parameters
    ----------
    T : array_like
        Dimensionless time grid, strictly increasing from 0 to 1. [-]
    area_ratio : array_like
        a(T) = Sp / Sp_max, positive, 1 at T = 1. [-]
    inflow_ratio : array_like
        phi(T) = v_in* / v. [-]
    extra : pandas.DataFrame, optional
        Further columns on the same grid (spread of the tests...).
    metadata : dict, optional
        Provenance (method, tests, options...), written as header lines.
    source : str, optional
        The file it was read from, for error messages.
    """

    T: np.ndarray
    area_ratio: np.ndarray
    inflow_ratio: np.ndarray
    extra: pd.DataFrame = field(default_factory=pd.DataFrame)
    metadata: dict = field(default_factory=dict)
    source: str | None = None

    def __post_init__(self):
        self.T = np.asarray(self.T, dtype=float).copy()
        self.area_ratio = np.asarray(self.area_ratio, dtype=float).copy()
        self.inflow_ratio = np.asarray(self.inflow_ratio, dtype=float).copy()
        self._validate()
        # the interpolants are built when first used: a batch solve stacks the
        # tables of its pairs and never needs each pair's own
        self._splines = None

    def _spline(self, which: str):
        if self._splines is None:
            area = area_interpolant(self.T, self.area_ratio)
            self._splines = {
                "area": area,
                "area_rate": area.derivative(),
                "inflow": inflow_interpolant(self.T, self.inflow_ratio),
            }
        return self._splines[which]

    def _validate(self) -> None:
        def fail(message, column):
            raise FunctionTableError(message, source=self.source, field=column)

        t, a, phi = self.T, self.area_ratio, self.inflow_ratio
        if t.ndim != 1 or t.size < 4:
            fail(f"expected at least 4 grid points of T, found {t.size}", "T")
        if a.shape != t.shape or phi.shape != t.shape:
            fail(f"expected {t.size} values per column, found {a.size} and {phi.size}", "T")
        for name, values in (("T", t), ("area_ratio", a), ("inflow_ratio", phi)):
            if not np.all(np.isfinite(values)):
                fail("expected finite numbers, found NaN or inf", name)
        if abs(t[0]) > 1e-9:
            fail(f"expected the table to start at T = 0, found T = {t[0]:g}", "T")
        if abs(t[-1] - 1) > 1e-9:
            fail(f"expected the table to end at T = 1, found T = {t[-1]:g}", "T")
        if np.any(np.diff(t) <= 0):
            fail("expected strictly increasing T", "T")
        if np.any(a <= 0):
            k = int(np.argmax(a <= 0))
            fail(
                f"expected a positive area ratio, found {a[k]:g} at T = {t[k]:g}",
                "area_ratio",
            )
        if abs(a[-1] - 1) > 1e-3:
            fail(f"expected area_ratio = 1 at T = 1, found {a[-1]:.6g}", "area_ratio")
        if np.any(a > AREA_RATIO_MAX):
            k = int(np.argmax(a > AREA_RATIO_MAX))
            fail(
                f"expected an area ratio of at most {AREA_RATIO_MAX:g}, found {a[k]:g} at "
                f"T = {t[k]:g}",
                "area_ratio",
            )
        if np.any(np.abs(phi) > INFLOW_RATIO_MAX):
            k = int(np.argmax(np.abs(phi) > INFLOW_RATIO_MAX))
            fail(
                f"expected an inflow ratio within +-{INFLOW_RATIO_MAX:g}, found "
                f"{phi[k]:g} at T = {t[k]:g}",
                "inflow_ratio",
            )
        self.T[0], self.T[-1] = 0.0, 1.0

    # ------------------------------------------------------------------ evaluation

    def area(self, T):
        """Area function a(T) = Sp / Sp_max (1 beyond T = 1). [-]"""
        t = np.asarray(T, dtype=float)
        return np.where(t > 1.0, 1.0, self._spline("area")(np.clip(t, 0.0, 1.0)))

    def area_rate(self, T):
        """da/dT of the interpolant, its left limit at T = 1, and 0 beyond. [-]"""
        t = np.asarray(T, dtype=float)
        return np.where(t > 1.0, 0.0, self._spline("area_rate")(np.clip(t, 0.0, 1.0)))

    def inflow(self, T):
        """Inflow function phi(T) = v_in*/v (phi(1) beyond T = 1). [-]"""
        t = np.asarray(T, dtype=float)
        return self._spline("inflow")(np.clip(t, 0.0, 1.0))

    @property
    def spline_area(self) -> CubicHermiteSpline:
        """The shape-preserving interpolant of the area table."""
        return self._spline("area")

    @property
    def spline_inflow(self) -> CubicSpline:
        """The cubic spline through the inflow table."""
        return self._spline("inflow")

    def on_grid(self, T) -> InputFunctions:
        """The same functions tabulated on another grid of T (0 to 1)."""
        grid = np.asarray(T, dtype=float)
        return InputFunctions(
            grid, self.area(grid), self.inflow(grid), metadata=dict(self.metadata)
        )

    def to_frame(self) -> pd.DataFrame:
        """The table as a DataFrame (``T``, ``area_ratio``, ``inflow_ratio``, extras)."""
        frame = pd.DataFrame(
            {"T": self.T, "area_ratio": self.area_ratio, "inflow_ratio": self.inflow_ratio}
        )
        for column in self.extra.columns:
            frame[column] = self.extra[column].to_numpy()
        return frame

    def __repr__(self) -> str:
        method = self.metadata.get("method", "?")
        return (
            f"InputFunctions(method={method!r}, n={self.T.size}, "
            f"a(0)={self.area_ratio[0]:.4g})"
        )


# ---------------------------------------------------------------------------- tables


def format_functions(functions: InputFunctions) -> str:
    """Write a function table as ``# parashock functions v1`` CSV text."""
    from parashock import __version__

    meta = {
        "parashock_version": __version__,
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }
    meta.update(functions.metadata)
    out = io.StringIO()
    out.write(FUNCTIONS_MAGIC + "\n")
    for key, value in meta.items():
        text = value if isinstance(value, str) else json.dumps(value)
        out.write(f"# {key}: {' '.join(str(text).split())}\n")
    frame = functions.to_frame()
    out.write(",".join(frame.columns) + "\n")
    for row in frame.itertuples(index=False):
        out.write(",".join(repr(float(v)) for v in row) + "\n")
    return out.getvalue()


def parse_functions(text: str, source: str | None = None) -> InputFunctions:
    """Read a function table from CSV text (see :func:`read_functions`)."""
    lines = text.splitlines()
    if not lines or lines[0].strip() != FUNCTIONS_MAGIC:
        found = lines[0].strip()[:60] if lines else "an empty file"
        raise FunctionTableError(
            f"expected the first line '{FUNCTIONS_MAGIC}', found '{found}'",
            source=source,
            line=1,
        )
    metadata: dict[str, str] = {}
    i = 1
    while i < len(lines) and lines[i].startswith("#"):
        key, sep, value = lines[i][1:].partition(":")
        if sep:
            metadata[key.strip()] = value.strip()
        i += 1
    if i >= len(lines):
        raise FunctionTableError(
            "expected a table after the header, found none", source=source
        )
    columns = [c.strip() for c in lines[i].split(",")]
    missing = [c for c in _REQUIRED if c not in columns]
    if missing:
        raise FunctionTableError(
            f"expected the columns {', '.join(_REQUIRED)}, found {', '.join(columns)}",
            source=source,
            line=i + 1,
            field=missing[0],
        )
    rows = []
    for lineno, line in enumerate(lines[i + 1 :], start=i + 2):
        if not line.strip():
            continue
        cells = line.split(",")
        if len(cells) != len(columns):
            raise FunctionTableError(
                f"expected {len(columns)} cells, found {len(cells)}",
                source=source,
                line=lineno,
            )
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            raise FunctionTableError(
                f"expected numbers, found '{line.strip()[:60]}'", source=source, line=lineno
            ) from None
    if not rows:
        raise FunctionTableError("expected table rows, found none", source=source)
    frame = pd.DataFrame(np.array(rows), columns=columns)
    return _from_frame(frame, metadata, source)


def _from_frame(frame: pd.DataFrame, metadata: dict, source) -> InputFunctions:
    area = frame["area_ratio"].to_numpy()
    falls = np.flatnonzero(np.diff(area) < -AREA_MONOTONE_TOLERANCE * np.abs(area[1:]))
    if falls.size:
        k = int(falls[0]) + 1
        raise FunctionTableError(
            f"expected an area ratio that never falls, found {area[k]:g} after "
            f"{area[k - 1]:g} at T = {frame['T'].iloc[k]:g}",
            source=source,
            field="area_ratio",
        )
    extra = frame[[c for c in frame.columns if c not in _REQUIRED]].reset_index(drop=True)
    return InputFunctions(
        frame["T"].to_numpy(),
        frame["area_ratio"].to_numpy(),
        frame["inflow_ratio"].to_numpy(),
        extra=extra,
        metadata=metadata,
        source=source,
    )


def read_functions(path) -> InputFunctions:
    """Read a function table (``# parashock functions v1`` CSV, or ``.h5``).

    Parameters
    ----------
    path : str or pathlib.Path
        The table.

    Returns
    -------
    InputFunctions

    Raises
    ------
    FunctionTableError
        Malformed table, or functions that are not physical (non-positive area,
        grid not from 0 to 1).
    """
    path = Path(path)
    if path.suffix.lower() in {".h5", ".hdf5"}:
        return _read_functions_h5(path)
    from parashock.io.csvtext import read_text

    return parse_functions(read_text(path), source=str(path))


def write_functions(functions: InputFunctions, path) -> Path:
    """Write a function table to CSV (or HDF5 for ``.h5``), whole or not at all."""
    from parashock.io.atomic import atomic_write, atomic_write_text

    path = Path(path)
    if path.suffix.lower() in {".h5", ".hdf5"}:
        return atomic_write(path, lambda tmp: _write_functions_h5(functions, tmp))
    return atomic_write_text(path, format_functions(functions))


def _write_functions_h5(functions: InputFunctions, path: Path) -> None:
    import h5py

    from parashock import __version__

    frame = functions.to_frame()
    with h5py.File(path, "w") as h5:
        h5.attrs["format"] = FUNCTIONS_MAGIC.lstrip("# ")
        h5.attrs["parashock_version"] = __version__
        h5.attrs["metadata"] = json.dumps(functions.metadata, default=str)
        h5.attrs["columns"] = json.dumps(list(frame.columns))
        for column in frame.columns:
            h5.create_dataset(column, data=frame[column].to_numpy(dtype=float))


def _read_functions_h5(path: Path) -> InputFunctions:
    import h5py

    try:
        h5 = h5py.File(path, "r")
    except (OSError, FileNotFoundError) as exc:
        raise FileFormatError(
            f"expected an HDF5 function table, found: {exc}", source=str(path)
        ) from None
    with h5:
        if h5.attrs.get("format") != FUNCTIONS_MAGIC.lstrip("# "):
            raise FunctionTableError(
                "expected an HDF5 file written by parashock as a function table",
                source=str(path),
            )
        columns = json.loads(h5.attrs["columns"])
        frame = pd.DataFrame({c: np.asarray(h5[c][()], dtype=float) for c in columns})
        metadata = json.loads(h5.attrs.get("metadata", "{}"))
    return _from_frame(frame, metadata, str(path))
