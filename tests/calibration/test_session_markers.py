"""Per-session marker offsets (``--session-frames base+markers``) and a campaign in one file per session."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import ndtri

from bushing_pin.calibration.files.csvio import write_campaign
from bushing_pin.calibration.identification.chain import Chain, se3_exp
from bushing_pin.calibration.identification.identify import identify
from bushing_pin.calibration.identification.residuals import residuals
from bushing_pin.calibration.identification.session_checks import shared_marker_check
from bushing_pin.calibration.identification.sessions import (
    SessionFrames,
    Sessions,
    in_first_frame,
    refine_sessions,
    register_sessions,
    session_x,
)
from bushing_pin.calibration.identification.simulate import TrueRobot, measure, true_robot
from bushing_pin.cli import main
from bushing_pin.commission.calibration import fit_campaign
from bushing_pin.commission.campaign_options import CampaignOptions
from bushing_pin.description import default_urdf_path
from bushing_pin.errors import InvalidParameter, MalformedFile
from tests.calibration.test_sessions import NOISE, move, moved_robot

#: Two-sided 1e-6 quantile of a standard normal: a recovered offset component further than this many
#: standard errors from the truth is a failure, not noise.
Z = float(-ndtri(0.5e-6))
SHIFTS = (np.zeros(3), np.array([1e-3, 0.0, 0.0]), np.array([0.0, -0.6e-3, 0.8e-3]))  # the probe remounted: 1 mm


def remounted(chain: Chain, robot: TrueRobot, s: int, shift: np.ndarray) -> TrueRobot:
    """Session ``s``'s robot: the tracker moved (s > 0) and the marker point shifted by ``shift`` (m)."""
    r = moved_robot(chain, robot, move(0.5 * s, 7.0 * s, direction=(1.0, 0.3, 0.1))) if s else robot
    x = r.x.copy()
    start = r.layout.marker_slice(0).start
    x[start : start + 3] += shift
    return TrueRobot(r.layout, x, r.seed, r.spreads)


def sessions_campaign(chain: Chain, seed: int, shifts=SHIFTS, n: int = 50, kind: str = "position"):
    """``(campaign, sessions, robots)``: n configurations per session, each in its own tracker frame."""
    robot = true_robot(chain, seed=seed)
    rng = np.random.default_rng(seed)
    robots = [remounted(chain, robot, s, d) for s, d in enumerate(shifts)]
    parts = [measure(chain, r, chain.random_configurations(rng, n), kind, NOISE, rng) for r in robots]
    campaign = parts[0]
    for p in parts[1:]:
        campaign = campaign.concatenate(p)
    labels = tuple("ABC"[: len(shifts)])
    return campaign, Sessions(labels, np.repeat(np.arange(len(shifts)), n)), robots


def in_layout(chain: Chain, robot: TrueRobot, layout) -> np.ndarray:
    """The true robot's parameters in ``layout`` (a position layout's marker points from the true frames)."""
    if layout.tool_size == robot.layout.tool_size:
        return robot.x
    x = layout.zeros()
    x[: layout.tool_slice.start] = robot.x[: layout.tool_slice.start]
    for m in range(layout.n_markers):
        x[layout.marker_slice(m)] = chain.point_from_frame(m, robot.x[robot.layout.marker_slice(m)])
    return x


def true_frames(chain: Chain, robots: list[TrueRobot], labels: tuple[str, ...], layout) -> SessionFrames:
    xs = [in_layout(chain, r, layout) for r in robots]
    bases = np.array([chain.base_nominal @ se3_exp(x[layout.base_slice]) for x in xs])
    return SessionFrames(labels, bases, np.array([x[layout.tool_slice] for x in xs]))


@settings(max_examples=4, deadline=None)
@given(seed=st.integers(0, 2**16), kind=st.sampled_from(["position", "pose"]))
def test_every_sessions_marker_offset_is_found_and_the_joints_are_a_one_session_fits(chain, seed, kind):
    """The offsets are recovered within their standard errors; the joints agree with the oracle's fit.

    The oracle knows every session's frame and marker offset (the campaign moved onto the first session's
    frame and marker): a one-session fit, efficient. The difference of the two estimates is then
    N(0, C_joint - C_oracle) (Hausman), whose variances are at most the joint fit's own: every estimated
    parameter agrees within ``Z`` of the joint fit's standard errors (two-sided 1e-6).
    """
    campaign, sessions, robots = sessions_campaign(chain, seed, kind=kind)
    layout = chain.layout(kind)
    truth = true_frames(chain, robots, sessions.labels, layout)
    x1 = in_layout(chain, robots[0], layout)
    oracle = identify(chain, in_first_frame(chain, layout, x1, campaign, sessions, truth), NOISE)
    first, frames = register_sessions(chain, campaign, sessions, NOISE, markers=True)
    joint, frames = refine_sessions(chain, campaign, sessions, identify(chain, first, NOISE), frames)
    assert frames.tools is not None and frames.tool_se is not None
    assert truth.tools is not None
    for s in (1, 2):
        d, true = frames.tools[s] - frames.tools[0], truth.tools[s] - truth.tools[0]
        assert np.linalg.norm(true[:3]) == pytest.approx(1e-3, rel=1e-3)  # the simulated remounting
        assert np.all(np.abs(d - true) < Z * frames.tool_se[s]), (s, d, true, frames.tool_se[s])
        assert np.all(frames.tool_se[s][:3] < 0.1e-3)  # 0.05 mm noise, 50 configurations: tens of microns
    assert np.array_equal(oracle.base_indices, joint.base_indices)
    est = oracle.base_indices
    z = (joint.x[est] - oracle.x[est]) / joint.std_errors
    assert np.all(np.abs(z) < Z), (np.abs(z).max(), seed, kind)
    assert 0.6 < joint.variance_factor < 1.5  # 450-900 residual rows: chi-square band about [0.75, 1.3]


