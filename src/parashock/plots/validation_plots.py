"""Figures of derived functions and of validation (cf. the paper's Figs. 7-11)."""

from __future__ import annotations

import numpy as np

from parashock.plots._common import finish, plt
from parashock.units import FOOT

__all__ = ["plot_unique_functions", "plot_deviations"]


def plot_unique_functions(functions, extractions=None, path=None, title=None):
    """The derived area and inflow functions with the tests' spread (cf. Fig. 9).

    Parameters
    ----------
    functions : InputFunctions
        A derived pair; its ``*_min``/``*_max`` and ``*_std`` columns, when present,
        draw the spread of the tests.
    extractions : sequence of ExtractionResult, optional
        The tests' own pairs, drawn as thin lines.
    path : str or pathlib.Path, optional
        Write the figure there.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    T = functions.T
    extra = functions.extra
    fig, axes = plt.subplots(2, 1, figsize=(7.0, 7.5), sharex=True)
    for ax, name, label in (
        (axes[0], "area_ratio", "a = Sp / Sp_max"),
        (axes[1], "inflow_ratio", "phi = v_in* / v"),
    ):
        if extractions:
            for e in extractions:
                ax.plot(e.table["T"], e.table[name], color="0.75", lw=0.6)
        if f"{name}_min" in extra:
            ax.fill_between(
                T,
                extra[f"{name}_min"],
                extra[f"{name}_max"],
                color="0.85",
                label="range of the tests",
            )
        if f"{name}_std" in extra:
            values = getattr(functions, name)
            ax.fill_between(
                T,
                values - extra[f"{name}_std"],
                values + extra[f"{name}_std"],
                color="0.6",
                alpha=0.5,
                label="+-1 std of the tests",
            )
        ax.plot(
            T,
            getattr(functions, name),
            "k-",
            lw=2,
            label=f"derived ({functions.metadata.get('method', '')})",
        )
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[1].set_xlabel("T = t / t_f")
    axes[0].set_title(title or "Near-unique area and inflow functions")
    return finish(fig, path)


def plot_deviations(reports: dict, path=None):
    """F_max deviation of every test against D0, for several reports and modes.

    Parameters
    ----------
    reports : dict of str to ValidationReport
        Label (method, leave-one-out...) -> report.
    path : str or pathlib.Path, optional
        Write the figure there.

    Returns
    -------
    matplotlib.figure.Figure
    """
    modes = sorted({m for r in reports.values() for m in r.modes})
    fig, axes = plt.subplots(1, len(modes), figsize=(6.0 * len(modes), 4.5), squeeze=False)
    markers = "osD^v<>x+"
    for ax, mode in zip(axes[0], modes, strict=True):
        for (label, report), marker in zip(reports.items(), markers * 4, strict=False):
            if mode not in report.modes:
                continue
            t = report.table
            d0 = t["nominal_diameter"].to_numpy(float) / FOOT
            dev = t[f"{mode}:deviation"].to_numpy(float)
            rms = np.sqrt(np.nanmean(dev**2))
            ax.semilogx(d0, dev, marker, mfc="none", label=f"{label} (RMS {rms:.1f} %)")
        ax.axhspan(-20, 20, color="0.9", zorder=0)
        ax.axhline(0, color="k", lw=0.8)
        ax.set_xlabel("D0 [ft]")
        ax.set_ylabel("F_max deviation (calc - meas)/meas [%]")
        ax.set_title(mode)
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    return finish(fig, path)
