"""The options of the method: the model's, the extraction's and the bands'.

Every choice the method leaves open (docs: "The method") is one field of a frozen,
validated dataclass here, with the default it names, so that extraction and the
forward model use the same model of the canopy:

- :class:`ModelOptions`: the opening-shock model (mode, cap, masses, T_0 rule...);
- :class:`ExtractionOptions`: how one record's functions are extracted (force fit,
  velocity, area fit, blend, paper or joint method);
- :class:`BandOptions`: the bootstrap bands of an extraction.

The calibrated constants of every band live here too, each named by what it
calibrates.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from parashock.exceptions import OptionsError

__all__ = [
    "ModelOptions",
    "ExtractionOptions",
    "BandOptions",
    "extraction_options",
    "MODES",
    "INITIAL_PHASE_RULES",
    "CAP_NAMES",
    "APPARENT_MASS_NAMES",
    "EXTRACTION_METHODS",
    "DEFAULT_EXTRACTION",
    "DEFAULT_GRID",
    "DEGREE_CRITERIA",
    "VELOCITY_METHODS",
    "BAND_LEVEL",
    "BAND_SEED",
    "BOOTSTRAP_RESAMPLES",
    "BOOTSTRAP_CALIBRATION",
    "COVARIANCE_CALIBRATION",
    "FILLING_TIME_ERROR",
    "FORCE_BLOCK_FRACTION",
    "GROUP_BOOTSTRAP_RESAMPLES",
]

MODES = ("prescribed_area", "continuity")
INITIAL_PHASE_RULES = ("fixed", "transit")

CAP_NAMES = ("ellipsoidal", "hemispherical")
"""The canopy caps of the geometric model (:data:`parashock.physics.geometry.CAPS`)."""

APPARENT_MASS_NAMES = ("instantaneous", "full", "linear", "none")
"""The apparent-mass models (:data:`parashock.physics.masses.APPARENT_MASS_MODELS`)."""

EXTRACTION_METHODS = ("paper", "joint")
"""How a record's functions are extracted: the paper's steps, or those then the
test's continuity model fitted to its force and film together."""

DEFAULT_EXTRACTION = "joint"
"""The extraction the command line and :func:`~parashock.extraction.extract` use:
the more accurate on the realistic records (``datasets/usaf-realistic``, median of
the per-test worst phi error on 0.2 <= T <= 0.95: 0.036 joint, 0.058 paper; worst
0.083 and 0.115), at about 0.5 s a record (in lockstep; 3.4 s alone) against 0.1 s."""

DEFAULT_GRID = np.round(np.linspace(0.0, 1.0, 101), 12)
"""The default grid of T: 0 to 1 by 0.01."""

DEGREE_CRITERIA = ("bic", "aic", "cv")
"""Rules that choose the force fit's degree."""

VELOCITY_METHODS = ("load_equation", "paper_eq7")
"""How v(T) follows from the force (:mod:`parashock.extraction.velocity`)."""

BAND_LEVEL = 0.9
"""Default level of every band. [-]"""

BAND_SEED = 2026
"""Seed of every bootstrap: a band is reproducible. [-]"""

BOOTSTRAP_RESAMPLES = 200
"""Default resamples of one extraction's bootstrap band: the 5 % and 95 % points
from 200 draws move by about 0.3 standard deviations from one seed to another. [-]"""

BOOTSTRAP_CALIBRATION = 2.75
"""The sides of a paper extraction's bootstrap band are widened about the function
by this factor, calibrated on known truth: it makes the 90 % band of phi cover 90 %
of the true phi at the points 0.2 <= T <= 0.95 of the 32 realistic records of seed
2026 (``datasets/usaf-realistic``; 0.59 with the bootstrap's own band, 0.83 with a
factor of 2). Checked on the 32 of seed 2027 (docs: the README). [-]"""

COVARIANCE_CALIBRATION = 2.25
"""A joint extraction's band half-widths are the fit covariance's times this factor.
The covariance holds the noise the residuals show; the model's own error (a single
body for a two-body opening, nine nodes for phi) and residuals correlated over the
fill make the real uncertainty larger. The factor is calibrated on known truth: it
makes the 90 % band cover 90 % of the true phi at the points 0.2 <= T <= 0.95 of the
32 realistic records of seed 2026 (0.60 with the covariance's own band; 0.86 with a
factor of 2). Checked on the 32 of seed 2027 (docs: the README). [-]"""

FILLING_TIME_ERROR = 0.03
"""Relative standard deviation of a recorded filling time: t_f is read from film as
the first frame at full inflation, to a frame or two in a few dozen, and test
reports round it. Clipped at two standard deviations. [-]"""

FORCE_BLOCK_FRACTION = 0.1
"""Blocks of the force residuals' bootstrap, as a fraction of the fill's samples. [-]"""

