"""CLI: urdf, fk, info; user errors are one line and exit 2, nothing is written."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from bushing_pin.cli import main
from bushing_pin.description import default_urdf_path, render_urdf
from bushing_pin.dimensions import ManipulatorSpec


def test_urdf_check_passes_on_committed_file(capsys):
    assert main(["urdf", "--check"]) == 0
    assert "up to date" in capsys.readouterr().out


def test_urdf_check_fails_on_stale_file(tmp_path, capsys):
    path = tmp_path / "arm.urdf"
    path.write_text(render_urdf(ManipulatorSpec()).replace('upper="2.0"', 'upper="2.1"'))
    assert main(["urdf", "--check", "-o", str(path)]) == 1
    assert "stale" in capsys.readouterr().err


def test_urdf_writes_overrides(tmp_path):
    path = tmp_path / "arm.urdf"
    assert main(["urdf", "-o", str(path), "--set", "h5=1.65", "--set", "boom_translation.upper=2.4"]) == 0
    text = path.read_text()
    assert text == render_urdf(ManipulatorSpec().with_overrides(["h5=1.65", "boom_translation.upper=2.4"]))
    assert 'upper="2.4"' in text


@pytest.mark.parametrize(
    ("value", "words"),
    [
        ("h5=-0.5", "negative"),
        ("luffing.lower=1.5", "lower limit"),
        ("wheel=1", "unknown name"),
        ("d6=two", "not a number"),
    ],
)
def test_urdf_bad_values_exit_2_and_write_nothing(tmp_path, capsys, value, words):
    path = tmp_path / "arm.urdf"
    assert main(["urdf", "-o", str(path), "--set", value]) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1 and "Traceback" not in err
    assert not path.exists() and list(tmp_path.iterdir()) == []


def test_fk_json_matches_model(arm, capsys):
    q = [0.1, 0.5, 0.2, 0.1, 0.3, 1.0, 0.2]
    assert main(["fk", *map(str, q), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(out["position_m"], arm.frame_placement(np.array(q)).translation, atol=1e-12)


def test_fk_table_in_mm(capsys):
    assert main(["fk", "0", "0", "0", "0", "0", "0", "0"]) == 0
    out = capsys.readouterr().out
    assert "-700.00 mm" in out and "350.00 mm" in out and "1720.00 mm" in out


def test_fk_wrong_count_exit_2(capsys):
    assert main(["fk", "1", "2"]) == 2
    assert "shape (7,)" in capsys.readouterr().err


def test_info_json(capsys):
    assert main(["info", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["dimensions_m"]["d6"] == pytest.approx(2.3)
    assert out["joints"][0]["name"] == "longitudinal_slide"


def test_console_script_usage_error_is_one_line():
    env = dict(os.environ)
    proc = subprocess.run(
        [sys.executable, "-m", "bushing_pin", "urdf", "--bogus"], capture_output=True, text=True, env=env, check=False
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "unrecognized arguments" in proc.stderr
    assert proc.stderr.startswith("bushing-pin urdf: error:"), proc.stderr  # the command's name, not only the tool's


def test_an_unknown_flag_of_a_nested_command_names_that_command(capsys):
    from bushing_pin.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["calibrate", "scanner", "stations", "--bogus", "-o", "x.csv"])
    err = capsys.readouterr().err.strip()
    assert exc.value.code == 2 and err.startswith("bushing-pin calibrate scanner stations: error: unrecognized"), err


def test_help_shows_examples():
    proc = subprocess.run(
        [sys.executable, "-m", "bushing_pin", "urdf", "--help"], capture_output=True, text=True, check=False
    )
    assert proc.returncode == 0 and "examples:" in proc.stdout and "--set" in proc.stdout


def test_default_urdf_untouched_by_failed_run():
    before = default_urdf_path().read_bytes()
    assert main(["urdf", "--set", "h1=-1"]) == 2
    assert default_urdf_path().read_bytes() == before


def test_closed_pipe_is_quiet():
    """A reader that closes the pipe early (`| head`) gets no traceback from us."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "bushing_pin", "info"], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    proc.stdout.close()  # closed before the child (still importing) writes anything
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err
    assert b"Traceback" not in err and b"BrokenPipeError" not in err


def test_help_texts_have_no_rest_markup(capsys):
    from bushing_pin.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, child in sub.choices.items():
        text = child.format_help()
        assert "``" not in text, name
        assert "example" in text.lower(), f"{name} --help shows no example"
