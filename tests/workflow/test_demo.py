"""``bushing-pin demo`` (reduced sizes) into a temporary report folder: the pipeline end to end.

The figures checked are the demo's own claims: the calibrated model puts both true hooks on the
true holes within a few times the calibration's Cramer-Rao floor (0.02-0.03 mm for this campaign,
plus the scan's own ~0.02 mm), the nominal model misses by millimetres.
"""

from __future__ import annotations

import json

from bushing_pin.cli import main
from bushing_pin.io import MANIFEST
from bushing_pin.pipeline import REPORT_FILES, STEPS


def test_demo_writes_the_report(tmp_path, clear_urdf, capsys):
    out = tmp_path / "report"
    rc = main(["demo", "--out", str(out), "--urdf", str(clear_urdf), "--quick", "--no-progress"])
    printed = capsys.readouterr().out
    assert rc == 0, printed
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    steps = summary["steps"]
    assert list(steps) == [name for name, _, _ in STEPS]
    assert all(s["status"] == "ok" for s in steps.values()), {k: s["status"] for k, s in steps.items()}
    assert sorted(summary["files"]) == sorted(REPORT_FILES)
    # nothing else, nothing missing; the hidden manifest lists them all, so a next run may replace them
    assert sorted(p.name for p in out.iterdir()) == sorted([*REPORT_FILES, MANIFEST])
    assert sorted(json.loads((out / MANIFEST).read_text(encoding="utf-8"))["files"]) == sorted(REPORT_FILES)
    for png in ("joints.png", "clearance.png", "scan_fit.png", "repeatability.png", "calibration_errors.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    html = (out / "workflow.html").read_text(encoding="utf-8")
    assert "MeshCat.Viewer" in html
    plan = steps["plan"]
    assert plan["plan"]["refused"] is None and plan["load_compensation"] is True
    assert [s["state"] for s in plan["plan"]["states"]] == [
        "stretching",
        "scanning",
        "disassembly",
        "reinstallation",
        "closing",
    ]
    assert all(s["min_clearance_m"] >= plan["plan"]["margin_m"] for s in plan["plan"]["states"])
    # statics of the plan on the calibrated model: stable, within the rated load and the effort limits
    assert plan["refused"] is None and plan["stability"]["passes"] is True
    assert [s["state"] for s in plan["stability"]["states"]] == [s["state"] for s in plan["plan"]["states"]]
    assert min(s["min_margin_tilted_m"] for s in plan["stability"]["states"]) > 0.3
    assert all(j["ratio"] < 1 for s in plan["efforts"]["states"] for j in s["joints"])
    assert "tip-over margin" in printed
    # the world judges the belief: both true hooks on the true holes with the calibrated model
    assert summary["model"] == "calibrated.urdf" and summary["true_robot"] == "true.urdf"
    floor = steps["calibration"]["validation"]["cramer_rao_rms_m"]
    assert set(summary["landing_error_m"]) == {"hook_tcp", "upper_hook"}
    assert max(summary["landing_error_m"].values()) < 5 * floor + 1e-4
    assert min(plan["nominal_landing_error_m"].values()) > 1e-3  # the nominal model misses by millimetres
    assert f"[{len(STEPS)}/{len(STEPS)}] html" in printed and "true hooks at hook-up" in printed


def test_an_interrupted_demo_leaves_no_report(tmp_path, clear_urdf, monkeypatch, capsys):
    """A step that raises something unexpected propagates (no blanket except) and no folder appears."""
    import bushing_pin.pipeline as pipeline

    def broken(run):
        raise RuntimeError("a bug in a step")

    steps = tuple((n, w, broken if n == "load" else f) for n, w, f in pipeline.STEPS)
    monkeypatch.setattr(pipeline, "STEPS", steps)
    out = tmp_path / "r"
    try:
        main(["demo", "--out", str(out), "--urdf", str(clear_urdf), "--quick", "--no-progress"])
    except RuntimeError as exc:
        assert "a bug in a step" in str(exc)
    else:  # pragma: no cover
        raise AssertionError("the bug was swallowed")
    capsys.readouterr()
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []  # no staging folder left behind
