"""Extraction of the input functions from test records (paper Section III).

:func:`extract` runs the whole inverse half of the method on one record, as the
method reads:

1. the paper's steps (:mod:`parashock.extraction.steps`): force fit, velocity from
   the impulse (Eq. 7) or the load's equation, area fit and canopy geometry
   (Eqs. 8-10, 20-21), inflow (Eqs. 11-12), blend near T = 0;
2. with ``method="joint"`` (the default), the test's continuity model fitted to its
   force history and film together (:mod:`parashock.extraction.joint`), its bands
   from the fit's covariance;
3. with bands and ``method="paper"``, the bootstrap bands
   (:mod:`parashock.extraction.bands`).

:func:`extract_many` does the same for many records, the joint fits in lockstep.
Both take their options whole (:class:`~parashock.options.ExtractionOptions`) or as
keywords.
"""

from __future__ import annotations

from parashock.exceptions import ExtractionError, InputError
from parashock.extraction.bands import extraction_bands
from parashock.extraction.joint import joint_extract_many
from parashock.extraction.result import ExtractionResult
from parashock.extraction.steps import paper_extract
from parashock.options import ExtractionOptions, ModelOptions, extraction_options
from parashock.progress import progress_bar
from parashock.records import TestRecord

__all__ = ["extract", "extract_many"]


def extract(
    record: TestRecord,
    extraction: ExtractionOptions | None = None,
    *,
    options: ModelOptions | None = None,
    **keywords,
) -> ExtractionResult:
    """Extract the area and inflow functions of one test record (Section III).

    The steps, each a function of :mod:`parashock.extraction.steps`: fit the force
    (step 1), integrate the velocity (step 2, Eq. 7 or the load's equation), fit the
    area (step 3), evaluate the canopy geometry and the inflow (steps 3-4, Eqs.
    8-12, 20-21), blend near T = 0 (step 5); then the joint fit or the bands.

    Parameters
    ----------
    record : TestRecord
        A record with force and projected-area samples and a filling time.
    extraction : ExtractionOptions, optional
        How to extract, passed whole (default ``ExtractionOptions()``: BIC degree,
        the load's equation, T_b = 0.15, the joint method, no bands).
    options : ModelOptions, optional
        The canopy model (cap, apparent mass, T_0 rule, gravity) shared with the
        forward solver.
    **keywords
        Changes to ``extraction``, by field name (``grid``, ``force_degree``,
        ``max_degree``, ``velocity``, ``area_monotone``, ``blend_below``,
        ``max_area_start``, ``method``), and ``bands=True`` with ``band_level`` and
        ``resamples`` (:meth:`~parashock.options.ExtractionOptions.with_keywords`).

    Returns
    -------
    ExtractionResult
        The bands, when asked, as columns ``<name>_low`` and ``<name>_high`` of
        its table and ``settings["band_level"]``.

    Raises
    ------
    ExtractionError
        No force, no area samples, area samples that stop before T = 1, no
        filling time, or a velocity that reaches zero.
    OptionsError
        An option out of its range.

    References
    ----------
    .. [1] Heinrich, H. G. and Saari, D. P., "Parachute opening shock calculations
       with experimentally established input functions", Journal of Aircraft,
       15(2), 1978, Section III.
    """
    settings = extraction_options(extraction, **keywords)
    options = options or ModelOptions()
    result = paper_extract(record, settings, options)
    return _finish([result], settings, "raise")[0]


def extract_many(
    records,
    extraction: ExtractionOptions | None = None,
    *,
    options: ModelOptions | None = None,
    errors: str = "raise",
    progress: bool | str = "auto",
    **keywords,
):
    """:func:`extract` of many records; the joint fits solved together.

    The paper's steps run record by record; the joint fits of all the records run in
    lockstep (:func:`~parashock.extraction.joint.joint_extract_many`): 0.5 s a
    record against 3.4 s one by one. Each record's result is the one
    :func:`extract` gives it alone: use this, not a loop of :func:`extract`, for
    a dataset.

    Parameters
    ----------
    records : sequence of TestRecord
    extraction : ExtractionOptions, optional
        As for :func:`extract`.
    options : ModelOptions, optional
        As for :func:`extract`.
    errors : {"raise", "report"}, optional
        A record that cannot be extracted: raise its error, or put the
        :class:`~parashock.exceptions.ExtractionError` (or input error) in its place.
    progress : {"auto", True, False}, optional
        A bar over the records' paper steps, then one over the joint fits, which
        all end together (default ``"auto"``: when stderr is a terminal or in Jupyter;
        :func:`~parashock.progress.show_progress`). It changes no result.
    **keywords
        As for :func:`extract`.

    Returns
    -------
    list
        An :class:`ExtractionResult` (or, with ``errors="report"``, an exception) per
        record.
    """
    settings = extraction_options(extraction, **keywords)
    options = options or ModelOptions()
    records = list(records)
    bar = progress_bar(progress, total=len(records), desc="extract", unit="record")
    try:
        results = []
        for record in records:
            try:
                results.append(paper_extract(record, settings, options))
            except (ExtractionError, InputError) as exc:
                if errors == "raise":
                    raise
                results.append(exc)
            bar.update(1)
    finally:
        bar.close()
    if settings.method != "joint":
        return _finish(results, settings, errors)
    # the joint fits run in lockstep: every record's ends with the last
    good = sum(not isinstance(r, Exception) for r in results)
    bar = progress_bar(progress, total=good, desc="joint fits (lockstep)", unit="record")
    try:
        results = _finish(results, settings, errors)
        bar.update(good)
        return results
    finally:
        bar.close()


def _finish(results, settings: ExtractionOptions, errors):
    """The paper extractions ``results`` through the joint fit and the bands."""
    bands = settings.bands
    if settings.method == "joint":
        good = [k for k, r in enumerate(results) if not isinstance(r, Exception)]
        fitted = joint_extract_many(
            [results[k] for k in good],
            level=bands.level if bands is not None else None,
            errors=errors,
        )
        results = list(results)
        for k, r in zip(good, fitted, strict=True):
            results[k] = r
    elif bands is not None:
        for result in results:
            if isinstance(result, Exception):
                continue
            for name, values in extraction_bands(result, bands).items():
                result.table[name] = values
    for result in results:
        if bands is not None and not isinstance(result, Exception):
            result.settings["band_level"] = bands.level
    return results
