"""Extraction of many records for ``extract``, ``derive`` and ``validate``.

The extraction options they share, and the extraction of a dataset's records
(in process, or on Dask in one chunk of records per worker).
"""

from __future__ import annotations

import argparse

__all__ = ["add_extraction_options", "extract_chunk", "extract_all"]


def _degree(text: str):
    from parashock.options import DEGREE_CRITERIA

    if text in DEGREE_CRITERIA:
        return text
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected an integer or one of {', '.join(DEGREE_CRITERIA)}, found '{text}'"
        ) from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a degree >= 1, found {value}")
    return value


def _degree_cap_arg(text: str):
    if text == "auto":
        return text
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected an integer or 'auto', found '{text}'"
        ) from None


def add_extraction_options(p):
    """The extraction options, and ``--skip-bad``."""
    group = p.add_argument_group("extraction options")
    group.add_argument(
        "--force-degree",
        type=_degree,
        default="bic",
        help="force fit degree, or bic, aic, cv (default bic)",
    )
    group.add_argument(
        "--max-degree",
        type=_degree_cap_arg,
        default="auto",
        help="largest degree tried, or auto (from the sample count, widened "
        "while the criterion sits at the cap; default)",
    )
    group.add_argument(
        "--velocity",
        choices=("load_equation", "paper_eq7"),
        default="load_equation",
        help="velocity from the impulse (default: "
        "the load's equation of motion; paper_eq7: Eq. 7 as printed)",
    )
    group.add_argument(
        "--blend-below",
        type=float,
        default=0.15,
        help="T_b of the T -> 0 treatment of phi (default 0.15; 0 disables)",
    )
    from parashock.options import DEFAULT_EXTRACTION, EXTRACTION_METHODS

    group.add_argument(
        "--extraction",
        choices=EXTRACTION_METHODS,
        default=DEFAULT_EXTRACTION,
        help="paper: the paper's steps; joint: then each test's continuity model "
        f"fitted to its force and film together (default {DEFAULT_EXTRACTION})",
    )
    p.add_argument(
        "--skip-bad",
        action="store_true",
        help="go on past files and records that cannot be used, listing them",
    )


def extract_chunk(item):
    """Some records' extractions, each its result or its input error (for a worker).

    The warnings raised come back with them, to be shown by the main process as
    its own (a Dask worker would print them in Python's raw format).
    """
    import warnings

    from parashock.extraction import extract_many

    records, settings = item
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        outcomes = extract_many(records, errors="report", **settings)
    return outcomes, [(w.category, str(w.message)) for w in caught]


def extract_all(args, records, options, bands=False):
    """Extract every record; with --skip-bad, list those that fail instead.

    The records are extracted together (the joint fits in lockstep); with --workers
    or --scheduler, on Dask, in one chunk of records per worker (each record's
    result is the same whatever the chunks).
    """
    from parashock.exceptions import ExtractionError

    settings = {
        "force_degree": args.force_degree,
        "max_degree": args.max_degree,
        "velocity": args.velocity,
        "blend_below": args.blend_below,
        "options": options,
        "method": args.extraction,
        "bands": bands,
        "band_level": getattr(args, "level", 0.9),
    }
    todo, skipped = _extractable(records)
    outcomes = _extract_in_chunks(args, todo, settings)
    results = []
    for record, outcome in zip(todo, outcomes, strict=True):
        if isinstance(outcome, Exception):
            if not args.skip_bad:
                raise outcome
            skipped.append((record.source or record.test_id, str(outcome)))
        else:
            results.append(outcome)
    if not results:
        raise ExtractionError("no record could be extracted (records need force and area)")
    return results, skipped


def _extractable(records):
    """``(records to extract, [(source, why)] of those with nothing to extract)``."""
    todo, skipped = [], []
    for record in records:
        if record.has_force and not record.has_area:
            # valid input (validate takes it), with nothing to extract: a notice
            skipped.append(
                (
                    record.source or record.test_id,
                    "force only: no projected area to extract from (validate uses it)",
                )
            )
            continue
        todo.append(record)
    return todo, skipped


def _extract_in_chunks(args, todo, settings):
    """Each record's outcome (result or error), in order, from chunks on Dask.

    In process (one chunk), the extraction's own bar counts the records; on Dask,
    a bar counts the chunks as they come back (the workers show none). Both on
    stderr, when it is a terminal (:func:`~parashock.progress.show_progress`).
    """
    import warnings

    from parashock.cluster import dask_client, run_all
    from parashock.progress import progress_bar

    workers, scheduler = getattr(args, "workers", 1), getattr(args, "scheduler", None)
    pieces = max(1, min(len(todo), workers if not scheduler else 2 * workers))
    chunks = [todo[k::pieces] for k in range(pieces)]
    with dask_client(workers, scheduler) as client:
        if client is None:
            done = [extract_chunk((c, {**settings, "progress": "auto"})) for c in chunks]
        else:
            items = [(c, {**settings, "progress": False}) for c in chunks]
            bar = progress_bar(
                "auto", total=pieces, desc="extract", unit="chunk", leave=False
            )
            try:
                done = run_all(extract_chunk, items, client, bar)
            finally:
                bar.close()
    by_record = {}
    for chunk, (outcome, caught) in zip(chunks, done, strict=True):
        by_record.update({id(r): o for r, o in zip(chunk, outcome, strict=True)})
        for category, message in caught:
            warnings.warn(message, category, stacklevel=3)  # at the command's call
    return [by_record[id(r)] for r in todo]
