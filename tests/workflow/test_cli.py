"""``bushing-pin simulate``: table, JSON, static page; a colliding plan is one line on stderr and exit 2."""

from __future__ import annotations

import json
import subprocess
import sys

from bushing_pin.cli import main

from .conftest import urdf_with_disk


def test_simulate_json_and_html(tmp_path, clear_urdf, capsys):
    page = tmp_path / "workflow.html"
    rc = main(["simulate", "--urdf", str(clear_urdf), "--json", "--html", str(page), "--frame-dt", "5"])
    out = capsys.readouterr().out
    assert rc == 0
    data = json.loads(out)
    assert data["plan"]["refused"] is None and data["scan"]["points"] > 1000
    html = page.read_text(encoding="utf-8")
    assert html.lstrip().lower().startswith("<!doctype html>") and "MeshCat.Viewer" in html


def test_simulate_refuses_a_colliding_geometry(tmp_path):
    """A 0.55 m turntable disk meets the bushing cap during the extraction: one line, exit 2."""
    urdf = urdf_with_disk(tmp_path, 0.55)
    res = subprocess.run([sys.executable, "-m", "bushing_pin", "simulate", "--urdf", str(urdf)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr
    assert "turntable_0 and carried_bushing_cap collide" in lines[0] and "state disassembly" in lines[0]


def test_help_has_examples():
    for cmd in ("simulate", "view", "demo"):
        res = subprocess.run([sys.executable, "-m", "bushing_pin", cmd, "--help"], capture_output=True, text=True,
                             timeout=60)
        assert res.returncode == 0 and "example" in res.stdout
