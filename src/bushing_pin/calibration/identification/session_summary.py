"""What every tracker session of a fitted campaign shows: its frames, its RMS and its marker offsets (SI).

:func:`session_report` is the ``sessions`` key of ``calibrate fit``'s report
(:mod:`~bushing_pin.calibration.identification.sessions` fits them); :func:`marker_offsets` gives a
session's marker offsets from the first session's with their standard errors
(``--session-frames base+markers``).
"""

from __future__ import annotations

import numpy as np

from bushing_pin.calibration.identification.campaign import Campaign
from bushing_pin.calibration.identification.chain import Chain
from bushing_pin.calibration.identification.identify import identify
from bushing_pin.calibration.identification.params import ParameterLayout
from bushing_pin.calibration.identification.residuals import Noise
from bushing_pin.calibration.identification.result import CalibrationResult, FitOptions
from bushing_pin.calibration.identification.sessions import SessionFrames, Sessions, session_x
from bushing_pin.calibration.identification.validate import held_out_errors


def session_report(
    chain: Chain,
    campaign: Campaign,
    sessions: Sessions,
    result: CalibrationResult,
    frames: SessionFrames,
    noise: Noise,
) -> dict[str, dict[str, object]]:
    """Per session: its base placement, its move from the first, observations, RMS (m).

    ``calibrated_rms_m`` is the calibrated model with the session's jointly fitted base;
    ``nominal_frames_fitted_rms_m`` the nominal joints with this session's own frames fitted alone.
    """
    out = frames.to_dict()
    for s, label in enumerate(sessions.labels):
        part = campaign.subset(sessions.rows(s))
        x = session_x(result.layout, result.x, chain, frames, s)
        e_cal, _ = held_out_errors(chain, result.layout, x, part)
        nominal = identify(
            chain, part, noise, FitOptions(groups=("base", "tool"), raise_on_failure=False, refit_inliers=False)
        )
        e_nom, _ = held_out_errors(chain, nominal.layout, nominal.x, part)
        out[label] |= {
            "n_measurements": part.n_measurements,
            "n_configurations": part.n_configurations,
            "calibrated_rms_m": float(np.sqrt(np.mean(e_cal**2))),
            "nominal_frames_fitted_rms_m": float(np.sqrt(np.mean(e_nom**2))),
            **marker_offsets(result.layout, frames, s),
        }
    return out


def marker_offsets(layout: ParameterLayout, frames: SessionFrames, s: int) -> dict[str, object]:
    """Session ``s``'s marker offsets from the first session's, with standard errors (``{}``: markers shared).

    Per marker: the translation offset (m; the layout's ``tool.<marker>.t*`` parameters, in the marker's
    model frame), its standard errors and norm; for frames (pose data) also the rotation offset (rad).
    """
    if frames.tools is None or frames.tool_se is None:
        return {}
    d, se, n = frames.tools[s] - frames.tools[0], frames.tool_se[s], layout.tool_size
    out: dict[str, object] = {
        "marker_offset_from_first_m": {m: d[k * n : k * n + 3].tolist() for k, m in enumerate(layout.markers)},
        "marker_offset_se_m": {m: se[k * n : k * n + 3].tolist() for k, m in enumerate(layout.markers)},
        "marker_offset_norm_m": {m: float(np.linalg.norm(d[k * n : k * n + 3])) for k, m in enumerate(layout.markers)},
    }
    if n == 6:
        out["marker_rotation_from_first_rad"] = {
            m: d[k * n + 3 : k * n + 6].tolist() for k, m in enumerate(layout.markers)
        }
        out["marker_rotation_se_rad"] = {m: se[k * n + 3 : k * n + 6].tolist() for k, m in enumerate(layout.markers)}
    return out
