"""``bushing-pin calibrate fit``: identify, validate, write the calibrated URDF (not a command module).

The parser is in :mod:`bushing_pin.cli.calibrate`; this runs it on a measured campaign file.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from bushing_pin.calibration.csvio import (
    read_campaign,
    read_measured_campaign,
)
from bushing_pin.calibration.export import calibrated_urdf
from bushing_pin.calibration.gross import GROSS_SIGMAS, MAX_GROSS_FRACTION, GrossErrors, screen_gross_errors
from bushing_pin.calibration.identify import FitOptions, identify
from bushing_pin.calibration.validate import held_out_errors, validate
from bushing_pin.cli._args import (
    check_outputs,
    commit_outputs,
)
from bushing_pin.cli._calibrate_landing import (
    chain_from_args,
    fixed_from_args,
    noise_from_args,
)
from bushing_pin.errors import CalibrationRefused, InvalidParameter
from bushing_pin.io import atomic_write_bytes, atomic_write_json, atomic_write_text

#: Documented maxima: they keep memory and time bounded (a 100,000-pose campaign is a 15 MB CSV).


def run_fit(args: argparse.Namespace) -> int:
    """Fit a campaign; the URDF, report and plot are written only once all of them are computed."""
    check_outputs(
        [("-o", args.output, (".urdf",)), ("--report", args.report, (".json",)), ("--plot", args.plot, (".png",))]
    )
    if args.plot is not None and args.held_out is None and args.cv is None:
        raise InvalidParameter("--plot needs --held-out (held-out errors) or --cv (cross-validated errors)")
    if (args.candidate or args.map) and args.cv is None:
        raise InvalidParameter("--candidate and --map need --cv K (the candidates are compared by cross-validation)")
    _, urdf_path, chain = chain_from_args(args)
    fixed = fixed_from_args(args)
    if args.joints is not None:
        from bushing_pin.calibration.join import join_campaign

        parsed = join_campaign(
            args.measurements,
            args.joints,
            chain,
            key=args.join,
            tolerance=args.join_tolerance,
            units=args.units,
            fixed=fixed,
        )
    else:
        parsed = read_campaign(args.measurements, chain, units=args.units, fixed=fixed)
    campaign = parsed.measured(args.measurements)
    noise = noise_from_args(args)
    gross = screen_gross_errors(chain, campaign, noise)  # None for distances (not screened)
    gross_report = None if gross is None else _gross_report(gross, campaign, parsed.lines)
    if gross is not None and gross.dropped:
        campaign = campaign.subset(gross.kept)
    options = FitOptions(loss=args.loss, f_scale=args.f_scale)
    selection = None
    if args.cv is not None:
        from bushing_pin.calibration.selection import DEFAULT_CANDIDATES, MAP_CANDIDATE, parse_candidate, select_model

        candidates = [*DEFAULT_CANDIDATES, *(parse_candidate(t) for t in args.candidate)]
        candidates += [MAP_CANDIDATE] if args.map else []
        with tqdm(
            total=len(candidates), desc="cross-validating", unit="model", file=sys.stderr, disable=args.no_progress
        ) as bar:
            selection, result = select_model(
                chain,
                campaign,
                noise,
                k=args.cv,
                candidates=candidates,
                options=options,
                rule=args.cv_rule,
                progress=bar.update,
            )
    else:
        result = identify(chain, campaign, noise, options)
    from bushing_pin.calibration.diagnosis import rank_report

    ranks = rank_report(chain, result, campaign)
    report = {
        "campaign": {
            "file": str(args.measurements),
            **campaign.to_dict(),
            "held_joints": list(parsed.held_joints),
            "ignored_columns": list(parsed.ignored_columns),
        },
        **result.to_dict(),
        "identifiability_at_estimate": ranks.to_dict(),
    }
    if gross_report is not None:
        report["gross_errors"] = gross_report
    if selection is not None:
        report["model_selection"] = selection.to_dict()
    validation = png = None
    nominal = identify(
        chain,
        campaign,
        noise,
        FitOptions(
            loss=args.loss,
            f_scale=args.f_scale,
            groups=("base", "tool"),
            raise_on_failure=False,
            refit_inliers=False,
        ),
    )
    _refuse_if_worse_on_campaign(chain, result, nominal, campaign)
    if args.held_out is not None:
        reference = read_measured_campaign(args.held_out, chain, units=args.units, fixed=fixed)
        validation = validate(chain, result, campaign, reference, nominal=nominal)
        if validation.rms_calibrated > validation.rms_nominal:
            raise CalibrationRefused(
                f"calibration refused, nothing written: it predicts {args.held_out.name} worse (RMS "
                f"{validation.rms_calibrated * 1e3:.4g} mm) than the nominal model with its frames fitted "
                f"({validation.rms_nominal * 1e3:.4g} mm); check both files (joints, units, gross errors)"
            )
        report["validation"] = {
            "file": str(args.held_out),
            "nominal_model": "nominal joints, base frame and markers fitted",
            **validation.to_dict(),
        }
    if args.plot is not None:
        from bushing_pin.calibration.plots import cv_plot_png, error_plot_png

        if selection is not None:
            png = cv_plot_png(selection, campaign.markers, campaign.marker)
        else:
            assert validation is not None  # --plot needs --held-out or --cv (checked above)
            png = error_plot_png(
                validation.per_measurement_nominal,
                validation.per_measurement_calibrated,
                validation.cramer_rao_rms,
                title=f"{campaign.measurement} calibration, held-out",
                quantity="distance error" if validation.measurement == "distance" else "position error",
            )
        report["plot"] = str(args.plot)
    urdf = None
    if args.output is not None:
        urdf = calibrated_urdf(
            Path(urdf_path).read_text(encoding="utf-8"),
            chain,
            result.layout,
            result.x,
            args.root_link,
            comment=f"calibrated by bushing-pin calibrate fit from {args.measurements.name}"
            + (f", model {selection.chosen} chosen by {selection.folds}-fold cross-validation" if selection else ""),
        )
        report["calibrated_urdf"] = str(args.output)
    # everything is computed: write
    if urdf is not None:
        atomic_write_text(args.output, urdf)
    if png is not None:
        atomic_write_bytes(args.plot, png)
    if args.report is not None:
        atomic_write_json(args.report, report)
    commit_outputs()  # every file or none, before anything says so
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    if parsed.ignored_columns or parsed.held_joints:
        notes = []
        if parsed.ignored_columns:
            notes.append(f"ignored columns (no marker given for them): {', '.join(parsed.ignored_columns)}")
        if parsed.held_joints:
            notes.append(f"joints without a column, held: {', '.join(parsed.held_joints)}")
        print("; ".join(notes))
    if gross is not None and gross.dropped:
        _print_gross(gross, campaign.n_measurements + len(gross.dropped), gross_report)
    if selection is not None:
        print(selection.table())
    _print_fit(result, validation, args)
    print(ranks.summary())
    for w in result.correlations():
        print(f"warning: estimates {w['a']} and {w['b']} are correlated (rho {w['rho']:+.3f})")
    for path in (args.output, args.report, args.plot):
        if path is not None:
            print(f"wrote {path}")
    return 0


def _print_fit(result, validation, args) -> None:
    c = result.convergence
    print(result.identifiability.summary())
    print(
        f"solver: {'converged' if c.success else 'NOT converged'} ({c.message}); {c.nfev} evaluations, "
        f"{c.seconds * 1e3:.1f} ms; RMS residual {result.rms_before * 1e3:.4f} -> {result.rms_after * 1e3:.4f} mm; "
        f"variance factor {result.variance_factor:.3f}; {len(result.outliers)} outliers flagged"
    )
    print(f"{'parameter':45s} {'value':>12s} {'std error':>12s}")
    for i, se in zip(result.base_indices, result.std_errors):
        name = result.layout.names[i]
        k = 1e3
        unit = "mm" if name.endswith("_m") else "mrad"
        print(f"{name:45s} {result.x[i] * k:9.4f} {unit:4s} {se * k:9.4f} {unit}")
    if validation is not None:
        v = validation
        print(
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
                print(
                    f"  {name}: {e['n']} held-out, RMS {e['rms_nominal_m'] * 1e3:.4f} -> "
                    f"{e['rms_calibrated_m'] * 1e3:.4f} mm{rot}"
                )


def _refuse_if_worse_on_campaign(chain, result, nominal, campaign) -> None:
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


def _gross_report(gross: GrossErrors, campaign, lines: tuple[int, ...]) -> dict:
    """The ``gross_errors`` key of the report: method, threshold and every dropped measurement (SI)."""

    def where(k: int) -> dict:
        return {"line": lines[k]} if lines else {"measurement": k}

    def configuration(c: int) -> str:
        k = int(np.flatnonzero(campaign.config == c)[0])
        return f"line {lines[k]}" if lines else f"configuration {c}"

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


def _print_gross(gross: GrossErrors, n: int, report: dict | None, shown: int = 20) -> None:
    """The dropped measurements, one line each (the first ``shown``; all of them are in the report)."""
    assert report is not None
    print(
        f"gross errors: dropped {len(gross.dropped)} of {n} measurements (more than "
        f"{gross.threshold_m * 1e3:.4g} mm, {GROSS_SIGMAS:g} sigma, from a robust fit), worst first:"
    )
    for d in report["dropped"][:shown]:
        where = f"line {d['line']}" if "line" in d else f"measurement {d['measurement']}"
        print(f"  {where}, marker {d['marker']}: {d['residual_m'] * 1e3:.4g} mm ({d['sigmas']:.3g} sigma); {d['why']}")
    if len(report["dropped"]) > shown:
        print(f"  ... and {len(report['dropped']) - shown} more (all of them in the report's gross_errors)")
