"""``bushing-pin calibrate fit``: identify, validate, write the calibrated URDF (not a command module).

The parser is in :mod:`bushing_pin.cli.calibrate`; this runs it on a measured campaign file.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from tqdm import tqdm

from bushing_pin.cli._args import check_outputs, commit_outputs
from bushing_pin.cli._reading import campaign_options
from bushing_pin.description import default_urdf_path
from bushing_pin.errors import InvalidParameter
from bushing_pin.io import atomic_write_bytes, atomic_write_json, atomic_write_text


def run_fit(args: argparse.Namespace) -> int:
    """Fit a campaign; the URDF, report and figure are written only once all of them are computed."""
    check_outputs(
        [("-o", args.output, (".urdf",)), ("--report", args.report, (".json",)), ("--png", args.png, (".png",))]
    )
    if args.png is not None and args.held_out is None and args.cv is None:
        raise InvalidParameter("--png needs --held-out (held-out errors) or --cv (cross-validated errors)")
    if (args.candidate or args.map) and args.cv is None:
        raise InvalidParameter("--candidate and --map need --cv K (the candidates are compared by cross-validation)")
    from bushing_pin.commission.calibration import fit_campaign

    urdf_path = args.urdf if getattr(args, "urdf", None) is not None else default_urdf_path()
    options = campaign_options(
        args,
        cv_rule=args.cv_rule,
        candidates=tuple(args.candidate),
        map=args.map,
        loss=args.loss,
        f_scale=args.f_scale,
        root_link=args.root_link,
        session_frames=args.session_frames,
    )
    n_candidates = None
    if args.cv is not None:
        from bushing_pin.calibration.identification import DEFAULT_CANDIDATES

        n_candidates = len(DEFAULT_CANDIDATES) + len(args.candidate) + int(args.map)
    with tqdm(
        total=n_candidates,
        desc="cross-validating",
        unit="model",
        file=sys.stderr,
        disable=args.no_progress or args.cv is None,
    ) as bar:
        fit = fit_campaign(
            args.measurements,
            urdf_path,
            options,
            held_out=args.held_out,
            progress=bar.update,
            held_out_units=args.held_out_units,
            accept_suspect=args.accept_suspect,
            predict_at=getattr(args, "predict_at", None),
        )
    campaign, selection, validation, report = fit.campaign, fit.selection, fit.validation, fit.report
    png = None
    if args.png is not None:
        from bushing_pin.calibration.identification import cv_plot_png, error_plot_png

        if selection is not None:
            png = cv_plot_png(selection, campaign.markers, campaign.marker)
        else:
            assert validation is not None  # --png needs --held-out or --cv (checked above)
            png = error_plot_png(
                validation.per_measurement_nominal,
                validation.per_measurement_calibrated,
                validation.cramer_rao_rms,
                title=f"{campaign.measurement} calibration, held-out",
                quantity="distance error" if validation.measurement == "distance" else "position error",
            )
        report["png"] = str(args.png)
    urdf = None
    if args.output is not None:
        urdf = fit.urdf(
            f"calibrated by bushing-pin calibrate fit from {fit.source_names}"
            + (f", model {selection.chosen} chosen by {selection.folds}-fold cross-validation" if selection else "")
        )
        report["calibrated_urdf"] = str(args.output)
    # everything is computed: write
    if urdf is not None:
        atomic_write_text(args.output, urdf)
    if png is not None:
        atomic_write_bytes(args.png, png)
    if args.report is not None:
        atomic_write_json(args.report, report)
    commit_outputs()  # every file or none, before anything says so
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    from bushing_pin.commission.fit_text import fit_lines

    for line in fit_lines(fit):
        print(line)
    for path in (args.output, args.report, args.png):
        if path is not None:
            print(f"wrote {path}")
    return 0


def add_session_frames_option(p: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """``--session-frames base|base+markers``: what every tracker session of the campaign gets of its own."""
    from bushing_pin.commission.session_fit import SESSION_FRAMES

    p.add_argument(
        "--session-frames",
        choices=SESSION_FRAMES,
        default="base",
        help="what every tracker session of the campaign (its session column, or one file each) gets of its own: "
        "base (default: its base frame; the joint and marker parameters shared), base+markers (also its marker "
        "points, or frames for pose data: the probe was remounted; the report gives every session's marker "
        "offset from the first's with its standard error)",
    )


def add_predict_at_option(p: argparse.ArgumentParser) -> None:
    """``--predict-at CONFIGS.csv``: where the calibrated model will be used (the report's ``prediction``)."""
    p.add_argument(
        "--predict-at",
        type=Path,
        default=None,
        metavar="CONFIGS.csv",
        help="configurations where the model will be used (joint columns, read like the campaign: --angles, "
        "--joint-map, --fixed-joints apply), e.g. the replacement plan's keyframes: the report gives the "
        "prediction standard error there and warns when they lie outside what the campaign excites; with --cv "
        "the model selection never picks a model that predicts them more than 3x worse than a smaller one",
    )
