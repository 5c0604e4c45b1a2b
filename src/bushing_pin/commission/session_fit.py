"""The tracker sessions of a campaign inside :func:`~bushing_pin.commission.calibration.fit_campaign`.

:meth:`SessionStage.start` reads the ``session`` column: several sessions are registered
(:func:`~bushing_pin.calibration.identification.sessions.register_sessions`) and the campaign is re-expressed in the
first session's frame for the gross-error screen and the model selection; without the column, the
campaign is checked to be one tracker frame
(:func:`~bushing_pin.calibration.identification.session_checks.single_frame_check`).
:meth:`SessionStage.refine` fits the chosen model jointly with every session's base (and, with
``--session-frames base+markers``, every session's marker parameters); with the markers shared,
:meth:`SessionStage.checks_after` asks whether one marker offset fits every session
(:func:`~bushing_pin.calibration.identification.session_checks.shared_marker_check`). SI units.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from bushing_pin import verdict
from bushing_pin.calibration.files import ParsedCampaign
from bushing_pin.calibration.identification import (
    CalibrationResult,
    Campaign,
    Chain,
    Noise,
    SessionFrames,
    Sessions,
    refine_sessions,
    register_sessions,
    session_report,
    settle_in_first_frame,
    shared_marker_check,
    single_frame_check,
)
from bushing_pin.errors import InvalidParameter

SESSION_FRAMES = ("base", "base+markers")  #: what ``--session-frames`` gives every tracker session of a campaign


@dataclass(frozen=True)
class SessionStage:
    """A campaign's sessions while it is fitted.

    Attributes:
        campaign: the campaign to screen and fit: in the first session's frame (as read for one session).
        checks: the ``one tracker frame`` check of a campaign without a session column (else empty).
        raw: the campaign as read (every session in its own frame), or ``None`` for one session.
        sessions: the session of every observation, or ``None`` for one session.
        frames: every session's base, or ``None`` for one session.
    """

    campaign: Campaign
    checks: tuple[verdict.Check, ...] = ()
    raw: Campaign | None = None
    sessions: Sessions | None = None
    frames: SessionFrames | None = None

    @classmethod
    def start(
        cls, chain: Chain, parsed: ParsedCampaign, campaign: Campaign, noise: Noise, mode: str = "base"
    ) -> SessionStage:
        """Register the sessions of ``parsed.sessions``, or check a campaign without them for a moved tracker.

        Args:
            chain: the nominal chain.
            parsed: what the reader found (the session of every observation).
            campaign: the campaign as read.
            noise: the stated (or provisional) noise.
            mode: ``--session-frames``: ``base`` (one base frame per session) or ``base+markers`` (and its
                own marker parameters).

        Raises:
            InvalidParameter: an unknown mode.
        """
        if mode not in SESSION_FRAMES:
            raise InvalidParameter(f"--session-frames must be one of {', '.join(SESSION_FRAMES)}, got {mode!r}")
        if not parsed.sessions:
            return cls(campaign, (single_frame_check(chain, campaign, parsed.lines),))
        sessions = Sessions.from_labels(parsed.sessions)
        if sessions.n == 1:
            return cls(campaign)
        first, frames = register_sessions(chain, campaign, sessions, noise, markers=mode == "base+markers")
        return cls(first, (), campaign, sessions, frames)

    def kept(self, rows: np.ndarray) -> SessionStage:
        """The stage after the gross-error screen kept the observations ``rows``."""
        if self.sessions is None or self.raw is None:
            return replace(self, campaign=self.campaign.subset(rows))
        return replace(
            self, campaign=self.campaign.subset(rows), raw=self.raw.subset(rows), sessions=self.sessions.subset(rows)
        )

    def refine(self, chain: Chain, result: CalibrationResult, loss: str) -> tuple[SessionStage, CalibrationResult]:
        """The chosen model fitted jointly with every session's base, and the campaign in its new first frame."""
        if self.sessions is None or self.raw is None or self.frames is None:
            return self, result
        refined, frames = refine_sessions(chain, self.raw, self.sessions, result, self.frames, loss)
        refined, first = settle_in_first_frame(chain, refined, self.raw, self.sessions, frames, loss)
        return replace(self, campaign=first, frames=frames), refined

    def checks_after(self, chain: Chain, result: CalibrationResult) -> tuple[verdict.Check, ...]:
        """The self-checks of the refined fit: one marker offset for every session (when the markers are shared)."""
        if self.sessions is None or self.raw is None or self.frames is None or self.frames.tools is not None:
            return ()
        if self.raw.measurement == "distance":
            return ()
        return (shared_marker_check(chain, self.raw, self.sessions, result, self.frames),)

    def report(self, chain: Chain, result: CalibrationResult) -> dict | None:
        """The report's ``sessions`` key: every session's base, move, RMS (m, rad); ``None`` for one session."""
        if self.sessions is None or self.raw is None or self.frames is None:
            return None
        shared = self.frames.tools is None
        return {
            "model": "one base frame per tracker session, joint and marker parameters shared; the calibrated "
            "URDF is in the first session's frame"
            if shared
            else "one base frame and one set of marker parameters per tracker session, joint parameters shared; "
            "the calibrated URDF is in the first session's frame with its markers",
            "sessions": session_report(chain, self.raw, self.sessions, result, self.frames, result.noise),
        }
