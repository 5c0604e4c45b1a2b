"""The fast kernels of a trial against the reference arithmetic they replaced (:mod:`bushing_pin.fastpath`).

Tolerances. One evaluation of the hand-eye's ranges reorders a few floating-point operations on ranges of
0.6 m: the difference is rounding, amplified by the ``sqrt`` of the ray-sphere discriminant near grazing
(``~1e-13`` m at the least cosine kept, 0.4); 1e-11 m leaves a factor 100. The Jacobian's rows of returns
the fit keeps agree to 1e-12 relative (rows of misses have an arbitrary sign in both). A whole trial's hook
errors (~0.2 mm) go through iterative fits stopping at a relative tolerance of 1e-12 and the selections of
returns: measured differences are below 3e-12 m for these seeds; 1e-9 m (1e-5 of the errors) fails on any
change of what is simulated. Rounding can flip a return lying on a selection threshold (|cos i| = 0.4, the
outlier cut): 1 seed in 80 of the benchmark moved a hook by 6e-6 m so, far below the Monte Carlo's sampling
error; the seeds here have no such return.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bushing_pin import fastpath
from bushing_pin.budget import prepare, simulate_commissioning
from bushing_pin.budget.montecarlo import trial
from bushing_pin.calibration.hand_eye.measurement import RangeModel, simulate_artefact_scan
from bushing_pin.scan.profiler import ProfilerSettings
from bushing_pin.scan.sweep import SweepSettings, scanning_configuration, sweep


@pytest.fixture(scope="module")
def prepared(arm):
    return prepare(arm)


@pytest.fixture(scope="module")
def commissioned(prepared):
    return simulate_commissioning(prepared, 1000)


def test_reference_is_scoped():
    assert fastpath.fast()
    with fastpath.reference():
        assert not fastpath.fast()
    assert fastpath.fast()


@pytest.mark.parametrize("seed", [1000, 1001, 1002, 7516, 9344, 9631])
def test_trial_matches_reference(prepared, seed):
    """Whole trials agree to 1e-9 m (rounding through the fits' stopping tolerances).

    Seeds 7516, 9344 and 9631 end the cylinder fit at a minimum flat to rounding, where whether a trial step's
    cost comes out a hair lower depends on the summation order: they failed in the compiled arithmetic (100
    iterations without a stop) before the "settled" stop (:data:`bushing_pin.scan.cylinder_lm.SETTLED`).
    """
    fast = trial(prepared, seed)
    ref = trial(prepared, seed, reference=True)
    assert fast.shape == ref.shape
    np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-9)


def test_range_model_matches_reference(commissioned):
    c, _ = commissioned
    scan, prior = c.artefact_scan, c.prior
    rng = np.random.default_rng(7)
    x = np.concatenate([rng.normal(size=6) * 2e-3, rng.normal(size=3) * 1e-4])
    rows = np.arange(len(scan.ranges))
    fast = RangeModel.of(c.model, scan, rows, prior)
    with fastpath.reference():
        ref = RangeModel.of(c.model, scan, rows, prior)
        t0, cos0, J0 = ref.ranges(x), ref.cosines(x), ref.jacobian(x)
    t1, cos1, J1 = fast.ranges(x), fast.cosines(x), fast.jacobian(x)
    np.testing.assert_allclose(t1, t0, rtol=0, atol=1e-11)
    np.testing.assert_allclose(cos1, cos0, rtol=0, atol=1e-10)
    kept = cos0 >= 0.4
    assert kept.sum() > 1000
    np.testing.assert_allclose(J1[kept], J0[kept], rtol=0, atol=1e-12 * np.abs(J0[kept]).max())
    # a subset slices the fast path's arrays: the same answer as a model built on those returns
    half = rows[::2]
    with fastpath.reference():
        sub0 = RangeModel.of(c.model, scan, half, prior).jacobian(x)
    np.testing.assert_allclose(
        fast.subset(half).jacobian(x)[kept[half]], sub0[kept[half]], rtol=0, atol=1e-12 * np.abs(J0).max()
    )


@pytest.mark.parametrize("dropout", [0.0, 0.2])
def test_artefact_scan_matches_reference(prepared, commissioned, dropout):
    _, truth = commissioned
    settings = ProfilerSettings.paper(sigma=5e-4, dropout=dropout)
    args = (truth.robot, prepared.settings.sphere, "lower_scanner", prepared.Q_artefact, prepared.station, settings)
    fast = simulate_artefact_scan(*args, 3)
    with fastpath.reference():
        ref = simulate_artefact_scan(*args, 3)
    np.testing.assert_array_equal(fast.profile, ref.profile)  # the same returns: the same draws, the same window
    np.testing.assert_array_equal(fast.rays, ref.rays)
    np.testing.assert_allclose(fast.ranges, ref.ranges, rtol=0, atol=1e-11)


@pytest.mark.parametrize(("sigma", "dropout", "exponent"), [(5e-4, 0.0, 0.0), (5e-4, 0.05, 1.0), (0.0, 0.0, 0.0)])
def test_bushing_sweep_matches_reference(arm, commissioned, sigma, dropout, exponent):
    """Every profile cast at once: the same returns (draws, window, surface), points to rounding."""
    _, truth = commissioned
    settings = ProfilerSettings.paper(sigma=sigma, dropout=dropout, incidence_exponent=exponent)
    bushing = truth.scene.bushing
    q0 = scanning_configuration(arm, bushing, SweepSettings())
    fast = sweep(arm, bushing, q0, settings, SweepSettings(), 11, truth=truth.robot)
    with fastpath.reference():
        ref = sweep(arm, bushing, q0, settings, SweepSettings(), 11, truth=truth.robot)
    assert fast.effective.sum() >= 10
    for name in ("profile", "ray_index", "surface", "hits", "effective"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(ref, name), err_msg=name)
    np.testing.assert_array_equal(fast.poses, ref.poses)
    # ranges ~0.5 m through a few products and one sqrt: rounding is ~1e-15 m; 1e-12 fails on any change
    for name in ("points", "true_points", "directions"):
        np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), rtol=0, atol=1e-12, err_msg=name)


@pytest.mark.parametrize(("dropout", "exponent"), [(0.0, 0.0), (0.05, 1.0)])
def test_cylinder_fit_matches_reference(arm, commissioned, dropout, exponent):
    """The fused cylinder kernel: the same inliers, the same verdict, the cylinder to rounding.

    The fit stops at a relative gradient of 1e-8 from the same start and the same iterates (rounding apart):
    measured differences are ~1e-16 m; 1e-12 m of a 0.1 m bushing fails on any change of the estimator.
    """
    from bushing_pin.scan.cylinder import fit_cylinder

    _, truth = commissioned
    settings = ProfilerSettings.paper(sigma=5e-4, dropout=dropout, incidence_exponent=exponent)
    bushing = truth.scene.bushing
    q0 = scanning_configuration(arm, bushing, SweepSettings())
    scan = sweep(arm, bushing, q0, settings, SweepSettings(), 5, truth=truth.robot)
    kw = {"directions": scan.directions, "incidence_exponent": exponent, "axis_hint": bushing.direction}
    fast = fit_cylinder(scan.points, noise=settings.sigma, **kw)
    with fastpath.reference():
        ref = fit_cylinder(scan.points, noise=settings.sigma, **kw)
    np.testing.assert_array_equal(fast.inliers, ref.inliers)
    assert (fast.residual, fast.stop_reason) == (ref.residual, ref.stop_reason)
    assert [c.passed for c in fast.verdict.checks] == [c.passed for c in ref.verdict.checks]
    for name in ("point", "direction", "radius"):
        np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), rtol=0, atol=1e-12, err_msg=name)


@pytest.mark.parametrize("measurement", ["position", "pose"])
def test_chain_prediction_matches_reference(prepared, measurement):
    """Markers and Jacobians from rotations and origins: the reference's to rounding (~1e-16 of metres)."""
    chain = prepared.chain
    layout = chain.layout(measurement)
    rng = np.random.default_rng(11)
    x = rng.normal(size=layout.size) * 1e-2  # centimetres and 10 mrad: far from nominal
    Q = chain.random_configurations(rng, 40)
    fast = chain.predict(x, Q, layout)
    with fastpath.reference():
        ref = chain.predict(x, Q, layout)
    for name in ("R", "p", "J_point", "J_rot"):
        a, b = getattr(fast, name), getattr(ref, name)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-13 * max(np.abs(b).max(), 1.0), err_msg=name)
    assert np.abs(ref.J_point).max() > 1.0  # the comparison sees the Jacobian's full size


