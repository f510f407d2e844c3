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

A reefed record (``conditions.reefing``) is extracted stage by stage
(:func:`extract_stages`, :mod:`parashock.extraction.staged`): the same three, on
each stage, into a :class:`~parashock.extraction.staged.StagedExtraction`.

:func:`extract_many` does the same for many records, the joint fits in lockstep.
Both take their options whole (:class:`~parashock.options.ExtractionOptions`) or as
keywords.
"""

from __future__ import annotations

from parashock.blasthreads import one_blas_thread
from parashock.exceptions import ExtractionError, InputError
from parashock.extraction.bands import extraction_bands
from parashock.extraction.joint import joint_extract_many
from parashock.extraction.result import ExtractionResult
from parashock.extraction.staged import StagedExtraction, staged_paper_extract
from parashock.extraction.steps import paper_extract
from parashock.options import ExtractionOptions, ModelOptions, extraction_options
from parashock.progress import progress_bar
from parashock.records import TestRecord

__all__ = ["extract", "extract_many", "extract_stages"]


@one_blas_thread
def extract(
    record: TestRecord,
    extraction: ExtractionOptions | None = None,
    *,
    options: ModelOptions | None = None,
    **keywords,
) -> ExtractionResult | StagedExtraction:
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
    ExtractionResult or StagedExtraction
        The bands, when asked, as columns ``<name>_low`` and ``<name>_high`` of
        its table and ``settings["band_level"]``. A reefed record gives a
        :class:`~parashock.extraction.staged.StagedExtraction`
        (:func:`extract_stages`), one result a stage.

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
    if record.conditions.reefing:
        staged = staged_paper_extract(record, settings, options)
        return _finish_staged([staged], settings)[0]
    result = paper_extract(record, settings, options)
    return _finish([result], settings, "raise")[0]


@one_blas_thread
def extract_stages(
    record: TestRecord,
    extraction: ExtractionOptions | None = None,
    *,
    options: ModelOptions | None = None,
    **keywords,
) -> StagedExtraction:
    """Extract a reefed record stage by stage (:mod:`parashock.extraction.staged`).

    The record is split at its disreef times; each stage is extracted as a record of
    its own over its own T = (t - t_start,j) / t_f,j, from its own Conditions (its
    full area and reefing ring; its start velocity the one the previous stage ended
    with), then through the joint fit or the bands as :func:`extract` does.

    Parameters
    ----------
    record : TestRecord
        A record with ``reefing``, force and film (an unreefed one is one stage:
        :func:`extract`'s result).
    extraction, options, **keywords
        As for :func:`extract`: the first stage's; a later stage takes them without
        the blend near T = 0 and without the initial phase
        (:func:`~parashock.extraction.staged.stage_extraction_options`,
        :func:`~parashock.extraction.staged.stage_model_options`).

    Returns
    -------
    StagedExtraction

    Raises
    ------
    ExtractionError
        As :func:`extract`, for any stage (named); a stage cut short before it fills;
        a stage with neither a measured filling time nor a plateau on film.
    """
    settings = extraction_options(extraction, **keywords)
    options = options or ModelOptions()
    staged = staged_paper_extract(record, settings, options)
    return _finish_staged([staged], settings)[0]


@one_blas_thread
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
        An :class:`ExtractionResult` (a
        :class:`~parashock.extraction.staged.StagedExtraction` for a reefed record;
        or, with ``errors="report"``, an exception) per record.
    """
    settings = extraction_options(extraction, **keywords)
    options = options or ModelOptions()
    records = list(records)
    bar = progress_bar(progress, total=len(records), desc="extract", unit="record")
    try:
        results = []
        for record in records:
            try:
                if record.conditions.reefing:
                    results.append(staged_paper_extract(record, settings, options))
                else:
                    results.append(paper_extract(record, settings, options))
            except (ExtractionError, InputError) as exc:
                if errors == "raise":
                    raise
                results.append(exc)
            bar.update(1)
    finally:
        bar.close()
    if settings.method != "joint":
        return _finish_staged(results, settings, errors)
    # the joint fits run in lockstep: every record's ends with the last
    good = sum(not isinstance(r, Exception) for r in results)
    bar = progress_bar(progress, total=good, desc="joint fits (lockstep)", unit="record")
    try:
        results = _finish_staged(results, settings, errors)
        bar.update(good)
        return results
    finally:
        bar.close()


def _finish_staged(results, settings: ExtractionOptions, errors="raise"):
    """:func:`_finish` of records' results, a reefed one's stages among them.

    Every stage is a result of its own in :func:`_finish` (the joint fits of all
    records and stages in lockstep); a reefed record whose stage fails is that
    stage's error.
    """
    flat, owners = [], []
    for k, result in enumerate(results):
        parts = result.stages if isinstance(result, StagedExtraction) else [result]
        flat.extend(parts)
        owners.extend([k] * len(parts))
    if not any(isinstance(r, StagedExtraction) for r in results):
        return _finish(flat, settings, errors)
    finished = _finish(flat, settings, errors)
    out = []
    for k, result in enumerate(results):
        mine = [r for r, owner in zip(finished, owners, strict=True) if owner == k]
        if not isinstance(result, StagedExtraction):
            out.append(mine[0])
            continue
        failed = [r for r in mine if isinstance(r, Exception)]
        out.append(failed[0] if failed else result.with_stages(mine))
    return out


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