GROUP_BOOTSTRAP_RESAMPLES = 400
"""Resamples of the averaged pair's band, a bootstrap over condition groups
(:func:`parashock.averaging.derive`). [-]"""


def _check_choice(name: str, value, allowed) -> None:
    if not isinstance(value, str) or value not in allowed:
        raise OptionsError(f"{name}: expected one of {', '.join(allowed)}, found {value!r}")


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
            "cap": (self.cap, CAP_NAMES),
            "apparent_mass": (self.apparent_mass, APPARENT_MASS_NAMES),
            "initial_phase": (self.initial_phase, INITIAL_PHASE_RULES),
        }
        for name, (value, allowed) in checks.items():
            _check_choice(name, value, allowed)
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


@dataclass(frozen=True)
class BandOptions:
    """Options of an extraction's uncertainty bands.

    Parameters
    ----------
    level : float, optional
        Level of the bands, in (0, 1) (default :data:`BAND_LEVEL`). [-]
    resamples : int, optional
        Bootstrap resamples of a paper extraction's band (default
        :data:`BOOTSTRAP_RESAMPLES`; a joint extraction's band comes from the fit's
        covariance).
    seed : int, optional
        Seed of the bootstrap (default :data:`BAND_SEED`).
    filling_time_error : float, optional
        Relative standard deviation of the recorded t_f (default
        :data:`FILLING_TIME_ERROR`; 0 takes t_f as exact). [-]
    """

    level: float = BAND_LEVEL
    resamples: int = BOOTSTRAP_RESAMPLES
    seed: int = BAND_SEED
    filling_time_error: float = FILLING_TIME_ERROR

    def __post_init__(self):
        level = self.level
        if (
            isinstance(level, bool)
            or not isinstance(level, int | float)
            or not 0 < level < 1
        ):
            raise OptionsError(f"band_level: expected a level in (0, 1), found {level}")
        resamples = self.resamples
        if isinstance(resamples, bool) or not isinstance(resamples, int | np.integer):
            raise OptionsError(
                f"resamples: expected a whole number >= 2, found {resamples!r}"
            )
        if resamples < 2:
            raise OptionsError(
                f"resamples: expected a whole number >= 2, found {resamples}"
            )
        error = self.filling_time_error
        if not (isinstance(error, int | float) and 0 <= error < 0.5):
            raise OptionsError(
                "filling_time_error: expected a relative error in [0, 0.5), "
                f"found {error!r}"
            )

    def replace(self, **changes) -> BandOptions:
        """Return a copy with some options changed (validated again)."""
        return replace(self, **changes)


