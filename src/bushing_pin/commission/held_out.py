"""Scoring a held-out file from another tracker session: register its frames on a few configurations, score the rest.

A held-out file measured after the tracker moved (another station: 0.85 m and 11 deg away) is in
another frame: scored with the campaign's base frame, both models miss by the move (674 mm) and the
comparison says nothing. ``--held-out-registration`` says what to re-fit on the held-out file itself:

* ``none`` (default): the held-out file is in the campaign's frame (the first session's, or the
  campaign session its ``session`` column names). A file whose nominal RMS is far beyond the
  campaign's (:data:`MAX_NOMINAL_GAIN`) is refused with the hint below (a self-check: exit 3,
  ``--accept-suspect`` overrides).
* ``base``: every held-out session's base frame is fitted (the model's joints and markers held) on a
  stated fraction of its configurations, evenly spaced through the file (``--registration-fraction``,
  default :data:`DEFAULT_FRACTION`, at least three configurations); the other configurations are scored.
* ``base+markers``: the base frame and the marker points (frames, for pose data) are re-fitted: the
  probe was remounted between sessions.

The nominal model (nominal joints) gets its frames registered on the same configurations, so "before" and
"after" are compared fairly. The Cramer-Rao floor accounts for the registration: with ``A`` the
whitened Jacobian of the registration residuals (columns ``F``: the re-fitted frames, ``theta``: the
other estimated parameters, covariance ``S_theta`` from the campaign) and ``G`` the Jacobian of the scored
points (m), the scored error is ``e = H d_theta + G_F P n`` with ``P = (A_F^T A_F)^-1 A_F^T`` and
``H = G_theta - G_F P A_theta``, so its covariance is

    C = H S_theta H^T + G_F (A_F^T A_F)^-1 G_F^T  (+ sigma^2 I for the held-out file's own noise).

``floor = sqrt(tr C / n)`` without the noise term (a noise-free reference), ``expected`` with it (a
measured file); ``|e|^2`` is a weighted chi-square, approximated by ``tr C / nu * chi2(nu)`` with
``nu = (tr C)^2 / tr C^2`` (Satterthwaite), which gives the band the RMS falls in with probability
``1 - 1e-6``. SI units (m, rad) throughout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from bushing_pin import verdict
from bushing_pin.calibration.identification import (
    CalibrationResult,
    Campaign,
    Chain,
    SessionFrames,
    Sessions,
    ValidationReport,
    base_vector,
    held_out_errors,
    in_first_frame,
    kabsch,
    marker_rows,
    observation_jacobian,
    refit_columns,
    residuals,
    se3_exp,
    validate,
)
from bushing_pin.errors import InvalidParameter

if TYPE_CHECKING:
    from bushing_pin.commission.campaign_options import CampaignOptions
    from bushing_pin.commission.session_fit import SessionStage

REGISTRATIONS = ("none", "base", "base+markers")  #: what ``--held-out-registration`` re-fits on the held-out file
DEFAULT_FRACTION = 0.25  #: share of every held-out session's configurations its frames are fitted on
MIN_REGISTRATION = 3  #: fewest configurations a session's frames are fitted on (a rigid registration needs three)
MIN_SCORED = 3  #: fewest configurations of a session left to score
#: Largest held-out nominal RMS (the campaign's frames) over the campaign's own (its frames fitted): the same
#: tracker frame gives about 1 (1.0 on a simulated held-out file), a held-out robot of other frames (5 mm, 5 mrad
#: off) 14.6, another station hundreds (387 at 2 m, 30 deg). "Far beyond": a held-out region of the workspace
#: away from the campaign's may have a few times its nominal RMS without being another session.
MAX_NOMINAL_GAIN = 20.0
HINT = (
    "the held-out file is not in the campaign's tracker frame (another session: the tracker or the probe moved); "
    "--held-out-registration base re-fits its base frame on a fraction of its configurations and scores the "
    "rest (base+markers: the marker points too)"
)

verdict.document(
    [
        (
            "campaign and held-out files",
            "held-out frame (--held-out-registration none)",
            f"held-out nominal RMS / the campaign's (frames fitted) <= {MAX_NOMINAL_GAIN:g}",
            "the held-out file is from another tracker session: --held-out-registration base",
        ),
    ]
)


def check_registration(mode: str, fraction: float) -> None:
    """Refuse an unknown registration or a fraction outside (0, 1).

    Raises:
        InvalidParameter: the option and its range.
    """
    if mode not in REGISTRATIONS:
        raise InvalidParameter(f"--held-out-registration must be one of {', '.join(REGISTRATIONS)}, got {mode!r}")
    if not (math.isfinite(fraction) and 0.0 < fraction < 1.0):
        raise InvalidParameter(f"--registration-fraction must be in (0, 1), got {fraction!r}")


@dataclass(frozen=True)
class HeldOutScore:
    """A held-out file scored (SI).

    Attributes:
        validation: the errors of the scored observations (nominal and calibrated) and the floor.
        check: the ``held-out frame`` self-check (mode ``none``), or ``None``.
        registration: the ``registration`` key of the report (mode, fraction, per-session frames, the
            expected RMS of a measured file and its band), or ``None`` (mode ``none``).
    """

    validation: ValidationReport
    check: verdict.Check | None
    registration: dict | None


def frame_check(validation: ValidationReport, campaign_nominal_rms: float) -> verdict.Check:
    """The held-out nominal RMS (the campaign's frames) against the campaign's own nominal RMS."""
    gain = validation.rms_nominal / max(campaign_nominal_rms, 1e-12)
    why = (
        f"held-out nominal RMS {validation.rms_nominal * 1e3:.4g} mm against the campaign's "
        f"{campaign_nominal_rms * 1e3:.4g} mm: {HINT}"
    )
    return verdict.Check(
        "held-out frame (--held-out-registration none)",
        float(gain),
        MAX_NOMINAL_GAIN,
        bool(math.isfinite(gain) and gain <= MAX_NOMINAL_GAIN),
        why,
    )


def in_campaign_frame(
    chain: Chain,
    result: CalibrationResult,
    reference: Campaign,
    labels: tuple[str, ...],
    frames: SessionFrames | None,
) -> Campaign:
    """A held-out file without registration, in the campaign's first frame (its sessions must be the campaign's).

    With per-session markers (``--session-frames base+markers``) a held-out session's observations are also moved
    onto the first session's markers (:func:`~bushing_pin.calibration.identification.sessions.in_first_frame`).

    Raises:
        InvalidParameter: a held-out session that is not a session of the campaign.
    """
    if not labels:
        return reference
    known = frames.labels if frames is not None else ()
    unknown = sorted(set(labels) - set(known))
    if unknown:
        raise InvalidParameter(
            f"held-out session(s) {', '.join(unknown)} are not sessions of the campaign: "
            "--held-out-registration base fits their frames"
        )
    assert frames is not None
    index = np.array([known.index(s) for s in labels], dtype=int)
    return in_first_frame(chain, result.layout, result.x, reference, Sessions(known, index), frames)


def _as_judged(reference: Campaign, layout_measurement: str) -> Campaign:
    """Pose references of a point calibration are judged (and registered) on their points."""
    if reference.measurement == "pose" and layout_measurement != "pose":
        return replace(reference, measurement="position", quats=None)
    return reference


def _register(chain: Chain, result: CalibrationResult, x: np.ndarray, part: Campaign, cols: np.ndarray) -> np.ndarray:
    """``x`` with the columns ``cols`` (the frames) fitted to ``part``, the base started by rigid registration."""
    layout = result.layout
    assert part.config is not None and part.points is not None
    pred = chain.predict(x, part.Q, layout, jacobian=False)
    T = kabsch(pred.p[part.config, marker_rows(chain, part)], part.points)
    x = x.copy()
    x[layout.base_slice] = base_vector(chain, T @ chain.base_nominal @ se3_exp(x[layout.base_slice]))

    return refit_columns(chain, layout, result.noise, x, part, cols, tol=1e-12)[1]


def _half(S: np.ndarray) -> np.ndarray:
    """A square root ``L`` of a covariance, ``L L^T = S`` (symmetric eigendecomposition, tiny negatives clipped)."""
    w, V = np.linalg.eigh(0.5 * (S + S.T))
    return V * np.sqrt(np.clip(w, 0.0, None))


def _split(n: int, fraction: float, label: str) -> tuple[np.ndarray, np.ndarray]:
    """Configurations ``(registered, scored)`` of a session of ``n``: evenly spaced, the first and last registered."""
    k = max(MIN_REGISTRATION, math.ceil(fraction * n))
    if n - k < MIN_SCORED:
        raise InvalidParameter(
            f"held-out session {label!r} has {n} configurations: registering {k} of them leaves fewer than "
            f"{MIN_SCORED} to score (lower --registration-fraction, or give more configurations)"
        )
    reg = np.unique(np.round(np.linspace(0, n - 1, k)).astype(int))
    return reg, np.setdiff1d(np.arange(n), reg)


def register_and_score(
    chain: Chain,
    result: CalibrationResult,
    nominal: CalibrationResult,
    reference: Campaign,
    labels: tuple[str, ...],
    mode: str,
    fraction: float,
    campaign_base: np.ndarray,
) -> HeldOutScore:
    """Fit every held-out session's frames on ``fraction`` of its configurations, score the rest (docstring).

    Args:
        chain: the nominal chain.
        result: the calibration.
        nominal: the nominal joints with the campaign's frames (its frames are re-fitted the same way).
        reference: the held-out measurements (each session in its own frame).
        labels: the session of every held-out observation (``()``: one session).
        mode: ``base`` or ``base+markers``.
        fraction: share of each session's configurations the frames are fitted on, in (0, 1).
        campaign_base: the campaign's first-session base (4x4), to report each held-out frame's move.

    Raises:
        InvalidParameter: distances, a session too small to split, registration columns the data do not determine.
    """
    check_registration(mode, fraction)
    layout = result.layout
    if reference.measurement == "distance" or layout.measurement == "distance":
        raise InvalidParameter("--held-out-registration: distances do not depend on the tracker's frame (use none)")
    reference = _as_judged(reference, layout.measurement)
    sessions = Sessions.from_labels(list(labels) if labels else ["1"] * reference.n_measurements)
    cols = np.arange(layout.base_slice.start, layout.base_slice.stop)
    if mode == "base+markers":
        cols = np.concatenate([cols, np.arange(layout.tool_slice.start, layout.tool_slice.stop)])
    est = result.base_indices
    theta = np.flatnonzero(~np.isin(est, cols))  # positions in est of the parameters not re-fitted
    S_theta = result.covariance[np.ix_(theta, theta)]
    assert reference.config is not None
    e_nom: list[np.ndarray] = []
    e_cal: list[np.ndarray] = []
    names: list[str] = []
    H_rows: list[np.ndarray] = []
    noise_blocks: list[np.ndarray] = []
    per_session: dict[str, dict[str, object]] = {}
    for s, label in enumerate(sessions.labels):
        part = reference.subset(sessions.rows(s))
        assert part.config is not None
        reg_c, score_c = _split(part.n_configurations, fraction, label)
        reg, scored = part.at_configurations(reg_c), part.at_configurations(score_c)
        x_cal = _register(chain, result, result.x, reg, cols)
        x_nom = _register(chain, nominal, nominal.x, reg, cols)
        e_nom.append(held_out_errors(chain, layout, x_nom, scored)[0])
        e_cal.append(held_out_errors(chain, layout, x_cal, scored)[0])
        mk = marker_rows(chain, scored)
        names += [chain.marker_names[k] for k in mk]
        A = residuals(chain, layout, x_cal, reg, result.noise)[1]
        A_F, A_t = A[:, cols], A[:, est[theta]]
        info_F = A_F.T @ A_F
        if np.linalg.matrix_rank(info_F) < cols.size:
            raise InvalidParameter(
                f"held-out session {label!r}: its {reg.n_configurations} registration configurations do not "
                f"determine the {mode} frames (raise --registration-fraction)"
            )
        S_F = np.linalg.inv(info_F)
        G = observation_jacobian(
            chain, layout, x_cal, np.concatenate([est[theta], cols]), scored.Q, None, mk, scored.config
        )
        G = G.reshape(-1, G.shape[-1])
        G_t, G_F = G[:, : theta.size], G[:, theta.size :]
        H_rows.append(G_t - G_F @ (S_F @ A_F.T @ A_t))
        noise_blocks.append(G_F @ _half(S_F))
        B = chain.base_nominal @ se3_exp(x_cal[layout.base_slice])
        T = campaign_base @ np.linalg.inv(B)
        per_session[label] = {
            "registered_configurations": int(reg_c.size),
            "scored_configurations": int(score_c.size),
            "move_from_campaign_m": float(np.linalg.norm(T[:3, 3])),
            "move_from_campaign_rad": float(np.arccos(np.clip((np.trace(T[:3, :3]) - 1) / 2, -1.0, 1.0))),
            "calibrated_rms_m": float(np.sqrt(np.mean(e_cal[-1] ** 2))),
        }
        if mode == "base+markers":
            d = x_cal[layout.tool_slice] - result.x[layout.tool_slice]
            per_session[label]["marker_change_m"] = {
                m: float(np.linalg.norm(d[k * layout.tool_size : k * layout.tool_size + 3]))
                for k, m in enumerate(layout.markers)
            }
    e_n, e_c = np.concatenate(e_nom), np.concatenate(e_cal)
    n = e_c.size
    # C = M + sigma^2 I with M = L L^T, L = [H S_theta^1/2, blockdiag(G_F S_F^1/2)] (3n rows)
    H = np.vstack(H_rows)
    L_t = H @ _half(S_theta)
    L_F = np.zeros((H.shape[0], sum(b.shape[1] for b in noise_blocks)))
    r0 = c0 = 0
    for b in noise_blocks:
        L_F[r0 : r0 + b.shape[0], c0 : c0 + b.shape[1]] = b
        r0, c0 = r0 + b.shape[0], c0 + b.shape[1]
    L = np.hstack([L_t, L_F])
    tr_M, tr_M2 = float(np.sum(L**2)), float(np.sum((L.T @ L) ** 2))
    sigma2 = result.noise.sigma**2
    tr_C = tr_M + 3 * n * sigma2
    tr_C2 = tr_M2 + 2 * sigma2 * tr_M + 3 * n * sigma2**2
    nu = max(int(tr_C**2 / tr_C2), 1)
    lo, hi = verdict.chi2_band(nu)
    expected = math.sqrt(tr_C / n)
    floor = math.sqrt(tr_M / n)
    validation = ValidationReport(
        measurement="position",
        n=int(n),
        rms_nominal=float(np.sqrt(np.mean(e_n**2))),
        max_nominal=float(e_n.max()),
        rms_calibrated=float(np.sqrt(np.mean(e_c**2))),
        max_calibrated=float(e_c.max()),
        cramer_rao_rms=floor,
        per_measurement_nominal=e_n,
        per_measurement_calibrated=e_c,
        markers=tuple(names),
    )
    registration = {
        "mode": mode,
        "fraction": fraction,
        "refitted": [layout.names[i] for i in cols],
        "sessions": per_session,
        "cramer_rao_rms_m": floor,
        "expected_rms_measured_m": expected,
        "expected_band_m": [expected * math.sqrt(lo), expected * math.sqrt(hi)],
        "band_dof": nu,
        "ratio_to_expected": validation.rms_calibrated / expected,
        "note": "floor: a noise-free reference; expected: a file measured with the campaign's noise "
        f"({result.noise.sigma * 1e3:.3g} mm per axis), band: probability 1 - {verdict.FALSE_ALARM:g}",
    }
    return HeldOutScore(validation, None, registration)


def score_held_out(
    chain: Chain,
    result: CalibrationResult,
    nominal: CalibrationResult,
    campaign: Campaign,
    reference: Campaign,
    labels: tuple[str, ...],
    options: CampaignOptions,
    staged: SessionStage,
) -> HeldOutScore:
    """Score a held-out file as ``options.held_out_registration`` says (module docstring).

    Args:
        chain: the nominal chain.
        result: the calibration (in the campaign's first frame).
        nominal: the nominal joints with the campaign's frames.
        campaign: the campaign it was fitted to (first frame; for the floor and the campaign's nominal RMS).
        reference: the held-out measurements as read.
        labels: the held-out file's session of every observation (``()``: no session column).
        options: the campaign options (``held_out_registration``, ``registration_fraction``).
        staged: the campaign's sessions (their frames, for a held-out file naming campaign sessions).

    Raises:
        InvalidParameter: an unknown registration or fraction, held-out sessions that cannot be scored.
    """
    mode, fraction = options.held_out_registration, options.registration_fraction
    check_registration(mode, fraction)
    if mode != "none":
        base = chain.base_nominal @ se3_exp(result.x[result.layout.base_slice])
        return register_and_score(chain, result, nominal, reference, labels, mode, fraction, base)
    reference = (
        in_campaign_frame(chain, result, reference, labels, staged.frames)
        if reference.measurement != "distance"
        else reference
    )
    validation = validate(chain, result, campaign, reference, nominal=nominal)
    if reference.measurement == "distance":
        return HeldOutScore(validation, None, None)
    e_nom, _ = held_out_errors(chain, nominal.layout, nominal.x, campaign)
    return HeldOutScore(validation, frame_check(validation, float(np.sqrt(np.mean(e_nom**2)))), None)
