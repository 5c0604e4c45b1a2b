"""Does the hook meet the hoisting hole? The landing of the nominal and the calibrated model.

The evaluation (:mod:`.evaluate`: commanded with each model's IK, executed by the true robot), its
report (:mod:`.report`) and the study that calibrates first (:mod:`.study`: simulated or from files).
It sits in :mod:`bushing_pin.calibration` because it judges calibrations; it is the only part of it
that imports :mod:`bushing_pin.ik` and :mod:`bushing_pin.scene`.
"""

from bushing_pin.calibration.landing.evaluate import hook_landing
from bushing_pin.calibration.landing.report import Landing, LandingReport, LandingSummary
from bushing_pin.calibration.landing.study import LandingStudy, landing_study

__all__ = [
    "Landing",
    "LandingReport",
    "LandingStudy",
    "LandingSummary",
    "hook_landing",
    "landing_study",
]
