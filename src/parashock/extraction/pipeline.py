"""Extraction of the input functions from one test record (paper Section III).

:func:`extract` runs the whole inverse half of the method on one record:

1. force: least-squares polynomial F(T) (:mod:`parashock.extraction.forcefit`);
2. velocity: impulse equation, Eq. 7, or the load's equation of motion
   (:mod:`parashock.extraction.velocity`);
3. area: smooth, monotone fit of the film samples, a(T) = Sp / Sp(T = 1)
   (:mod:`parashock.extraction.areafit`), and the canopy geometry, Eqs. 8-10, 20-21
   (:mod:`parashock.physics.geometry`), with d(V/V_max)/dT by the chain rule;
4. inflow: Eqs. 11-12 (:mod:`parashock.extraction.inflow`), blended to phi(0) = 1 below T_b.

The result holds the per-test function table on a grid of T and every fit's
diagnostics; :meth:`ExtractionResult.functions` gives the test's own pair of input
functions for the forward model.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from parashock.exceptions import (
    DataWarning,
    ExtractionError,
    GeometryDomainError,
    OptionsError,
)
from parashock.extraction.areafit import AREA_AFTER_FILL, MIN_FRAMES, AreaFit, fit_area
from parashock.extraction.forcefit import ForceFit, fit_force
from parashock.extraction.inflow import blend_initial, inflow_ratio
from parashock.extraction.velocity import VelocityHistory, impulse_velocity
from parashock.functions import InputFunctions
from parashock.io.record_csv import TestRecord
from parashock.options import ModelOptions
from parashock.physics.geometry import CanopyGeometry, get_cap

__all__ = [
    "ExtractionResult",
    "extract",
    "extract_many",
    "DEFAULT_GRID",
    "EXTRACTION_COLUMNS",
]

DEFAULT_GRID = np.round(np.linspace(0.0, 1.0, 101), 12)
"""The default grid of T: 0 to 1 by 0.01."""

#: Columns of the per-test function table, with their meaning.
EXTRACTION_COLUMNS = {
    "T": "dimensionless time t/t_f",
    "force": "force fit [N]",
    "velocity_ratio": "v/v_s",
    "projected_area_ratio": "Sp/S0 (the area fit)",
    "area_ratio": "a = Sp/Sp(T=1)",
    "inlet_diameter_ratio": "d/D0",
    "inlet_area_ratio": "S_in/S0",
    "volume_ratio": "V/V_max",
    "volume_rate": "d(V/V_max)/dT",
    "inflow_ratio": "phi = v_in*/v",
    "blended": "phi replaced by the T -> 0 treatment",
}


@dataclass
class ExtractionResult:
    """The input functions of one test and how they were obtained.

    Attributes
    ----------
    test_id : str
        The record's test id.
    record : TestRecord
        The record extracted from.
    table : pandas.DataFrame
        The columns of :data:`EXTRACTION_COLUMNS` on the grid of T (SI for
        ``force``).
    force_fit : ForceFit
    area_fit : AreaFit
    velocity : VelocityHistory
    options : ModelOptions
    blend_below : float
        T_b. [-]
    settings : dict
        The choices made (degree rule, velocity method...).
    """

    test_id: str
    record: TestRecord
    table: pd.DataFrame
    force_fit: ForceFit
    area_fit: AreaFit
    velocity: VelocityHistory
    options: ModelOptions
    blend_below: float
    settings: dict = field(default_factory=dict)

    @property
    def conditions(self):
        """The record's conditions."""
        return self.record.conditions

    def functions(self) -> InputFunctions:
        """The test's own pair a(T), phi(T) as :class:`InputFunctions`."""
        return InputFunctions(
            self.table["T"].to_numpy(),
            self.table["area_ratio"].to_numpy(),
            self.table["inflow_ratio"].to_numpy(),
            metadata={"method": "extract", "tests": self.test_id},
        )

    def diagnostics(self) -> dict:
        """Fit diagnostics (SI): force degree and RMS, area RMS, monotone flag..."""
        return {
            "force_fit_degree": self.force_fit.degree,
            "force_fit_criterion": self.force_fit.criterion,
            "force_fit_rms": self.force_fit.residual_rms,
            "force_fit_samples": self.force_fit.n_samples,
            "force_fit_cap": self.force_fit.cap,
            "force_fit_at_cap": self.force_fit.at_cap,
            "area_fit_rms": self.area_fit.residual_rms,
            "area_fit_samples": self.area_fit.n_samples,
            "area_fit_edf": self.area_fit.effective_dof,
            "area_fit_noise": self.area_fit.noise,
            "area_fit_exact": self.area_fit.exact,
            "area_fit_monotone": self.area_fit.monotone,
            "full_open_area_ratio": self.settings["full_open_area_ratio"],
            "full_open_area_source": self.settings["full_open_area_source"],
            "area_at_fill": float(self.area_fit(1.0)),
            "velocity_method": self.velocity.method,
            "blend_below": self.blend_below,
        }


