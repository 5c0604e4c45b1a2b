"""The calibrated model drives the plan (issue 10, done-when 1), as a user runs it from the CLI.

``calibrate simulate`` draws a true robot and a 6-DoF probe campaign of both hooks and the lower
scanner, ``calibrate fit`` writes the calibrated URDF, and ``simulate --urdf calibrated.urdf
--true-urdf true.urdf`` plans the five states on the calibrated model, collision-checked, with the
scene in the tracker frame. Tolerance: the calibration's Cramer-Rao floor (about 0.03 mm here)
plus the scan's own precision at 0.5 mm profiler noise (about 0.02-0.05 mm on the axis, up to
0.1 mm at the far hook), i.e. a few times 0.03 mm; the nominal model misses by millimetres.
"""

from __future__ import annotations

import json

import pytest

from bushing_pin.cli import main

MARKERS = ["--frame", "hook_tcp", "--frame", "upper_hook", "--frame", "lower_scanner"]


@pytest.mark.slow
def test_simulate_with_the_calibrated_model_on_the_true_robot(tmp_path, capsys):
    c, h, t, cal, rep = (tmp_path / n for n in ("c.csv", "h.csv", "true.urdf", "cal.urdf", "fit.json"))
    common = ["--measurement", "pose", *MARKERS]
    sim = ["calibrate", "simulate", *common, "--poses", "50", "--seed", "4", "-o", str(c), "--held-out", str(h)]
    assert main([*sim, "--true-urdf", str(t)]) == 0
    assert main(["calibrate", "fit", str(c), *MARKERS, "-o", str(cal), "--held-out", str(h), "--report", str(rep)]) == 0
    capsys.readouterr()
    floor = json.loads(rep.read_text())["validation"]["cramer_rao_rms_m"]
    scene = tmp_path / "tracker.yaml"
    scene.write_text("reference:\n  frame: measurement_frame\n")
    assert main(["simulate", "--urdf", str(cal), "--true-urdf", str(t), "--scene", str(scene), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["model"].startswith(str(cal)) and out["true_robot"] == str(t)
    assert out["plan"]["refused"] is None
    assert all(s["samples_checked"] > 0 for s in out["plan"]["states"])  # collision-checked, every state
    assert set(out["landing_error_m"]) == {"hook_tcp", "upper_hook"}
    assert max(out["landing_error_m"].values()) < 5 * floor + 1e-4
    assert main(["simulate", "--true-urdf", str(t), "--scene", str(scene), "--json"]) == 0
    nominal = json.loads(capsys.readouterr().out)
    assert min(nominal["landing_error_m"].values()) > 1e-3


def _help_examples(command: str, after: str) -> list[str]:
    """The shell lines of ``command --help``'s examples from the comment containing ``after``, joined."""
    import argparse

    from bushing_pin.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    block = sub.choices[command].epilog.split("examples:", 1)[1].split("\n\n", 1)[0]
    block = block.split(after, 1)[1]
    lines, buf = [], ""
    for raw in block.splitlines():
        line = raw.strip()
        if line.endswith("\\"):
            buf += line[:-1] + " "
            continue
        if not line.startswith("#") and (buf + line).strip():
            lines.append(buf + line)
        buf = ""
    return lines


@pytest.fixture(scope="module")
def help_example(tmp_path_factory):
    """The files of ``simulate --help``'s calibrated-model example, run as printed; its simulate's JSON."""
    import contextlib
    import io
    import os
    import shlex
    import subprocess

    folder = tmp_path_factory.mktemp("help_example")
    lines = _help_examples("simulate", "the calibrated model on the true robot")
    assert lines[-1].startswith("bushing-pin simulate --urdf calibrated.urdf --true-urdf true.urdf")
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        for line in lines:
            if not line.startswith("bushing-pin"):  # the printf of the tracker-frame scene
                subprocess.run(["bash", "-c", line], check=True)
                continue
            out = io.StringIO()
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
                code = main(shlex.split(line)[1:])
            assert code == 0, f"{line!r} exited {code}"
    finally:
        os.chdir(cwd)
    return folder, json.loads(out.getvalue())


@pytest.mark.slow
def test_simulate_help_example_on_a_calibrated_model_runs_as_printed(help_example):
    """Issue 19 item 7: the help's example was ``simulate --urdf calibrated.urdf --true-urdf true.urdf`` alone,
    which fails ("no effective profile among 39") on the README's first calibration example (no reflector
    on the scanner). Now it carries its campaign; both hooks land within the calibrated pipeline's bound above
    (a few times the 0.03 mm Cramer-Rao floor of this campaign plus the scan's 0.1 mm: 0.3 mm)."""
    _, out = help_example
    assert out["plan"]["refused"] is None
    assert max(out["landing_error_m"].values()) < 3e-4


@pytest.mark.slow
def test_budget_and_simulate_budget_take_a_calibrated_urdf(help_example, capsys):
    """Issue 19 item 7: ``budget --urdf calibrated.urdf`` and ``simulate --urdf calibrated.urdf --budget`` ended in
    ``ValueError: Several frames match ... measurement_frame`` (the calibrated URDF's root link and the simulated
    commissioning's tracker frame had the same name)."""
    folder, _ = help_example
    cal, true, scene = (str(folder / n) for n in ("calibrated.urdf", "true.urdf", "tracker.yaml"))
    capsys.readouterr()
    assert main(["budget", "--urdf", cal, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["decision"] == "GO"
    assert all(0 < v["hook_tcp"] < 1e-3 for k, v in out["budget"]["terms_m"].items() if k != "deflection")
    argv = ["simulate", "--urdf", cal, "--true-urdf", true, "--scene", scene, "--budget", "--json"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["decision"] == "GO" and set(out["p_hit"]) == {"hook_tcp", "upper_hook"}
    assert max(out["landing_error_m"].values()) < 3e-4
