"""Figures of sweeps: the F_max distribution and its most influential input."""

from __future__ import annotations

import numpy as np

from parashock.plots._common import finish, plt, scaled, unit_of

__all__ = ["plot_sweep"]


def plot_sweep(summary, path=None, units: str = "imperial"):
    """The distribution of F_max, and F_max against the most influential input.

    Parameters
    ----------
    summary : SweepSummary
        A sweep's summary (:func:`parashock.sweeps.sweep`); its rows are every case,
        or a regular subsample of a long sweep.
    path : str or pathlib.Path, optional
        Write the figure there.
    units : {"imperial", "si"}, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    from parashock.sweeps import COLUMN_KINDS

    rows = summary.sample
    force = scaled(rows["max_force"].to_numpy(dtype=float), "force", units)
    ok = np.isfinite(force)
    unit = unit_of("force", units)
    fig, (left, right) = plt.subplots(1, 2, figsize=(11.0, 4.2))
    left.hist(force[ok], bins=min(80, max(10, int(np.sqrt(ok.sum())))), color="0.6")
    for p, value in summary.percentiles.items():
        x = scaled(value, "force", units)
        left.axvline(x, color="tab:red", lw=1, ls="--")
        left.annotate(f"P{p:g}", (x, left.get_ylim()[1] * 0.95), rotation=90, fontsize=8,
                      ha="right", va="top")  # fmt: skip
    left.set_xlabel(f"F_max [{unit}]")
    left.set_ylabel("cases")
    left.set_title(f"{summary.cases:,} cases, {summary.failed} failed")
    if summary.influence:
        name = max(summary.influence, key=lambda k: abs(summary.influence[k]))
        kind = COLUMN_KINDS.get(name, "dimensionless")
        values = rows[name].to_numpy(dtype=float)
        if kind != "dimensionless":
            values = scaled(values, kind, units)
            label = f"{name} [{unit_of(kind, units)}]"
        else:
            label = name
        right.plot(values[ok], force[ok], ".", ms=2, alpha=0.4)
        right.set_xlabel(label)
        right.set_title(f"rank correlation {summary.influence[name]:+.2f}")
    right.set_ylabel(f"F_max [{unit}]")
    for ax in (left, right):
        ax.grid(alpha=0.3)
    return finish(fig, path)
