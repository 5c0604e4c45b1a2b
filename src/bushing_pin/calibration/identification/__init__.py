"""Identification: the error model, campaigns, the fit, its checks, model selection, validation and pose design.

The measured markers (:mod:`.markers`), the error parameters (:mod:`.params`), the perturbed chain of
every marker with its analytic identification Jacobian (:mod:`.chain`, :mod:`.residuals`),
identifiability (:mod:`.regressor`, :mod:`.diagnosis`, :mod:`.gauge`), the true-robot simulator
(:mod:`.simulate`), the fit (:mod:`.identify`, :mod:`.gross`, :mod:`.noise`, :mod:`.sessions`), its
self-checks (:mod:`.fit_checks`), model selection (:mod:`.selection`, :mod:`.prediction`), held-out
validation against the Cramer-Rao floor (:mod:`.validate`) and pose selection (:mod:`.poses`).
"""

from bushing_pin.calibration.identification.campaign import Campaign
from bushing_pin.calibration.identification.chain import Chain, se3_exp
from bushing_pin.calibration.identification.commissioning import COMMISSIONING_MARKERS
from bushing_pin.calibration.identification.diagnosis import rank_report
from bushing_pin.calibration.identification.gauge import fix_gauge, relabel
from bushing_pin.calibration.identification.gross import GROSS_SIGMAS, MAX_GROSS_FRACTION, GrossErrors
from bushing_pin.calibration.identification.identify import identify, kabsch
from bushing_pin.calibration.identification.markers import Marker, as_markers
from bushing_pin.calibration.identification.noise import (
    before_and_after,
    estimate_noise,
    noise_warnings,
    screen_and_estimate,
)
from bushing_pin.calibration.identification.params import MEASUREMENTS, ParameterLayout
from bushing_pin.calibration.identification.plots import cv_plot_png, error_plot_png
from bushing_pin.calibration.identification.pose_study import study_poses
from bushing_pin.calibration.identification.poses import (
    INDICES,
    Observability,
    Selection,
    candidate_set,
    observability,
    select_poses,
)
from bushing_pin.calibration.identification.regressor import Identifiability, identifiability, theoretical_base_count
from bushing_pin.calibration.identification.residuals import Noise, marker_rows, residuals
from bushing_pin.calibration.identification.result import LOSSES, CalibrationResult, FitOptions
from bushing_pin.calibration.identification.selection import (
    DEFAULT_CANDIDATES,
    MAP_CANDIDATE,
    parse_candidate,
    select_model,
)
from bushing_pin.calibration.identification.selection_text import pose_study_text
from bushing_pin.calibration.identification.session_checks import refit_columns, shared_marker_check, single_frame_check
from bushing_pin.calibration.identification.session_summary import session_report
from bushing_pin.calibration.identification.sessions import (
    SessionFrames,
    Sessions,
    base_vector,
    in_first_frame,
    refine_sessions,
    register_sessions,
    settle_in_first_frame,
    to_first_frame,
)
from bushing_pin.calibration.identification.simulate import (
    MAX_OUTLIER_FRACTION,
    Spreads,
    TrueRobot,
    held_out_campaign,
    measure,
    perturbed_model,
    simulate_campaign,
    true_robot,
)
from bushing_pin.calibration.identification.undetermined import leave_out_undetermined, left_out_warning
from bushing_pin.calibration.identification.validate import (
    ValidationReport,
    cramer_rao_rms,
    held_out_errors,
    observation_jacobian,
    validate,
)

__all__ = [
    "COMMISSIONING_MARKERS",
    "DEFAULT_CANDIDATES",
    "GROSS_SIGMAS",
    "INDICES",
    "LOSSES",
    "MAP_CANDIDATE",
    "MAX_GROSS_FRACTION",
    "MAX_OUTLIER_FRACTION",
    "MEASUREMENTS",
    "CalibrationResult",
    "Campaign",
    "Chain",
    "FitOptions",
    "GrossErrors",
    "Identifiability",
    "Marker",
    "Noise",
    "Observability",
    "ParameterLayout",
    "Selection",
    "SessionFrames",
    "Sessions",
    "Spreads",
    "TrueRobot",
    "ValidationReport",
    "as_markers",
    "base_vector",
    "before_and_after",
    "candidate_set",
    "cramer_rao_rms",
    "cv_plot_png",
    "error_plot_png",
    "estimate_noise",
    "fix_gauge",
    "held_out_campaign",
    "held_out_errors",
    "identifiability",
    "identify",
    "in_first_frame",
    "kabsch",
    "leave_out_undetermined",
    "left_out_warning",
    "marker_rows",
    "measure",
    "noise_warnings",
    "observability",
    "observation_jacobian",
    "parse_candidate",
    "perturbed_model",
    "pose_study_text",
    "rank_report",
    "refine_sessions",
    "refit_columns",
    "register_sessions",
    "relabel",
    "residuals",
    "screen_and_estimate",
    "se3_exp",
    "select_model",
    "select_poses",
    "session_report",
    "settle_in_first_frame",
    "shared_marker_check",
    "simulate_campaign",
    "single_frame_check",
    "study_poses",
    "theoretical_base_count",
    "to_first_frame",
    "true_robot",
    "validate",
]
