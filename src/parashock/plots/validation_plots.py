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
        draw the spread of the tests, its ``*_low``/``*_high`` columns the band of
        the pair itself (a bootstrap over the tests' groups).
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
        band = functions.band
        if band is not None:
            short = "area" if name == "area_ratio" else "inflow"
            ax.fill_between(
                T,
                getattr(band, f"{short}_low"),
                getattr(band, f"{short}_high"),
                color="tab:blue",
                alpha=0.6,
                label="band of the derived pair ("
                + (band.description or "bootstrap").split(" over")[0]
                + ")",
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
        low, high = -25.0, 25.0  # the +-20 % band always in view
        for (label, report), marker in zip(reports.items(), markers * 4, strict=False):
            if mode not in report.modes:
                continue
            t = report.table
            d0 = t["nominal_diameter"].to_numpy(float) / FOOT
            dev = t[f"{mode}:deviation"].to_numpy(float)
            rms = np.sqrt(np.nanmean(dev**2))
            name = _mode_label(label, report, mode)
            ax.semilogx(d0, dev, marker, mfc="none", label=f"{name} (RMS {rms:.1f} %)")
            if np.isfinite(dev).any():
                low = min(low, float(np.nanmin(dev)) - 5)
                high = max(high, float(np.nanmax(dev)) + 5)
        ax.axhspan(-20, 20, color="0.9", zorder=0)
        ax.axhline(0, color="k", lw=0.8)
        ax.set_ylim(low, high)
        ax.set_xlabel("D0 [ft]")
        ax.set_ylabel("F_max deviation (calc - meas)/meas [%]")
        ax.set_title(mode)
        ax.grid(alpha=0.3)
        # below the panel, so that long names never cover the points or spill over
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.15), fontsize=8)
    return finish(fig, path)


def _mode_label(label: str, report, mode: str) -> str:
    """The name of what predicted ``mode``: that mode's own table, when it has one."""
    functions = getattr(report, "functions", None)
    if isinstance(functions, dict) and mode in functions:
        pair = functions[mode]
        method = pair.metadata.get("method", "functions")
        source = pair.source.split("/")[-1] if pair.source else ""
        return f"{method} ({source})" if source else method
    return label


def plot_opening_force_chart(tests, report, path=None, **settings):
    """The opening-force chart: C_k against the mass ratio R_m, tests and methods.

    C_k = F_max / (q_s (C_D S)_0) against R_m = rho (C_D S)_0^(3/2) / m (log axis),
    in the manner of Potvin's and OSCALC's charts: the tests (measured F_max), the
    model's predictions of the same tests in each mode of ``report``, and the Pflanz
    and Knacke curves for t_f = n_fill D0 / v_s. Heavy loads (small R_m) approach
    C_x; light loads fall far below it.

    Parameters
    ----------
    tests : sequence of TestRecord
        The tests of the report, in its order.
    report : ValidationReport
        Predictions of those tests.
    path : str or pathlib.Path, optional
        Write the figure there.
    **settings
        Settings of the classic methods (``exponent``, ``opening_force_coefficient``,
        ``filling_distance``, ``cap``; see
        :func:`parashock.baselines.classic_estimates`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from parashock.baselines import chart_curves, mass_ratio, opening_force_coefficient
    from parashock.extraction.fullopen import with_full_open_areas

    cap = settings.get("cap", "ellipsoidal")
    conditions = [r.conditions for r in with_full_open_areas(tests)]
    r_m = mass_ratio(conditions, cap)
    t = report.table
    fig, ax = plt.subplots(figsize=(7.0, 4.8))
    measured = t["max_force_measured"].to_numpy(float)
    ax.semilogx(
        r_m, opening_force_coefficient(measured, conditions, cap), "ko", ms=4, label="tests"
    )
    for mode, marker in zip(report.modes, "sD^", strict=False):
        predicted = t[f"{mode}:max_force_predicted"].to_numpy(float)
        ck = opening_force_coefficient(predicted, conditions, cap)
        ax.semilogx(r_m, ck, marker, mfc="none", ms=5, label=f"model ({mode})")
    grid = np.geomspace(min(r_m.min(), 1e-3) / 2, max(r_m.max(), 10.0) * 2, 200)
    curve_settings = {k: v for k, v in settings.items() if k != "cap"}
    curves = chart_curves(grid, **curve_settings)
    n_fill = curve_settings.get("filling_distance", 8.0)
    ax.semilogx(grid, curves["pflanz"], "k--", label=f"Pflanz, t_f = {n_fill:g} D0/v_s")
    ax.semilogx(
        grid, curves["knacke"], "k:", label=f"Knacke C_x X1, t_f = {n_fill:g} D0/v_s"
    )
    ax.set_xlabel("mass ratio R_m = rho (C_D S)_0^1.5 / m [-]")
    ax.set_ylabel("opening-force coefficient C_k = F_max / (q_s (C_D S)_0) [-]")
    ax.set_title("Opening-force coefficient against mass ratio")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="best", fontsize=8)
    return finish(fig, path)
