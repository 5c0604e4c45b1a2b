"""How a campaign file is read and fitted: the options ``calibrate fit`` and ``commission`` share (SI units)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from bushing_pin.calibration.files import ROOT_LINK, ExportConvention
from bushing_pin.calibration.identification import Noise
from bushing_pin.errors import InvalidParameter
from bushing_pin.model import TOOL_FRAME

PROVISIONAL = Noise()  #: the noise a campaign is screened with before its own is estimated (0.05 mm, 0.1 mrad)


@dataclass(frozen=True)
class CampaignOptions:
    """How a campaign file is read and fitted (the options of ``calibrate fit``; SI).

    Attributes:
        markers: the measured frames / markers in column order (``--frame`` / ``--marker``).
        joints: the controller's joint log to join with the tracker export (``--joints``), or ``None``.
        join: the join key, ``"pose"`` or ``"time"`` (``None``: pose if both files have it).
        join_tolerance: largest time difference when joining by time (s).
        units: unit of the positions in the file (``"m"``, ``"mm"``, ``"cm"``).
        fixed: values of joints the file has no column for (m, rad).
        convention: the controller's export conventions of the campaign, the joint log and the held-out
            file (degrees, joint-name map, coupled joints, quaternion order;
            :mod:`~bushing_pin.calibration.files.exports`).
        sigma: the tracker's position noise per axis (m), or ``None``: estimated from the campaign
            (:func:`~bushing_pin.calibration.identification.noise.estimate_noise`, robust), and reported.
        sigma_rot: its orientation noise per axis for pose data (rad), or ``None``: estimated likewise.
        cv: K of the K-fold cross-validation that chooses the model, or ``None`` (the full model).
        cv_rule: ``"one_se"`` or ``"min"``.
        candidates: extra candidate models ``NAME=PATTERN[,PATTERN]``.
        map: also the full model with a Gaussian prior (strength by CV).
        loss: the robust loss (``"linear"``: least squares).
        f_scale: the robust loss's knee (sigmas).
        root_link: the name of the measurement frame's root link in the calibrated URDF.
        held_out_registration: what is re-fitted on the held-out file before it is scored: ``none``,
            ``base`` or ``base+markers`` (:mod:`~bushing_pin.commission.held_out`).
        registration_fraction: share of every held-out session's configurations its frames are fitted on.
        session_frames: what every tracker session of the campaign gets of its own: ``base`` (its base frame)
            or ``base+markers`` (and its marker points / frames; :mod:`~bushing_pin.commission.session_fit`).
    """

    markers: tuple[str, ...] = (TOOL_FRAME,)
    joints: Path | None = None
    join: str | None = None
    join_tolerance: float = 0.05
    units: str = "m"
    fixed: dict[str, float] = field(default_factory=dict)
    convention: ExportConvention = field(default_factory=ExportConvention)
    sigma: float | None = None
    sigma_rot: float | None = None
    cv: int | None = None
    cv_rule: str = "one_se"
    candidates: tuple[str, ...] = ()
    map: bool = False
    loss: str = "linear"
    f_scale: float = 3.0
    root_link: str = ROOT_LINK
    held_out_registration: str = "none"
    registration_fraction: float = 0.25
    session_frames: str = "base"

    def __post_init__(self) -> None:
        if (self.candidates or self.map) and self.cv is None:
            raise InvalidParameter(
                "--candidate and --map need --cv K (the candidates are compared by cross-validation)"
            )

    @property
    def noise(self) -> Noise:
        """The stated noise model (0.05 mm / 0.1 mrad where not stated: the start of the estimate)."""
        return Noise(
            sigma=PROVISIONAL.sigma if self.sigma is None else self.sigma,
            sigma_rot=PROVISIONAL.sigma_rot if self.sigma_rot is None else self.sigma_rot,
        )

    @classmethod
    def from_dict(cls, d: dict) -> CampaignOptions:
        """The inverse of :meth:`to_dict`."""
        return cls(
            markers=tuple(d["markers"]),
            joints=None if d["joints"] is None else Path(d["joints"]),
            join=d["join"],
            join_tolerance=float(d["join_tolerance_s"]),
            units=str(d["units"]),
            fixed={str(k): float(v) for k, v in d["fixed_joints"].items()},
            convention=ExportConvention.from_dict(d.get("export_convention")),
            sigma=None if d["sigma_m"] is None else float(d["sigma_m"]),
            sigma_rot=None if d["sigma_rot_rad"] is None else float(d["sigma_rot_rad"]),
            cv=d["cv"],
            cv_rule=str(d["cv_rule"]),
            candidates=tuple(d["candidates"]),
            map=bool(d["map"]),
            loss=str(d["loss"]),
            f_scale=float(d["f_scale"]),
            held_out_registration=str(d.get("held_out_registration", "none")),
            registration_fraction=float(d.get("registration_fraction", 0.25)),
            session_frames=str(d.get("session_frames", "base")),
        )

    def to_dict(self) -> dict[str, object]:
        """JSON-ready (SI)."""
        return {
            "markers": list(self.markers),
            "joints": None if self.joints is None else str(self.joints),
            "join": self.join,
            "join_tolerance_s": self.join_tolerance,
            "units": self.units,
            "fixed_joints": dict(self.fixed),
            "export_convention": self.convention.to_dict(),
            "sigma_m": self.sigma,
            "sigma_rot_rad": self.sigma_rot,
            "cv": self.cv,
            "cv_rule": self.cv_rule,
            "candidates": list(self.candidates),
            "map": self.map,
            "loss": self.loss,
            "f_scale": self.f_scale,
            "held_out_registration": self.held_out_registration,
            "registration_fraction": self.registration_fraction,
            "session_frames": self.session_frames,
        }
