"""The ``budget`` study: a simulated commissioning's budget and, on request, its Monte Carlo check.

:func:`budget_study` simulates the commissioning of one world (:func:`~bushing_pin.budget.simulate_commissioning`),
computes its budget and GO / NO-GO and, with ``trials``, runs the end-to-end Monte Carlo
(:func:`~bushing_pin.budget.montecarlo.monte_carlo`) against the budget pooled over ``worlds``
commissionings; :class:`BudgetStudy` holds the budget, the check and the JSON report.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from bushing_pin.budget.commissioning import CommissioningSettings, prepare, simulate_commissioning
from bushing_pin.budget.montecarlo import Validation, monte_carlo, validate_budget
from bushing_pin.budget.report import Budget, pooled_budget


@dataclass(frozen=True)
class BudgetStudy:
    """The budget of a simulated commissioning and its optional Monte Carlo check.

    Attributes:
        budget: the budget at the hook-up and along the extraction (m) with its GO / NO-GO.
        report: the JSON report (SI): ``seed``, ``settings``, the budget's keys, ``monte_carlo`` when checked.
        validation: the Monte Carlo check of the pooled prediction, or None.
    """

    budget: Budget
    report: dict[str, Any]
    validation: Validation | None


def budget_study(
    settings: CommissioningSettings,
    *,
    urdf: str | os.PathLike[str] | None = None,
    scene: str | os.PathLike[str] | None = None,
    seed: int = 0,
    clearance: float | None = None,
    confidence: float = 0.997,
    trials: int = 0,
    worlds: int = 16,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int], None] | None = None,
) -> BudgetStudy:
    """The budget of the commissioning of world ``seed``; with ``trials``, its Monte Carlo check.

    Args:
        settings: the commissioning's settings (noises in m, the FEA's relative uncertainty).
        urdf: the nominal URDF (default the committed one).
        scene: the scene YAML, read in the tracker frame (default the packaged one).
        seed: the simulated world's seed.
        clearance: the hoisting hole's clearance (m); None: the scene's ``bushing.hole_clearance``.
        confidence: the required probability that each hook meets its hole, in (0, 1).
        trials: end-to-end Monte Carlo trials (0: none).
        worlds: commissionings (seeds 0 ..) pooled into the prediction the Monte Carlo checks.
        workers: Monte Carlo processes (None: every core).
        scheduler: a Dask scheduler's address to run the Monte Carlo on instead (``tcp://HOST:8786``).
        progress: called with the number of trials just finished.

    Raises:
        InvalidParameter: bad settings, or no Dask scheduler at ``scheduler``.
    """
    from bushing_pin.budget import budget_of, world_sources
    from bushing_pin.model import Manipulator
    from bushing_pin.scene import load_scene

    the_scene = load_scene(scene)
    prepared = prepare(Manipulator.from_urdf(urdf), settings, the_scene)
    commissioning, _ = simulate_commissioning(prepared, seed)
    budget = budget_of(commissioning, clearance, confidence)
    report: dict[str, Any] = {"seed": seed, "settings": settings.to_dict(), **budget.to_dict()}
    validation = None
    if trials:
        from bushing_pin.budget.parallel import dask_client

        client = dask_client(scheduler) if scheduler else None
        try:
            mc = monte_carlo(
                trials, settings, urdf=urdf, scene=scene, workers=workers, progress=progress, executor=client
            )
        finally:
            if client is not None:
                client.close()
        expected = pooled_budget(world_sources(prepared, range(worlds)), budget.clearance, confidence)
        validation = validate_budget(expected, mc)
        report["monte_carlo"] = {
            **validation.to_dict(),
            "seconds": mc.seconds,
            "workers": mc.workers,
            "prediction_pooled_over_worlds": worlds,
            "failed_seeds": [s for s, _ in mc.failures],
        }
    return BudgetStudy(budget, report, validation)
