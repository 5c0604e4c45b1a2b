"""Library functions that the commands call for what they once computed themselves.

Each is checked against an independent reference (a closed form, a figure of the paper, or the contract the
command's output relies on); the commands' own tests check that their output stayed the same.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bushing_pin.errors import InvalidParameter
from bushing_pin.io.structured import parse_fixed_joints
from bushing_pin.units import parse_grade


# ------------------------------------------------------------------ units.parse_grade (stability --tilt)
@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 99.99))
def test_grade_in_percent(percent):
    assert parse_grade(f"{percent!r}%") == pytest.approx(percent / 100.0, rel=1e-12, abs=1e-15)


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 0.78))  # below 45 deg: a grade below 100 %
def test_grade_of_an_angle_is_its_tangent(angle):
    assert parse_grade(f"{angle!r}rad") == pytest.approx(math.tan(angle), rel=1e-12, abs=1e-15)
    assert parse_grade(f"{math.degrees(angle)!r}deg") == pytest.approx(math.tan(angle), rel=1e-9, abs=1e-15)


@pytest.mark.parametrize("text", ["abc", "100%", "-1%", "1.0", "nan", "inf%", "46deg", ""])
def test_grade_refused(text):
    with pytest.raises(InvalidParameter):
        parse_grade(text)


def test_tilt_option_keeps_the_message():
    from bushing_pin.cli.stability import tilt_grade

    with pytest.raises(argparse.ArgumentTypeError, match=r"'abc' is not a grade \(1%, 0.01\) or an angle"):
        tilt_grade("abc")
    with pytest.raises(argparse.ArgumentTypeError, match=r"tilt '150%' must be a grade in \[0, 100 %\)"):
        tilt_grade("150%")
    assert tilt_grade("1%") == pytest.approx(0.01, rel=1e-15)


# ------------------------------------------------------------------ io.structured.parse_fixed_joints
def test_fixed_joints_from_text_and_yaml(tmp_path):
    assert parse_fixed_joints(None) == {} and parse_fixed_joints("") == {}
    assert parse_fixed_joints(" hook_telescope = 0.5,turntable=-1e-3") == {"hook_telescope": 0.5, "turntable": -1e-3}
    f = tmp_path / "fixed.yaml"
    f.write_text("hook_telescope: 0.25\nluffing: 1\n", encoding="utf-8")
    assert parse_fixed_joints(str(f)) == {"hook_telescope": 0.25, "luffing": 1.0}


@pytest.mark.parametrize(
    "text, match",
    [
        ("hook_telescope", "expected JOINT=VALUE"),
        ("hook_telescope=half", "is not a number"),
        ("hook_telescope=2e6", "magnitude <= 1e6"),
        ("hook_telescope=nan", "is not a number"),
    ],
)
def test_fixed_joints_refused(text, match):
    with pytest.raises(InvalidParameter, match=match):
        parse_fixed_joints(text)


def test_fixed_joints_yaml_must_be_a_mapping(tmp_path):
    f = tmp_path / "fixed.yaml"
    f.write_text("- 1\n- 2\n", encoding="utf-8")
    with pytest.raises(InvalidParameter, match="expected a mapping"):
        parse_fixed_joints(str(f))


# ------------------------------------------------------------------ scan.cloud_fit
def test_cloud_rays_from_a_viewpoint():
    from bushing_pin.scan.cloud_fit import cloud_rays

    rng = np.random.default_rng(3)
    points = rng.normal(size=(50, 3)) + 5.0
    own = rng.normal(size=(50, 3))
    viewpoint = np.array([0.1, -0.2, 0.3])
    rays = cloud_rays(points, own, viewpoint, no_rays=False)
    assert np.allclose(np.linalg.norm(rays, axis=1), 1.0, atol=1e-12)
    # each point lies on its ray from the viewpoint: point = viewpoint + t ray with t = |point - viewpoint|
    t = np.linalg.norm(points - viewpoint, axis=1)
    assert np.allclose(viewpoint + t[:, None] * rays, points, atol=1e-12)
    assert cloud_rays(points, own, None, no_rays=False) is own
    assert cloud_rays(points, own, viewpoint, no_rays=True) is None


def test_cloud_fit_in_millimetres_is_the_fit_in_metres():
    from bushing_pin.scan.cloud_fit import fit_cloud
    from bushing_pin.scan.ply import PointCloud

    rng = np.random.default_rng(7)
    phi, z = rng.uniform(0, 2 * np.pi, 2000), rng.uniform(-0.3, 0.3, 2000)
    radius = 0.2
    pts = np.c_[radius * np.cos(phi), radius * np.sin(phi), z] + rng.normal(scale=1e-4, size=(2000, 3))
    in_m = fit_cloud(PointCloud(pts), expected_radius=0.25)
    in_mm = fit_cloud(PointCloud(pts * 1e3), expected_radius=0.25, units="mm")
    # 1e-4 m noise on 2000 points: the radius is known to about 1e-4 / sqrt(2000) ~ 2e-6 m
    assert in_m.fit.radius == pytest.approx(radius, abs=2e-5)
    assert in_mm.fit.radius == pytest.approx(in_m.fit.radius, abs=1e-9)
    assert np.allclose(in_mm.points, pts, atol=1e-12)
    assert in_m.rays is None
    assert "unit magnitude" in [c.name for c in in_m.fit.verdict.checks]


# ------------------------------------------------------------------ load.prediction
def test_fea_targets_and_the_fitted_ratio():
    from bushing_pin.load.fit import default_match
    from bushing_pin.load.loadcase import LoadCase
    from bushing_pin.load.prediction import fitted_ratio, given_fea_targets

    assert given_fea_targets([("1:1", 1e-3, 1e-5), ("2:1", 2e-3, 2e-5)]) == {"1:1": (1e-3, 1e-5), "2:1": (2e-3, 2e-5)}
    with pytest.raises(InvalidParameter, match="given twice"):
        given_fea_targets([("1:1", 1e-3, 1e-5), ("1:1", 2e-3, 2e-5)])
    match = default_match()
    assert fitted_ratio(LoadCase.from_ratio("2:1"), match) == "2:1"  # the paper's design load
    assert fitted_ratio(LoadCase.from_ratio("2:1", 1200.0), match) is None  # another load: a prediction
    assert fitted_ratio(LoadCase.from_ratio("3:2"), match) is None  # a split the FEA does not give


def test_predicted_load_reproduces_the_paper_at_its_case():
    from bushing_pin.load.fit import PAPER_FEA
    from bushing_pin.load.loadcase import LoadCase
    from bushing_pin.load.prediction import predict_load
    from bushing_pin.model import Manipulator
    from bushing_pin.scene import Bushing

    arm = Manipulator.from_urdf()
    at_fea = predict_load(arm, Bushing(), LoadCase.from_ratio("1:1"))
    assert at_fea.fea_configuration and at_fea.roles["hook_tcp"] == "fitted"
    assert at_fea.paper == PAPER_FEA["1:1"]
    # fitted by construction: the paper's total deformation of hook_tcp to the match's worst relative error
    total = float(np.linalg.norm(at_fea.D[0, :3]))
    assert total == pytest.approx(PAPER_FEA["1:1"][0], rel=max(1e-6, 2 * at_fea.match.max_relative_error))
    q = at_fea.q.copy()
    q[arm.joint_index("boom_translation")] -= 0.2  # a shorter arm: not the FEA's configuration
    elsewhere = predict_load(arm, Bushing(), LoadCase.from_ratio("1:1"), q=q, breakdown=True)
    assert not elsewhere.fea_configuration and elsewhere.paper is None
    assert elsewhere.roles == {"hook_tcp": "predicted", "upper_hook": "predicted"}
    # the breakdown is a decomposition: its sources add up to the deflection (first order, linear); the
    # deflection is ~1e-3 m, so 1e-12 m is rounding of a dozen terms, far below any modelling change
    assert np.allclose(sum(elsewhere.contrib.values()), elsewhere.D, rtol=0.0, atol=1e-12)
    # a shorter arm under the same load bends less at hook_tcp than the fitted maximum-reach case
    assert np.linalg.norm(elsewhere.D[0, :3]) < total


# ------------------------------------------------------------------ scan.sweep_joints
def test_sweep_joints_advance_by_the_spacing():
    from bushing_pin.model import Manipulator
    from bushing_pin.scan.sweep import SWEEP_JOINT, SweepSettings
    from bushing_pin.scan.sweep_joints import sweep_joints
    from bushing_pin.scene import load_scene

    scene = load_scene(None)
    settings_ = SweepSettings.for_scanner("lower_scanner", n_profiles=5, spacing=0.03)
    sweep = sweep_joints(Manipulator.from_urdf(), scene, settings_)
    j = sweep.joint_names.index(SWEEP_JOINT)
    assert sweep.Q.shape == (5, len(sweep.joint_names))
    assert np.allclose(np.diff(sweep.Q[:, j]), 0.03, atol=1e-12)
    out = sweep.to_dict("joints.csv")
    assert out["profiles"] == 5 and out["output"] == "joints.csv"
    assert out["sweep_range_m"] == pytest.approx([sweep.Q[0, j], sweep.Q[-1, j]], abs=0.0)
    assert "30.0 mm apart" in sweep.lines()[1]
    assert "row 0 = the coarse position" in sweep.comment


# ------------------------------------------------------------------ calibration.flange_files / landing.study
def test_flange_sphere_from_the_command_line(tmp_path):
    from bushing_pin.calibration.flange_files import flange_sphere

    assert flange_sphere(None, 5e-5, None, 0.1, fit_radius=False) == (0.1, None)
    radius, prior = flange_sphere(None, 5e-5, (1.0, 2.0, 3.0), 0.1, fit_radius=True)
    assert radius is None
    assert np.array_equal(prior[0], [1.0, 2.0, 3.0]) and np.allclose(prior[1], np.eye(3) * 25e-10, rtol=1e-12)


def test_landing_study_wants_campaign_and_truth_together():
    from bushing_pin.calibration.landing import landing_study

    with pytest.raises(InvalidParameter, match="go together"):
        landing_study(None, None, None, None, campaign="campaign.csv")  # type: ignore[arg-type]


def test_simulated_configurations_stay_within_the_limits(tmp_path):
    from bushing_pin.calibration.campaign_simulation import simulation_configurations
    from bushing_pin.calibration.files import write_configurations
    from bushing_pin.calibration.identification import Chain
    from bushing_pin.description import default_urdf_path
    from bushing_pin.urdf_read import load_pin_model

    chain = Chain(load_pin_model(default_urdf_path()), ["hook_tcp"])
    rng = np.random.default_rng(5)
    Q = simulation_configurations(chain, rng, 4)
    lo, hi = chain.joint_limits()
    assert Q.shape[0] == 4 and all(np.all((t >= lo) & (t <= hi)) for t in chain.joint_values(Q))
    path = tmp_path / "q.csv"
    write_configurations(path, chain.model, Q)
    assert np.allclose(simulation_configurations(chain, rng, 0, path), Q, rtol=0.0, atol=1e-15)
    bad = Q.copy()
    j = chain.names.index("boom_translation")
    bad[2, j] = hi[j] + 0.1  # 100 mm beyond the limit
    write_configurations(path, chain.model, bad)
    with pytest.raises(InvalidParameter, match=r"data row 3: boom_translation = .* is outside its limits"):
        simulation_configurations(chain, rng, 0, path)
