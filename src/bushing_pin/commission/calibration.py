"""The geometric calibration of a measured campaign file: the recipe ``calibrate fit`` and ``commission`` share.

:func:`fit_campaign` reads the campaign (a tracker export, optionally joined with the controller's joint
log), screens gross errors, identifies the geometric errors (the full model, or the model chosen by
K-fold cross-validation), refuses a calibration that fits its own campaign worse than the nominal model with
its frames fitted, and optionally validates it on a held-out file. Everything in SI units (m, rad).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np

from bushing_pin.calibration.files import (
    ROOT_LINK,
    ParsedCampaign,
    calibrated_urdf,
    held_out_unit,
    predict_at_configurations,
    read_campaign_files,
)
from bushing_pin.calibration.identification import (
    GROSS_SIGMAS,
    MAX_GROSS_FRACTION,
    CalibrationResult,
    Campaign,
    Chain,
    FitOptions,
    GrossErrors,
    ValidationReport,
    before_and_after,
    estimate_noise,
    fit_checks,
    held_out_errors,
    identify,
    noise_warnings,
    screen_and_estimate,
)
from bushing_pin.commission.campaign_options import PROVISIONAL, CampaignOptions
from bushing_pin.commission.held_out import score_held_out
from bushing_pin.commission.session_fit import SessionStage
from bushing_pin.errors import CalibrationRefused, InvalidParameter
from bushing_pin.model import TOOL_FRAME
from bushing_pin.verdict import Verdict, judge

PathLike = str | os.PathLike[str]


@dataclass(frozen=True, kw_only=True)
class CampaignFit:
    """A fitted campaign (belief only; SI).

    Attributes:
        chain: the nominal chain of the measured markers.
        parsed: what the reader found (held joints, ignored columns, file lines).
        campaign: the measurements kept after the gross-error screen.
        result: the identification (the chosen model).
        nominal: the nominal joints with only the base and marker frames fitted (the fair "before").
        selection: the cross-validation, or ``None``.
        gross: the gross-error screen (``None`` for distances).
        validation: the held-out validation, or ``None``.
        report: the JSON report of ``calibrate fit`` (campaign, result, identifiability, screen, selection).
        urdf_xml: the nominal URDF text the chain was built from.
        source: the campaign file.
        root_link: the calibrated URDF's root link (the measurement frame).
        ranks: the identifiability at the estimate
        (:func:`~bushing_pin.calibration.identification.diagnosis.rank_report`).
        noise: the ``noise`` key of the report: the noise used, whether stated or estimated, and the estimate.
        before_after: the ``before_after`` key: RMS of the nominal model with its frames fitted and of the
            calibrated model on the same measurements (m).
        warnings: what the user must read (the stated noise does not fit, too many outlier flags, ...).
        verdict: the self-checks (:mod:`~bushing_pin.calibration.identification.fit_checks`; suspect only with
            accept_suspect).
    """

    chain: Chain
    parsed: ParsedCampaign
    campaign: Campaign
    result: CalibrationResult
    nominal: CalibrationResult
    selection: Any
    gross: GrossErrors | None
    validation: ValidationReport | None
    report: dict
    urdf_xml: str
    source: Path
    root_link: str = ROOT_LINK
    ranks: Any = None
    noise: dict = field(default_factory=dict)
    before_after: dict = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    verdict: Verdict | None = None
    prediction: Any = None  #: the :class:`~bushing_pin.calibration.identification.prediction.PredictionReport`
    left_out: tuple[str, ...] = ()  #: parameters fixed because these data do not determine them (name, se)
    gauge: Any = None  #: the URDF's :class:`~bushing_pin.calibration.identification.gauge.Gauge` (smallest offsets)
    sources: tuple[Path, ...] = ()  #: every campaign file (several: one per tracker session), or ``()``: ``source``

    @property
    def source_names(self) -> str:
        """The campaign file's name, or the names of its files (comma separated)."""
        return ", ".join(p.name for p in self.sources) if self.sources else self.source.name

    def urdf(self, comment: str | None = None) -> str:
        """The calibrated URDF text (root: the measurement frame)."""
        if comment is None:
            sel = self.selection
            comment = f"calibrated by bushing-pin from {self.source_names}" + (
                f", model {sel.chosen} chosen by {sel.folds}-fold cross-validation" if sel is not None else ""
            )
        x = self.result.x if self.gauge is None else self.gauge.x  # structural trade-offs in the frames
        return calibrated_urdf(self.urdf_xml, self.chain, self.result.layout, x, self.root_link, comment)

    @property
    def sigma(self) -> float:
        """The tracker's position noise per axis the fit used (m): stated, or estimated from the campaign."""
        return float(self.noise.get("sigma_m", PROVISIONAL.sigma))

    @property
    def quality(self) -> dict[str, object]:
        """The quality verdict: ``ok`` when converged with a variance factor in [1/4, 4] (the noise model fits)."""
        c, vf = self.result.convergence, self.result.variance_factor
        notes = []
        if not c.success:
            notes.append(f"solver not converged ({c.message})")
        if not 0.25 <= vf <= 4.0:
            notes.append(f"variance factor {vf:.3g} outside [0.25, 4]: the stated tracker noise does not fit")
        if self.validation is not None and self.validation.ratio > 3.0:
            notes.append(f"held-out RMS {self.validation.ratio:.3g} x the Cramer-Rao floor")
        notes.extend(self.warnings)
        if self.verdict is not None and not self.verdict.trusted:
            notes.append(self.verdict.summary())
        return {"verdict": "ok" if not notes else "suspect", "notes": notes, "variance_factor": vf}


