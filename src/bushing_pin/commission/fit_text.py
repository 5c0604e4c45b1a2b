"""The text of a campaign fit: the lines ``bushing-pin calibrate fit`` prints (lengths in mm, angles in mrad).

:func:`fit_lines` turns a :class:`~bushing_pin.commission.calibration.CampaignFit` into its summary: what the
reader ignored or held, the gross errors dropped, the model selection, the parameters with their standard
errors, the held-out validation, the noise, the before/after RMS, the tracker sessions, the prediction
sets, the identifiability and the correlation warnings. The JSON report (:attr:`CampaignFit.report`) holds
the same in SI.
"""

from __future__ import annotations

import math

from bushing_pin.calibration.identification import GROSS_SIGMAS, GrossErrors
from bushing_pin.commission.calibration import CampaignFit


def fit_lines(fit: CampaignFit, *, gross_shown: int = 20) -> list[str]:
    """The summary of a fitted campaign, one string per printed line.

    Args:
        fit: the fitted campaign.
        gross_shown: at most this many dropped measurements are listed (all are in the report).
    """
    parsed, result = fit.parsed, fit.result
    out: list[str] = []
    notes = []
    if parsed.ignored_columns:
        notes.append(f"ignored columns (no marker given for them): {', '.join(parsed.ignored_columns)}")
    if parsed.held_joints:
        notes.append(f"joints without a column, held: {', '.join(parsed.held_joints)}")
    if notes:
        out.append("; ".join(notes))
    gross = fit.gross
    if gross is not None and gross.dropped:
        n = fit.campaign.n_measurements + len(gross.dropped)
        out += _gross_lines(gross, n, fit.report.get("gross_errors"), gross_shown)
    if fit.selection is not None:
        out.append(fit.selection.table())
    out += _result_lines(fit)
    out += _noise_lines(fit)
    out += _session_lines(fit.report)
    out += [] if fit.prediction is None else [s.line() for s in fit.prediction.sets]
    out.append(fit.ranks.summary())
    if fit.gauge is not None:  # the structural trade-offs are in the summary: how the URDF's gauge moved them
        out += list(fit.gauge.lines()[len(fit.gauge.structural) :])
    for w in result.correlations():
        out.append(f"warning: estimates {w['a']} and {w['b']} are correlated (rho {w['rho']:+.3f})")
    return out


def _result_lines(fit: CampaignFit) -> list[str]:
    result, v = fit.result, fit.validation
    c = result.convergence
    out = [
        result.identifiability.summary(),
        f"solver: {'converged' if c.success else 'NOT converged'} ({c.message}); {c.nfev} evaluations, "
        f"{c.seconds * 1e3:.1f} ms; variance factor {result.variance_factor:.3f}; "
        f"{len(result.outliers)} outliers flagged",
        f"{'parameter':45s} {'value':>12s} {'std error':>12s}",
    ]
    for i, se in zip(result.base_indices, result.std_errors):
        name = result.layout.names[i]
        unit = "mm" if name.endswith("_m") else "mrad"
        out.append(f"{name:45s} {result.x[i] * 1e3:9.4f} {unit:4s} {se * 1e3:9.4f} {unit}")
    if v is None:
        return out
    out.append(
        f"held-out {v.measurement} errors over {v.n}: nominal (base and markers fitted) RMS "
        f"{v.rms_nominal * 1e3:.4f} mm max {v.max_nominal * 1e3:.4f} mm; calibrated RMS "
        f"{v.rms_calibrated * 1e3:.4f} mm max "
        f"{v.max_calibrated * 1e3:.4f} mm; Cramer-Rao floor {v.cramer_rao_rms * 1e3:.4f} mm "
        f"(ratio {v.ratio:.2f})"
    )
    per = v.per_marker()
    if len(per) > 1 or v.rot_calibrated is not None:
        for name, e in per.items():
            rot = (
                f"; orientation {e['rms_nominal_rad'] * 1e3:.4f} -> {e['rms_calibrated_rad'] * 1e3:.4f} mrad"
                if "rms_calibrated_rad" in e
                else ""
            )
            out.append(
                f"  {name}: {e['n']} held-out, RMS {e['rms_nominal_m'] * 1e3:.4f} -> "
                f"{e['rms_calibrated_m'] * 1e3:.4f} mm{rot}"
            )
    return out


