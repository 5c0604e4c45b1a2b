"""``commission`` on a campaign measured from two tracker stations (a ``session`` column)."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from bushing_pin import Manipulator
from bushing_pin.calibration.files import read_campaign, write_campaign
from bushing_pin.calibration.identification import Chain
from bushing_pin.cli import main
from bushing_pin.commission.world_files import write_world_files
from tests.calibration.test_sessions import ISSUE_MOVE, move
from tests.commission.test_commission import _args


@pytest.fixture(scope="module")
def two_stations(tmp_path_factory):
    """A world's files; its campaign's second half re-expressed as seen from the issue's second tracker station.

    The first station is the scene's frame (the tracker measured the hall and the holes from there): the
    calibrated URDF is in the first session's frame, so nothing else changes.
    """
    folder = tmp_path_factory.mktemp("stations")
    wf = write_world_files(folder, 1)
    arm = Manipulator.from_urdf()
    parsed = read_campaign(wf.campaign, Chain.from_manipulator(arm, list(wf.markers)))
    campaign = parsed.measured()
    assert campaign.points is not None and campaign.config is not None
    N = campaign.n_configurations
    second = campaign.config >= N // 2
    M_inv = np.linalg.inv(move(*ISSUE_MOVE))  # W_2 = M^-1 W_1
    points = campaign.points.copy()
    points[second] = points[second] @ M_inv[:3, :3].T + M_inv[:3, 3]
    labels = ["station_1"] * (N // 2) + ["station_2"] * (N - N // 2)
    write_campaign(folder / "sessions.csv", replace(campaign, points=points), arm.model, sessions=labels)
    write_campaign(folder / "unlabelled.csv", replace(campaign, points=points), arm.model)
    return folder, wf


def _commission(wf, campaign, out) -> int:
    args = _args(wf, out)
    args[args.index("--campaign") + 1] = str(campaign)
    return main([*args, "--json"])


@pytest.mark.slow
def test_commission_fits_every_sessions_frame_and_reports_them(two_stations, capsys):
    folder, wf = two_stations
    assert _commission(wf, folder / "sessions.csv", folder / "out") == 0  # GO, as the one-station campaign
    record = json.loads((folder / "out" / "record.json").read_text())
    capsys.readouterr()
    sessions = record["estimates"]["calibration"]["sessions"]["sessions"]
    assert list(sessions) == ["station_1", "station_2"]
    assert sessions["station_2"]["move_from_first_m"] == pytest.approx(ISSUE_MOVE[0], abs=1e-3)
    assert sessions["station_2"]["move_from_first_rad"] == pytest.approx(np.deg2rad(ISSUE_MOVE[1]), abs=1e-3)
    for s in sessions.values():  # both sessions fitted to the tracker's noise (0.05 mm per axis: 0.087 mm 3-D)
        assert s["calibrated_rms_m"] < 0.15e-3
    assert record["decision"] == "GO"
    page = (folder / "out" / "report.html").read_text()
    assert "tracker session station_2" in page


@pytest.mark.slow
def test_commission_without_the_session_column_is_refused(two_stations, capsys):
    folder, wf = two_stations
    assert _commission(wf, folder / "unlabelled.csv", folder / "refused") == 3
    err = capsys.readouterr().err
    assert "two tracker sessions" in err and "session" in err and len(err.strip().splitlines()) == 1
    assert not (folder / "refused").exists()
