"""The cylinder fit's hinted path (``axis_hint`` and ``noise`` given): the full search's answer, never less safe.

Claims: on clean clouds a good hint gives the full search's answer to the solve's rounding (its stopping rule:
relative gradient 1e-8, so far below 1e-6 of a standard error); a hint the cloud contradicts (wrong axis,
understated noise) falls back to the full search; over the well-posed space of
:mod:`tests.scan.test_cylinder_global` a hint of any quality leaves the safety claims as they were.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import bushing_pin.scan.cylinder as cylinder_module
from bushing_pin.scan.cylinder import fit_cylinder
from tests.scan.clouds import errors_in_se, profiler_cloud, random_unit
from tests.scan.test_cylinder_global import _WELL_POSED, _cloud


def _tilted(d: np.ndarray, deg: float, rng: np.random.Generator) -> np.ndarray:
    """``d`` turned by ``deg`` about a random perpendicular axis."""
    e = np.cross(d, random_unit(rng))
    e /= np.linalg.norm(e)
    return np.cos(np.radians(deg)) * d + np.sin(np.radians(deg)) * e


def _searches(monkeypatch) -> list[int]:
    """Counts the full searches (calls of the 120-direction candidate search)."""
    calls: list[int] = []
    real = cylinder_module.candidate_starts

    def counted(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(cylinder_module, "candidate_starts", counted)
    return calls


def _agree(a, b) -> None:
    """Two fits of one cloud: the same cylinder to 1e-6 of its standard errors."""
    assert a.n_inliers == b.n_inliers
    assert np.linalg.norm(a.point - b.point) <= 1e-6 * a.point_se
    assert np.linalg.norm(a.direction - b.direction) <= 1e-6 * a.direction_se
    assert abs(a.radius - b.radius) <= 1e-6 * a.radius_se


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    radius=st.floats(0.05, 0.5),
    noise=st.floats(1e-4, 1e-3),
    arc=st.floats(90.0, 200.0),
    hint_error_deg=st.floats(0.0, 5.0),
)
def test_a_good_hint_gives_the_full_searchs_answer(seed, radius, noise, arc, hint_error_deg):
    rng = np.random.default_rng(seed)
    cloud = profiler_cloud(rng, radius=radius, arc_deg=arc, noise=noise, outliers=0.0)
    hint = _tilted(cloud.direction, hint_error_deg, rng)
    hinted = fit_cylinder(cloud.points, axis_hint=hint, noise=noise)
    full = fit_cylinder(cloud.points, axis_hint=hint, noise=noise, full_search=True)
    _agree(hinted, full)
    assert hinted.verdict is not None and hinted.verdict.trusted


def test_the_hinted_path_skips_the_search_and_a_bad_hint_does_not(monkeypatch):
    cloud = profiler_cloud(np.random.default_rng(4), outliers=0.02)
    calls = _searches(monkeypatch)
    good = fit_cylinder(cloud.points, axis_hint=cloud.direction, noise=5e-4)
    assert calls == []  # taken: no full search
    assert max(errors_in_se(good, cloud)) < 4.0
    wrong = np.cross(cloud.direction, random_unit(np.random.default_rng(5)))  # perpendicular to the axis
    bad = fit_cylinder(cloud.points, axis_hint=wrong, noise=5e-4)
    assert calls == [1]  # refused: the full search answered
    assert max(errors_in_se(bad, cloud)) < 4.0
    _agree(bad, fit_cylinder(cloud.points, axis_hint=wrong, noise=5e-4, full_search=True))
    fit_cylinder(cloud.points, axis_hint=cloud.direction)  # no stated noise: nothing to gate on
    assert calls == [1, 1, 1]


def test_understated_noise_falls_back_to_the_full_search(monkeypatch):
    """The robust cost against a noise stated 5x too small: 5x the prediction, beyond the slack of 2."""
    cloud = profiler_cloud(np.random.default_rng(6), outliers=0.0, noise=5e-4)
    calls = _searches(monkeypatch)
    fit = fit_cylinder(cloud.points, axis_hint=cloud.direction, noise=1e-4, accept_suspect=True, on_suspect=str)
    assert calls == [1]
    assert max(errors_in_se(fit, cloud)) < 4.0


@settings(max_examples=30, deadline=None)
@given(arc=st.floats(90.0, 200.0), hint=st.sampled_from(["true", "tilted 20 deg", "random"]), **_WELL_POSED)
def test_any_hint_leaves_arcs_of_90_degrees_or_more_right(
    seed, arc, hint, radius, noise, outliers, profiles, length, tilt, per_profile
):
    """The claim of ``test_arcs_of_90_degrees_or_more_are_always_right``, with a hint of any quality."""
    cloud = _cloud(seed, arc, radius, noise, outliers, profiles, length, tilt, per_profile)
    rng = np.random.default_rng(seed + 1)
    axis = {"true": cloud.direction, "tilted 20 deg": _tilted(cloud.direction, 20.0, rng), "random": random_unit(rng)}
    fit = fit_cylinder(cloud.points, axis_hint=axis[hint], noise=noise)
    assert max(errors_in_se(fit, cloud)) < 4.0


@pytest.mark.parametrize("bad", [[0.0, 0.0, 0.0], [np.nan, 0.0, 1.0]])
def test_a_bad_hint_is_refused_whatever_the_path(bad):
    cloud = profiler_cloud(np.random.default_rng(7))
    with pytest.raises(cylinder_module.InvalidParameter, match="axis_hint"):
        fit_cylinder(cloud.points, axis_hint=np.array(bad), noise=5e-4)