def _noise_lines(fit: CampaignFit) -> list[str]:
    """The noise used (stated or estimated), the honest before/after, and the warnings."""
    n, ba = fit.noise, fit.before_after
    rot = f", {n['sigma_rot_rad'] * 1e3:.3g} mrad" if n.get("sigma_rot_rad") is not None else ""
    est = n["estimate"]
    if n["source"] == "stated":
        first = (
            f"noise: stated {n['sigma_m'] * 1e3:.3g} mm{rot} per axis "
            f"(the residuals show {est['sigma_m'] * 1e3:.3g} mm)"
        )
    else:
        first = (
            f"noise: {n['source']} from the residuals (robust, {est['n']} measurements): {n['sigma_m'] * 1e3:.3g} mm"
            f"{rot} per axis (state it with --sigma)"
        )
    return [
        first,
        f"RMS error over the {ba['n']} measurements: nominal model with its frames fitted "
        f"{ba['nominal_frames_fitted_rms_m'] * 1e3:.4f} mm -> calibrated {ba['calibrated_rms_m'] * 1e3:.4f} mm",
        *(f"warning: {w}" for w in fit.warnings),
    ]


def _gross_lines(gross: GrossErrors, n: int, report: dict | None, shown: int) -> list[str]:
    """The dropped measurements, one line each (the first ``shown``; all of them are in the report)."""
    assert report is not None
    out = [
        f"gross errors: dropped {len(gross.dropped)} of {n} measurements (more than "
        f"{gross.threshold_m * 1e3:.4g} mm, {GROSS_SIGMAS:g} sigma, from a robust fit), worst first:"
    ]
    for d in report["dropped"][:shown]:
        where = f"line {d['line']}" if "line" in d else f"measurement {d['measurement']}"
        where = f"{d['file']} {where}" if "file" in d else where
        out.append(
            f"  {where}, marker {d['marker']}: {d['residual_m'] * 1e3:.4g} mm ({d['sigmas']:.3g} sigma); {d['why']}"
        )
    if len(report["dropped"]) > shown:
        out.append(f"  ... and {len(report['dropped']) - shown} more (all of them in the report's gross_errors)")
    return out


def _session_lines(report: dict) -> list[str]:
    """Every tracker session's move and RMS, and the held-out registration (when there are any)."""
    out = []
    for k, (label, e) in enumerate(report.get("sessions", {}).get("sessions", {}).items()):
        out.append(
            f"session {label}: {e['n_measurements']} measurements, base {e['move_from_first_m'] * 1e3:.1f} mm and "
            f"{math.degrees(e['move_from_first_rad']):.2f} deg from the first session's; RMS nominal "
            f"(its frames fitted) {e['nominal_frames_fitted_rms_m'] * 1e3:.4f} mm -> calibrated "
            f"{e['calibrated_rms_m'] * 1e3:.4f} mm"
        )
        for m, d in e.get("marker_offset_from_first_m", {}).items() if k > 0 else ():
            se = e["marker_offset_se_m"][m]
            out.append(
                f"  marker {m}: offset from the first session's ({', '.join(f'{v * 1e3:+.4f}' for v in d)}) mm, "
                f"standard errors ({', '.join(f'{v * 1e3:.4f}' for v in se)}) mm, "
                f"|offset| {e['marker_offset_norm_m'][m] * 1e3:.4f} mm"
            )
    reg = report.get("validation", {}).get("registration")
    if reg is not None:
        lo, hi = reg["expected_band_m"]
        out.append(
            f"held-out registration {reg['mode']} on {reg['fraction']:g} of each session's configurations: "
            f"expected RMS of a measured file {reg['expected_rms_measured_m'] * 1e3:.4f} mm "
            f"(band {lo * 1e3:.4f} - {hi * 1e3:.4f} mm), ratio {reg['ratio_to_expected']:.2f}"
        )
    return out