def full_open_ratio(conditions, options: ModelOptions) -> float:
    """Sp_max/S0 of a test: its own (header or film), else the canopy model's. [-]"""
    if conditions.full_open_area_ratio is not None:
        return float(conditions.full_open_area_ratio)
    return float(get_cap(options.cap).full_area_ratio)


def _label(record: TestRecord) -> str:
    """``record 'USAF-44' (path.csv)``: the record named in messages."""
    return f"record '{record.test_id}' ({record.source})"


def _area_samples(record: TestRecord, tf: float, max_start: float):
    t, sp = record.area_trace()
    if t.size == 0:
        raise ExtractionError(
            f"{_label(record)}: the inflow step needs "
            "projected_area (or projected_diameter) samples, found force only"
        )
    T = t / tf
    t, sp, T = t[T >= 0], sp[T >= 0], T[T >= 0]  # pre-trigger frames: not the fill
    frames = int(np.sum(T <= 1.0))
    if frames < MIN_FRAMES:
        raise ExtractionError(
            f"{_label(record)}: expected at least {MIN_FRAMES} film frames from T = 0 "
            f"to T = 1 (t_f = {tf:.4g} s), found {frames}"
        )
    if T.size == 0 or T.max() < 1.0:
        raise ExtractionError(
            f"{_label(record)}: expected area samples up to "
            f"T = 1 (t = t_f = {tf:.4g} s), found the last at T = "
            f"{T.max() if T.size else float('nan'):.3g}"
        )
    # sparse film: the first frame may come up to a frame and a half after T = 0
    start = max(max_start, 1.5 * float(np.median(np.diff(T)))) if T.size > 1 else max_start
    if T.min() > start:
        raise ExtractionError(
            f"{_label(record)}: expected area samples from "
            f"T <= {start:.3g}, found the first at T = {T.min():.3g}"
        )
    # the fill ends at T = 1: the fit takes the frames up to it, and exact samples
    # of the next quarter of t_f to set its level there (film frames after T = 1
    # give the full-open area instead: fit_area leaves them out)
    keep = T <= 1.0 + AREA_AFTER_FILL
    return T[keep], sp[keep]


def _checked_filling_time(record: TestRecord, label: str) -> float:
    """The record's filling time, after checking it has what extraction needs."""
    if not record.has_force:
        raise ExtractionError(f"{label}: expected force samples, found none")
    tf = record.conditions.filling_time
    if tf is None:
        raise ExtractionError(f"{label}: extraction needs the header key 'filling_time'")
    return tf


def _checked_grid(grid) -> np.ndarray:
    grid = DEFAULT_GRID if grid is None else np.asarray(grid, dtype=float)
    if abs(grid[0]) > 1e-12 or abs(grid[-1] - 1) > 1e-12 or np.any(np.diff(grid) <= 0):
        raise OptionsError("grid: expected strictly increasing T from 0 to 1")
    return grid


def _fit_force_history(record: TestRecord, tf: float, degree, max_degree) -> ForceFit:
    """Step 1: the least-squares polynomial F(T) over the fill, 0 <= T <= 1."""
    t_force, f_force = record.force_trace()
    # time increases: the fill's samples are one slice (views, no copies of a long log)
    before = int(np.searchsorted(t_force, 0.0, side="left"))
    if before:
        # pre-trigger data: time 0 is the snatch-force peak, the fit starts there
        warnings.warn(
            f"{_label(record)}: {before} rows at negative time (before the snatch) left "
            "out of the force fit",
            DataWarning,
            stacklevel=3,
        )
    T_force = t_force[before:] / tf
    end = int(np.searchsorted(T_force, 1.0 + 1e-12, side="right"))
    fill = f_force[before : before + end]
    if fill.size and not np.max(fill) > 0:
        raise ExtractionError(
            f"{_label(record)}: expected a riser force that rises above zero during the "
            f"fill, found its largest sample {float(np.max(fill)):g} (in N): no opening "
            "to extract"
        )
    try:
        return fit_force(
            T_force[:end],
            f_force[before : before + end],
            degree,
            max_degree=max_degree,
            domain=(0.0, 1.0),
        )
    except ExtractionError as exc:
        raise ExtractionError(f"{_label(record)}: force fit: {exc}") from None


