"""Conditioning of the FEA match and the sensitivity of its predictions (load/sensitivity.py)."""

from __future__ import annotations

import numpy as np
import pytest

from bushing_pin.errors import InvalidParameter
from bushing_pin.load.fit import MATCH_GROUPS, fea_problem
from bushing_pin.load.sensitivity import fea_sensitivity


@pytest.fixture(scope="module")
def small_step(arm, fea_match, path):
    """Sensitivities from new matches with 1e-4 changes: the linear regime."""
    return fea_sensitivity(arm, fea_match, step=1e-4, path=path)


def test_relative_jacobian_against_finite_differences(arm, fea_match):
    problem = fea_problem(arm, fea_match.nominal, fea_match.targets, fea_match.q)
    s = np.log([fea_match.scales[g] for g in MATCH_GROUPS])
    A = problem.relative_jacobian(s)
    h = 1e-6
    fd = np.column_stack(
        [(problem.figures(s + h * e) - problem.figures(s - h * e)) / (2 * h) / problem.goal for e in np.eye(4)]
    )
    np.testing.assert_allclose(A, fd, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(problem.figures(s) / problem.goal, 1.0, atol=1e-9)  # at the fit


def test_new_matches_follow_the_inverse_jacobian(small_step):
    """Independent paths: new matches from SciPy least_squares vs the analytic Jacobian's inverse (implicit
    function theorem: d log s = A^-1 d log t). With 1e-4 steps the second-order terms are ~1e-4 x
    (the largest amplification, 29), so 1 % agreement."""
    linear = np.linalg.inv(small_step.jacobian)
    np.testing.assert_allclose(small_step.scale_change / small_step.step, linear, rtol=0.01, atol=0.01)
    sv = np.linalg.svd(small_step.jacobian, compute_uv=False)
    assert small_step.condition_number == pytest.approx(sv[0] / sv[-1])


def test_one_percent_sensitivities(arm, fea_match, path, small_step):
    """The README's table: at 1 % the changes are the linear ones to within their second-order terms.

    The worst amplifications (upper hook ~7, hook-boom multiplier ~29) are what the paper's four
    numbers leave open; the hook_tcp line distance moves least.
    """
    sens = fea_sensitivity(arm, fea_match, path=path)
    assert sens.step == 0.01 and sens.prediction_change.shape == (len(sens.predictions), 4)
    lin = small_step.prediction_change / small_step.step * sens.step
    np.testing.assert_allclose(sens.prediction_change, lin, atol=0.25 * np.abs(lin).max())
    amp = dict(zip(sens.predictions, sens.amplification))
    assert amp["upper_hook deflection at the FEA configuration, 1:1"] > 3
    assert amp["hook_tcp line distance (Eq. 42-45), 1:1"] < amp["upper_hook line distance (Eq. 42-45), 1:1"]
    # predictions at the paper's targets equal the fit's own outputs
    assert sens.values[sens.predictions.index("upper_hook deflection at the FEA configuration, 1:1")] == (
        pytest.approx(fea_match.upper_hook["1:1"][0], rel=1e-12)
    )
    d = sens.to_dict()
    assert set(d["predicted"]) == set(sens.predictions) and set(d["fitted"]["multipliers"]) == set(MATCH_GROUPS)
    assert "(predicted)" in sens.table() and "(fitted)" in sens.table()


def test_bad_step(arm, fea_match):
    with pytest.raises(InvalidParameter, match="step"):
        fea_sensitivity(arm, fea_match, step=0.5)


def test_the_old_name_feafit_is_gone():
    """0.1.0 is unreleased: no deprecated aliases (``FeaMatch`` is the FEA match, "fit" a least-squares fit)."""
    import bushing_pin.load

    assert not hasattr(bushing_pin.load, "FeaFit") and hasattr(bushing_pin.load, "FeaMatch")