def fit_campaign(
    measurements: PathLike | Sequence[PathLike],
    urdf: PathLike,
    options: CampaignOptions | None = None,
    *,
    held_out: PathLike | Sequence[PathLike] | None = None,
    progress: Callable[[int], object] | None = None,
    held_out_units: str | None = None,
    accept_suspect: bool = False,
    predict_at: PathLike | np.ndarray | None = None,
) -> CampaignFit:
    """Read, screen, identify (and select), refuse if worse, validate: one campaign file.

    Args:
        measurements: the campaign CSV (or the tracker export when ``options.joints`` is given), or several
            CSVs: one tracker session each (:mod:`~bushing_pin.calibration.files.campaigns`).
        urdf: the nominal URDF file.
        options: reading and fitting options.
        held_out: a held-out campaign CSV to validate against, or several (one tracker session each when
            ``options.held_out_registration`` registers their frames).
        progress: called with 1 after each cross-validated candidate.
        held_out_units: unit of the held-out file (``None``: its header's ``# units: mm``, else metres).
        accept_suspect: a failed self-check is a loud warning and the verdict goes into the report.
        predict_at: configurations where the model will be used (``(N, nq)`` m, rad, or a CSV with joint
            columns read like the campaign): the report's ``prediction`` key gives the prediction standard
            errors there, and the model selection's guard judges there
            (:mod:`~bushing_pin.calibration.identification.prediction`).

    Raises:
        Untrustworthy: a self-check failed (:mod:`~bushing_pin.calibration.identification.fit_checks`: a campaign whose
            magnitudes suggest another unit, convergence, variance factor, standard errors, residual structure).
        MalformedFile: a file that cannot be read.
        CalibrationRefused: the solver did not converge, or the calibration predicts its own campaign or the
            held-out file worse than the nominal model with its frames fitted.
        InvalidParameter: inconsistent options.
    """
    from bushing_pin.urdf_read import load_pin_model

    options = options or CampaignOptions()
    sources = _paths(measurements)
    measurements, urdf = sources[0], Path(urdf)
    if len(sources) > 1 and options.joints is not None:
        raise InvalidParameter("--joints joins one tracker export: give one campaign file with it")
    chain = Chain(load_pin_model(urdf), list(options.markers) or [TOOL_FRAME])
    if options.joints is not None:
        from bushing_pin.calibration.files import join_campaign

        parsed = join_campaign(
            measurements,
            options.joints,
            chain,
            key=options.join,
            tolerance=options.join_tolerance,
            units=options.units,
            fixed=options.fixed,
            convention=options.convention,
        )
    else:
        parsed = read_campaign_files(
            sources, chain, units=options.units, fixed=options.fixed, convention=options.convention
        )
    campaign = parsed.measured(measurements)
    from bushing_pin.calibration.identification import leave_out_undetermined, left_out_warning
    from bushing_pin.calibration.identification import prediction as pred

    predict_q = predict_at_configurations(predict_at, chain, options.fixed, options.convention)
    unit_checks = [fit_checks.campaign_unit_check(chain, campaign, options.units, "--units", "campaign")]
    fit_checks.refuse_unit(unit_checks[0], accept_suspect)
    # tracker sessions (or one frame, checked)
    staged = SessionStage.start(chain, parsed, campaign, options.noise, options.session_frames)
    for check in staged.checks:
        unit_checks.append(check)
        fit_checks.refuse_unit(check, accept_suspect)
    campaign = staged.campaign
    fit_options = FitOptions(loss=cast(Any, options.loss), f_scale=options.f_scale)
    noise, gross, estimate = screen_and_estimate(chain, campaign, options.sigma, options.sigma_rot, fit_options)
    gross_report = None if gross is None else gross_errors_report(gross, campaign, parsed.lines, parsed.sources)
    if gross is not None and gross.dropped:
        staged = staged.kept(gross.kept)
        campaign = staged.campaign
    selection = None
    if options.cv is not None:
        from bushing_pin.calibration.identification import (
            DEFAULT_CANDIDATES,
            MAP_CANDIDATE,
            parse_candidate,
            select_model,
        )

        candidates = [*DEFAULT_CANDIDATES, *(parse_candidate(t) for t in options.candidates)]
        candidates += [MAP_CANDIDATE] if options.map else []
        selection, result = select_model(
            chain,
            campaign,
            noise,
            k=options.cv,
            candidates=candidates,
            options=fit_options,
            rule=options.cv_rule,
            progress=progress,
            predict_at=predict_q,
        )
    else:
        result = identify(chain, campaign, noise, fit_options)
    result, left_out = leave_out_undetermined(chain, campaign, noise, fit_options, result)
    staged, result = staged.refine(chain, result, options.loss)  # every session's frames fitted jointly
    campaign = staged.campaign
    unit_checks += staged.checks_after(chain, result)  # one marker offset for every session?
    from bushing_pin.calibration.identification import rank_report

    ranks = rank_report(chain, result, campaign)
    from dataclasses import replace as _replace

    from bushing_pin.calibration.identification import fix_gauge, relabel

    gauge = fix_gauge(chain, result.layout, result.x, ranks.directions)  # the URDF's gauge: smallest offsets
    result = _replace(result, identifiability=relabel(result.identifiability, gauge.structural))
    report: dict[str, object] = {
        "campaign": {
            "file": str(measurements),
            **({"files": [str(p) for p in sources]} if len(sources) > 1 else {}),
            **campaign.to_dict(),
            "held_joints": list(parsed.held_joints),
            "ignored_columns": list(parsed.ignored_columns),
            "export_convention": options.convention.to_dict(),
        },
        **result.to_dict(),
        "identifiability_at_estimate": ranks.to_dict(),
        "gauge": gauge.to_dict(),
    }
    cast(dict, report["identifiability"])["structural"] = [t.to_dict() for t in gauge.structural]
    if gross_report is not None:
        report["gross_errors"] = gross_report
    if selection is not None:
        report["model_selection"] = selection.to_dict()
    if staged.sessions is not None:
        report["sessions"] = staged.report(chain, result)
    nominal = identify(
        chain,
        campaign,
        noise,
        FitOptions(
            loss=cast(Any, options.loss),
            f_scale=options.f_scale,
            groups=("base", "tool"),
            raise_on_failure=False,
            refit_inliers=False,
        ),
    )
    refuse_if_worse_on_campaign(chain, result, nominal, campaign)
    before_after = before_and_after(chain, result, nominal, campaign)
    report["before_after"] = before_after
    likely = estimate if estimate is not None else estimate_noise(chain, campaign, result.x, result.base_indices.size)
    stated = options.sigma is not None and (options.sigma_rot is not None or campaign.measurement != "pose")
    warnings = noise_warnings(result, campaign.n_measurements, likely) if stated else []
    noise_report = {
        "source": "stated"
        if stated
        else "estimated"
        if options.sigma is None
        else "position stated, rotation estimated",
        "sigma_m": noise.sigma,
        "sigma_rot_rad": noise.sigma_rot if campaign.measurement == "pose" else None,
        "estimate": likely.to_dict(),
    }
    report["noise"] = noise_report
    prediction = pred.prediction_report(chain, result, campaign, predict_q)
    warnings = [*warnings, *left_out_warning(left_out), *prediction.warnings]
    report["prediction"], report["left_out"] = prediction.to_dict(), list(left_out)
    report["warnings"] = list(warnings)
    validation = None
    if held_out is not None:
        held_outs = _paths(held_out)
        held_out, unit = held_outs[0], held_out_unit(held_outs[0], held_out_units)
        parsed_ref = read_campaign_files(
            held_outs,
            chain,
            units=unit,
            fixed=options.fixed,
            convention=options.convention,
            label_files=options.held_out_registration != "none",
        )
        reference = parsed_ref.measured(held_out)
        unit_checks.append(fit_checks.campaign_unit_check(chain, reference, unit, "--held-out-units", "held-out file"))
        fit_checks.refuse_unit(unit_checks[-1], accept_suspect)
        scored = score_held_out(chain, result, nominal, campaign, reference, parsed_ref.sessions, options, staged)
        validation = scored.validation
        if scored.check is not None:  # another tracker session scored in the campaign's frame: refused with the hint
            unit_checks.append(scored.check)
            fit_checks.refuse_unit(scored.check, accept_suspect)
        if validation.rms_calibrated > validation.rms_nominal:
            raise CalibrationRefused(
                f"calibration refused, nothing written: it predicts {', '.join(p.name for p in held_outs)} worse (RMS "
                f"{validation.rms_calibrated * 1e3:.4g} mm) than the nominal model with its frames fitted "
                f"({validation.rms_nominal * 1e3:.4g} mm); check both files (joints, units, gross errors)"
            )
        report["validation"] = {
            "file": str(held_out),
            **({"files": [str(p) for p in held_outs]} if len(held_outs) > 1 else {}),
            "nominal_model": "nominal joints, base frame and markers fitted",
            **validation.to_dict(),
            **({"registration": scored.registration} if scored.registration is not None else {}),
        }
    checks = unit_checks + fit_checks.calibration_checks(chain, campaign, result, fit_options, sigma_stated=stated)
    trust = judge(fit_checks.ESTIMATOR, checks, accept_suspect=accept_suspect)
    report["verdict"] = trust.to_dict()
    return CampaignFit(
        chain=chain,
        parsed=parsed,
        campaign=campaign,
        result=result,
        nominal=nominal,
        selection=selection,
        gross=gross,
        validation=validation,
        report=report,
        urdf_xml=urdf.read_text(encoding="utf-8"),
        source=measurements,
        root_link=options.root_link,
        ranks=ranks,
        noise=noise_report,
        before_after=before_after,
        warnings=tuple(warnings),
        verdict=trust,
        prediction=prediction,
        left_out=tuple(left_out),
        gauge=gauge,
        sources=tuple(sources) if len(sources) > 1 else (),
    )


