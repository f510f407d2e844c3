"""Reference forward solver: one case with scipy's ``solve_ivp`` at tight tolerance.

The integration of the segments and the filling-time root are those of
:mod:`parashock.forward.segments`; with elastic lines the two-body model of
:mod:`parashock.forward.twobody` is solved instead.
"""

from __future__ import annotations

from parashock.conditions import Conditions
from parashock.exceptions import ConditionsError, GeometryDomainError
from parashock.forward.results import ForwardResult
from parashock.forward.segments import SingleBodyCase
from parashock.forward.twobody import solve_two_body
from parashock.functions import InputFunctions
from parashock.options import ModelOptions
from parashock.physics.dynamics import imposed_filling_times

__all__ = ["solve"]


def solve(
    functions: InputFunctions,
    conditions: Conditions,
    options: ModelOptions | None = None,
    *,
    filling_time=None,
    method: str = "DOP853",
    rtol: float = 1e-10,
    atol: float = 1e-12,
    n_points: int = 301,
    t_eval=None,
    lines=None,
) -> ForwardResult:
    """Force-time history of one case (reference solver, ``solve_ivp``).

    Implements the forward model of Eqs. 2, 3, 5, 13 and 14 with the masses of
    Eqs. 16-19 and the filling time from continuity (Eqs. 4, 6, 11).

    Parameters
    ----------
    functions : InputFunctions
        Area and inflow functions a(T), phi(T).
    conditions : Conditions
        The case.
    options : ModelOptions, optional
        Model options (mode, cap, apparent mass, T_0 rule...).
    filling_time : None, "measured" or float, optional
        ``None`` (default): t_f from continuity. ``"measured"``: the conditions'
        filling time. A number imposes t_f [s]. Only ``None`` is allowed in
        ``continuity`` mode, where t_f is the time Dp reaches Dp_max.
    method : str, optional
        ``solve_ivp`` method (default ``"DOP853"``).
    rtol, atol : float, optional
        Relative tolerance; absolute tolerance relative to the state scales
        (v_s, 1 rad, Dp_max or Sp_max v_s).
    n_points : int, optional
        Points of the output history on [0, T_end].
    t_eval : array_like or callable, optional
        Times of the output history instead (increasing, within [0, T_end t_f]), or
        a function of t_f returning them. [s]
    lines : ElasticLines, optional
        Elastic suspension lines between load and canopy: solve the two-body model
        of :mod:`parashock.forward.twobody` instead of the single-body model.

    Returns
    -------
    ForwardResult

    Raises
    ------
    SolverError
        If the integration fails (the message names the case and the reason).
    ConditionsError
        If the conditions or the filling-time choice are not usable.

    References
    ----------
    .. [1] H. G. Heinrich and D. P. Saari, "Parachute opening shock calculations
       with experimentally established input functions", Journal of Aircraft
       15(2), 1978, Eqs. 2-6, 13-19.
    """
    options = options or ModelOptions()
    if lines is not None:
        if filling_time is not None:
            raise ConditionsError(
                "the two-body model takes t_f from continuity; expected filling_time=None",
                field="filling_time",
            )

        return solve_two_body(
            functions,
            conditions,
            lines,
            options,
            method=method,
            rtol=rtol,
            atol=atol,
            n_points=n_points,
            t_eval=t_eval,
        )
    try:
        case = SingleBodyCase(functions, conditions, options, method, rtol, atol)
        imposed = imposed_filling_times(filling_time, [conditions], options)
        if imposed is None:
            tf, iterations = case.solve_filling_time()
        else:
            tf, iterations = float(imposed[0]), 0
        return case.run(tf, n_points, iterations, t_eval)
    except GeometryDomainError as exc:
        # the canopy model cannot hold the case: name the inputs it rests on
        raise ConditionsError(
            f"{exc.message}: the suspension lines are too short for the canopy (or the "
            "nominal diameter too large for them)",
            field="suspension_line_length",
        ) from None
