"""Line fits (Eq. 44), track distances, Eq. 45 and the report."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize

from bushing_pin.errors import DegenerateInput
from bushing_pin.load.loadcase import LoadCase
from bushing_pin.load.repeatability import (
    PAPER_EQ45,
    Line3D,
    compare_tracks,
    eq45,
    fit_line,
    line_distance_profile,
    repeatability,
)

vec = st.lists(st.floats(-2, 2), min_size=3, max_size=3)


@settings(max_examples=30)
@given(vec, vec, st.integers(0, 2**31))
def test_fit_line_matches_scikit_spatial(p0, d, seed):
    d = np.asarray(d)
    if np.linalg.norm(d) < 0.1:
        d = np.array([0.0, 1.0, 0.0])
    gen = np.random.default_rng(seed)
    t = np.linspace(0, 1.2, 25)
    P = np.asarray(p0) + np.outer(t, d) + gen.normal(0, 1e-3, (25, 3))
    Line = pytest.importorskip("skspatial.objects").Line  # in the bench-scan extra
    ours = fit_line(P)
    ref = Line.best_fit(P)
    assert abs(ours.direction @ np.asarray(ref.direction) / np.linalg.norm(ref.direction)) == pytest.approx(1, abs=1e-9)
    np.testing.assert_allclose(ours.distance(np.asarray(ref.point)[None])[0], 0.0, atol=1e-9)
    assert ours.direction @ (P[-1] - P[0]) > 0


def test_fit_line_minimises_eq44(rng):
    """Eq. 44 by brute force: no other line (direction + point) has a smaller sum of squared distances."""
    P = np.outer(np.linspace(0, 1.2, 40), [0.1, 0.88, 0.47]) + rng.normal(0, 5e-4, (40, 3))
    ours = fit_line(P)

    def cost(x):
        d = x[3:] / np.linalg.norm(x[3:])
        return float(np.sum(Line3D(x[:3], d, 0.0).distance(P) ** 2))

    best = minimize(
        cost,
        np.concatenate([P[0], P[-1] - P[0]]),
        method="Nelder-Mead",
        options={"xatol": 1e-12, "fatol": 1e-16, "maxiter": 20000, "maxfev": 40000},
    )
    assert cost(np.concatenate([ours.point, ours.direction])) <= best.fun * (1 + 1e-6)
    assert ours.rms == pytest.approx(np.sqrt(best.fun / len(P)), rel=1e-3)


def test_fit_line_exact_and_degenerate():
    P = np.array([[0, 0, 0], [1, 2, 3], [2, 4, 6.0]])
    line = fit_line(P)
    assert line.rms < 1e-14
    np.testing.assert_allclose(line.direction, np.array([1, 2, 3]) / np.sqrt(14))
    with pytest.raises(DegenerateInput):
        fit_line(np.ones((5, 3)))
    with pytest.raises(DegenerateInput):
        fit_line(np.ones((1, 3)))


def test_track_distance_sees_only_the_perpendicular_offset():
    d = np.array([0.1, 0.9, 0.4])
    d /= np.linalg.norm(d)
    C = np.outer(np.linspace(0, -1.2, 31), d)
    n = np.cross(d, [1.0, 0, 0])
    n /= np.linalg.norm(n)
    target = Line3D(C[0], -d, 0.0)
    across = compare_tracks("hook_tcp", C, C + 1e-3 * n, target)
    along = compare_tracks("hook_tcp", C, C + 1e-3 * d, target)
    assert across.max_line_distance == pytest.approx(1e-3, rel=1e-9)
    assert along.max_line_distance == pytest.approx(0.0, abs=1e-12)
    assert along.max_deflection == pytest.approx(1e-3)
    tilted = compare_tracks("hook_tcp", C, C + np.linspace(0, 2e-3, 31)[:, None] * n, target)
    assert tilted.max_line_distance == pytest.approx(2e-3, rel=1e-5)  # cos of a 1.7 mrad tilt


def test_line_distance_is_largest_at_an_end():
    a = Line3D(np.zeros(3), np.array([1.0, 0, 0]), 0.0)
    b = Line3D(np.array([0, 1e-3, 0]), np.array([1.0, 1e-3, 2e-3]) / np.linalg.norm([1.0, 1e-3, 2e-3]), 0.0)
    t = np.linspace(-1, 1, 2001)
    prof = line_distance_profile(a, b, t)
    assert np.argmax(prof) in (0, len(t) - 1)


def test_eq45_paper_arithmetic():
    """The paper's arithmetic is right (ERRATA 8); the x component is double counted."""
    for dv, du, dl in PAPER_EQ45.values():
        assert round(eq45(dv, du) * 1e3, 4) == pytest.approx(dl * 1e3, abs=1e-12)


