"""The classic opening-force methods, for estimates side by side with the model's.

Loads engineers check every opening-force estimate against hand methods [1]_. Two are
implemented here, as plain functions of the same :class:`~parashock.Conditions` the
forward model takes, vectorised over cases:

- :func:`pflanz`: Pflanz's method. The drag area grows from zero as
  (C_D S)(t) = (C_D S)_0 (t/t_f)^n, with no added mass and no gravity, so that the
  load's equation m dv/dt = -q (C_D S)(t) integrates in closed form. With the
  ballistic parameter A = 2 m / (rho (C_D S)_0 v_s t_f) and tau = t/t_f::

      v/v_s = 1 / (1 + tau^(n+1) / (A (n+1)))
      F / (q_s (C_D S)_0) = tau^n (v/v_s)^2

  and F_max = X1 q_s (C_D S)_0, X1(A, n) the maximum over 0 <= tau <= 1 (the force
  reduction factor, :func:`pflanz_reduction_factor`, exact, not a digitised curve).
- :func:`knacke`: Knacke's opening-force coefficient method,
  F_max = C_x X1 q_s (C_D S)_0, with C_x the infinite-mass opening-force
  coefficient (about 1.7 for solid flat circular canopies) and, where no filling
  time is measured, t_f = n_fill D0 / v_s with Knacke's filling distance n_fill = 8.

(C_D S)_0 is the full-open drag area C_Dp Sp_max of the model (0.750 S0 with the
defaults), m the suspended mass. The same quantities give the coordinates of the
classic C_k-R_m chart: the opening-force coefficient C_k = F_max / (q_s (C_D S)_0)
and the mass ratio R_m = rho (C_D S)_0^(3/2) / m (:func:`opening_force_coefficient`,
:func:`mass_ratio`). Heavy loads (small R_m) approach C_x; light loads fall far
below it.

With included and apparent mass and gravity off, T_0 = 0 and a(T) = T^n with t_f
imposed, the forward model *is* Pflanz's problem (``ModelOptions(included_mass=False,
apparent_mass="none", gravity=False, initial_phase_end=0)``): the tests check both
solvers against :func:`pflanz_reduction_factor` to 1e-4.

References
----------
.. [1] T. W. Knacke, Parachute Recovery Systems Design Manual, NWC TP 6575, Naval
   Weapons Center, China Lake, 1991 (opening forces: Pflanz's method and the
   opening-force coefficient method).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from parashock.conditions import Conditions
from parashock.exceptions import ConditionsError, OptionsError
from parashock.physics.dynamics import KNACKE_FILLING_DISTANCE
from parashock.physics.geometry import get_cap

__all__ = [
    "PFLANZ_EXPONENT",
    "KNACKE_OPENING_FORCE_COEFFICIENT",
    "ClassicEstimate",
    "pflanz_reduction_factor",
    "ballistic_parameter",
    "pflanz",
    "knacke",
    "opening_force_coefficient",
    "mass_ratio",
    "full_open_drag_area",
    "classic_estimates",
    "chart_curves",
    "METHODS",
]

METHODS = ("pflanz", "knacke")
"""The classic methods, in the order reports list them."""

PFLANZ_EXPONENT = 2.0
"""n of the drag-area growth (C_D S)(t) = (C_D S)_0 (t/t_f)^n, default 2: a drag area
growing faster than linearly, as a solid canopy's does. It is a parameter because
the value belongs to the user's reference for the canopy type: the literature's
values differ between methods and canopy types, and the shipped dataset's film grows
as about T^3.2 between T = 0.2 and 1 (the median over its 43 records of a power-law
fit of a(T)). [-]"""

KNACKE_OPENING_FORCE_COEFFICIENT = 1.7
"""C_x, the infinite-mass opening-force coefficient of unreefed solid flat circular
canopies, about 1.7 in Knacke's manual (its table of solid textile parachutes, as
transcribed in public sources). [-]"""

_SOURCES = {
    "pflanz": "Pflanz's method (Knacke, Parachute Recovery Systems Design Manual)",
    "knacke": (
        "opening-force coefficient method, C_x = infinite-mass opening-force "
        "coefficient (Knacke, Parachute Recovery Systems Design Manual)"
    ),
}


@dataclass
class ClassicEstimate:
    """A classic method's estimate of the maximum force, per case.

    Attributes
    ----------
    method : str
        ``"pflanz"`` or ``"knacke"``.
    max_force : numpy.ndarray
        F_max. [N]
    reduction_factor : numpy.ndarray
        X1, the force reduction factor. [-]
    opening_force_coefficient : float
        C_x (1 for Pflanz's method). [-]
    ballistic_parameter : numpy.ndarray
        A = 2 m / (rho (C_D S)_0 v_s t_f). [-]
    filling_time : numpy.ndarray
        t_f the method used. [s]
    filling_time_source : list of str
        ``"measured"`` or ``"filling distance n = ..."`` per case.
    exponent : float
        n of the drag-area growth. [-]
    source : str
        Where the method comes from.
    """

    method: str
    max_force: np.ndarray
    reduction_factor: np.ndarray
    opening_force_coefficient: float
    ballistic_parameter: np.ndarray
    filling_time: np.ndarray
    filling_time_source: list[str] = field(default_factory=list)
    exponent: float = PFLANZ_EXPONENT
    source: str = ""

    def __len__(self) -> int:
        return len(self.max_force)


def pflanz_reduction_factor(ballistic_parameter, exponent) -> tuple:
    """The force reduction factor X1(A, n) of Pflanz's method, exactly.

    X1 = max over 0 <= tau <= 1 of tau^n / (1 + tau^(n+1) / (A (n+1)))^2. Setting the
    derivative of its logarithm to zero gives u = tau^(n+1) / (A (n+1)) = n / (n + 2),
    so tau* = (A n (n+1) / (n+2))^(1/(n+1)) and X1 = tau*^n ((n+2) / (2n+2))^2 when
    tau* < 1; otherwise the force still grows at tau = 1 and X1 = (1 + 1/(A (n+1)))^-2.

    Parameters
    ----------
    ballistic_parameter : float or array_like
        A = 2 m / (rho (C_D S)_0 v_s t_f), > 0. [-]
    exponent : float or array_like
        n of the drag-area growth, > 0. [-]

    Returns
    -------
    tuple of numpy.ndarray
        ``(X1, tau_peak)``: the factor [-] and the time of the peak over t_f [-].

    Raises
    ------
    OptionsError
        A or n not positive.

    References
    ----------
    .. [1] T. W. Knacke, Parachute Recovery Systems Design Manual, NWC TP 6575,
       1991 (Pflanz's method).
    """
    a = np.asarray(ballistic_parameter, dtype=float)
    n = np.asarray(exponent, dtype=float)
    if not np.all(np.isfinite(n) & (n > 0)):
        raise OptionsError(
            f"expected a drag-area exponent n > 0, found {np.min(n):g}", field="exponent"
        )
    if not np.all(np.isfinite(a) & (a > 0)):
        raise OptionsError(
            f"expected a ballistic parameter A > 0, found {np.min(a):g}",
            field="ballistic_parameter",
        )
    tau = (a * n * (n + 1) / (n + 2)) ** (1 / (n + 1))
    interior = tau < 1
    at_peak = tau**n * ((n + 2) / (2 * n + 2)) ** 2
    at_end = 1 / (1 + 1 / (a * (n + 1))) ** 2
    return np.where(interior, at_peak, at_end), np.minimum(tau, 1.0)


def ballistic_parameter(mass, air_density, drag_area, snatch_velocity, filling_time):
    """Pflanz's ballistic parameter A = 2 m / (rho (C_D S)_0 v_s t_f).

    Parameters
    ----------
    mass : float or array_like
        m, the decelerated mass. [kg]
    air_density : float or array_like
        rho. [kg/m^3]
    drag_area : float or array_like
        (C_D S)_0, the full-open drag area. [m^2]
    snatch_velocity : float or array_like
        v_s. [m/s]
    filling_time : float or array_like
        t_f. [s]

    Returns
    -------
    numpy.ndarray
        A. [-]
    """
    return (
        2
        * np.asarray(mass, dtype=float)
        / (air_density * drag_area * snatch_velocity * filling_time)
    )


def _cases(conditions) -> list[Conditions]:
    if isinstance(conditions, Conditions):
        conditions = [conditions]
    conditions = list(conditions)
    if not conditions:
        raise ConditionsError("expected at least one case, found none")
    return conditions


def _column(conditions: Sequence[Conditions], name: str) -> np.ndarray:
    return np.array([getattr(c, name) for c in conditions], dtype=float)


def full_open_drag_area(conditions, cap: str = "ellipsoidal") -> np.ndarray:
    """(C_D S)_0 = C_Dp Sp_max of each case, the model's full-open drag area. [m^2]

    Parameters
    ----------
    conditions : Conditions or sequence of Conditions
        The cases.
    cap : str, optional
        The canopy model's cap, which sets Sp_max / S0 (0.420 for the default)
        where a case does not carry its own ``full_open_area_ratio``.

    Returns
    -------
    numpy.ndarray
        (C_D S)_0. [m^2]
    """
    cases = _cases(conditions)
    s0 = np.pi * _column(cases, "nominal_diameter") ** 2 / 4
    default = get_cap(cap).full_area_ratio
    ratio = np.array(
        [
            default if c.full_open_area_ratio is None else c.full_open_area_ratio
            for c in cases
        ],
        dtype=float,
    )
    return _column(cases, "drag_coefficient") * ratio * s0


def _filling_times(cases, filling_distance):
    """Each case's measured t_f, else n_fill D0 / v_s; refused when neither exists."""
    tf = np.empty(len(cases))
    sources = []
    for k, c in enumerate(cases):
        if c.filling_time is not None:
            tf[k] = c.filling_time
            sources.append("measured")
        elif filling_distance is not None:
            tf[k] = filling_distance * c.nominal_diameter / c.snatch_velocity
            sources.append(f"filling distance n = {filling_distance:g}")
        else:
            which = f"case {k}: " if len(cases) > 1 else ""
            raise ConditionsError(
                f"{which}the classic methods need a filling time: expected a measured "
                "filling_time or a filling-distance constant, found neither",
                field="filling_time",
            )
    if filling_distance is not None and not filling_distance > 0:
        raise OptionsError(
            f"expected a filling distance > 0, found {filling_distance:g}",
            field="filling_distance",
        )
    return tf, sources


def _estimate(method, conditions, exponent, coefficient, filling_distance, cap):
    cases = _cases(conditions)
    tf, sources = _filling_times(cases, filling_distance)
    drag_area = full_open_drag_area(cases, cap)
    rho = _column(cases, "air_density")
    v_s = _column(cases, "snatch_velocity")
    mass = _column(cases, "suspended_mass")
    a = ballistic_parameter(mass, rho, drag_area, v_s, tf)
    x1, _ = pflanz_reduction_factor(a, exponent)
    q_s = 0.5 * rho * v_s**2
    return ClassicEstimate(
        method=method,
        max_force=coefficient * x1 * q_s * drag_area,
        reduction_factor=x1,
        opening_force_coefficient=float(coefficient),
        ballistic_parameter=a,
        filling_time=tf,
        filling_time_source=sources,
        exponent=float(exponent),
        source=_SOURCES[method],
    )


def pflanz(
    conditions,
    *,
    exponent: float = PFLANZ_EXPONENT,
    filling_distance: float | None = None,
    cap: str = "ellipsoidal",
) -> ClassicEstimate:
    """Maximum force by Pflanz's method, F_max = X1(A, n) q_s (C_D S)_0.

    Parameters
    ----------
    conditions : Conditions or sequence of Conditions
        The cases (their filling time, D0, m_l, v_s, rho, C_Dp).
    exponent : float, optional
        n of the drag-area growth (default :data:`PFLANZ_EXPONENT`). [-]
    filling_distance : float, optional
        n_fill for cases without a measured filling time, t_f = n_fill D0 / v_s;
        ``None`` (default): such a case is an error. [-]
    cap : str, optional
        The canopy model's cap, for Sp_max.

    Returns
    -------
    ClassicEstimate

    Raises
    ------
    ConditionsError
        A case without a filling time and no ``filling_distance``.
    OptionsError
        n, A or the filling distance not positive.

    References
    ----------
    .. [1] T. W. Knacke, Parachute Recovery Systems Design Manual, NWC TP 6575,
       1991 (Pflanz's method).
    """
    return _estimate("pflanz", conditions, exponent, 1.0, filling_distance, cap)


def knacke(
    conditions,
    *,
    exponent: float = PFLANZ_EXPONENT,
    opening_force_coefficient: float = KNACKE_OPENING_FORCE_COEFFICIENT,
    filling_distance: float | None = KNACKE_FILLING_DISTANCE,
    cap: str = "ellipsoidal",
) -> ClassicEstimate:
    """Maximum force by the opening-force coefficient method, C_x X1 q_s (C_D S)_0.

    Parameters
    ----------
    conditions : Conditions or sequence of Conditions
        The cases.
    exponent : float, optional
        n of the drag-area growth in X1 (default :data:`PFLANZ_EXPONENT`). [-]
    opening_force_coefficient : float, optional
        C_x, the infinite-mass opening-force coefficient (default 1.7). [-]
    filling_distance : float, optional
        n_fill for cases without a measured filling time (default Knacke's 8 for
        solid flat circular canopies); ``None`` makes such a case an error. [-]
    cap : str, optional
        The canopy model's cap, for Sp_max.

    Returns
    -------
    ClassicEstimate

    Raises
    ------
    ConditionsError
        A case without a filling time and no ``filling_distance``.
    OptionsError
        n, A, C_x or the filling distance not positive.

    References
    ----------
    .. [1] T. W. Knacke, Parachute Recovery Systems Design Manual, NWC TP 6575,
       1991 (opening-force coefficient method, filling distance).
    """
    if not opening_force_coefficient > 0:
        raise OptionsError(
            f"expected an opening-force coefficient C_x > 0, found "
            f"{opening_force_coefficient:g}",
            field="opening_force_coefficient",
        )
    return _estimate(
        "knacke", conditions, exponent, opening_force_coefficient, filling_distance, cap
    )


def opening_force_coefficient(max_force, conditions, cap: str = "ellipsoidal"):
    """C_k = F_max / (q_s (C_D S)_0), the ordinate of the C_k-R_m chart.

    Parameters
    ----------
    max_force : float or array_like
        F_max per case. [N]
    conditions : Conditions or sequence of Conditions
        The cases.
    cap : str, optional
        The canopy model's cap, for Sp_max.

    Returns
    -------
    numpy.ndarray
        C_k. [-]
    """
    cases = _cases(conditions)
    q_s = 0.5 * _column(cases, "air_density") * _column(cases, "snatch_velocity") ** 2
    return np.asarray(max_force, dtype=float) / (q_s * full_open_drag_area(cases, cap))


def mass_ratio(conditions, cap: str = "ellipsoidal") -> np.ndarray:
    """R_m = rho (C_D S)_0^(3/2) / m, the abscissa of the C_k-R_m chart. [-]

    Parameters
    ----------
    conditions : Conditions or sequence of Conditions
        The cases.
    cap : str, optional
        The canopy model's cap, for Sp_max.

    Returns
    -------
    numpy.ndarray
        R_m. [-]
    """
    cases = _cases(conditions)
    drag_area = full_open_drag_area(cases, cap)
    rho = _column(cases, "air_density")
    return rho * drag_area**1.5 / _column(cases, "suspended_mass")


def classic_estimates(
    conditions,
    *,
    exponent: float = PFLANZ_EXPONENT,
    opening_force_coefficient: float = KNACKE_OPENING_FORCE_COEFFICIENT,
    filling_distance: float | None = KNACKE_FILLING_DISTANCE,
    cap: str = "ellipsoidal",
) -> dict[str, ClassicEstimate]:
    """Both classic estimates of the cases, with the same n and filling times.

    Cases without a measured filling time take t_f = n_fill D0 / v_s in both
    methods (``filling_distance``, Knacke's 8 by default).

    Parameters
    ----------
    conditions : Conditions or sequence of Conditions
        The cases.
    exponent : float, optional
        n of the drag-area growth. [-]
    opening_force_coefficient : float, optional
        C_x of Knacke's method. [-]
    filling_distance : float, optional
        n_fill for cases without a measured filling time. [-]
    cap : str, optional
        The canopy model's cap, for Sp_max.

    Returns
    -------
    dict of str to ClassicEstimate
        ``{"pflanz": ..., "knacke": ...}``.
    """
    common = {"exponent": exponent, "filling_distance": filling_distance, "cap": cap}
    return {
        "pflanz": pflanz(conditions, **common),
        "knacke": knacke(
            conditions, opening_force_coefficient=opening_force_coefficient, **common
        ),
    }


def chart_curves(
    mass_ratios,
    *,
    exponent: float = PFLANZ_EXPONENT,
    opening_force_coefficient: float = KNACKE_OPENING_FORCE_COEFFICIENT,
    filling_distance: float = KNACKE_FILLING_DISTANCE,
    nominal_drag_coefficient: float = 1.786 * 0.420,
) -> dict[str, np.ndarray]:
    """C_k of both methods along R_m, for a filling time t_f = n_fill D0 / v_s.

    With t_f = n_fill D0 / v_s and (C_D S)_0 = C_D0 pi D0^2 / 4 the ballistic
    parameter depends on R_m alone: A = 2 sqrt(C_D0 pi / 4) / (n_fill R_m).

    Parameters
    ----------
    mass_ratios : array_like
        R_m. [-]
    exponent : float, optional
        n. [-]
    opening_force_coefficient : float, optional
        C_x. [-]
    filling_distance : float, optional
        n_fill. [-]
    nominal_drag_coefficient : float, optional
        C_D0 = (C_D S)_0 / S0 (default 0.750, the model's). [-]

    Returns
    -------
    dict of str to numpy.ndarray
        ``{"pflanz": C_k, "knacke": C_k}``. [-]
    """
    r_m = np.asarray(mass_ratios, dtype=float)
    a = 2 * np.sqrt(nominal_drag_coefficient * np.pi / 4) / (filling_distance * r_m)
    x1, _ = pflanz_reduction_factor(a, exponent)
    return {"pflanz": x1, "knacke": opening_force_coefficient * x1}
