"""Shared fixtures: the default manipulator, its POE model, seeded generators."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from bushing_pin import TOOL_FRAME, Manipulator, ScrewModel

settings.register_profile(
    "ci",
    max_examples=60,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
settings.register_profile(
    "dev",
    max_examples=200,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def arm() -> Manipulator:
    """The committed manipulator URDF in Pinocchio."""
    return Manipulator.from_urdf()


@pytest.fixture(scope="session")
def screw_model(arm: Manipulator) -> ScrewModel:
    """POE model of the tool frame, extracted from ``arm``."""
    return ScrewModel.from_pinocchio(arm.model, TOOL_FRAME)


#: Debian's Chromium, driven by Playwright (never `playwright install`), and its flags for a headless,
#: offline run.
CHROMIUM = "/usr/bin/chromium"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


@pytest.fixture(scope="module")
def browser():
    """A headless Chromium (skips when playwright or Debian's chromium is missing)."""
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
    if not os.access(CHROMIUM, os.X_OK):
        pytest.skip(f"{CHROMIUM} is not installed (.ci/run installs Debian's chromium)")
    pw = sync_api.sync_playwright().start()
    try:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
    except Exception as exc:
        pw.stop()
        pytest.skip(f"chromium cannot be launched: {exc}")
    yield b
    b.close()
    pw.stop()


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator (every test gets the same stream)."""
    return np.random.default_rng(20261213)


#: Tests that take more than a few seconds on the 2-core machine (whole modules or single tests, by node id
#: prefix): the plan-and-collision-check runs, the browser, the demo, the long calibration and IK sweeps.
#: ``scripts/test -m "not slow"`` leaves them out for the edit-test loop; CI runs everything. Tests may
#: also carry ``@pytest.mark.slow`` themselves.
SLOW = (
    "tests/workflow/test_plan.py",
    "tests/workflow/test_demo.py",
    "tests/workflow/test_cli.py",
    "tests/workflow/test_calibrated_pipeline.py",
    "tests/viz/test_browser.py",
    "tests/viz/test_static.py",
    "tests/viz/test_server.py::test_view_exits_cleanly_on_signal",
    "tests/viz/test_server.py::test_view_shows_a_colliding_plan_only_when_allowed",
    "tests/test_scene_commands.py::test_simulate_follows_the_scene",
    "tests/scan/test_cli_examples.py",
    "tests/ik/test_numeric.py::test_numeric_converges_on_random_targets",
    "tests/ik/test_numeric.py::test_numeric_with_the_analytic_redundancy_agrees_joint_by_joint",
    "tests/calibration/test_selection.py::test_synthetic_campaigns_choose_the_full_model_at_the_floor",
    "tests/calibration/test_realdata.py::test_cli_fit_with_cross_validation_on_the_real_campaign",
    "tests/calibration/test_identify.py::test_outliers_with_robust_loss_within_1_5_of_cramer_rao",
    "tests/calibration/test_cli_calibrate.py::test_simulate_fit_round_trip",
    "tests/test_hostile.py::test_hostile[simulate",
    "tests/test_hostile.py::test_every_q_in_json_is_a_dict_by_joint_name",
    "tests/test_hostile.py::test_interrupted_demo_leaves_no_report_folder",
    "tests/statics/test_workflow_statics.py::test_simulate_json_has_stability_and_efforts_per_state",
    "tests/scan/test_cylinder.py::test_ray_aware_fit_reaches_the_floor_with_incidence_dependent_noise",
    "tests/calibration/test_realdata_ur10.py::test_leave_one_out_does_not_choose_the_overfitting_full_model",
)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark the tests listed in :data:`SLOW` with ``slow``."""
    for item in items:
        if item.nodeid.startswith(SLOW):
            item.add_marker(pytest.mark.slow)
