"""The two-body model with suspension lines rated for the opening they carry.

:func:`solve_with_lines` takes the steps a designer takes: the single-body opening
force first (:func:`~parashock.forward.reference.solve`), typical nylon lines rated
for it (:func:`~parashock.forward.twobody.nylon_lines`), then the two-body solve
with those lines (:func:`~parashock.forward.reference.solve` with ``lines``).
"""

from __future__ import annotations

from parashock.exceptions import ConditionsError
from parashock.forward.reference import solve
from parashock.forward.twobody import nylon_lines
from parashock.options import ModelOptions

__all__ = ["solve_with_lines"]


def solve_with_lines(
    functions,
    conditions,
    options=None,
    *,
    safety_factor: float = 2.0,
    method: str = "Radau",
    rtol: float = 1e-8,
    atol: float = 1e-12,
    n_points: int = 301,
):
    """Two-body solution with typical nylon lines rated for the single-body F_max.

    As a designer sizes the lines for the expected opening force, the single-body
    model is solved first (:func:`~parashock.forward.reference.solve` at its
    defaults); :func:`nylon_lines` rated for ``safety_factor`` times its F_max
    then join load and canopy in a second, two-body solve (an implicit method:
    the lines are stiff). t_f comes from continuity in both.

    Parameters
    ----------
    functions : InputFunctions
        Area and inflow functions a(T), phi(T).
    conditions : Conditions
        The case; needs a parachute mass > 0 (the canopy body). The lines are
        ``conditions.line_length`` long (Ls, default D0). [SI]
    options : ModelOptions, optional
        Model options (mode, cap, apparent mass, T_0 rule...).
    safety_factor : float, optional
        Rated strength of all lines over the single-body F_max. [-]
    method : str, optional
        ``solve_ivp`` method of the two-body solve (default ``"Radau"``).
    rtol, atol : float, optional
        Tolerances of the two-body solve; see
        :func:`~parashock.forward.reference.solve`. [-]
    n_points : int, optional
        Points of the output history on [0, T_end].

    Returns
    -------
    ForwardResult
        The two-body solution; ``info["lines"]`` holds the :class:`ElasticLines`
        and ``info["design_force"]`` the single-body F_max they are rated for. [N]

    Raises
    ------
    ConditionsError
        If the conditions have no parachute mass, or are not usable.
    SolverError
        If an integration fails.
    """
    options = options or ModelOptions()
    if not conditions.parachute_mass > 0:
        raise ConditionsError(
            "the two-body model needs a parachute mass > 0 (the canopy body), found 0",
            field="parachute_mass",
        )
    design_force = solve(functions, conditions, options).max_force
    lines = nylon_lines(
        conditions.nominal_diameter,
        conditions.suspended_mass,
        line_length=conditions.line_length,
        design_force=design_force,
        safety_factor=safety_factor,
    )
    result = solve(
        functions,
        conditions,
        options,
        lines=lines,
        method=method,
        rtol=rtol,
        atol=atol,
        n_points=n_points,
    )
    result.info["lines"] = lines
    result.info["design_force"] = design_force
    return result