def test_identification_matches_reference(prepared):
    """The normal-equation Levenberg-Marquardt reaches MINPACK's minimum (its stopping error ~1e-10)."""
    from bushing_pin.calibration.identification import identify, measure, true_robot

    s = prepared.settings
    robot = true_robot(prepared.chain, s.spreads, 5)
    campaign = measure(prepared.chain, robot, prepared.Q_train, "position", s.noise, np.random.default_rng(5))
    fast = identify(prepared.chain, campaign, s.noise)
    with fastpath.reference():
        ref = identify(prepared.chain, campaign, s.noise)
    assert fast.estimated == ref.estimated and fast.convergence.success and ref.convergence.success
    # MINPACK stops at a relative cost decrease of 1e-12: parameters to ~1e-10 (m, rad) of the minimum
    np.testing.assert_allclose(fast.x, ref.x, rtol=0, atol=1e-8)
    assert abs(fast.convergence.cost_final - ref.convergence.cost_final) <= 1e-10 * ref.convergence.cost_final
    np.testing.assert_allclose(fast.std_errors, ref.std_errors, rtol=1e-6)


def test_hand_eye_normal_equations_match_the_stacked_rows(commissioned):
    """Per-profile ``J_k^T J_k`` and ``J_k^T f_k`` without the rows: the stacked reference's to rounding.

    A planar fan (the 4-row sums) and the same returns shuffled with rays tilted out of the plane (the 5-row
    sums, the profiles unsorted); the normal matrix is built from 9-column rows of ~1e3 (whitened ~1e6), its
    rounding is ~1e-15 relative: 1e-12 fails on any wrong term.
    """
    c, _ = commissioned
    scan, prior = c.artefact_scan, c.prior
    rng = np.random.default_rng(8)
    x = np.concatenate([rng.normal(size=6) * 2e-3, rng.normal(size=3) * 1e-4])
    rows = np.arange(len(scan.ranges))
    planar = RangeModel.of(c.model, scan, rows, prior)
    keep = planar.cosines(x) >= 0.4
    R, p = planar.R, planar.p
    order = rng.permutation(np.flatnonzero(keep))
    tilted = scan.rays[order] + rng.normal(size=(len(order), 3)) * 1e-2
    tilted /= np.linalg.norm(tilted, axis=1, keepdims=True)
    shuffled = RangeModel(R, p, tilted, prior, scan.profile[order])
    # the returns that still hit (a miss's row has an arbitrary sign in either arithmetic: J^T f is not defined)
    for model, in_order in ((planar.subset(keep), True), (shuffled.subset(shuffled.cosines(x) >= 0.4), False)):
        assert model.kernel is not None and model.kernel.sorted == in_order
        f = rng.normal(size=len(model.profile))
        profiles, H, g = model.normal(x, f)
        with fastpath.reference():
            J = model.jacobian(x)
        assert np.array_equal(profiles, np.unique(model.profile))
        scale = np.abs(J.T @ J).max()
        for i, k in enumerate(profiles):
            Jk = J[model.profile == k]
            np.testing.assert_allclose(H[i], Jk.T @ Jk, rtol=0, atol=1e-12 * scale)
            np.testing.assert_allclose(g[i], Jk.T @ f[model.profile == k], rtol=0, atol=1e-12 * np.sqrt(scale * len(f)))