def _fit_area_history(record: TestRecord, tf: float, max_start, monotone):
    """Step 3: the area fit Sp(T), and a(T) = Sp/Sp(1) with its derivative."""
    label = _label(record)
    T_area, sp = _area_samples(record, tf, max_start)
    try:
        area_fit = fit_area(
            T_area,
            sp,
            monotone=monotone,
            domain=(0.0, max(1.0, float(T_area.max()))),
            break_at=1.0,
        )
    except ExtractionError as exc:
        raise ExtractionError(f"{label}: area fit: {exc}") from None
    sp_full = float(area_fit(1.0))
    if not sp_full > 0:
        raise ExtractionError(f"{label}: the area fit at T = 1 is not positive")

    def area(T):
        return area_fit(T) / sp_full

    def area_rate(T):
        return area_fit.derivative(T) / sp_full

    return area_fit, area, area_rate


def _canopy_and_inflow(T, velocity, area, area_rate, geometry, conditions, tf, label):
    """Steps 3-4: geometry (Eqs. 8-10, 20-21) and inflow (Eqs. 11-12) along T.

    d(V/V_max)/dT comes by the chain rule, dV/dDp dDp/da da/dT, never by
    differencing samples.

    Returns
    -------
    tuple of numpy.ndarray
        ``(a, d [m], S_in [m^2], V [m^3], d(V/V_max)/dT, phi)``.
    """
    a = area(T)
    a_pos = np.maximum(a, 0.0)
    dp = geometry.projected_diameter(a_pos)
    try:
        d, s_in, volume, dvolume = geometry.evaluate(dp)
    except GeometryDomainError as exc:
        raise ExtractionError(f"{label}: {exc}") from None
    with np.errstate(divide="ignore", invalid="ignore"):
        ddp = np.where(
            a_pos > 0,
            geometry.max_projected_diameter * area_rate(T) / (2 * np.sqrt(a_pos)),
            0.0,
        )
    volume_rate = dvolume * ddp / geometry.max_volume
    s0 = geometry.nominal_area
    v_s = conditions.snatch_velocity
    phi = inflow_ratio(
        volume_rate, s_in / s0, velocity / v_s, geometry.max_volume, s0, v_s, tf
    )
    return a, d, s_in, volume, volume_rate, phi


_BLEND_PROBE = 1e-4
"""Half-step of the central difference that gives phi's slope at T_b. [-]"""


def _velocity_grid(grid, blend_below) -> np.ndarray:
    """The grid with the probes around T_b where phi's value and slope are read."""
    if not blend_below > 0:
        return grid
    h = _BLEND_PROBE
    return np.unique(
        np.concatenate([grid, [blend_below - h, blend_below, blend_below + h]])
    )


def _blend_near_start(grid, v_grid, phi, blend_below, label):
    """Step 5: phi on the grid, blended to phi(0) = 1 below T_b (and the marks)."""
    phi_grid = phi[np.searchsorted(v_grid, grid)]
    blended = np.zeros(grid.shape, dtype=bool)
    if blend_below > 0:
        h = _BLEND_PROBE
        k = np.searchsorted(v_grid, [blend_below - h, blend_below, blend_below + h])
        value = float(phi[k[1]])
        slope = float((phi[k[2]] - phi[k[0]]) / (2 * h))
        if not (np.isfinite(value) and np.isfinite(slope)):
            raise ExtractionError(
                f"{label}: the inflow function is undefined at T_b = {blend_below}"
            )
        phi_grid, blended = blend_initial(grid, phi_grid, blend_below, slope, value)
    bad = ~np.isfinite(phi_grid)
    if np.any(bad):
        raise ExtractionError(
            f"{label}: the inflow function is undefined at T = {grid[bad][0]:.3g} (zero "
            "inlet area or velocity); raise blend_below"
        )
    return phi_grid, blended