def test_the_first_frame_campaign_has_the_joint_fits_residuals(chain):
    """Moved onto the first session's frame and markers, every residual keeps its norm (pose data)."""
    campaign, sessions, _ = sessions_campaign(chain, 5, SHIFTS[:2], n=30, kind="pose")
    first, frames = register_sessions(chain, campaign, sessions, NOISE, markers=True)
    fit, frames = refine_sessions(chain, campaign, sessions, identify(chain, first, NOISE), frames)
    moved = in_first_frame(chain, fit.layout, fit.x, campaign, sessions, frames)
    r1 = residuals(chain, fit.layout, fit.x, moved, NOISE, jacobian=False)[0].reshape(-1, 3)
    own = [
        residuals(
            chain, fit.layout, session_x(fit.layout, fit.x, chain, frames, s), campaign.subset(sessions.rows(s)), NOISE
        )[0].reshape(-1, 3)
        for s in range(sessions.n)
    ]
    np.testing.assert_allclose(np.linalg.norm(r1, axis=1), np.linalg.norm(np.vstack(own), axis=1), rtol=1e-9)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_shared_marker_fits_a_remounted_probe_badly_and_the_check_says_so(chain, seed):
    """Base frames only: the remounted session's own marker refit drops its chi-square far past the F limit."""
    campaign, sessions, _ = sessions_campaign(chain, seed)
    first, frames = register_sessions(chain, campaign, sessions, NOISE)
    fit, frames = refine_sessions(chain, campaign, sessions, identify(chain, first, NOISE), frames)
    check = shared_marker_check(chain, campaign, sessions, fit, frames)
    assert not check.passed and check.figure > 10 * float(check.threshold)  # type: ignore[arg-type]
    assert "--session-frames base+markers" in check.why
    assert fit.variance_factor > 4  # the stated noise does not fit either
    same, s2, _ = sessions_campaign(chain, seed, (np.zeros(3),) * 3)
    first, frames = register_sessions(chain, same, s2, NOISE)
    fit, frames = refine_sessions(chain, same, s2, identify(chain, first, NOISE), frames)
    assert shared_marker_check(chain, same, s2, fit, frames).passed


@pytest.fixture(scope="module")
def files(tmp_path_factory, arm, chain):
    """The remounted campaign as one file with a session column and as three files, one per session."""
    d = tmp_path_factory.mktemp("remounted")
    campaign, sessions, robots = sessions_campaign(chain, 7)
    write_campaign(d / "all.csv", campaign, arm.model, sessions=[sessions.labels[s] for s in sessions.index])
    for s, label in enumerate(sessions.labels):
        write_campaign(d / f"{label}.csv", campaign.subset(sessions.rows(s)), arm.model)
    return d, robots


def _fit(d, *args: str) -> tuple[int, dict]:
    rep = d / "fit.json"
    rep.unlink(missing_ok=True)
    rc = main(["calibrate", "fit", *args, "--report", str(rep)])
    return rc, json.loads(rep.read_text()) if rep.exists() else {}


def test_base_only_is_refused_naming_the_option(files, tmp_path, capsys):
    d, _ = files
    rc, _ = _fit(tmp_path, str(d / "all.csv"), "--sigma", "5e-5")
    err = capsys.readouterr().err
    assert rc == 3 and "one marker offset for all sessions" in err and "--session-frames base+markers" in err
    assert len(err.strip().splitlines()) == 1


def test_base_and_markers_from_one_file_or_three_agree(files, tmp_path, capsys):
    d, _ = files
    rc, one = _fit(tmp_path, str(d / "all.csv"), "--session-frames", "base+markers")
    out = capsys.readouterr().out
    assert rc == 0 and one["verdict"]["trusted"]
    sessions = one["sessions"]["sessions"]
    for s, label in ((1, "B"), (2, "C")):
        got = np.array(sessions[label]["marker_offset_from_first_m"]["hook_tcp"])
        se = np.array(sessions[label]["marker_offset_se_m"]["hook_tcp"])
        assert np.all(np.abs(got - SHIFTS[s]) < Z * se), (label, got, se)
    assert "  marker hook_tcp: offset from the first session's (+1.0" in out
    rc, three = _fit(tmp_path, *(str(d / f"{s}.csv") for s in "ABC"), "--session-frames", "base+markers")
    assert rc == 0 and list(three["sessions"]["sessions"]) == ["A", "B", "C"]
    assert three["campaign"]["files"] == [str(d / f"{s}.csv") for s in "ABC"]
    # the same observations in the same order: the same fit
    np.testing.assert_allclose(
        [p["value"] for p in three["parameters"]], [p["value"] for p in one["parameters"]], rtol=1e-9, atol=1e-12
    )


