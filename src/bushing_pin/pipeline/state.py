"""The state of one demo run: its options, each step's result, and the step errors (SI).

:class:`Run` holds the belief, the world and what was estimated, filled step by step by
:mod:`bushing_pin.pipeline.steps`; :func:`jsonable` turns results into plain JSON types.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from bushing_pin.errors import BushingPinError
from bushing_pin.model import Manipulator
from bushing_pin.scene import Scene
from bushing_pin.world import World

if TYPE_CHECKING:  # the steps import these when they run (start-up time of the CLI)
    from bushing_pin.budget import Budget
    from bushing_pin.calibration.commissioning import SimulatedCalibration
    from bushing_pin.calibration.scanner_stations import SimulatedHandEye
    from bushing_pin.scan.localise import Localisation
    from bushing_pin.workflow.pipeline import ReplacementRun

#: Files a complete report folder holds (``summary.json`` last).
REPORT_FILES = (
    "nominal.urdf",
    "true.urdf",
    "calibrated.urdf",
    "calibration_errors.png",
    "scan_fit.png",
    "repeatability.png",
    "joints.png",
    "clearance.png",
    "budget.png",
    "workflow.html",
    "summary.json",
)


@dataclass(frozen=True)
class PipelineOptions:
    """Sizes and noise of the run (SI).

    Attributes:
        seed: seed of the true robot (the campaign uses ``seed + 1``, the scan ``seed``).
        quick: reduced sizes (a smoke test): fewer poses, path samples and animation frames.
        tracker_noise: laser-tracker noise per axis (m); its 6-DoF probe's per axis (rad) is twice it in mrad.
        profiler_noise: profiler range noise, 1 sigma along the ray (m).
        urdf: a given nominal URDF instead of regenerating the committed one.
        scene: a scene YAML (default: the packaged scene); the demo reads it in the tracker's frame.
    """

    seed: int = 0
    quick: bool = False
    tracker_noise: float = 5e-5
    profiler_noise: float = 5e-4
    urdf: Path | None = None
    scene: Path | None = None

    @property
    def n_poses(self) -> int:
        """Training configurations of the campaign."""
        return 30 if self.quick else 50

    @property
    def n_held_out(self) -> int:
        """Held-out configurations."""
        return 60 if self.quick else 200


@dataclass(frozen=True)
class StepResult:
    """What a step produced: JSON data (SI), a headline for people, files by name (text or bytes)."""

    data: dict
    headline: str = ""
    files: dict[str, str | bytes] = field(default_factory=dict)


class StepSkipped(BushingPinError):
    """A step that cannot run because an earlier one failed."""


@dataclass
class Run:
    """The state of one run, filled step by step (the belief, the world and what was estimated)."""

    options: PipelineOptions
    scene: Scene | None = None
    nominal: Manipulator | None = None
    calibration: SimulatedCalibration | None = None
    world: World | None = None
    model: Manipulator | None = None
    localisation: Localisation | None = None
    deflection: Callable[[np.ndarray], np.ndarray] | None = None
    replacement: ReplacementRun | None = None
    hand_eye: SimulatedHandEye | None = None
    budget: Budget | None = None

    def need(self, *names: str) -> None:
        """Raise :class:`StepSkipped` unless every attribute in ``names`` is set.

        A step then narrows the attributes for the type checker with an ``assert`` of the same names.
        """
        missing = [n for n in names if getattr(self, n) is None]
        if missing:
            raise StepSkipped(f"needs the {', '.join(missing)} of an earlier step")


class StepFailed(BushingPinError):
    """A step that ran but failed; carries what it produced."""

    def __init__(self, message: str, partial: StepResult) -> None:
        super().__init__(message)
        self.partial = partial


def trim_arrays(d: dict) -> dict:
    """Drop long per-sample arrays from a JSON dict (keeps the summary readable)."""
    out = {}
    for k, v in d.items():
        if isinstance(v, list) and len(v) > 12 and all(isinstance(x, (int, float, list)) for x in v):
            continue
        out[k] = trim_arrays(v) if isinstance(v, dict) else v
    return out
