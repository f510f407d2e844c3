"""The result of one record's extraction: its function table and its fits.

:class:`ExtractionResult` holds the per-test table on a grid of T (the columns of
:data:`EXTRACTION_COLUMNS`), every fit's diagnostics, and the options it was
extracted with; :meth:`ExtractionResult.functions` gives the test's own pair of
input functions for the forward model.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import pandas as pd

from parashock.extraction.areafit import AreaFit
from parashock.extraction.forcefit import ForceFit
from parashock.extraction.velocity import VelocityHistory
from parashock.functions import InputFunctions
from parashock.options import ExtractionOptions, ModelOptions
from parashock.records import TestRecord

__all__ = ["ExtractionResult", "EXTRACTION_COLUMNS"]

#: Columns of the per-test function table, with their meaning.
EXTRACTION_COLUMNS = {
    "T": "dimensionless time t/t_f",
    "force": "force fit [N]",
    "velocity_ratio": "v/v_s",
    "projected_area_ratio": "Sp/S0 (the area fit)",
    "area_ratio": "a = Sp/Sp(T=1)",
    "inlet_diameter_ratio": "d/D0",
    "inlet_area_ratio": "S_in/S0",
    "volume_ratio": "V/V_max",
    "volume_rate": "d(V/V_max)/dT",
    "inflow_ratio": "phi = v_in*/v",
    "blended": "phi replaced by the T -> 0 treatment",
}


@dataclass
class ExtractionResult:
    """The input functions of one test and how they were obtained.

    Attributes
    ----------
    test_id : str
        The record's test id.
    record : TestRecord
        The record extracted from.
    table : pandas.DataFrame
        The columns of :data:`EXTRACTION_COLUMNS` on the grid of T (SI for
        ``force``).
    force_fit : ForceFit
    area_fit : AreaFit
    velocity : VelocityHistory
    options : ModelOptions
    blend_below : float
        T_b. [-]
    settings : dict
        The choices made (degree rule, velocity method...).
    extraction : ExtractionOptions or None
        The options it was extracted with.
    """

    test_id: str
    record: TestRecord
    table: pd.DataFrame
    force_fit: ForceFit
    area_fit: AreaFit
    velocity: VelocityHistory
    options: ModelOptions
    blend_below: float
    settings: dict = field(default_factory=dict)
    extraction: ExtractionOptions | None = None

    @property
    def conditions(self):
        """The record's conditions."""
        return self.record.conditions

    def functions(self) -> InputFunctions:
        """The test's own pair a(T), phi(T) as :class:`InputFunctions`."""
        return InputFunctions(
            self.table["T"].to_numpy(),
            self.table["area_ratio"].to_numpy(),
            self.table["inflow_ratio"].to_numpy(),
            metadata={"method": "extract", "tests": self.test_id},
        )

    def diagnostics(self) -> dict:
        """Fit diagnostics (SI): force degree and RMS, area RMS, monotone flag..."""
        return {
            "force_fit_degree": self.force_fit.degree,
            "force_fit_criterion": self.force_fit.criterion,
            "force_fit_rms": self.force_fit.residual_rms,
            "force_fit_samples": self.force_fit.n_samples,
            "force_fit_cap": self.force_fit.cap,
            "force_fit_at_cap": self.force_fit.at_cap,
            "area_fit_rms": self.area_fit.residual_rms,
            "area_fit_samples": self.area_fit.n_samples,
            "area_fit_edf": self.area_fit.effective_dof,
            "area_fit_noise": self.area_fit.noise,
            "area_fit_exact": self.area_fit.exact,
            "area_fit_monotone": self.area_fit.monotone,
            "full_open_area_ratio": self.settings["full_open_area_ratio"],
            "full_open_area_source": self.settings["full_open_area_source"],
            "area_at_fill": float(self.area_fit(1.0)),
            "velocity_method": self.velocity.method,
            "blend_below": self.blend_below,
        }