def test_hand_eye_fit_matches_reference(commissioned):
    """The hand-eye on normal equations against the stacked rows: the same returns, checks and placement.

    The two run the same Levenberg-Marquardt iterations to rounding; its stopping rule (relative cost change
    1e-12) leaves the placement ~1e-10 m from the minimum along the flattest direction (measured: <= 3e-10 m
    over 12 trials): 1e-9 m and 1e-9 rad. The covariance and the leave-one-out spread agree to 1e-6 relative.
    """
    from bushing_pin.calibration.hand_eye.joints import HandEyeOptions, fit_scanner

    c, _ = commissioned
    he = c.hand_eye
    options = HandEyeOptions(sigma=he.options.sigma)
    fast = fit_scanner(c.model, c.artefact_scan, c.prior, options, origin_prior=he.origin_prior)
    with fastpath.reference():
        ref = fit_scanner(c.model, c.artefact_scan, c.prior, options, origin_prior=he.origin_prior)
    np.testing.assert_array_equal(fast.kept, ref.kept)
    assert (fast.n_grazing, fast.n_outliers, fast.rounds) == (ref.n_grazing, ref.n_outliers, ref.rounds)
    assert [ch.passed for ch in fast.verdict.checks] == [ch.passed for ch in ref.verdict.checks]
    np.testing.assert_allclose(fast.placement, ref.placement, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast.covariance, ref.covariance, rtol=1e-6, atol=1e-6 * np.abs(ref.covariance).max())
    np.testing.assert_allclose(fast.loo_std_errors, ref.loo_std_errors, rtol=1e-6)
    np.testing.assert_allclose(fast.identifiability.std, ref.identifiability.std, rtol=1e-6)
    np.testing.assert_allclose(fast.profile_rms, ref.profile_rms, rtol=1e-6)