def test_report(arm, stiffness, path):
    for ratio in ("1:1", "2:1"):
        rep = repeatability(arm, LoadCase.from_ratio(ratio), stiffness, path)
        # Eq. 45 applied to the model's own deflection vector exceeds its norm by ~x^2/(2|d|)
        x = abs(rep.fea_deflection[0])
        assert rep.fea_eq45 - rep.fea_norm == pytest.approx(x**2 / (2 * rep.fea_norm), rel=1e-3)
        d = rep.to_dict()  # which figures are fitted (the FEA case at hook_tcp) and which predicted (the tracks)
        assert d["fea_configuration"]["role"] == "fitted" and "paper_eq45_m" in d
        assert {t["role"] for t in d["tracks"].values()} == {"predicted"}
        for tr in rep.tracks:
            # independent: the loaded samples are FK + the deflection computed one by one
            i = len(path.s) // 2
            k = 0 if tr.frame == "hook_tcp" else 1
            d = stiffness.deflection(arm, path.Q[i], rep.load.wrenches())[k, :3]
            np.testing.assert_allclose(
                tr.loaded[i], arm.frame_placement(path.Q[i], tr.frame).translation + d, atol=1e-12
            )
            assert 0 < tr.max_line_distance <= tr.max_deflection + 1e-12
            # triangle inequality: the fitted line is within its largest residual of the samples
            worst_residual = tr.loaded_line.distance(tr.loaded).max()
            assert abs(tr.max_line_distance - tr.deviation_from_target.max()) <= worst_residual + 1e-7
        # the path never reaches the FEA's maximum arm length, so the path deflection is smaller
        assert rep.tracks[0].max_deflection < rep.fea_norm
    other = repeatability(arm, LoadCase.from_ratio("3:1"), stiffness, path)
    assert other.paper_eq45 is None and other.to_dict()["fea_configuration"]["role"] == "predicted"


def test_png_with_compensation(arm, stiffness, path):
    from bushing_pin.load.plots import repeatability_png

    reps = [repeatability(arm, LoadCase.from_ratio(r), stiffness, path) for r in ("1:1", "2:1")]
    comp = {"1:1": np.full((len(path.s), 2), 1e-5), "2:1": np.full((len(path.s), 2), 2e-5)}
    png = repeatability_png(reps, comp, dpi=50)
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000


def test_the_figure_legend_states_the_largest_value_of_its_curve(calibrated, stiffness):
    """Issue 19 item 7: the demo's repeatability.png drew hook_tcp 0.5-4.7 mm and upper_hook 10-12 mm from the axis
    while its legend said 0.866 mm (the Eq. 44 line distance, another quantity). Every "max X mm" of the legend must be
    the largest value of the curve it labels, and the commanded track is on the axis on a calibrated model."""
    import re

    import matplotlib.pyplot as plt

    from bushing_pin.ik.refine import TOLERANCE
    from bushing_pin.load.path import extraction_path
    from bushing_pin.load.plots import repeatability_figure

    path = extraction_path(calibrated, n=21)
    reps = [repeatability(calibrated, LoadCase.from_ratio(r), stiffness, path) for r in ("1:1", "2:1")]
    comp = {"1:1": np.linspace(1e-5, 3e-5, 21)[:, None] * [1.0, 2.0]}
    fig = repeatability_figure(reps, comp)
    try:
        top, bottom = fig.axes[:2]
        checked = set()
        for line in bottom.get_lines():
            m = re.search(r"max (\d+\.\d{3}) mm", line.get_label())
            if m is None:
                continue
            # the label rounds to 0.001 mm: half of that is the tolerance
            assert float(m.group(1)) == pytest.approx(np.max(line.get_ydata()), abs=0.5e-3), line.get_label()
            checked.add(line.get_label().split(" (")[0])
        assert {f"{r} {f} loaded, off the axis" for r in ("1:1", "2:1") for f in ("hook_tcp", "upper_hook")} <= checked
        assert {"1:1 hook_tcp compensated, simulated robot", "2:1 hook_tcp Eq. 44 line distance"} <= checked
        # the drawn distances are the report's, which are the loaded points' distances from the holes' axis lines
        for rep in reps:
            for k, tr in enumerate(rep.tracks):
                axis_line = Line3D(rep.path.targets[0, k], rep.path.bushing.direction, 0.0)
                np.testing.assert_allclose(tr.deviation_from_target, axis_line.distance(tr.loaded), atol=1e-12)
        commanded = [ln for ln in top.get_lines() if ln.get_label().startswith("commanded track")]
        assert len(commanded) == 2
        for line in commanded:  # mm
            assert np.max(np.abs(line.get_ydata())) <= TOLERANCE * 1e3
    finally:
        plt.close(fig)
