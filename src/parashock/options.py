"""Modelling options shared by extraction and the forward solver.

Every choice the method leaves open (docs: "The method") is one field here, with the
default it names, so that extraction and the forward model use the same model of the
canopy.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from parashock.exceptions import OptionsError
from parashock.physics.geometry import CAPS
from parashock.physics.masses import APPARENT_MASS_MODELS

__all__ = ["ModelOptions", "MODES", "INITIAL_PHASE_RULES"]

MODES = ("prescribed_area", "continuity")
INITIAL_PHASE_RULES = ("fixed", "transit")


@dataclass(frozen=True)
class ModelOptions:
    """Options of the opening-shock model.

    Parameters
    ----------
    mode : {"prescribed_area", "continuity"}, optional
        ``"prescribed_area"`` (the paper's, default): the area function a(T) is
        given and t_f follows from the continuity integral (or is imposed).
        ``"continuity"``: only the inflow function phi(T) is given; the projected
        diameter is a state driven by continuity, and t_f is the time it first
        reaches Dp_max.
    cap : {"ellipsoidal", "hemispherical"}, optional
        Cap of the geometric canopy model (Eqs. 20-21 or Eq. 8).
    apparent_mass : {"instantaneous", "full", "linear", "none"}, optional
        Apparent-mass model: Eq. 19 with the instantaneous m_i (default), with the
        full-inflation m_i, Eq. 17, or none (m_a = 0).
    included_mass : bool, optional
        Include the air mass inside the canopy, Eq. 16 (default). ``False`` drops
        it: with ``apparent_mass="none"``, no gravity, T_0 = 0 and a(T) = T^n the
        model is Pflanz's (:mod:`parashock.baselines`).
    initial_phase : {"fixed", "transit"}, optional
        End of the initial (unfurling) phase: ``T_0 = initial_phase_end``
        (default 0.15) or ``T_0 = D0 / (2 v_s t_f)``, the time air takes from skirt
        to apex of the stretched-out canopy.
    initial_phase_end : float, optional
        T_0 of the ``"fixed"`` rule. [-]
    initial_drag_area : float, optional
        Drag area (C_D S)_p of the stretched-out canopy during the initial phase;
        ``None`` (default) uses C_Dp Sp(T) from the area function. [m^2]
    gravity : bool, optional
        Include gravity (default). ``False`` drops every g term (analytic checks).
    end_time : float, optional
        T_end, the end of the integration (default 1.5). [-]
    initial_diameter : float, optional
        Continuity mode: Dp(0); ``None`` (default) takes Dp_max sqrt(a(0)) from
        the area function. [m]
    """

    mode: str = "prescribed_area"
    cap: str = "ellipsoidal"
    apparent_mass: str = "instantaneous"
    included_mass: bool = True
    initial_phase: str = "fixed"
    initial_phase_end: float = 0.15
    initial_drag_area: float | None = None
    gravity: bool = True
    end_time: float = 1.5
    initial_diameter: float | None = None

    def __post_init__(self):
        checks = {
            "mode": (self.mode, MODES),
            "cap": (self.cap, tuple(CAPS)),
            "apparent_mass": (self.apparent_mass, APPARENT_MASS_MODELS),
            "initial_phase": (self.initial_phase, INITIAL_PHASE_RULES),
        }
        for name, (value, allowed) in checks.items():
            if value not in allowed:
                raise OptionsError(
                    f"{name}: expected one of {', '.join(allowed)}, found {value!r}"
                )
        if not 0 <= self.initial_phase_end < 1:
            raise OptionsError(
                f"initial_phase_end: expected 0 <= T_0 < 1, found {self.initial_phase_end}"
            )
        if not self.end_time >= 1:
            raise OptionsError(f"end_time: expected T_end >= 1, found {self.end_time}")
        if self.initial_drag_area is not None and not self.initial_drag_area >= 0:
            raise OptionsError(
                f"initial_drag_area: expected >= 0 m^2, found {self.initial_drag_area}"
            )
        if self.initial_diameter is not None and not self.initial_diameter > 0:
            raise OptionsError(
                f"initial_diameter: expected > 0 m, found {self.initial_diameter}"
            )

    def replace(self, **changes) -> ModelOptions:
        """Return a copy with some options changed."""
        return replace(self, **changes)