def test_true_stiffness_newton_matches_the_least_squares(prepared):
    """The world's stiffness by Newton's method against the reference's ``least_squares`` from the same start.

    Reachable figures (1 % draws, as the trials'): Newton reaches the root to rounding (relative figure errors
    ~1e-16), the reference stops at its gradient tolerance (figure errors up to ~1e-10): the multipliers then
    differ along the fit's flattest direction (condition number ~150, measured <= 7e-8 relative over 3000
    draws; 1e-6), the figures (~1 mm, ~0.05 mm) by the reference's stopping error (measured 1.2e-13 m; 1e-12 m,
    a thousandth of what a trial is compared to). An unreachable draw (Monte Carlo
    trial 1206's) has no root: the Newton iteration gives up and the reference solver answers, bit for bit.
    """
    import dataclasses

    from bushing_pin.budget.commissioning import fea_newton, fea_targets, true_stiffness
    from bushing_pin.load.fit import hook_figures
    from bushing_pin.load.loadcase import LoadCase

    def figures(model):
        return np.concatenate(
            [hook_figures(model, prepared.nominal, prepared.fea.q, LoadCase.from_ratio(r))[0] for r in ("1:1", "2:1")]
        )

    rng = np.random.default_rng(17)
    for err in rng.normal(size=(25, 4)) * prepared.settings.fea_uncertainty:
        fast = true_stiffness(prepared, err)
        with fastpath.reference():
            ref = true_stiffness(prepared, err)
        goal = np.array([v for r in ("1:1", "2:1") for v in fea_targets(err)[r]])
        np.testing.assert_allclose(figures(fast), goal, rtol=1e-12, atol=0)  # the root, to rounding
        np.testing.assert_allclose(figures(ref), goal, rtol=1e-8, atol=0)  # the reference's stopping error
        np.testing.assert_allclose(fast.theta, ref.theta, rtol=1e-6, atol=0)
        np.testing.assert_allclose(figures(fast), figures(ref), rtol=0, atol=1e-12)  # m: 1e-3 of the trial's 1e-9
    far = np.random.default_rng([1206, 1]).normal(size=4) * prepared.settings.fea_uncertainty
    targets = fea_targets(far)
    problem = dataclasses.replace(prepared.fea_equations, goal=np.array([v for r in targets for v in targets[r]]))
    assert fea_newton(problem, prepared.fea_start) is None
    with fastpath.reference():
        ref = true_stiffness(prepared, far)
    assert np.array_equal(true_stiffness(prepared, far).theta, ref.theta)


@settings(max_examples=50, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    damping=st.floats(1e-6, 1e3),
)
def test_hand_eye_predicted_decrease_is_exact_on_a_linear_problem(seed, damping):
    """The damped step's predicted cost decrease is the actual one when the residuals are linear in ``x``.

    ``f(s) = f0 + J s``: the cost drop of ``s = -(A + D)^-1 g`` is ``-(2 g^T s + s^T A s)`` exactly, what
    :func:`_predicted` gives from ``A`` and ``D`` alone; rounding of ``|f|^2 ~ 1e2`` is ~1e-13.
    """
    from bushing_pin.calibration.hand_eye.solve import _predicted

    rng = np.random.default_rng(seed)
    J, f0 = rng.normal(size=(40, 9)), rng.normal(size=40)
    A, g = J.T @ J, J.T @ f0
    D = damping * np.diag(A)
    step = -np.linalg.solve(A + np.diag(D), g)
    actual = f0 @ f0 - (f0 + J @ step) @ (f0 + J @ step)
    assert _predicted(step, A, D) == pytest.approx(actual, rel=1e-9, abs=1e-11 * (f0 @ f0))


