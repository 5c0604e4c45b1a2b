"""The ``repeatability`` study: tracks per load (Eq. 42-45), the elastic calibration, ISO 9283.

:func:`repeatability_study` runs what the ``repeatability`` report shows: the commanded extraction path,
one :class:`~bushing_pin.load.repeatability.RepeatabilityReport` per load case, optionally the elastic
calibration and compensation (:func:`~bushing_pin.load.elastic.elastic_calibration`) and the ISO 9283
Monte Carlo figures; :class:`RepeatabilityStudy` holds them with their JSON, text and figure.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from bushing_pin.load.elastic import ElasticResult, elastic_calibration
from bushing_pin.load.fit import default_stiffness
from bushing_pin.load.iso9283 import JointNoise, MonteCarlo, iso9283_report
from bushing_pin.load.loadcase import LoadCase
from bushing_pin.load.path import ExtractionPath, extraction_path
from bushing_pin.load.repeatability import RepeatabilityReport, repeatability

if TYPE_CHECKING:
    from bushing_pin.model import Manipulator
    from bushing_pin.scene import Bushing


@dataclass(frozen=True)
class RepeatabilityStudy:
    """The repeatability of the loaded extraction, with its optional compensation and ISO 9283 figures.

    Attributes:
        path: the commanded extraction path (its ``Q`` has shape ``(n, nq)``, m and rad).
        reports: one report per load case (m, rad).
        elastic: the elastic calibration and compensation, or None.
        iso: the ISO 9283 figures per load (m), empty when skipped.
    """

    path: ExtractionPath
    reports: list[RepeatabilityReport]
    elastic: ElasticResult | None
    iso: dict[str, Any]

    def to_dict(self) -> dict[str, object]:
        """The JSON report (SI): ``reports``, ``elastic_calibration``, ``iso9283`` and its joint noise."""
        out: dict[str, object] = {"reports": [r.to_dict() for r in self.reports]}
        if self.elastic:
            out["elastic_calibration"] = self.elastic.to_dict()
        if self.iso:
            out["iso9283"] = self.iso
            out["iso9283_noise"] = JointNoise.default().to_dict()
        return out

    def text(self, arm: Manipulator) -> list[str]:
        """The report as lines (mm, mrad; :func:`bushing_pin.load.report_text.repeatability_text`)."""
        from bushing_pin.load.report_text import repeatability_text

        return repeatability_text(arm, self.path, self.reports, self.elastic, self.iso)

    def png(self) -> bytes:
        """The tracks / deviation figure (PNG bytes), with the compensated tracks when there are some."""
        from bushing_pin.load.plots import repeatability_png

        return repeatability_png(self.reports, self.elastic.compensated if self.elastic else None)


def repeatability_study(
    arm: Manipulator,
    bushing: Bushing,
    loads: Sequence[LoadCase],
    *,
    samples: int = 61,
    arm_length: str | float = "max",
    compensate: bool = False,
    configs: int = 30,
    noise: float = 5e-5,
    prior_spread: float | None = 0.5,
    accept_suspect: bool = False,
    iso_samples: int = 0,
    iso_cycles: int = 200,
    seed: int = 0,
    progress: bool = False,
) -> RepeatabilityStudy:
    """Tracks per load along the extraction; the elastic calibration and ISO 9283 on request.

    Args:
        arm: the model, rooted at the scene's reference frame.
        bushing: the scene's bushing (its axis and insertion depth set the path).
        loads: the load cases (N, split between the hooks).
        samples: path samples over the insertion length (>= 2).
        arm_length: the start boom_translation: ``"max"``, ``"middle"`` or a length (m).
        compensate: simulate an elastic calibration campaign, identify, compensate and evaluate.
        configs: the campaign's configurations.
        noise: the campaign's measurement noise per coordinate (m).
        prior_spread: relative std of the prior compliances (-); None: plain least squares.
        accept_suspect: compensate with an identification that fails a self-check (a loud warning).
        iso_samples: ISO 9283 pose samples (0: skip; else >= 2).
        iso_cycles: ISO 9283 path cycles per path sample (>= 2).
        seed: seed of the campaign and the Monte Carlo.
        progress: show progress bars on stderr.

    Raises:
        SuspectResult: the identification fails a self-check and ``accept_suspect`` is false.
    """
    loads = list(loads)
    stiffness = default_stiffness(arm)
    path = extraction_path(arm, bushing, n=samples, arm_length=arm_length)
    reports = [repeatability(arm, lc, stiffness, path) for lc in loads]
    elastic = None
    if compensate:
        elastic = elastic_calibration(
            arm,
            stiffness,
            path,
            loads,
            n_configurations=configs,
            noise=noise,
            prior_spread=prior_spread,
            rng=seed,
            progress=progress,
            accept_suspect=accept_suspect,
        )
    iso = {}
    if iso_samples:
        iso = iso9283_report(
            MonteCarlo(arm, stiffness), path.Q, loads, iso_samples, iso_cycles, rng=seed, progress=progress
        )
    return RepeatabilityStudy(path, reports, elastic, iso)