def _paths(files: PathLike | Sequence[PathLike]) -> list[Path]:
    """One file, or several, as paths (at least one)."""
    out = [Path(files)] if isinstance(files, (str, os.PathLike)) else [Path(p) for p in files]
    if not out:
        raise InvalidParameter("no campaign file given")
    return out


def refuse_if_worse_on_campaign(
    chain: Chain, result: CalibrationResult, nominal: CalibrationResult, campaign: Campaign
) -> None:
    """:class:`CalibrationRefused` when the calibration fits its own campaign worse than the frames-only fit.

    Both are judged on the calibration's inliers (all measurements if it flagged every one); the full model
    contains the frames-only one, so a converged fit is never worse there (1e-6 relative: solver tolerance).
    """
    if not result.convergence.success:
        raise CalibrationRefused(
            f"calibration refused, nothing written: the solver did not converge ({result.convergence.message})"
        )
    e_cal, _ = held_out_errors(chain, result.layout, result.x, campaign)
    e_nom, _ = held_out_errors(chain, nominal.layout, nominal.x, campaign)
    rows = np.setdiff1d(np.arange(campaign.n_measurements), np.array(result.outliers, dtype=int))
    rows = rows if rows.size else np.arange(campaign.n_measurements)
    rms_cal, rms_nom = (float(np.sqrt(np.mean(e[rows] ** 2))) for e in (e_cal, e_nom))
    if rms_cal > rms_nom * (1 + 1e-6) + 1e-12:
        raise CalibrationRefused(
            f"calibration refused, nothing written: it fits its own campaign worse (RMS {rms_cal * 1e3:.4g} mm over "
            f"{rows.size} measurements) than the nominal model with its frames fitted ({rms_nom * 1e3:.4g} mm)"
        )