def test_hand_eye_stops_without_crawling(prepared):
    """Commissionings whose last hand-eye solve crawls in the reference (flat cost, 15-25 evaluations).

    The fast path's stopping tests (:mod:`bushing_pin.calibration.hand_eye.solve`) end on the step whose
    predicted and actual changes are below 1e-12 of the cost; the reference schedule's steps after it move
    the placement by less than its stopping tolerance: the same returns, checks and placement to 1e-9 m
    (measured <= 3e-11 m), the final solve in at most half the reference's evaluations (measured 4 of 18-24).
    Which seeds crawl moves with the last bits of the identification before it, so the test takes candidates
    (seeds that crawled when it was written) and needs at least two of them to crawl.
    """
    from bushing_pin.calibration.hand_eye.joints import HandEyeOptions, fit_scanner

    crawled = 0
    for seed in (1, 7, 9, 20, 37):
        c, _ = simulate_commissioning(prepared, seed)
        he = c.hand_eye
        options = HandEyeOptions(sigma=he.options.sigma)
        with fastpath.reference():
            ref = fit_scanner(c.model, c.artefact_scan, c.prior, options, origin_prior=he.origin_prior)
        if ref.nfev < 15:  # not the case this is about: the reference does not crawl here
            continue
        crawled += 1
        fast = fit_scanner(c.model, c.artefact_scan, c.prior, options, origin_prior=he.origin_prior)
        assert fast.nfev <= ref.nfev // 2, seed
        np.testing.assert_array_equal(fast.kept, ref.kept)
        assert (fast.n_grazing, fast.n_outliers, fast.rounds) == (ref.n_grazing, ref.n_outliers, ref.rounds)
        assert [ch.passed for ch in fast.verdict.checks] == [ch.passed for ch in ref.verdict.checks]
        np.testing.assert_allclose(fast.placement, ref.placement, rtol=0, atol=1e-9)
    assert crawled >= 2, f"only {crawled} of the candidate seeds crawl in the reference: pick new ones"


def test_stalled_exact_range_phase_gives_the_budget_answer(prepared, monkeypatch):
    """The exact range phase gives up when it stalls, with the answer of spending its whole budget.

    Grazing rays clamp the range Jacobian at ``MIN_COS``: the exact cost reaches its minimum to rounding in a
    few steps, then its relative gradient (3e-8 .. 4e-4 on these scans) cannot fall to 1e-8 in any number of
    iterations, and the fit solves the first-order form from the same start. Giving up after ``STALL`` flat
    steps must leave that answer as it was (bit for bit: the first-order solve does not see the exact phase's
    iterates), in fewer iterations. Seeds whose scans stall (about 1 in 7 does).
    """
    import bushing_pin.scan.cylinder as cylinder

    sigma = prepared.settings.profiler_sigma
    stalled = 0
    for seed in (29, 39, 44, 55):
        loc = simulate_commissioning(prepared, seed)[0].localisation
        kw = {
            "directions": loc.scan.directions,
            "reference_direction": loc.fitted.direction,
            "axis_hint": loc.fitted.direction,
            "noise": sigma,
        }
        fit = cylinder.fit_cylinder(loc.points, **kw)
        with monkeypatch.context() as m:
            m.setattr(cylinder, "STALL", 10**6)  # never: the exact phase spends its budget
            budget = cylinder.fit_cylinder(loc.points, **kw)
        assert (fit.residual, fit.stop_reason) == (budget.residual, budget.stop_reason)
        np.testing.assert_array_equal(fit.inliers, budget.inliers)
        for name in ("point", "direction", "covariance"):
            np.testing.assert_array_equal(getattr(fit, name), getattr(budget, name), err_msg=name)
        assert fit.radius == budget.radius
        if fit.iterations < budget.iterations:  # it stalled: the first-order form, 20 iterations fewer or more
            stalled += 1
            assert fit.residual == "range, first order" and fit.iterations <= budget.iterations - 20
        else:  # a relative gradient below COST_GTOL (44: 3.5e-8) is no proof of a clamped Jacobian: the budget runs
            assert fit.iterations == budget.iterations
    assert stalled >= 2


