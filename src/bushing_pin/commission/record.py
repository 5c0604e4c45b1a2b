"""``record.json`` and the files of a commissioning's output folder.

The record (SI units) holds ``inputs`` (each input file's path and SHA-256), ``version``, ``options``,
``estimates`` (the calibration, the hand-eye and the cylinder fit, each with its covariance and its quality
verdict), ``hook_up_q`` (joint name -> the commanded hook-up), ``keyframes`` (the five states' named
configurations), ``plan`` (per state its duration and smallest clearance), ``statics``, ``trajectory``,
``budget`` (terms per hook), ``p_hit`` per hook, ``decision``, ``reduce_first`` and ``warnings``.

The folder: ``record.json``, ``calibrated.urdf`` (the hand-eye included), ``trajectory.csv``,
``trajectory.mcap``, ``report.html`` (:mod:`~bushing_pin.commission.report`), ``budget.png``, ``scan_fit.png``,
``calibration_residuals.png``.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from bushing_pin.io import jsonable, q_json

#: Files of a complete output folder (``record.json`` is its marker).
OUTPUT_FILES = (
    "record.json",
    "calibrated.urdf",
    "trajectory.csv",
    "trajectory.mcap",
    "report.html",
    "budget.png",
    "scan_fit.png",
    "calibration_residuals.png",
)


def _hand_eye_estimate(he, prior) -> dict[str, object] | None:
    if he is None:
        return None
    notes = []
    if not 0.25 <= he.variance_factor <= 4.0:
        notes.append(
            f"variance factor {he.variance_factor:.3g} outside [0.25, 4]: the stated profiler noise does not fit"
        )
    if he.identifiability.undetermined.any():
        notes.append(he.identifiability.summary())
    return {
        **he.to_dict(),
        "covariance": he.psi_covariance.tolist(),
        "covariance_order": ["tx", "ty", "tz", "rx", "ry", "rz"],
        "artefact_measured": prior.to_dict(),
        "quality": {"verdict": "ok" if not notes else "suspect", "notes": notes},
    }


def _fit_estimate(fit, sigma: float) -> dict[str, object]:
    notes = []
    verdict = getattr(fit, "verdict", None)
    if verdict is not None and getattr(verdict, "ok", True) is False:
        notes.append(str(getattr(verdict, "summary", verdict)))
    if fit.rms > 3.0 * sigma:
        notes.append(f"RMS residual {fit.rms * 1e3:.3g} mm over 3 x the profiler's {sigma * 1e3:.3g} mm")
    if fit.n_inliers < 0.8 * fit.n_points:
        notes.append(f"only {fit.n_inliers} of {fit.n_points} points kept")
    return {**fit.to_dict(), "quality": {"verdict": "ok" if not notes else "suspect", "notes": notes}}


def build_record(inputs, cal, he, prior, fit, scan, aim, plan, statics, budget, traj, limits, warnings) -> dict:
    """The record (module docstring); JSON-ready."""
    from bushing_pin import __version__
    from bushing_pin.commission.budget import budget_record
    from bushing_pin.commission.files import sha256

    result = cal.result
    names = result.layout.names
    calibration = {
        "file": inputs.recorded_path(cal.source),
        "markers": list(cal.chain.marker_names),
        "measurement": result.layout.measurement,
        "configurations": len(cal.campaign.Q),
        "measurements": int(cal.campaign.n_measurements),
        "parameters": [
            {"name": names[i], "value": float(result.x[i]), "std_error": float(s)}
            for i, s in zip(result.base_indices, result.std_errors)
        ],
        "covariance": np.asarray(result.covariance).tolist(),
        "covariance_order": [names[i] for i in result.base_indices],
        "variance_factor": result.variance_factor,
        "rms_residual_before_m": result.rms_before,
        "rms_residual_after_m": result.rms_after,
        "outliers": list(result.outliers),
        "gross_errors_dropped": 0 if cal.gross is None else len(cal.gross.dropped),
        "model_selection": None if cal.selection is None else cal.selection.to_dict(),
        "quality": cal.quality,
    }
    if "sessions" in cal.report:  # tracker sessions: every session's frames, RMS (and marker offsets)
        calibration["sessions"] = cal.report["sessions"]
    states = [
        {
            "state": s.state,
            "duration_s": s.duration,
            "min_clearance_m": s.min_clearance,
            "closest_pair": None if s.pair is None else list(s.pair),
        }
        for s in plan.states
    ]
    skip = {"campaign_options", "record_folder", *inputs.files()}
    opts = {k: v for k, v in inputs.__dict__.items() if k not in skip}
    opts["campaign"] = inputs.campaign_options.to_dict()
    record: dict[str, Any] = {
        "version": __version__,
        "inputs": {role: {"path": inputs.recorded_path(p), "sha256": sha256(p)} for role, p in inputs.files().items()},
        "input_paths": "as given" if inputs.record_folder is None else "relative to this record's folder",
        "options": opts,
        "estimates": {
            "calibration": calibration,
            "hand_eye": _hand_eye_estimate(he, prior),
            "cylinder_fit": {
                **_fit_estimate(fit, inputs.profiler_sigma),
                "profiles": int(scan.n_profiles),
                "points": len(scan.points),
            },
        },
        "hook_targets": {"hook_tcp_m": aim.target.tolist(), "upper_hook_m": aim.upper_target.tolist()},
        "hook_up_q": q_json(plan.joint_names, plan.keyframes.hook),
        "keyframes": {k: q_json(plan.joint_names, v) for k, v in plan.keyframes.to_dict().items()},
        "plan": {
            "duration_s": plan.duration,
            "margin_m": plan.margin,
            "states": states,
            "max_joint_speed_ratio": plan.max_joint_speed_ratio,
        },
        "statics": statics.to_dict(),
        "trajectory": {**traj.to_dict(), **limits, "files": ["trajectory.csv", "trajectory.mcap"]},
        **budget_record(budget),
        "warnings": list(warnings),
        "files": list(OUTPUT_FILES),
    }
    return jsonable(record)  # type: ignore[return-value]


def output_files(record: dict, urdf: str, budget, plan, traj, model, loc) -> dict[str, str | bytes]:
    """``{name: content}`` of the output folder, the report's files aside (:mod:`~bushing_pin.commission.report`)."""
    from bushing_pin.commission.trajectory import to_csv, to_mcap
    from bushing_pin.scan.plots import render_fit_png

    kinds = tuple(j.kind for j in model.joints)
    return {
        "record.json": json.dumps(record, indent=2, allow_nan=False) + "\n",
        "calibrated.urdf": urdf,
        "trajectory.csv": to_csv(traj, kinds),
        "trajectory.mcap": to_mcap(traj),
        "budget.png": budget.png(),
        "scan_fit.png": render_fit_png(loc.points, loc.fit, loc.scan.profile, title="cylinder fit of the bushing scan"),
    }
