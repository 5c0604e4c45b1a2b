"""Virtual-joint stiffness: symmetry, linearity, Jacobians vs finite differences, a stepped-cantilever closed form."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bushing_pin.errors import InvalidParameter, UnknownName
from bushing_pin.load.beam import STEEL45_E, Section
from bushing_pin.load.fit import MATCH_GROUPS, PAPER_FEA, _group_masks, fea_configuration, hook_figures, match_to_fea
from bushing_pin.load.loadcase import HOOK_FRAMES, LoadCase
from bushing_pin.load.stiffness import SEGMENTS, StiffnessModel, compliance_geometry

unit = st.floats(0.0, 1.0)


def _q(arm, u):
    return arm.lower + np.asarray(u) * (arm.upper - arm.lower)


@settings(max_examples=25)
@given(st.lists(unit, min_size=7, max_size=7))
def test_cartesian_compliance_symmetric_psd(arm, stiffness, u):
    C = stiffness.cartesian_compliance(compliance_geometry(arm, _q(arm, u)))
    np.testing.assert_allclose(C, C.T, atol=1e-12 * np.abs(C).max())
    assert np.linalg.eigvalsh(C / np.abs(C).max()).min() > -1e-12


@settings(max_examples=25)
@given(
    st.lists(unit, min_size=7, max_size=7),
    st.floats(-3, 3),
    st.floats(-3, 3),
    st.lists(st.floats(-1e4, 1e4), min_size=12, max_size=12),
)
def test_linear_in_the_load(arm, stiffness, u, a, b, w):
    q = _q(arm, u)
    W1 = LoadCase.from_ratio("2:1").wrenches()
    W2 = np.array(w).reshape(2, 6)
    lhs = stiffness.deflection(arm, q, a * W1 + b * W2)
    rhs = a * stiffness.deflection(arm, q, W1) + b * stiffness.deflection(arm, q, W2)
    np.testing.assert_allclose(lhs, rhs, atol=1e-12 + 1e-9 * np.abs(rhs).max())


@settings(max_examples=20)
@given(st.lists(unit, min_size=7, max_size=7), st.lists(unit, min_size=3, max_size=3))
def test_chassis_translation_changes_nothing(arm, stiffness, u, v):
    q1 = _q(arm, u)
    q2 = q1.copy()
    q2[:3] = _q(arm, [*v, 0, 0, 0, 0])[:3]
    W = LoadCase().wrenches()
    np.testing.assert_allclose(stiffness.deflection(arm, q1, W), stiffness.deflection(arm, q2, W), atol=1e-15)


def test_joint_part_against_finite_differences(arm, rng):
    """Joint compliance only: delta = J C J^T F equals FK(q + C J^T F) - FK(q) to first order."""
    names = tuple(f"joint:{j}" for j in arm.joint_names)
    theta = np.zeros(31)
    theta[:7] = rng.uniform(1e-9, 1e-8, 7)
    base = StiffnessModel.from_sections(arm)
    model = base.with_theta(theta)
    assert model.names[:7] == names
    W = LoadCase.from_ratio("2:1").wrenches()
    for q in arm.random_configuration(rng, 5):
        geo = compliance_geometry(arm, q)
        tau = geo.joint_jacobian.T @ W.reshape(12)
        dq = theta[:7] * tau
        eps = 1e-3
        for k, frame in enumerate(HOOK_FRAMES):
            p0 = arm.frame_placement(q, frame).translation
            p1 = arm.frame_placement(q + eps * dq, frame).translation
            p_1 = arm.frame_placement(q - eps * dq, frame).translation
            fd = (p1 - p_1) / (2 * eps)
            np.testing.assert_allclose(model.deflection(arm, q, W)[k, :3], fd, atol=1e-12)
            assert np.all(np.isfinite(p0))


def test_segment_jacobian_against_a_rigid_perturbation(arm, rng):
    """Perturb each segment-tip spring by a small twist in its axes and move the hooks as rigid bodies."""
    for q in arm.random_configuration(rng, 3):
        geo = compliance_geometry(arm, q)
        pts = [arm.frame_placement(q, f).translation for f in HOOK_FRAMES]
        for e, name in enumerate(SEGMENTS):
            R, tip = geo.segment_axes[e], geo.segment_tips[e]
            for j in range(6):
                xi = np.zeros(6)
                xi[j] = 1e-6
                Rm = pin.exp3(R @ xi[3:])
                for k, frame in enumerate(HOOK_FRAMES):
                    moved = tip + R @ xi[:3] + Rm @ (pts[k] - tip)
                    carried = frame != "upper_hook" or name != "hook_boom"
                    expect = (moved - pts[k]) / 1e-6 if carried else np.zeros(3)
                    np.testing.assert_allclose(geo.segment_jacobians[e][6 * k : 6 * k + 3, j], expect, atol=1e-5)


def test_stepped_cantilever_closed_form(arm):
    """Boom horizontal along +y, only main-boom bending in the vertical plane, 1 kN on the upper hook.

    Two-segment cantilever (luffing boom l1, EI1; inner cylinder overhang l2, EI2), force F at the tip:
    d = F l1^3/(3 EI1) + F l2 l1^2/(2 EI1) + (F l1^2/(2 EI1) + F l2 l1/EI1) l2 + F l2^3/(3 EI2).
    """
    base = StiffnessModel.from_sections(arm)
    theta = np.zeros_like(base.theta)
    for seg in ("luffing_boom", "inner_cylinder"):
        theta[base.names.index(f"{seg}:bend_w")] = base.theta[base.names.index(f"{seg}:bend_w")]
    model = base.with_theta(theta)
    q = np.zeros(7)
    q[5] = 1.3
    W = np.zeros((2, 6))
    F = 1000.0
    W[1, 2] = -F
    d = model.deflection(arm, q, W)
    dims = arm.dimensions()
    l1, l2 = dims.d6, q[5]
    EI1 = STEEL45_E * base.sections["luffing_boom"].i_w
    EI2 = STEEL45_E * base.sections["inner_cylinder"].i_w
    expect = (
        F * l1**3 / (3 * EI1)
        + F * l2 * l1**2 / (2 * EI1)
        + (F * l1**2 / (2 * EI1) + F * l2 * l1 / EI1) * l2
        + F * l2**3 / (3 * EI2)
    )
    assert -d[1, 2] == pytest.approx(expect, rel=1e-12)
    np.testing.assert_allclose(d[1, :2], 0.0, atol=1e-15)
    assert -d[0, 2] < -d[1, 2]  # the lower hook is nearer the luffing axis


def test_contributions_and_regressor_add_up(arm, stiffness, rng):
    q = arm.random_configuration(rng)
    W = LoadCase.from_ratio("1:2").wrenches()
    geo = compliance_geometry(arm, q)
    total = stiffness.deflection(arm, q, W)
    np.testing.assert_allclose(sum(stiffness.contributions(geo, W).values()), total, atol=1e-15)
    np.testing.assert_allclose((stiffness.regressor(geo, W) @ stiffness.theta).reshape(2, 6), total, atol=1e-15)


def test_fea_match_meets_its_targets(arm, fea_match):
    """The solver converges: the fitted figures equal the paper's (not evidence: 4 multipliers, 4 numbers).

    Checked with FK-independent figures: the deflection recomputed from the regressor of the
    compliance geometry, not the fit's own bookkeeping.
    """
    q = fea_configuration(arm)
    geo = compliance_geometry(arm, q)
    for ratio, (total, x) in PAPER_FEA.items():
        d = (fea_match.model.regressor(geo, LoadCase.from_ratio(ratio).wrenches()) @ fea_match.model.theta)[:3]
        assert np.linalg.norm(d) == pytest.approx(total, rel=1e-9)
        assert abs(d[0]) == pytest.approx(x, rel=1e-9)
        assert hook_figures(fea_match.model, arm, q, LoadCase.from_ratio(ratio))[0] == pytest.approx(
            [total, x], rel=1e-9
        )
    figures = fea_match.to_dict()["figures"]
    assert {f["role"] for f in figures if f["frame"] == "hook_tcp"} == {"fitted"}
    assert {f["role"] for f in figures if f["frame"] == "upper_hook"} == {"predicted"}


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fea_match_recovers_known_multipliers(arm, seed):
    """A truth the fit does not see: multipliers drawn at random (a factor 0.2-5 each), their FEA figures
    computed from the compliance geometry, then fitted from the usual grid of starts: recovered to 1e-7.

    The problem is square and (with these figures) well posed, so the fit is unique; this is what makes
    the paper's 4 numbers determine the 4 multipliers at all (how well: tests/load/test_sensitivity.py).
    """
    base = StiffnessModel.from_sections(arm)
    q = fea_configuration(arm)
    truth = np.exp(np.random.default_rng(seed).uniform(np.log(0.2), np.log(5.0), 4))
    masks = _group_masks(base.names)
    theta = base.theta * ~masks.any(axis=0) + truth @ (masks * base.theta)
    model = base.with_theta(theta)
    targets = {r: tuple(hook_figures(model, arm, q, LoadCase.from_ratio(r))[0]) for r in PAPER_FEA}
    fit = match_to_fea(arm, base, targets=targets)
    np.testing.assert_allclose([fit.scales[g] for g in MATCH_GROUPS], truth, rtol=1e-7)


def test_fea_configuration_holds_the_boom_along_the_axis(arm):
    from bushing_pin.scene import Bushing

    q = fea_configuration(arm)
    R = arm.frame_placement(q, "hook_tcp").rotation
    np.testing.assert_allclose(R[:, 1], Bushing().direction, atol=1e-12)
    assert q[arm.joint_index("boom_translation")] == arm.upper[arm.joint_index("boom_translation")]
    spacing = np.linalg.norm(
        arm.frame_placement(q, "upper_hook").translation - arm.frame_placement(q, "hook_tcp").translation
    )
    assert spacing == pytest.approx(Bushing().hook_spacing)


def test_bad_inputs(arm, stiffness):
    with pytest.raises(InvalidParameter):
        stiffness.deflection(arm, np.zeros(7), np.zeros((2, 3)))
    with pytest.raises(UnknownName):
        StiffnessModel.from_sections(arm, {"tail_boom": Section.box(0.2, 0.2, 0.01)})
    with pytest.raises(InvalidParameter):
        StiffnessModel.from_sections(arm, joint_stiffness={"luffing": 0.0})
    with pytest.raises(InvalidParameter):
        stiffness.with_theta(-stiffness.theta)


def test_joint_jacobian_matches_the_poe_model(arm, rng):
    """The Pinocchio LOCAL_WORLD_ALIGNED joint columns equal the POE space Jacobian shifted to the hook."""
    from bushing_pin.poe import ScrewModel, hat

    for frame_k, frame in enumerate(HOOK_FRAMES):
        sm = ScrewModel.from_pinocchio(arm.model, frame)
        for q in arm.random_configuration(rng, 3):
            Js = sm.space_jacobian(q)
            p = sm.fk(q)[:3, 3]
            J_lwa = np.vstack([Js[:3] - hat(p) @ Js[3:], Js[3:]])
            geo = compliance_geometry(arm, q)
            np.testing.assert_allclose(geo.joint_jacobian[6 * frame_k : 6 * frame_k + 6], J_lwa, atol=1e-12)


@settings(max_examples=25)
@given(st.lists(unit, min_size=7, max_size=7), st.lists(st.floats(-1e5, 1e5), min_size=12, max_size=12))
def test_compliance_times_is_the_basis_sum_applied(arm, stiffness, u, w):
    """``compliance_times`` (no ``(12, 12)`` matrix) equals ``sum_k theta_k basis[k] @ w`` (to rounding, 1e-12)."""
    geo = compliance_geometry(arm, _q(arm, u))
    wrench = np.asarray(w)
    expected = stiffness.cartesian_compliance_from_basis(geo) @ wrench
    got = stiffness.compliance_times(geo, wrench)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12 * max(np.abs(expected).max(), 1e-300))