def test_take_profiles_incidence_from_the_roots() -> None:
    """The batched cast's incidence cosines (from the quadratic's roots) equal the per-profile normals' to rounding."""
    from bushing_pin.model import Manipulator
    from bushing_pin.scan.profiler import take_profile, take_profiles
    from bushing_pin.scene import Bushing

    arm, bushing = Manipulator.from_urdf(), Bushing()
    sweep_settings = SweepSettings()
    Q = _sweep_joints(arm, bushing, sweep_settings)
    placements = [arm.frame_placement(q, sweep_settings.scanner) for q in Q]
    R = np.array([m.rotation for m in placements])
    o = np.array([m.translation for m in placements])
    prof_settings = ProfilerSettings.paper(sigma=2e-4, incidence_exponent=1.0)
    _, batch, hits = take_profiles(R, o, bushing, prof_settings, np.random.default_rng(5))
    gen = np.random.default_rng(5)
    one = [take_profile(R[k], o[k], bushing, prof_settings, gen) for k in range(len(R))]
    assert hits.tolist() == [len(p.points) for p in one]
    assert 0.0 < len(batch.points) == sum(hits)
    np.testing.assert_allclose(batch.cos_incidence, np.concatenate([p.cos_incidence for p in one]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(batch.ranges, np.concatenate([p.ranges for p in one]), rtol=0, atol=1e-12)


def _sweep_joints(arm, bushing, sweep_settings):
    """The paper's sweep joints on ``arm`` (``(n_profiles, nq)``)."""
    from bushing_pin.scan.sweep import sweep_configurations

    return sweep_configurations(arm, scanning_configuration(arm, bushing, sweep_settings), sweep_settings)


@given(labels=st.lists(st.integers(0, 40), min_size=1, max_size=200), ordered=st.booleans())
def test_ranks_of_profiles_equal_unique_inverse(labels: list[int], ordered: bool) -> None:
    """The group check's profile ranks equal ``np.unique``'s inverse, ascending labels or not."""
    from bushing_pin.scan.cylinder_checks import _ranks

    x = np.array(sorted(labels) if ordered else labels)
    np.testing.assert_array_equal(_ranks(x), np.unique(x, return_inverse=True)[1].reshape(-1))


@settings(max_examples=30, deadline=None)
@given(
    u=st.lists(st.floats(0.0, 1.0), min_size=7, max_size=7), w=st.lists(st.floats(-1e5, 1e5), min_size=12, max_size=12)
)
def test_compliance_geometry_and_sag_match_reference(prepared, u, w) -> None:
    """The virtual joints' Jacobians built at once, and the sag without the (12, 12) matrix, against the loops.

    The same products and sums in another order (one Jacobian pass for both hooks, the segments' frames
    together, ``J (c J^T w)`` for ``(J c J^T) w``): rounding, ~1e-16 relative; 1e-12 relative leaves 1e4.
    """
    from tests.load.test_compliance_jit import assert_compliance_matches_reference

    arm, stiff = prepared.nominal, prepared.stiffness  # the FEA-matched stiffness the trial uses
    q = arm.lower + np.asarray(u) * (arm.upper - arm.lower)
    assert_compliance_matches_reference(arm, stiff, q, np.asarray(w).reshape(2, 6))


def test_compliance_geometry_refuses_a_negative_boom_like_the_reference(prepared) -> None:
    """A boom overhang below zero (outside the limits: ``q`` is not checked against them) is refused on both paths."""
    from bushing_pin.errors import InvalidParameter
    from bushing_pin.load.stiffness import compliance_geometry

    arm = prepared.nominal
    q = arm.neutral().copy()
    q[arm.joint_index("boom_translation")] = -0.5
    with pytest.raises(InvalidParameter, match="inner_cylinder has negative length"):
        compliance_geometry(arm, q)
    with fastpath.reference(), pytest.raises(InvalidParameter, match="inner_cylinder has negative length"):
        compliance_geometry(arm, q)


def test_origin_prior_matches_reference(commissioned) -> None:
    """The origin's prior from the campaign (the scanner's axes first, one contraction) against the per-profile sum.

    The same sum in another order: rounding of a ``(3, 3)`` covariance, ~1e-16 relative; 1e-12.
    """
    from bushing_pin.budget.commissioning import SCANNER
    from bushing_pin.calibration.hand_eye.origin import from_calibration

    c, _ = commissioned
    Q = c.prepared.Q_artefact
    fast = from_calibration(c.prepared.chain, c.calibration, c.model, Q, SCANNER).covariance
    with fastpath.reference():
        ref = from_calibration(c.prepared.chain, c.calibration, c.model, Q, SCANNER).covariance
    np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    assert np.linalg.eigvalsh(ref).min() > 0


@pytest.mark.parametrize("measurement", ["position", "pose", "distance"])
def test_point_jacobian_is_the_predictions(prepared, measurement) -> None:
    """The points-only Jacobian (no rotation Jacobian) is ``predict``'s, bit for bit, and the reference's path."""
    chain = prepared.chain
    layout = chain.layout(measurement)
    rng = np.random.default_rng(12)
    x = rng.normal(size=layout.size) * 1e-2
    Q = chain.random_configurations(rng, 20)
    p, J_point = chain.point_jacobian(x, Q, layout)
    full = chain.predict(x, Q, layout)
    assert np.array_equal(p, full.p) and np.array_equal(J_point, full.J_point)
    with fastpath.reference():
        p_ref, J_ref = chain.point_jacobian(x, Q, layout)
    np.testing.assert_allclose(J_point, J_ref, rtol=0, atol=1e-13 * max(np.abs(J_ref).max(), 1.0))
    np.testing.assert_allclose(p, p_ref, rtol=0, atol=1e-13)


def test_position_residuals_in_any_observation_order(prepared) -> None:
    """The in-order views and the indexed copies give the same rows: a shuffled campaign permutes them exactly."""
    from bushing_pin.calibration.identification import measure, true_robot
    from bushing_pin.calibration.identification.residuals import residuals

    s = prepared.settings
    chain = prepared.chain
    robot = true_robot(chain, s.spreads, 6)
    campaign = measure(chain, robot, prepared.Q_train, "position", s.noise, np.random.default_rng(6))
    layout = chain.layout("position")
    x = np.random.default_rng(7).normal(size=layout.size) * 1e-3
    r, J = residuals(chain, layout, x, campaign, s.noise)
    order = np.random.default_rng(8).permutation(campaign.n_measurements)
    r_s, J_s = residuals(chain, layout, x, campaign.subset(order), s.noise)
    rows = (3 * order[:, None] + np.arange(3)).reshape(-1)
    assert np.array_equal(r_s, r[rows]) and np.array_equal(J_s, J[rows])
    with fastpath.reference():
        r_ref, J_ref = residuals(chain, layout, x, campaign, s.noise)
    np.testing.assert_allclose(r, r_ref, rtol=0, atol=1e-9)  # unitless (sigma): 1e-9 sigma, rounding is ~1e-12
    np.testing.assert_allclose(J, J_ref, rtol=0, atol=1e-12 * np.abs(J_ref).max())


def test_unexcited_verdicts_are_remembered_per_base(prepared) -> None:
    """The structural regressor's verdicts, cached per base set, are those computed afresh on a writable copy."""
    from bushing_pin.calibration.identification.identify import _structural
    from bushing_pin.calibration.identification.regressor import identifiability
    from bushing_pin.calibration.identification.result import FitOptions

    s = prepared.settings
    chain = prepared.chain
    layout = chain.layout("position")
    cand = FitOptions().candidates(layout)
    J_rich, _ = _structural(chain, layout, s.noise, cand)
    J = J_rich[:18]  # two configurations of three markers: 16 of 27 combinations, the others unexcited
    cached = [identifiability(J, layout, candidates=cand, J_structural=J_rich) for _ in range(2)]
    fresh = identifiability(J, layout, candidates=cand, J_structural=J_rich.copy())
    assert cached[0] == cached[1] == fresh
    assert sum(d.reason == "not excited by these poses" for d in fresh.dependencies) > 0