def extract(
    record: TestRecord,
    *,
    grid=None,
    force_degree: int | str = "bic",
    max_degree: int | str = "auto",
    velocity: str = "load_equation",
    area_monotone: bool | str = "auto",
    blend_below: float = 0.15,
    options: ModelOptions | None = None,
    max_area_start: float = 0.05,
    bands: bool = False,
    band_level: float = 0.9,
    resamples: int = 200,
    method: str | None = None,
) -> ExtractionResult:
    """Extract the area and inflow functions of one test record (Section III).

    The steps, each a function of this module: fit the force (step 1), integrate
    the velocity (step 2, Eq. 7 or the load's equation), fit the area (step 3),
    evaluate the canopy geometry and the inflow (steps 3-4, Eqs. 8-12, 20-21),
    blend near T = 0 (step 5).

    Parameters
    ----------
    record : TestRecord
        A record with force and projected-area samples and a filling time.
    grid : array_like, optional
        Grid of T from 0 to 1 (default 0 to 1 by 0.01).
    force_degree : int or {"bic", "aic", "cv"}, optional
        Polynomial degree of the force fit, or the rule that chooses it.
    max_degree : int or "auto", optional
        Largest degree tried; ``"auto"`` (default) follows the sample count and
        widens while the criterion sits at the cap
        (:func:`~parashock.extraction.forcefit.fit_force`).
    velocity : {"load_equation", "paper_eq7"}, optional
        How v(T) follows from the force (see :mod:`parashock.extraction.velocity`).
    area_monotone : {"auto", True, False}, optional
        Monotone constraint of the area fit.
    blend_below : float, optional
        T_b: below it phi is replaced by the blend to phi(0) = 1 (0 disables).
    options : ModelOptions, optional
        The canopy model (cap, apparent mass, T_0 rule, gravity) shared with the
        forward solver.
    max_area_start : float, optional
        Latest T of the first area sample (or a frame and a half, if later).
    bands : bool, optional
        Add the bootstrap bands of a(T), v/v_s and phi(T) at ``band_level``
        (columns ``<name>_low`` and ``<name>_high``; see
        :mod:`parashock.extraction.bands`).
    band_level : float, optional
        Level of the bands. [-]
    resamples : int, optional
        Bootstrap resamples of the bands.
    method : {"paper", "joint"}, optional
        ``"paper"``: the paper's steps above. ``"joint"``: those, then the test's
        continuity model fitted to its force history and film together
        (:func:`~parashock.extraction.joint.joint_extract`); its bands come from
        the fit's covariance. Default:
        :data:`~parashock.extraction.joint.DEFAULT_EXTRACTION` (``"joint"``).

    Returns
    -------
    ExtractionResult

    Raises
    ------
    ExtractionError
        No force, no area samples, area samples that stop before T = 1, no
        filling time, or a velocity that reaches zero.

    References
    ----------
    .. [1] Heinrich, H. G. and Saari, D. P., "Parachute opening shock calculations
       with experimentally established input functions", Journal of Aircraft,
       15(2), 1978, Section III.
    """
    from parashock.extraction.joint import DEFAULT_EXTRACTION

    method = DEFAULT_EXTRACTION if method is None else method
    _check_method(method, bands, band_level)
    options = options or ModelOptions()
    c = record.conditions
    label = _label(record)
    tf = _checked_filling_time(record, label)
    grid = _checked_grid(grid)
    # the film is checked first: a force-only record is told so, not a fit's complaint
    area_fit, area, area_rate = _fit_area_history(record, tf, max_area_start, area_monotone)
    force_fit = _fit_force_history(record, tf, force_degree, max_degree)
    v_grid = _velocity_grid(grid, blend_below)
    try:
        vel = impulse_velocity(
            v_grid,
            force_fit,
            c,
            filling_time=tf,
            method=velocity,
            area=(area, area_rate),
            options=options,
        )
    except ExtractionError as exc:
        raise ExtractionError(f"{label}: {exc}") from None
    full_open = full_open_ratio(c, options)
    geometry = CanopyGeometry(
        c.nominal_diameter, c.line_length, options.cap, full_area_ratio=full_open
    )
    a, d, s_in, volume, volume_rate, phi = _canopy_and_inflow(
        v_grid, vel.velocity, area, area_rate, geometry, c, tf, label
    )
    phi_grid, blended = _blend_near_start(grid, v_grid, phi, blend_below, label)
    on_grid = np.searchsorted(v_grid, grid)
    s0 = geometry.nominal_area
    table = pd.DataFrame(
        {
            "T": grid,
            "force": force_fit(grid),
            "velocity_ratio": vel.velocity[on_grid] / c.snatch_velocity,
            "projected_area_ratio": area_fit(grid) / s0,
            "area_ratio": a[on_grid],
            "inlet_diameter_ratio": d[on_grid] / c.nominal_diameter,
            "inlet_area_ratio": s_in[on_grid] / s0,
            "volume_ratio": volume[on_grid] / geometry.max_volume,
            "volume_rate": volume_rate[on_grid],
            "inflow_ratio": phi_grid,
            "blended": blended,
        }
    )
    result = ExtractionResult(
        test_id=record.test_id,
        record=record,
        table=table,
        force_fit=force_fit,
        area_fit=area_fit,
        velocity=vel,
        options=options,
        blend_below=blend_below,
        settings={
            "force_degree": force_degree,
            "max_degree": max_degree,
            "velocity": velocity,
            "area_monotone": area_monotone,
            "filling_time": tf,
            "full_open_area_ratio": full_open,
            "full_open_area_source": record.full_open_area_source,
            "max_area_start": max_area_start,
            "extraction": "paper",
        },
    )
    return _finish([result], method, bands, band_level, resamples, "raise")[0]


