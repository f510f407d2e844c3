"""Figures of one extraction, in the manner of the paper's Figs. 1-5."""

from __future__ import annotations

import numpy as np

from parashock.plots._common import finish, plt, scaled, unit_of

__all__ = ["plot_extraction"]


def plot_extraction(result, path=None, units: str = "imperial"):
    """Five panels: force and fit, velocity, area and inlet area, dV/dT, inflow.

    Parameters
    ----------
    result : ExtractionResult
        One test's extraction.
    path : str or pathlib.Path, optional
        Write the figure there (PNG, SVG or PDF by suffix).
    units : {"imperial", "si"}, optional
        Units of the axes.

    Returns
    -------
    matplotlib.figure.Figure
    """
    record = result.record
    # the table's T: the recorded t_f, or the joint fit's own
    tf = result.settings.get("joint_filling_time", result.settings["filling_time"])
    joint = result.settings.get("extraction") == "joint"
    table = result.table
    T = table["T"].to_numpy()
    c = record.conditions
    fig, axes = plt.subplots(5, 1, figsize=(7.0, 13.0), sharex=True)
    t_f, f_f = record.force_trace()
    u_force = unit_of("force", units)
    ax = axes[0]
    ax.plot(t_f / tf, scaled(f_f, "force", units), ".", ms=2, color="0.6", label="measured")
    ax.plot(
        T,
        scaled(table["force"].to_numpy(), "force", units),
        "k-",
        label="continuity model fitted to force and film"
        if joint
        else f"polynomial fit (degree {result.force_fit.degree})",
    )
    ax.set_ylabel(f"force [{u_force}]")
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{record.test_id}: extraction of the input functions")
    level = result.settings.get("band_level")
    band = f"{100 * level:g} % band" if level else None

    def shade(ax, name, scale=1.0):
        if f"{name}_low" in table:
            ax.fill_between(
                T,
                scale * table[f"{name}_low"].to_numpy(),
                scale * table[f"{name}_high"].to_numpy(),
                color="0.8",
                label=band,
            )

    ax = axes[1]
    shade(ax, "velocity_ratio")
    ax.plot(T, table["velocity_ratio"], "k-")
    ax.set_ylabel("v / v_s")
    ax = axes[2]
    t_a, s_a = record.area_trace()
    s0 = c.nominal_area
    # the band of a(T) in Sp/S0: a times the fit's area at T = 1
    shade(ax, "area_ratio", float(table["projected_area_ratio"].iloc[-1]))
    ax.plot(t_a / tf, s_a / s0, "o", ms=3, mfc="none", color="0.4", label="measured Sp/S0")
    ax.plot(T, table["projected_area_ratio"], "k-", label="fit Sp/S0")
    ax.plot(T, table["inlet_area_ratio"], "k--", label="inlet S_in/S0")
    ax.set_ylabel("area / S0")
    ax.legend(loc="best", fontsize=8)
    ax = axes[3]
    ax.plot(T, table["volume_rate"], "k-")
    ax.set_ylabel("d(V/V_max)/dT")
    ax = axes[4]
    blended = table["blended"].to_numpy()
    phi = table["inflow_ratio"].to_numpy()
    shade(ax, "inflow_ratio")
    ax.plot(T[~blended], phi[~blended], "k-", label="extracted")
    if blended.any():
        edge = np.flatnonzero(blended)[-1] + 2
        ax.plot(T[:edge], phi[:edge], "k--", label="drawn to phi(0) = 1")
    ax.set_ylabel("v_in* / v")
    ax.set_xlabel("T = t / t_f")
    ax.legend(loc="best", fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    return finish(fig, path)
