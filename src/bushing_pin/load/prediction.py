"""The ``load`` study: the stiffness matched to an FEA, the hooks' deflection at one configuration.

:func:`predict_load` computes what the ``load`` report shows (:func:`bushing_pin.load.report_text.load_report`
and :func:`~bushing_pin.load.report_text.load_text` format it): the match to the paper's FEA figures or to
given ones, the configuration (the FEA's by default), the hooks' deflection twists, the breakdown per
compliance source and the FEA sensitivity on request.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from bushing_pin.errors import InvalidParameter
from bushing_pin.load.fit import FeaMatch, checked_match_to_fea, default_match, fea_configuration
from bushing_pin.load.loadcase import LoadCase
from bushing_pin.load.stiffness import compliance_geometry

if TYPE_CHECKING:
    from bushing_pin.load.sensitivity import FeaSensitivity
    from bushing_pin.model import Manipulator
    from bushing_pin.scene import Bushing


@dataclass(frozen=True, kw_only=True)
class LoadPrediction:
    """The hooks' deflection under one load case, with what it was matched to.

    Attributes:
        load: the load case.
        q: the configuration, shape ``(nq,)`` (m, rad).
        D: the hooks' deflection twists in ``HOOK_FRAMES`` order, shape ``(2, 6)`` (m, rad; base_link).
        roles: ``"fitted"`` or ``"predicted"`` per hook frame.
        match: the stiffness matched to the FEA.
        paper: the FEA's ``(total, x)`` deflection of this case (m), when it is a target of the fit.
        sens: the FEA sensitivity, or None.
        contrib: the displacement per compliance source, each shape ``(2, 6)`` (m, rad); may be empty.
        fea_given: the FEA figures were given rather than the paper's.
        fea_configuration: ``q`` is the FEA configuration.
    """

    load: LoadCase
    q: np.ndarray
    D: np.ndarray
    roles: dict[str, str]
    match: FeaMatch
    paper: tuple[float, float] | None
    sens: FeaSensitivity | None
    contrib: dict[str, np.ndarray]
    fea_given: bool
    fea_configuration: bool


def fitted_ratio(load: LoadCase, match: FeaMatch) -> str | None:
    """The match's target key of ``load``: one of its splits at the FEA's design load (25500 N), else ``None``."""
    same_force = abs(load.total_force - LoadCase().total_force) <= 1e-9 * LoadCase().total_force
    return load.ratio_text if same_force and load.ratio_text in match.targets else None


def given_fea_targets(figures: Sequence[tuple[str, float, float]]) -> dict[str, tuple[float, float]]:
    """``{ratio: (total, x)}`` (m) of FEA figures ``(ratio, total, x)``; a split given twice is refused."""
    targets: dict[str, tuple[float, float]] = {}
    for key, total, x in figures:
        if key in targets:
            raise InvalidParameter(f"--fea: the figures of load split {key} are given twice")
        targets[key] = (total, x)
    return targets


def predict_load(
    arm: Manipulator,
    bushing: Bushing,
    load: LoadCase,
    *,
    fea: Sequence[tuple[str, float, float]] = (),
    accept_suspect: bool = False,
    q: np.ndarray | None = None,
    breakdown: bool = False,
    sensitivity: bool = False,
) -> LoadPrediction:
    """The hooks' deflection under ``load`` with the stiffness matched to the paper's or the given FEA.

    Args:
        arm: the model, rooted at the scene's reference frame.
        bushing: the scene's bushing (its axis sets the FEA configuration).
        load: the load case (N, split between the hooks).
        fea: an FEA's figures ``(ratio, total, x)`` (m) for at least two splits; empty: the paper's.
        accept_suspect: use a match to ``fea`` that fails a self-check (a loud warning) instead of refusing.
        q: the configuration, shape ``(nq,)`` (m, rad; within the limits); None: the FEA configuration.
        breakdown: also the displacement per compliance source.
        sensitivity: also the FEA sensitivity (a few seconds).

    Raises:
        InvalidParameter: a split given twice, or ``q`` outside the limits.
        SuspectResult: the match to ``fea`` fails a self-check and ``accept_suspect`` is false.
    """
    from bushing_pin.load.sensitivity import fea_sensitivity
    from bushing_pin.scene import Bushing

    if fea:
        match = checked_match_to_fea(arm, given_fea_targets(fea), accept_suspect=accept_suspect)
    else:
        match = default_match(arm)
    at_fea = q is None
    q = fea_configuration(arm, bushing) if q is None else arm.check_configuration(q, within_limits=True)
    W = load.wrenches()
    ratio = fitted_ratio(load, match)
    # the FEA figures belong to its configuration: the Table 1 axis (the packaged scene's)
    paper_axis = bool(np.allclose(bushing.direction, Bushing().direction))
    paper = match.targets[ratio] if ratio is not None and at_fea and paper_axis else None
    # hook_tcp at the paper's case is one of the match's targets; everything else is a prediction
    return LoadPrediction(
        load=load,
        q=q,
        D=match.model.deflection(arm, q, W),
        roles={"hook_tcp": "fitted" if paper else "predicted", "upper_hook": "predicted"},
        match=match,
        paper=paper,
        sens=fea_sensitivity(arm, match, bushing=bushing) if sensitivity else None,
        contrib=match.model.contributions(compliance_geometry(arm, q), W) if breakdown else {},
        fea_given=bool(fea),
        fea_configuration=at_fea,
    )
