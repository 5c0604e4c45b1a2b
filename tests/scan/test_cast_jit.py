"""The compiled ray casting (:mod:`bushing_pin.scan.cast_jit`) against the per-profile reference cast.

Tolerance: a range of ~0.5 m through three scalar dot products (instead of one matrix product) and one
``sqrt``: rounding is ~1e-16 m, amplified near grazing by the discriminant's ``sqrt``; 1e-12 m (cosines 1e-12)
leaves a factor 1e3 and fails on any change of the geometry.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from bushing_pin.scan.profiler import ProfilerSettings, take_profile, take_profiles
from bushing_pin.scene import Bushing

unit = st.floats(-1.0, 1.0, allow_nan=False)
_HITS: list[int] = []


@st.composite
def placements(draw):
    """Scanners ~0.55 m from points of the bushing, looking at them within ~20 deg, plus a random roll."""
    bushing = Bushing()
    k = draw(st.integers(1, 5))
    R, o = [], []
    for _ in range(k):
        s = draw(st.floats(0.0, 1.0))
        target = bushing.point + (bushing.s_tip + s * (bushing.s_flange - bushing.s_tip)) * bushing.direction
        away = np.array(draw(st.tuples(unit, unit, unit)))
        away -= (away @ bushing.direction) * bushing.direction
        if np.linalg.norm(away) < 0.1:
            away = np.cross(bushing.direction, [0.0, 0.0, 1.0])
        away /= np.linalg.norm(away)
        origin = target + draw(st.floats(0.5, 0.7)) * away
        z = -away + 0.3 * np.array(draw(st.tuples(unit, unit, unit)))
        z /= np.linalg.norm(z)
        x = np.cross(np.array(draw(st.tuples(unit, unit, unit))) + np.array([0.0, 0.0, 2.0]), z)
        x /= np.linalg.norm(x)
        R.append(np.column_stack([x, np.cross(z, x), z]))
        o.append(origin)
    return np.array(R), np.array(o), bushing


@settings(max_examples=60, deadline=None)
@given(placements(), st.floats(0.0, 1e-3), st.sampled_from([0.0, 0.1]), st.sampled_from([0.0, 1.0]))
def test_compiled_cast_is_the_per_profile_reference(placed, sigma, dropout, exponent):
    R, o, bushing = placed
    prof = ProfilerSettings(
        n_points=101, min_range=0.0, max_range=2.0, sigma=sigma, dropout=dropout, incidence_exponent=exponent
    )
    profile, batch, hits = take_profiles(R, o, bushing, prof, np.random.default_rng(3))
    gen = np.random.default_rng(3)
    one = [take_profile(R[k], o[k], bushing, prof, gen) for k in range(len(R))]
    _HITS.append(int(hits.sum()))
    assert hits.tolist() == [len(p.points) for p in one]  # the same returns: the same draws, the same window
    np.testing.assert_array_equal(profile, np.repeat(np.arange(len(R)), hits))
    np.testing.assert_array_equal(batch.ray_index, np.concatenate([p.ray_index for p in one]))
    np.testing.assert_array_equal(batch.surface, np.concatenate([p.surface for p in one]))
    for name, atol in (("true_ranges", 1e-12), ("ranges", 1e-12), ("cos_incidence", 1e-12), ("points", 1e-12)):
        ref = np.concatenate([getattr(p, name) for p in one])
        np.testing.assert_allclose(getattr(batch, name), ref, rtol=0, atol=atol, err_msg=name)


def test_the_cast_examples_return_points():
    """Not vacuous: most examples of the comparison above returned points (run after it)."""
    if _HITS:
        assert sum(h > 0 for h in _HITS) > len(_HITS) // 2


@settings(max_examples=40, deadline=None)
@given(placements(), st.floats(0.0, 1e-3), st.tuples(unit, unit, unit), st.tuples(unit, unit, unit))
def test_returns_placed_through_the_model_are_the_sweep_reference(placed, sigma, turn, shift):
    """Ranges cast by the true scanner, placed where the model puts it: the reference's ``mMt`` applied per profile."""
    import pinocchio as pin

    from bushing_pin.scan.profiler import cast_returns
    from bushing_pin.scan.sweep import _through

    R, o, bushing = placed
    prof = ProfilerSettings(n_points=101, min_range=0.0, max_range=2.0, sigma=sigma)
    # the model's belief: every placement off by one small rigid motion (a calibration's millimetres)
    delta = pin.SE3(pin.exp3(0.01 * np.asarray(turn)), 0.005 * np.asarray(shift))
    model = [delta * pin.SE3(R[k], o[k]) for k in range(len(R))]
    Rm, om = np.array([m.rotation for m in model]), np.array([m.translation for m in model])
    profile, ray, ranges, true_ranges, points, true_points, directions, _, _, hits = cast_returns(
        R, o, bushing, prof, np.random.default_rng(4), placed=(Rm, om)
    )
    gen = np.random.default_rng(4)
    one = []
    for k in range(len(R)):
        p = take_profile(R[k], o[k], bushing, prof, gen)
        one.append(_through(p, model[k] * pin.SE3(R[k], o[k]).inverse()))
    assert hits.tolist() == [len(p.points) for p in one]
    np.testing.assert_array_equal(profile, np.repeat(np.arange(len(R)), hits))
    np.testing.assert_array_equal(ray, np.concatenate([p.ray_index for p in one]))
    ref_true = np.concatenate([p.points - (p.ranges - p.true_ranges)[:, None] * p.directions for p in one])
    for got, name, ref in (
        (ranges, "ranges", np.concatenate([p.ranges for p in one])),
        (true_ranges, "true_ranges", np.concatenate([p.true_ranges for p in one])),
        (points, "points", np.concatenate([p.points for p in one])),
        (true_points, "true_points", ref_true),
        (directions, "directions", np.concatenate([p.directions for p in one])),
    ):
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12, err_msg=name)
