"""Calibration files: campaign CSVs, controller exports, joined tracker logs and the calibrated URDF.

Campaign CSV files (:mod:`.csvio` over :mod:`.csvlayout` and :mod:`.csvtable`; several files as the tracker
sessions of one campaign: :mod:`.campaigns`), the units a file states
(:mod:`.units`), controller conventions (:mod:`.exports`), a tracker export joined with a joint log
(:mod:`.join`) and the calibrated URDF (:mod:`.export`).
"""

from bushing_pin.calibration.files.campaigns import read_campaign_files
from bushing_pin.calibration.files.csvio import (
    UNITS,
    ParsedCampaign,
    configurations_to_csv,
    predict_at_configurations,
    read_campaign,
    read_measured_campaign,
    write_campaign,
    write_configurations,
)
from bushing_pin.calibration.files.export import ROOT_LINK, calibrated_urdf, write_calibrated_urdf
from bushing_pin.calibration.files.exports import ANGLES, QUATERNION_ORDERS, ExportConvention
from bushing_pin.calibration.files.join import join_campaign
from bushing_pin.calibration.files.units import held_out_unit

__all__ = [
    "ANGLES",
    "QUATERNION_ORDERS",
    "ROOT_LINK",
    "UNITS",
    "ExportConvention",
    "ParsedCampaign",
    "calibrated_urdf",
    "configurations_to_csv",
    "held_out_unit",
    "join_campaign",
    "predict_at_configurations",
    "read_campaign",
    "read_campaign_files",
    "read_measured_campaign",
    "write_calibrated_urdf",
    "write_campaign",
    "write_configurations",
]
