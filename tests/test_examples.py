"""Every script of examples/ runs from a foreign folder, writes only into the folder it is given, and prints a
result that means something (the figure it claims, not just exit status 0)."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from tests.conftest import REPO

EXAMPLES = REPO / "examples"


def _run(name: str, cwd, *args: str) -> str:
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args], cwd=cwd, capture_output=True, text=True, timeout=600, check=False
    )
    assert proc.returncode == 0, f"{name} exited {proc.returncode}:\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
    return proc.stdout


def _number(pattern: str, text: str) -> float:
    m = re.search(pattern, text)
    assert m is not None, f"{pattern!r} not in:\n{text}"
    return float(m.group(1))


def test_every_example_is_tested():
    tested = {"fk_ik.py", "calibrate_campaign.py", "fit_cloud.py", "replacement_plan.py", "budget_go_nogo.py"}
    assert {p.name for p in EXAMPLES.glob("*.py") if not p.name.startswith("_")} == tested


def test_fk_ik_round_trip(tmp_path):
    out = _run("fk_ik.py", tmp_path)
    assert _number(r"worst position error ([0-9.e+-]+) m", out) < 1e-9
    assert _number(r"direction ([0-9.e+-]+) rad", out) < 1e-9
    assert list(tmp_path.iterdir()) == []  # writes nothing


def test_calibrate_campaign_beats_the_nominal_model(tmp_path):
    out = _run("calibrate_campaign.py", tmp_path, "out")
    before = _number(r"nominal \(frames fitted\) ([0-9.]+) mm", out)
    after = _number(r"calibrated ([0-9.]+) mm", out)
    floor = _number(r"Cramer-Rao floor ([0-9.]+) mm", out)
    assert after < 0.1 * before and after < 2 * floor, out  # within 2x the floor: 50 poses, one seed
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["calibrated.urdf", "campaign.csv", "held_out.csv"]
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_fit_cloud_finds_the_true_axis(tmp_path):
    out = _run("fit_cloud.py", tmp_path, "out")
    # 0.2 mm noise over 9540 points: the fit's standard errors are about 0.01 mm / 0.001 deg (Cramer-Rao floor)
    assert _number(r"radius ([0-9.]+) mm off", out) < 0.05
    assert _number(r"axis ([0-9.]+) deg", out) < 0.005
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["scan.ply"]


def test_fit_cloud_reads_a_real_pcd(tmp_path):
    out = _run("fit_cloud.py", tmp_path, "out", str(REPO / "tests" / "data" / "osd_test31_cylinder.pcd"))
    # the can of the Object Segmentation Database: about 36 mm radius (the README's real-scan table)
    assert 35.0 < _number(r"radius ([0-9.]+) mm", out) < 37.5


@pytest.mark.slow
def test_replacement_plan_lands_both_hooks(tmp_path):
    out = _run("replacement_plan.py", tmp_path, "out")
    for state in ("stretching", "scanning", "disassembly", "reinstallation", "closing"):
        assert re.search(rf"^{state}\s+[0-9.]+ s", out, re.M), state
    assert _number(r"hook_tcp ([0-9.]+) mm", out) < 1.0 and _number(r"upper_hook ([0-9.]+) mm", out) < 1.0
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["plan.json"]


@pytest.mark.slow
def test_budget_go_then_no_go(tmp_path):
    out = _run("budget_go_nogo.py", tmp_path, "out")
    assert re.search(r"^GO: both hooks meet their holes", out, re.M), out
    assert "with a 0.05 mm clearance: NO-GO" in out
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["budget.json", "budget.png"]