def _finish(results, method, bands, band_level, resamples, errors):
    """The paper extractions ``results`` through the joint fit and the bands."""
    if method == "joint":
        from parashock.extraction.joint import joint_extract_many

        good = [k for k, r in enumerate(results) if not isinstance(r, Exception)]
        fitted = joint_extract_many(
            [results[k] for k in good], level=band_level if bands else None, errors=errors
        )
        results = list(results)
        for k, r in zip(good, fitted, strict=True):
            results[k] = r
    elif bands:
        from parashock.extraction.bands import extraction_bands

        for result in results:
            if isinstance(result, Exception):
                continue
            for name, values in extraction_bands(
                result, level=band_level, resamples=resamples
            ).items():
                result.table[name] = values
    for result in results:
        if bands and not isinstance(result, Exception):
            result.settings["band_level"] = band_level
    return results


def extract_many(records, *, errors: str = "raise", method: str | None = None, **settings):
    """:func:`extract` of many records; the joint fits solved together.

    The paper's steps run record by record; the joint fits of all the records run in
    lockstep (:func:`~parashock.extraction.joint.joint_extract_many`): 0.5 s a
    record against 3.4 s one by one. Each record's
    result is the one :func:`extract` gives it alone.

    Parameters
    ----------
    records : sequence of TestRecord
    errors : {"raise", "report"}, optional
        A record that cannot be extracted: raise its error, or put the
        :class:`~parashock.exceptions.ExtractionError` (or input error) in its place.
    method : {"paper", "joint"}, optional
        As for :func:`extract`.
    **settings
        The other keywords of :func:`extract`.

    Returns
    -------
    list
        An :class:`ExtractionResult` (or, with ``errors="report"``, an exception) per
        record.
    """
    from parashock.exceptions import InputError
    from parashock.extraction.joint import DEFAULT_EXTRACTION

    method = DEFAULT_EXTRACTION if method is None else method
    bands = settings.pop("bands", False)
    band_level = settings.pop("band_level", 0.9)
    resamples = settings.pop("resamples", 200)
    _check_method(method, bands, band_level)
    results = []
    for record in records:
        try:
            results.append(extract(record, method="paper", **settings))
        except (ExtractionError, InputError) as exc:
            if errors == "raise":
                raise
            results.append(exc)
    return _finish(results, method, bands, band_level, resamples, errors)


def _check_method(method, bands, band_level):
    from parashock.extraction.joint import EXTRACTION_METHODS

    if method not in EXTRACTION_METHODS:
        raise OptionsError(
            f"method: expected one of {', '.join(EXTRACTION_METHODS)}, found {method!r}"
        )
    if bands and not 0 < band_level < 1:
        raise OptionsError(f"band_level: expected a level in (0, 1), found {band_level}")