@dataclass(frozen=True)
class ExtractionOptions:
    """Options of the extraction of one record's functions (paper Section III).

    Parameters
    ----------
    grid : sequence of float, optional
        Grid of T from 0 to 1, strictly increasing (default :data:`DEFAULT_GRID`,
        0 to 1 by 0.01). [-]
    force_degree : int or {"bic", "aic", "cv"}, optional
        Polynomial degree of the force fit, or the rule that chooses it.
    max_degree : int or "auto", optional
        Largest degree tried; ``"auto"`` (default) follows the sample count and
        widens while the criterion sits at the cap
        (:func:`~parashock.extraction.forcefit.fit_force`).
    velocity : {"load_equation", "paper_eq7"}, optional
        How v(T) follows from the force (see :mod:`parashock.extraction.velocity`).
    area_monotone : {"auto", True, False}, optional
        Monotone constraint of the area fit.
    blend_below : float, optional
        T_b: below it phi is replaced by the blend to phi(0) = 1 (0 disables; else
        at least 0.001). [-]
    max_area_start : float, optional
        Latest T of the first area sample (or a frame and a half, if later). [-]
    method : {"paper", "joint"}, optional
        ``"paper"``: the paper's steps. ``"joint"`` (default,
        :data:`DEFAULT_EXTRACTION`): those, then the test's continuity model fitted
        to its force history and film together.
    bands : BandOptions or None, optional
        Add the bands of a(T), v/v_s and phi(T) (columns ``<name>_low`` and
        ``<name>_high``); ``None`` (default) adds none.

    Notes
    -----
    :meth:`with_keywords` takes the keywords of :func:`~parashock.extraction.extract`
    (``bands=True``, ``band_level=0.5``, ``resamples=400``...).
    """

    grid: tuple[float, ...] = field(
        default_factory=lambda: tuple(DEFAULT_GRID.tolist()), repr=False
    )
    force_degree: int | str = "bic"
    max_degree: int | str = "auto"
    velocity: str = "load_equation"
    area_monotone: bool | str = "auto"
    blend_below: float = 0.15
    max_area_start: float = 0.05
    method: str = DEFAULT_EXTRACTION
    bands: BandOptions | None = None

    def __post_init__(self):
        grid = self.grid
        if grid is None:
            grid = DEFAULT_GRID
        values = np.asarray(grid, dtype=float)
        if (
            values.ndim != 1
            or values.size < 2
            or abs(values[0]) > 1e-12
            or abs(values[-1] - 1) > 1e-12
            or np.any(np.diff(values) <= 0)
        ):
            raise OptionsError("grid: expected strictly increasing T from 0 to 1")
        object.__setattr__(self, "grid", tuple(values.tolist()))
        _check_choice("method", self.method, EXTRACTION_METHODS)
        _check_choice("velocity", self.velocity, VELOCITY_METHODS)
        degree = self.force_degree
        if not (isinstance(degree, str) and degree in DEGREE_CRITERIA) and not (
            isinstance(degree, int | np.integer)
            and not isinstance(degree, bool)
            and degree >= 0
        ):
            raise OptionsError(
                "force_degree: expected a degree >= 0 or one of "
                f"{', '.join(DEGREE_CRITERIA)}, found {degree!r}"
            )
        cap = self.max_degree
        if cap != "auto" and not (
            isinstance(cap, int | np.integer) and not isinstance(cap, bool) and cap >= 1
        ):
            raise OptionsError(
                f"max_degree: expected a degree >= 1 or 'auto', found {cap!r}"
            )
        if self.area_monotone not in ("auto", True, False):
            raise OptionsError(
                "area_monotone: expected 'auto', True or False, found "
                f"{self.area_monotone!r}"
            )
        blend = self.blend_below
        if not (isinstance(blend, int | float) and (blend == 0 or 1e-3 <= blend < 1)):
            # phi's slope at T_b is read 1e-4 either side of it, within the fill
            raise OptionsError(
                f"blend_below: expected 0 (no blend) or 0.001 <= T_b < 1, found {blend!r}"
            )
        if not (isinstance(self.max_area_start, int | float) and self.max_area_start > 0):
            raise OptionsError(
                f"max_area_start: expected T > 0, found {self.max_area_start!r}"
            )
        if self.bands is not None and not isinstance(self.bands, BandOptions):
            raise OptionsError(
                f"bands: expected BandOptions or None, found {type(self.bands).__name__}"
            )

    @property
    def grid_array(self) -> np.ndarray:
        """The grid of T as an array. [-]"""
        return np.array(self.grid)

    def replace(self, **changes) -> ExtractionOptions:
        """Return a copy with some options changed (validated again)."""
        return replace(self, **changes)

    def with_keywords(self, **keywords) -> ExtractionOptions:
        """A copy with the keywords of :func:`~parashock.extraction.extract` applied.

        ``bands`` may be a bool (``True``: the default :class:`BandOptions`, or the
        ones already set) or :class:`BandOptions`; ``band_level`` and ``resamples``
        change the bands' level and resamples (ignored without bands); ``grid=None``
        is the default grid; every other keyword is a field.
        """
        changes = dict(keywords)
        bands = changes.pop("bands", self.bands)
        level = changes.pop("band_level", None)
        resamples = changes.pop("resamples", None)
        if isinstance(bands, bool | np.bool_ | int):  # bands=True, np.True_, 1, 0...
            bands = (self.bands or BandOptions()) if bands else None
        if bands is not None and isinstance(bands, BandOptions):
            band_changes = {}
            if level is not None:
                band_changes["level"] = level
            if resamples is not None:
                band_changes["resamples"] = resamples
            if band_changes:
                bands = bands.replace(**band_changes)
        if "grid" in changes and changes["grid"] is None:
            changes["grid"] = DEFAULT_GRID
        if "method" in changes and changes["method"] is None:
            changes["method"] = DEFAULT_EXTRACTION
        known = [*self.__dataclass_fields__, "band_level", "resamples"]
        unknown = sorted(set(changes) - set(self.__dataclass_fields__))
        if unknown:
            raise OptionsError(
                f"extraction options: unknown keyword {unknown[0]!r}, expected one of "
                f"{', '.join(known)}"
            )
        return replace(self, bands=bands, **changes)


def extraction_options(
    extraction: ExtractionOptions | None = None, **keywords
) -> ExtractionOptions:
    """The extraction options of a call: ``extraction`` (or the defaults) and keywords.

    Parameters
    ----------
    extraction : ExtractionOptions, optional
        The options passed whole; ``None`` takes the defaults.
    **keywords
        Changes to them (:meth:`ExtractionOptions.with_keywords`).

    Returns
    -------
    ExtractionOptions
    """
    if extraction is None:
        extraction = ExtractionOptions()
    elif not isinstance(extraction, ExtractionOptions):
        raise OptionsError(
            f"extraction: expected ExtractionOptions, found {type(extraction).__name__}"
        )
    return extraction.with_keywords(**keywords) if keywords else extraction
