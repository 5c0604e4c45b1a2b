"""``report.html``: the one page the engineer who signs a commissioning off reads.

Self-contained (nothing is loaded from the network): the figures are ``data:`` URIs and the 3-D animation is
the static meshcat page (:func:`bushing_pin.viz.static_page`, its viewer JavaScript embedded) in an
``<iframe srcdoc>``. In order: the decision (GO / NO-GO, why, what to reduce first), ``p_hit`` per hook, the
budget chart and its terms, the calibration residuals, the hand-eye and the cylinder-fit quality, the
clearance and stability margins per state, the 3-D animation, the warnings and the inputs with their SHA-256.

Every number on the page is read from the record (``record.json``), so the page and the record cannot
disagree; lengths are shown in mm, angles in degrees (the record keeps SI units).
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

#: Plan time per animation frame of the embedded 3-D view (s): a 9-minute plan loops in about 9 s at 30 frames/s.
FRAME_DT = 2.0
#: The figures of the page, in order: file name in the output folder and caption.
FIGURES = (
    ("budget.png", "budget: RMS 3-D error of each term per hook at the hook-up and the extracted end"),
    ("calibration_residuals.png", "calibration residuals: every campaign measurement, nominal vs calibrated"),
    ("scan_fit.png", "cylinder fit of the bushing scan"),
)

_STYLE = """
body { font: 14px/1.45 system-ui, sans-serif; margin: 0 auto; max-width: 1100px; padding: 0 16px 40px; color: #222; }
h1 { font-size: 30px; margin: 0; } h2 { font-size: 19px; margin: 28px 0 8px; border-bottom: 1px solid #ccc; }
#decision { padding: 14px 18px; margin: 16px 0; border-radius: 6px; color: #fff; }
#decision.go { background: #1d7a34; } #decision.no-go { background: #b3261e; }
#decision p { margin: 6px 0 0; }
table { border-collapse: collapse; margin: 6px 0; font-variant-numeric: tabular-nums; }
th, td { border: 1px solid #ccc; padding: 3px 8px; text-align: left; vertical-align: top; }
th { background: #f2f2f2; } td.num { text-align: right; }
.ok { color: #1d7a34; font-weight: 600; } .suspect { color: #b3261e; font-weight: 600; }
figure { margin: 8px 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { color: #555; font-size: 12px; }
iframe { width: 100%; height: 620px; border: 1px solid #ccc; }
code { font-size: 12px; word-break: break-all; }
"""


def _e(value: object) -> str:
    return html.escape(str(value), quote=True)


def _mm(metres: object, digits: int = 3) -> str:
    if not isinstance(metres, (int, float)) or not math.isfinite(metres):
        return "-"
    return f"{metres * 1e3:.{digits}f}"


def _pct(p: float, draws: int) -> str:
    """A probability in percent; when every draw hit, the rule-of-three bound (as ``Budget.line`` prints)."""
    return f"&gt; {100 * (1 - 3 / draws):.3f} %" if p >= 1.0 else f"{100 * p:.3f} %"


def _table(head: Sequence[str], rows: Iterable[Sequence[object]], num: Sequence[bool] = ()) -> str:
    """An HTML table; ``num[k]`` right-aligns column ``k``; cells are escaped unless given as ``_Raw``."""
    out = ["<table><tr>" + "".join(f"<th>{_e(h)}</th>" for h in head) + "</tr>"]
    for row in rows:
        cells = []
        for k, c in enumerate(row):
            cls = ' class="num"' if k < len(num) and num[k] else ""
            cells.append(f"<td{cls}>{c if isinstance(c, _Raw) else _e(c)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    return "".join(out) + "</table>"


class _Raw(str):
    """Markup that :func:`_table` puts in a cell as it is."""


def _verdict(quality: Mapping[str, Any] | None) -> _Raw:
    if not quality:
        return _Raw("-")
    v = str(quality.get("verdict", "-"))
    notes = "; ".join(str(n) for n in quality.get("notes", []) or [])
    return _Raw(f'<span class="{_e(v)}">{_e(v)}</span>' + (f" ({_e(notes)})" if notes else ""))


def _figure(name: str, caption: str, data: bytes | None) -> str:
    if not data:
        return ""
    uri = "data:image/png;base64," + base64.b64encode(data).decode("ascii")
    return (
        f'<figure id="fig-{_e(name.removesuffix(".png"))}"><img alt="{_e(caption)}" src="{uri}">'
        f"<figcaption>{_e(name)}: {_e(caption)}</figcaption></figure>"
    )


def _decision(record: Mapping[str, Any]) -> str:
    draws = int(record.get("p_draws", 100_000))
    hooks = ", ".join(f"{_e(h)} {_pct(p, draws)}" for h, p in record["p_hit"].items())
    first = record["reduce_first"]
    go = record["decision"] == "GO"
    return (
        f'<header id="decision" class="{"go" if go else "no-go"}"><h1>{_e(record["decision"])}</h1>'
        f"<p>both hooks meet their holes (clearance {_mm(record['clearance_m'], 2)} mm) with probability "
        f"{_pct(record['p_both'], draws)} ({hooks}); required {100 * record['confidence']:.1f} %.</p>"
        f"<p>reduce first: {_e(first['label'])} - {_e(first['action'])}</p></header>"
    )


def _p_hit(record: Mapping[str, Any]) -> str:
    draws = int(record.get("p_draws", 100_000))
    total = record["budget"]["total_m"]
    rows = [
        (h, _Raw(_pct(p, draws)), _mm(total.get(h)), _mm(record["clearance_m"], 2)) for h, p in record["p_hit"].items()
    ]
    rows.append(("both hooks", _Raw(_pct(record["p_both"], draws)), "", ""))
    return (
        '<section id="p-hit"><h2>Probability that each hook meets its hole (at the hook-up)</h2>'
        + _table(("hook", "p_hit", "total RMS 3-D error (mm)", "hole clearance (mm)"), rows, (False, True, True, True))
        + f"<p>{draws:,} draws of the linear model; required {100 * record['confidence']:.1f} % for both.</p></section>"
    )


def _budget(record: Mapping[str, Any], figures: Mapping[str, bytes]) -> str:
    b = record["budget"]
    hooks = list(b["total_m"])
    rows = [(b["labels"][t], *(_mm(b["terms_m"][t].get(h), 4) for h in hooks)) for t in b["terms_m"]]
    rows.append(("total (in quadrature)", *(_mm(b["total_m"][h], 4) for h in hooks)))
    return (
        '<section id="budget"><h2>Uncertainty budget of this commissioning</h2>'
        + _figure(*FIGURES[0], figures.get(FIGURES[0][0]))
        + _table(("term (RMS 3-D error at the hook-up, mm)", *hooks), rows, (False, *([True] * len(hooks))))
        + "</section>"
    )


def _calibration(record: Mapping[str, Any], figures: Mapping[str, bytes]) -> str:
    c = record["estimates"]["calibration"]
    rows = [
        ("campaign", c["file"]),
        ("markers", ", ".join(c["markers"])),
        ("configurations / measurements", f"{c['configurations']} / {c['measurements']}"),
        ("RMS residual, nominal (frames fitted) (mm)", _mm(c["rms_residual_before_m"], 4)),
        ("RMS residual, calibrated (mm)", _mm(c["rms_residual_after_m"], 4)),
        ("variance factor", f"{c['variance_factor']:.3g}"),
        ("parameters estimated", len(c["parameters"])),
        ("outliers / gross errors dropped", f"{len(c['outliers'])} / {c['gross_errors_dropped']}"),
        ("quality", _verdict(c["quality"])),
        *_session_rows(c.get("sessions")),
    ]
    return (
        '<section id="calibration"><h2>Geometric calibration: residuals</h2>'
        + _table(("", "value"), rows)
        + _figure(*FIGURES[1], figures.get(FIGURES[1][0]))
        + "</section>"
    )


def _session_rows(sessions: Mapping[str, Any] | None) -> list[tuple[str, str]]:
    """One row per tracker session of the campaign: its base's move, its RMS, its marker offsets (none: one)."""
    if not sessions:
        return []
    rows = []
    for label, e in sessions["sessions"].items():
        offsets = "".join(
            f"; marker {m} offset {_mm(v, 4)} mm" for m, v in e.get("marker_offset_norm_m", {}).items() if v
        )
        rows.append(
            (
                f"tracker session {label}",
                f"{e['n_measurements']} measurements; base {_mm(e['move_from_first_m'], 1)} mm, "
                f"{math.degrees(e['move_from_first_rad']):.2f} deg from the first session's; RMS calibrated "
                f"{_mm(e['calibrated_rms_m'], 4)} mm{offsets}",
            )
        )
    return rows


def _hand_eye(record: Mapping[str, Any]) -> str:
    he = record["estimates"]["hand_eye"]
    if he is None:
        body = (
            "<p>No hand-eye was measured: the scanner's placement carries its mounting tolerance in the budget "
            "(see the warnings).</p>"
        )
    else:
        rows = [
            ("scanner", he.get("scanner", "-")),
            ("translation standard error (mm)", _mm(he.get("translation_se_m"), 4)),
            ("rotation standard error (mrad)", _mm(he.get("rotation_se_rad"), 4)),
            ("RMS range residual (mm)", _mm(he.get("rms_range_m"), 4)),
            ("variance factor", f"{he.get('variance_factor', float('nan')):.3g}"),
            ("returns used", he.get("returns", "-")),
            ("quality", _verdict(he.get("quality"))),
        ]
        body = _table(("", "value"), rows)
    return f'<section id="hand-eye"><h2>Scanner hand-eye</h2>{body}</section>'


def _cylinder(record: Mapping[str, Any], figures: Mapping[str, bytes]) -> str:
    f = record["estimates"]["cylinder_fit"]
    rows = [
        ("profiles / points / inliers", f"{f['profiles']} / {f['points']} / {f['n_inliers']}"),
        ("radius (mm)", f"{_mm(f['radius_m'], 2)} ± {_mm(f.get('radius_se_m'), 3)}"),
        ("axis direction standard error (mrad)", _mm(f.get("direction_se_rad"), 4)),
        ("axis point standard error (mm)", _mm(f.get("point_se_m"), 4)),
        ("RMS residual (mm)", _mm(f["rms_m"], 4)),
        ("quality", _verdict(f["quality"])),
    ]
    return (
        '<section id="cylinder-fit"><h2>Cylinder fit of the bushing</h2>'
        + _table(("", "value"), rows)
        + _figure(*FIGURES[2], figures.get(FIGURES[2][0]))
        + "</section>"
    )


def _states(record: Mapping[str, Any]) -> str:
    stab = {s["state"]: s for s in record["statics"]["stability"]["states"]}
    rows = []
    for s in record["plan"]["states"]:
        st = stab.get(s["state"], {})
        pair = " / ".join(s["closest_pair"]) if s.get("closest_pair") else "-"
        fa = st.get("min_force_angle_rad")
        rows.append(
            (
                s["state"],
                f"{s['duration_s']:.1f}",
                _mm(s["min_clearance_m"], 1),
                pair,
                _mm(st.get("min_margin_m"), 0),
                _mm(st.get("min_margin_tilted_m"), 0),
                "-" if fa is None else f"{math.degrees(fa):.1f}",
                "-" if st.get("max_payload_over_rated_load") is None else f"{st['max_payload_over_rated_load']:.2f}",
            )
        )
    stability = record["statics"]["stability"]
    head = (
        "state",
        "duration (s)",
        "min clearance (mm)",
        "closest pair",
        "min stability margin (mm)",
        f"at the worst tilt {stability.get('tilt_grade', '')} (mm)",
        "min force angle (deg)",
        "payload / rated load",
    )
    return (
        '<section id="states"><h2>Clearance and stability margins per state</h2>'
        + _table(head, rows, (False, True, True, False, True, True, True, True))
        + f"<p>required clearance {_mm(record['plan']['margin_m'], 1)} mm between any two bodies (certified "
        f"between samples); support state {_e(stability.get('support_state'))}; statics "
        f"{'pass' if stability.get('passes') else 'FAIL: ' + _e(stability.get('refused'))}.</p></section>"
    )


def _animation(viewer: str | None) -> str:
    if viewer is None:
        return ""
    return (
        '<section id="animation"><h2>3-D animation of the plan</h2>'
        f'<iframe id="viewer" title="3-D animation of the plan" srcdoc="{_e(viewer)}"></iframe>'
        "<p>The calibrated model with the bushing on its fitted axis, the five states looped; drag to turn, "
        "scroll to zoom, controls at the top right.</p></section>"
    )


def _inputs(record: Mapping[str, Any]) -> str:
    rows = [(role, e["path"], _Raw(f"<code>{_e(e['sha256'])}</code>")) for role, e in record["inputs"].items()]
    warnings = "".join(f"<li>{_e(w)}</li>" for w in record.get("warnings", []))
    return (
        '<section id="warnings"><h2>Warnings</h2>'
        + (f"<ul>{warnings}</ul>" if warnings else "<p>none</p>")
        + '</section><section id="inputs"><h2>Inputs</h2>'
        + _table(("role", "file", "SHA-256"), rows)
        + f"<p>bushing-pin {_e(record.get('version'))}; files of this folder: "
        f"{_e(', '.join(record.get('files', [])))}.</p></section>"
    )


def report_html(record: Mapping[str, Any], figures: Mapping[str, bytes], viewer: str | None = None) -> str:
    """The page (module docstring) from the record, the PNG figures (:data:`FIGURES`) and the 3-D page.

    Args:
        record: the commissioning record (``record.json``'s content).
        figures: ``{file name: PNG bytes}``; a figure that is missing is left out.
        viewer: the static meshcat page (HTML) to embed, or ``None`` for none.
    """
    title = f"bushing-pin commissioning: {record['decision']}"
    body = (
        _decision(record)
        + _p_hit(record)
        + _budget(record, figures)
        + _calibration(record, figures)
        + _hand_eye(record)
        + _cylinder(record, figures)
        + _states(record)
        + _animation(viewer)
        + _inputs(record)
    )
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{_e(title)}</title>\n<style>{_STYLE}</style>\n</head>\n<body>\n{body}\n</body>\n</html>\n"
    )


def residuals_png(cal) -> bytes:
    """Per-measurement campaign residuals (mm, log scale): the nominal model with its frames fitted vs calibrated.

    The residuals are those of the fitted campaign (not held out): how much the calibration explains, and that
    what is left is at the tracker's noise (its 1-sigma 3-D figure ``sqrt(3) sigma`` drawn as a line).
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from bushing_pin.calibration.identification import held_out_errors
    from bushing_pin.plotting import png_bytes

    e_cal, _ = held_out_errors(cal.chain, cal.result.layout, cal.result.x, cal.campaign)
    e_nom, _ = held_out_errors(cal.chain, cal.nominal.layout, cal.nominal.x, cal.campaign)
    distance = cal.campaign.measurement == "distance"
    fig = Figure(figsize=(9, 3.8), dpi=100)
    ax = fig.subplots()
    k = np.arange(len(e_cal))
    for e, style, label in ((e_nom, "o", "nominal joints, frames fitted"), (e_cal, "s", "calibrated")):
        mm = np.maximum(np.asarray(e, dtype=float) * 1e3, 1e-6)
        ax.plot(k, mm, style, ms=3, label=f"{label}: RMS {np.sqrt(np.mean(mm**2)):.4f} mm")
    sigma = float(cal.result.noise.sigma) * (1.0 if distance else np.sqrt(3.0))
    ax.axhline(sigma * 1e3, color="k", ls="--", lw=1, label=f"tracker noise, 1 sigma: {sigma * 1e3:.4f} mm")
    ax.set_yscale("log")
    ax.set_xlabel("campaign measurement (index)")
    ax.set_ylabel(f"{'distance' if distance else 'position'} residual (mm)")
    ax.set_title(f"residuals of the campaign's {len(e_cal)} {'distances' if distance else 'positions'} (fitted data)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="center right", fontsize=8)
    # fixed margins for this fixed size (tight_layout measured every label: a third of the figure's time)
    fig.subplots_adjust(left=0.075, right=0.985, bottom=0.13, top=0.92)
    return png_bytes(fig)


def viewer_page(model, scene, fitted, plan, statics, loc) -> str:
    """The static 3-D page of the plan on ``model`` with the bushing on its ``fitted`` axis (no world)."""
    from bushing_pin.viz import static_page
    from bushing_pin.workflow.replacement import ReplacementRun

    run = ReplacementRun(
        points=loc.points,
        profile=loc.scan.profile,
        cylinder=loc.fit,
        scan_summary=loc.scan.summary(),
        fit=loc.fit.to_dict(),
        fitted=fitted,
        plan=plan,
        axis_error_deg=float("nan"),
        model="calibrated.urdf",
        true_robot="(not known: a measured commissioning)",
        statics=statics,
    )
    return static_page(
        model,
        scene.with_bushing(fitted),
        run,
        frame_dt=FRAME_DT,
        title=f"bushing-pin commissioning: the plan on the calibrated model ({plan.duration:.0f} s)",
    )


def report_files(record: Mapping[str, Any], files: Mapping[str, Any], cal, model, scene, plan, statics, loc) -> dict:
    """``{"calibration_residuals.png": ..., "report.html": ...}`` for the output folder."""
    figures = {name: files[name] for name, _ in FIGURES if isinstance(files.get(name), bytes)}
    figures["calibration_residuals.png"] = residuals_png(cal)
    viewer = viewer_page(model, scene, plan.fitted, plan, statics, loc)
    return {
        "calibration_residuals.png": figures["calibration_residuals.png"],
        "report.html": report_html(record, figures, viewer),
    }