def _timeless(d: object) -> object:
    """A report without its timings (``seconds``: the one thing two identical fits may differ in)."""
    if isinstance(d, dict):
        return {k: _timeless(v) for k, v in d.items() if k != "seconds"}
    return [_timeless(v) for v in d] if isinstance(d, list) else d


def test_one_file_in_a_list_is_one_file(files):
    d, _ = files
    a = fit_campaign(d / "A.csv", default_urdf_path())
    b = fit_campaign([d / "A.csv"], default_urdf_path())
    assert json.dumps(_timeless(a.report), default=str) == json.dumps(_timeless(b.report), default=str)
    assert a.urdf() == b.urdf() and "sessions" not in a.report and "files" not in a.report["campaign"]


def test_a_file_with_its_own_sessions_is_labelled_stem_colon_label(files, tmp_path, arm, chain):
    d, _ = files
    campaign, _, _ = sessions_campaign(chain, 8, (np.zeros(3),) * 2, n=30)
    write_campaign(tmp_path / "north.csv", campaign, arm.model, sessions=["1"] * 30 + ["2"] * 30)
    fit = fit_campaign([d / "A.csv", tmp_path / "north.csv"], default_urdf_path(), accept_suspect=True)
    assert list(fit.report["sessions"]["sessions"]) == ["A", "north:1", "north:2"]


def test_files_of_another_layout_or_unit_are_refused_naming_the_file(files, tmp_path, capsys, arm, chain):
    d, _ = files
    text = (d / "B.csv").read_text()
    (tmp_path / "mm.csv").write_text("# units: mm\n" + text)
    with pytest.raises(MalformedFile, match=r"mm\.csv: not the layout of A\.csv: units mm in its header, A\.csv"):
        fit_campaign([d / "A.csv", tmp_path / "mm.csv"], default_urdf_path())
    pose, _, _ = sessions_campaign(chain, 9, (np.zeros(3),), n=20, kind="pose")
    write_campaign(tmp_path / "pose.csv", pose, arm.model)
    assert main(["calibrate", "fit", str(d / "A.csv"), str(tmp_path / "pose.csv")]) == 2
    err = capsys.readouterr().err
    assert "pose.csv: not the layout of A.csv: pose data, A.csv has position data" in err
    assert len(err.strip().splitlines()) == 1
    with pytest.raises(InvalidParameter, match="two campaign files are named 'A'"):
        fit_campaign([d / "A.csv", tmp_path / "x" / "A.csv"], default_urdf_path())


def test_several_held_out_files_are_one_session_each(files, tmp_path, arm, chain):
    """Held-out files from the remounted stations B and C, registered and scored one by one."""
    d, robots = files
    rng = np.random.default_rng(11)
    for label, robot in zip("BC", robots[1:]):
        held = measure(chain, robot, chain.random_configurations(rng, 40), "position", NOISE, rng)
        write_campaign(tmp_path / f"{label}_test.csv", held, arm.model)
    options = CampaignOptions(held_out_registration="base+markers", session_frames="base+markers")
    fit = fit_campaign(
        d / "all.csv", default_urdf_path(), options, held_out=[tmp_path / "B_test.csv", tmp_path / "C_test.csv"]
    )
    reg = fit.report["validation"]["registration"]
    assert list(reg["sessions"]) == ["B_test", "C_test"]
    lo, hi = reg["expected_band_m"]
    assert lo < fit.validation.rms_calibrated < hi
    assert fit.report["validation"]["files"] == [str(tmp_path / "B_test.csv"), str(tmp_path / "C_test.csv")]


def test_several_held_out_files_in_the_campaigns_frame_are_joined(files, tmp_path, arm, chain):
    """``--held-out-registration none``: the files' session columns name campaign sessions, markers included.

    Station B's file is moved onto station A's frame and marker by the fit's frames and offsets: its errors are
    the held-out noise (0.087 mm 3-D RMS) and the model's (floor about 0.03 mm); 40 points keep the RMS below
    0.12 mm but for a 1e-6 chance. Without the marker correction station B's points would miss by 1 mm.
    """
    d, robots = files
    rng = np.random.default_rng(12)
    names = [tmp_path / "h1.csv", tmp_path / "h2.csv"]
    for name, label, robot in zip(names, "AB", robots):
        held = measure(chain, robot, chain.random_configurations(rng, 20), "position", NOISE, rng)
        write_campaign(name, held, arm.model, sessions=[label] * 20)
    options = CampaignOptions(session_frames="base+markers")
    fit = fit_campaign(d / "all.csv", default_urdf_path(), options, held_out=names)
    v = fit.validation
    assert v is not None and v.n == 40 and "registration" not in fit.report["validation"]
    assert v.rms_calibrated < 0.15e-3 < 1e-3 < v.rms_nominal
