"""The ``load`` and ``repeatability`` subcommands."""

from __future__ import annotations

import json

import pytest

from bushing_pin.cli import main


def test_load_table_and_json(capsys):
    assert main(["load", "--ratio", "2:1"]) == 0
    out = capsys.readouterr().out
    assert "17000.0 N" in out and "8500.0 N" in out and "hook_tcp is fitted here" in out
    assert "(model hook_tcp" not in out  # no fitted value printed next to its own target as a check
    assert main(["load", "--ratio", "1:1", "--mass", "1200", "--json", "--breakdown"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["load"]["total_force_N"] == 1200 * 10 * 1.5
    assert "paper_fea_m" not in data and "fea_sensitivity" not in data
    assert set(data["deflection"]) == {"hook_tcp", "upper_hook"}
    # another mass: nothing at this load was fitted
    assert {v["role"] for v in data["deflection"].values()} == {"predicted"}


def test_load_sensitivity_json(capsys):
    assert main(["load", "--ratio", "2:1", "--json", "--sensitivity"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert (
        data["deflection"]["hook_tcp"]["role"] == "fitted" and data["deflection"]["upper_hook"]["role"] == "predicted"
    )
    sens = data["fea_sensitivity"]
    assert sens["conditioning"]["condition_number"] > 1
    assert len(sens["predicted"]) == 10 and all(len(v["change"]) == 4 for v in sens["predicted"].values())
    roles = {(f["frame"], f["role"]) for f in data["stiffness_fit"]["figures"]}
    assert roles == {("hook_tcp", "fitted"), ("upper_hook", "predicted")}


def test_load_errors_are_one_line(capsys):
    assert main(["load", "--ratio", "2-1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'2-1'" in err
    with pytest.raises(SystemExit) as exc:  # an argument error (argparse)
        main(["load", "--mass", "-5"])
    assert exc.value.code == 2
    assert "--mass: must be > 0 kg" in capsys.readouterr().err


def test_repeatability_png_and_json(tmp_path, capsys):
    png = tmp_path / "tracks.png"
    assert (
        main(
            [
                "repeatability",
                "--samples",
                "11",
                "--png",
                str(png),
                "--iso-samples",
                "2000",
                "--iso-cycles",
                "20",
                "--no-progress",
                "--json",
            ]
        )
        == 0
    )
    data = json.loads(capsys.readouterr().out)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [r["load"]["ratio_lower_upper"] for r in data["reports"]] == ["1:1", "2:1"]
    assert data["reports"][0]["paper_eq45_m"]["delta_l_printed"] == 1.3701e-3
    assert set(data["iso9283"]) == {"1:1", "2:1"}
    assert main(["repeatability", "--samples", "11", "--ratio", "2:1"]) == 0
    out = capsys.readouterr().out
    assert "Eq.45" in out and "counted twice" in out


def test_repeatability_on_a_calibrated_urdf_commands_the_track_on_the_axis(arm, tmp_path, capsys):
    """Issue 19 item 7: ``repeatability --urdf calibrated.urdf`` reported the commanded track 7.9 mm off the axis."""
    from bushing_pin.ik.refine import TOLERANCE
    from tests.load.conftest import calibrated_xml

    urdf = tmp_path / "calibrated.urdf"
    urdf.write_text(calibrated_xml(arm, 4))
    assert main(["repeatability", "--urdf", str(urdf), "--samples", "11", "--ratio", "1:1", "--json"]) == 0
    (report,) = json.loads(capsys.readouterr().out)["reports"]
    assert report["path"]["max_fk_error_m"] <= TOLERANCE
    for track in report["tracks"].values():  # loaded: off the axis by the deflection across it, no more
        assert track["max_deviation_from_target_m"] <= track["max_deflection_m"] + TOLERANCE


def test_repeatability_errors(capsys):
    assert main(["repeatability", "--arm-length", "0.2"]) == 2
    assert "boom_translation" in capsys.readouterr().err