def gross_errors_report(
    gross: GrossErrors, campaign: Campaign, lines: Sequence[int], sources: Sequence[str] = ()
) -> dict:
    """The ``gross_errors`` key of the report: method, threshold and every dropped measurement (SI).

    ``sources``: the file of every observation (a campaign in several files), or ``()``.
    """

    def where(k: int) -> dict:
        return ({"file": sources[k]} if sources else {}) | ({"line": lines[k]} if lines else {"measurement": k})

    def configuration(c: int) -> str:
        k = int(np.flatnonzero(campaign.config == c)[0])
        return (f"{sources[k]} " if sources else "") + (f"line {lines[k]}" if lines else f"configuration {c}")

    dropped = []
    for i, k in enumerate(gross.dropped):
        dropped.append(
            {
                **where(k),
                "marker": campaign.markers[campaign.marker[k]],
                "residual_m": gross.residual_m[i],
                "sigmas": gross.sigmas[i],
                "why": gross.why(i, configuration),
            }
        )
    return {
        "method": "LMedS frames registration, graduated Cauchy fit of the full model, reweighted least squares",
        "screened": gross.n,
        "threshold_sigmas": GROSS_SIGMAS,
        "threshold_m": gross.threshold_m,
        "scale_sigmas": gross.scale,
        "max_fraction": MAX_GROSS_FRACTION,
        "dropped": dropped,
    }
