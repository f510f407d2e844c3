"""A whole-flight log with the openings found in it (``import --plot``)."""

from __future__ import annotations

import numpy as np

from parashock.plots._common import finish, plt

__all__ = ["plot_log"]


def plot_log(log, path=None, *, highlight=(), ax=None):
    """Draw a whole log: the load factor, each opening's crop and its time zero.

    Parameters
    ----------
    log : FlightLog
        From :func:`~parashock.ingest.scan_log` (or an import's ``result.log``).
    path : str or pathlib.Path, optional
        Write the figure here (PNG, SVG, PDF by the suffix).
    highlight : sequence of int, optional
        Event numbers drawn as imported (the others as found).
    ax : matplotlib.axes.Axes, optional
        Draw into these axes.

    Returns
    -------
    matplotlib.figure.Figure
        ``|f|`` in g for an accelerometer, ``F / W`` for a load cell, against the
        log's clock: each event's crop shaded, its snatch (t = 0) and line stretch
        marked, its number over its peak.
    """
    fig, ax = (ax.figure, ax) if ax is not None else plt.subplots(figsize=(10, 4))
    t = log.time
    s = log.force / log.weight
    label = "|f| [g]" if log.kind == "specific-force" else "F / W [-]"
    ax.plot(t, s, color="0.25", lw=0.6, label=label)
    for e in log.events:
        chosen = e.number in highlight
        colour = "tab:red" if chosen else "tab:blue"
        # the record: snatch to the crop's end; lighter, the pre-trigger margin (kept
        # for the tare, dropped from the record)
        ax.axvspan(t[e.snatch], t[e.end - 1], color=colour, alpha=0.18 if chosen else 0.1)
        ax.axvspan(t[e.start], t[e.snatch], color=colour, alpha=0.06)
        ax.axvline(t[e.snatch], color=colour, lw=1.0)
        ax.axvline(t[e.stretch], color=colour, lw=0.6, ls=":")
        ax.annotate(
            f"{e.number}: t = 0 at {t[e.snatch]:.3f} s",
            (t[e.snatch], e.peak_factor),
            xytext=(4, 2),
            textcoords="offset points",
            fontsize=8,
            color=colour,
        )
    ax.axhline(1.0, color="0.6", lw=0.5, ls="--")
    ax.set_xlabel(f"time on the log's clock [s] ({log.clock.name})")
    ax.set_ylabel(label)
    ax.set_xlim(float(t[0]), float(t[-1]))
    ax.set_ylim(min(-0.2, float(np.min(s))), 1.08 * float(np.max(s)))
    ax.set_title(
        f"{log.table.source.split('/')[-1]}: {len(log.events)} opening"
        + ("s" if len(log.events) != 1 else "")
        + " (shaded: the record, lighter: its pre-trigger margin; solid: the snatch; "
        "dotted: line stretch)",
        fontsize=9,
    )
    return finish(fig, path)
