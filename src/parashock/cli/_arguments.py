"""The argument groups several commands share (units, model, classic methods, Dask)."""

from __future__ import annotations

__all__ = [
    "add_units",
    "add_model_options",
    "add_baseline_options",
    "baseline_settings",
    "add_loo_by",
    "add_engine",
    "add_level",
]


def add_units(parser, what="what is written"):
    """``--units {imperial,si}``, the units of ``what``."""
    parser.add_argument(
        "--units",
        choices=("imperial", "si"),
        default="imperial",
        help=f"units of {what} (default imperial: ft, lbf, ft/s, s)",
    )


def add_model_options(parser, modes=True):
    """The model options (``--mode`` too if ``modes``); see ``model_options``."""
    from parashock.options import INITIAL_PHASE_RULES, MODES
    from parashock.physics.geometry import CAPS
    from parashock.physics.masses import APPARENT_MASS_MODELS

    group = parser.add_argument_group("model options")
    if modes:
        group.add_argument(
            "--mode",
            choices=MODES,
            default="prescribed_area",
            help="forward mode (default prescribed_area, the paper's)",
        )
    group.add_argument(
        "--cap",
        choices=tuple(CAPS),
        default="ellipsoidal",
        help="cap of the canopy model (default ellipsoidal)",
    )
    group.add_argument(
        "--apparent-mass",
        choices=APPARENT_MASS_MODELS,
        default="instantaneous",
        help="apparent-mass model (default Eq. 19)",
    )
    group.add_argument(
        "--initial-phase",
        choices=INITIAL_PHASE_RULES,
        default="fixed",
        help="T_0 rule: fixed T_0 or D0/(2 v_s t_f) (default fixed)",
    )
    group.add_argument(
        "--initial-phase-end",
        type=float,
        default=0.15,
        help="T_0 of the fixed rule (default 0.15)",
    )
    group.add_argument(
        "--end-time",
        type=float,
        default=1.5,
        help="T_end of the forward integration (default 1.5)",
    )


def add_baseline_options(parser):
    """The settings of the classic methods; see ``baseline_settings``."""
    from parashock.baselines import KNACKE_OPENING_FORCE_COEFFICIENT, PFLANZ_EXPONENT
    from parashock.physics.dynamics import KNACKE_FILLING_DISTANCE

    group = parser.add_argument_group("classic methods (Pflanz, Knacke's C_x)")
    group.add_argument(
        "--pflanz-exponent",
        type=float,
        default=PFLANZ_EXPONENT,
        metavar="N",
        help=f"n of the drag-area growth (C_D S)_0 (t/t_f)^n (default {PFLANZ_EXPONENT:g})",
    )
    group.add_argument(
        "--opening-force-coefficient",
        type=float,
        default=KNACKE_OPENING_FORCE_COEFFICIENT,
        metavar="CX",
        help="C_x, infinite-mass opening-force coefficient of Knacke's method "
        f"(default {KNACKE_OPENING_FORCE_COEFFICIENT:g})",
    )
    group.add_argument(
        "--filling-distance",
        type=float,
        default=KNACKE_FILLING_DISTANCE,
        metavar="N",
        help="n_fill of t_f = n_fill D0 / v_s for tests or designs without a measured "
        f"filling time (default Knacke's {KNACKE_FILLING_DISTANCE:g})",
    )


def baseline_settings(args) -> dict:
    """The keywords of :func:`parashock.baselines.classic_estimates` given."""
    return {
        "exponent": args.pflanz_exponent,
        "opening_force_coefficient": args.opening_force_coefficient,
        "filling_distance": args.filling_distance,
        "cap": args.cap,
    }


def add_loo_by(p):
    """``--loo-by {condition,record}``: what a leave-out fold leaves out."""
    p.add_argument(
        "--loo-by",
        choices=("condition", "record"),
        default="condition",
        help="what a leave-out fold leaves out: every test of the same conditions "
        "(D0, W, v_s, altitude within 1 %%, or the header key group; default) or one "
        "record",
    )


def add_engine(p):
    """``--workers`` and ``--scheduler``: execution on Dask."""
    group = p.add_argument_group("execution on Dask")
    group.add_argument(
        "--workers",
        type=int,
        default=1,
        help="local Dask worker processes (default 1: in process, no cluster)",
    )
    group.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="submit to a running dask.distributed scheduler (tcp://host:8786)",
    )


def add_level(p):
    """``--level`` of the prediction intervals; see ``checked_level``."""
    p.add_argument(
        "--level",
        type=float,
        default=0.9,
        help="level of the prediction intervals, in (0, 1) (default 0.9)",
    )
