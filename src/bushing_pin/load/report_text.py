"""Text and JSON of the ``load`` and ``repeatability`` reports: deflections and tracks for people.

The library computes (:mod:`bushing_pin.load.fit`, :mod:`bushing_pin.load.repeatability`,
:mod:`bushing_pin.load.elastic`); this module only formats its results, in mm, mrad and N.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from bushing_pin.io import q_json
from bushing_pin.joint_names import format_q
from bushing_pin.load.loadcase import HOOK_FRAMES
from bushing_pin.load.repeatability import ERRATA_NOTE

if TYPE_CHECKING:
    from bushing_pin.load.elastic import ElasticResult
    from bushing_pin.load.path import ExtractionPath
    from bushing_pin.load.prediction import LoadPrediction
    from bushing_pin.load.repeatability import RepeatabilityReport
    from bushing_pin.model import Manipulator


def load_report(
    arm: Manipulator,
    prediction: LoadPrediction,
) -> dict[str, Any]:
    """The ``load`` report as a JSON-ready dictionary (SI units).

    Args:
        arm: the manipulator.
        prediction: the deflection study (:func:`bushing_pin.load.prediction.predict_load`; SI).
    """
    p = prediction
    load, q, D, roles, match, paper = p.load, p.q, p.D, p.roles, p.match, p.paper
    sens, contrib, fea_given, fea_configuration = p.sens, p.contrib, p.fea_given, p.fea_configuration
    out: dict[str, Any] = {
        "load": load.to_dict(),
        "q": q_json(arm.joint_names, q),
        "fea_configuration": fea_configuration,
        "deflection": {
            f: {
                "displacement_m": D[k, :3].tolist(),
                "rotation_rad": D[k, 3:].tolist(),
                "norm_m": float(np.linalg.norm(D[k, :3])),
                "role": roles[f],
            }
            for k, f in enumerate(HOOK_FRAMES)
        },
        "fea_figures": "given (--fea)" if fea_given else "the paper's",
        "stiffness_fit": match.to_dict(),
    }
    if paper:
        out["paper_fea_m" if not fea_given else "fea_m"] = {
            "total": paper[0],
            "x": paper[1],
            "role": "target of the stiffness fit",
        }
    if sens is not None:
        out["fea_sensitivity"] = sens.to_dict()
    if contrib:
        out["breakdown_m"] = {k: v[:, :3].tolist() for k, v in contrib.items()}
    return out


def load_text(
    arm: Manipulator,
    prediction: LoadPrediction,
) -> list[str]:
    """The ``load`` report as lines: load case, deflection table, stiffness match, sensitivity, breakdown.

    Args: as :func:`load_report`.

    Returns:
        The lines, without trailing newlines.
    """
    p = prediction
    load, q, D, roles, match, paper = p.load, p.q, p.D, p.roles, p.match, p.paper
    sens, contrib, fea_given, fea_configuration = p.sens, p.contrib, p.fea_given, p.fea_configuration
    lines: list[str] = []
    out = lines.append
    lower, upper = load.forces
    out(
        f"load case: {load.mass:g} kg x {load.g:g} m/s^2 x {load.safety_factor:g} = {load.total_force:.1f} N, "
        f"split {load.ratio_text} (lower:upper)"
    )
    out(f"  hook_tcp   {lower:10.1f} N   upper_hook {upper:10.1f} N   (along gravity, -z of base_link)")
    where = "FEA configuration (maximum arm length)" if fea_configuration else "given configuration"
    out(f"{where}: {format_q(arm.joint_names, (j.kind for j in arm.joints), q)}")
    out("  frame        dx (mm)    dy (mm)    dz (mm)   |d| (mm)   rot (mrad)")
    for k, f in enumerate(HOOK_FRAMES):
        d = D[k, :3] * 1e3
        out(
            f"  {f:<10} {d[0]:10.4f} {d[1]:10.4f} {d[2]:10.4f} {np.linalg.norm(d):10.4f} "
            f"{np.linalg.norm(D[k, 3:]) * 1e3:10.4f}   {roles[f]}"
        )
    source = "given" if fea_given else "paper's"
    if paper:
        out(
            f"  hook_tcp is fitted here: the stiffness has 4 multipliers for the {source} 4 FEA numbers (this case: "
            f"{paper[0] * 1e3:.4f} mm, {paper[1] * 1e3:.6f} mm along x), so it matches them by construction; "
            "see --sensitivity for what they determine"
        )
    out(
        f"stiffness matched to the FEA: worst relative error {match.max_relative_error:.2e}; "
        f"section stiffness x{1 / match.scales['main_boom_sections']:.2f} (main boom), "
        f"x{1 / match.scales['hook_boom_sections']:.2f} (hook boom) of nominal; cylinders "
        + ", ".join(
            f"{n.split(':')[1]} {1 / match.model.theta[match.model.names.index(n)] / 1e6:.2f} MN/m"
            for n in ("joint:boom_translation", "joint:hook_telescope")
        )
    )
    if match.verdict is not None and fea_given:
        out(
            f"  {match.verdict.summary()}"
            + (" (ACCEPTED WITH --accept-suspect)" if match.verdict.accepted_suspect else "")
        )
    if sens is not None:
        out(
            f"FEA match conditioning: singular values {', '.join(f'{v:.3g}' for v in sens.singular_values)} "
            f"(relative figures per log-multiplier), condition number {sens.condition_number:.0f}"
        )
        out(sens.table())
    if contrib:
        out("breakdown of the displacement (mm):")
        out(f"  {'source':<28} {'hook_tcp':^26s}  | {'upper_hook':^26s}")
        out(
            f"  {'':<28} "
            + " ".join(f"{c:>8s}" for c in ("dx", "dy", "dz"))
            + "  | "
            + " ".join(f"{c:>8s}" for c in ("dx", "dy", "dz"))
        )
        for name, v in contrib.items():
            a, b = v[0, :3] * 1e3, v[1, :3] * 1e3
            out(f"  {name:<28} " + " ".join(f"{x:8.4f}" for x in a) + "  | " + " ".join(f"{x:8.4f}" for x in b))
    return lines


def repeatability_text(
    arm: Manipulator,
    path: ExtractionPath,
    reports: list[RepeatabilityReport],
    elastic: ElasticResult | None,
    iso: dict[str, Any],
) -> list[str]:
    """The ``repeatability`` report as lines: tracks per load, the elastic calibration, ISO 9283.

    Args:
        arm: the manipulator.
        path: the extraction path (its ``Q`` has shape ``(n, nq)``, m and rad).
        reports: one repeatability report per load case.
        elastic: the elastic calibration and compensation, or None.
        iso: the ISO 9283 figures per load (m), empty when skipped.

    Returns:
        The lines, without trailing newlines.
    """
    lines: list[str] = []
    out = lines.append
    q0 = path.Q[0]
    out(f"extraction: {path.bushing.insertion_depth * 1e3:.0f} mm along the bushing axis, {len(path.s)} samples")
    out(f"start: {format_q(arm.joint_names, (j.kind for j in arm.joints), q0)}")
    out(
        "load   hook        max |d| (mm)  line distance (mm)  max off-axis (mm)  | FEA |d| (mm)  Eq.45 paper (mm)"
        "  Eq.45 of model (mm)"
    )
    out(
        "       (the track columns are predicted; at the paper's 1:1 and 2:1 loads 'FEA |d|' and 'Eq.45 of model' "
        "are fitted: the stiffness reproduces the FEA by construction, so they match the paper without proving it)"
    )
    for r in reports:
        paper = f"{r.paper_eq45[2] * 1e3:16.4f}" if r.paper_eq45 else f"{'-':>16}"
        for k, t in enumerate(r.tracks):
            tail = f" | {r.fea_norm * 1e3:12.4f}  {paper}  {r.fea_eq45 * 1e3:19.4f}" if k == 0 else ""
            out(
                f"{r.load.ratio_text:<6} {t.frame:<11} {t.max_deflection * 1e3:12.4f}  "
                f"{t.max_line_distance * 1e3:18.4f}  {t.deviation_from_target.max() * 1e3:17.4f}{tail}"
            )
    out(f"note: {ERRATA_NOTE}")
    out(
        "      The line distance (Eq. 44 fits) only sees the deflection across the axis; the along-axis part "
        "shifts the bushing along its own track."
    )
    if elastic:
        idn = elastic.identification
        out(
            f"elastic calibration: {elastic.n_measurements} loaded measurements, noise {elastic.noise * 1e3:.3f} mm; "
            f"rank {idn.rank}/{idn.n_parameters}, condition {idn.condition_number:.3g}, "
            f"{len(idn.unobservable)} unobservable, {len(idn.confounded)} confounded"
        )
        if idn.verdict is not None:
            out(
                f"  {idn.verdict.summary()}"
                + (" (ACCEPTED WITH --accept-suspect)" if idn.verdict.accepted_suspect else "")
            )
        out("  load   hook        off-axis before (mm)  after (mm)  3-D error after (mm)")
        for key in elastic.compensated:
            for k, f in enumerate(("hook_tcp", "upper_hook")):
                out(
                    f"  {key:<6} {f:<11} {elastic.uncompensated[key][:, k].max() * 1e3:20.4f}"
                    f"  {elastic.compensated[key][:, k].max() * 1e3:10.4f}"
                    f"  {elastic.compensated_error_3d[key][:, k].max() * 1e3:20.4f}"
                )
    if iso:
        out("ISO 9283 (hook_tcp, joint noise + 5 % load spread):")
        for key, v in iso.items():
            pz, pt = v["pose"], v["path"]
            out(
                f"  {key:<6} AP {pz['AP_m'] * 1e3:.4f} mm  RP {pz['RP_m'] * 1e3:.4f} mm  "
                f"AT {pt['AT_m'] * 1e3:.4f} mm  RT {pt['RT_m'] * 1e3:.4f} mm  ({pz['n']} pose samples)"
            )
    return lines
