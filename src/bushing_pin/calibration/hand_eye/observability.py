"""What the artefact scans determine of the scanner's six placement parameters.

From the information of ``psi`` with the artefact's parameters marginalised (ranges and the tracker's
prior), columns scaled by the expected mounting error: the rank, each parameter's standard error, which
are excited, and which are undetermined (kept at the model's value, dropped worst first).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bushing_pin.decisions import argbest
from bushing_pin.errors import DegenerateInput

#: Names (with units) of the six placement corrections, scanner frame.
PSI_NAMES = ("tx_m", "ty_m", "tz_m", "rx_rad", "ry_rad", "rz_rad")
#: Expected mounting error (m, rad) a parameter is judged against: 2 mm, 3 mrad.
EXPECTED_MOUNT_ERROR = (2e-3, 3e-3)


@dataclass(frozen=True)
class HandEyeIdentifiability:
    """What the artefact scans (and the tracker's measurement of the artefact) determine of the six parameters.

    From the information of ``psi`` with the artefact's parameters marginalised (ranges and the tracker's
    prior), columns scaled by the expected mounting error.

    Attributes:
        singular_values: ``(6,)`` square roots of the scaled information's eigenvalues, largest first.
        rank: how many combinations are determined (singular value above 1e-8 of the largest).
        std: ``(6,)`` standard errors of the parameters (m, rad; ``inf`` where not determined).
        excited: ``(6,)`` True where ``std`` is below a tenth of the expected mounting error.
        undetermined: ``(6,)`` True where ``std`` exceeds ten times the expected error: such a parameter is
            not estimated (it keeps the model's value, with the expected error as its uncertainty).
        unexcited: names of the parameters not excited, and for a rank deficit the free combinations.
    """

    singular_values: np.ndarray
    rank: int
    std: np.ndarray
    excited: np.ndarray
    undetermined: np.ndarray
    unexcited: tuple[str, ...]

    def summary(self) -> str:
        """One line for people."""
        if not self.unexcited:
            return f"all 6 placement parameters excited (rank {self.rank} of 6)"
        kept = [PSI_NAMES[i] for i in np.flatnonzero(self.undetermined)]
        extra = f"; undetermined, kept at the model's value: {', '.join(kept)}" if kept else ""
        return f"rank {self.rank} of 6; weakly excited: {', '.join(self.unexcited)}{extra}"

    def to_dict(self) -> dict[str, object]:
        """JSON-ready (SI)."""
        return {
            "rank": self.rank,
            "singular_values": self.singular_values.tolist(),
            "std": dict(zip(PSI_NAMES, [float(v) if np.isfinite(v) else None for v in self.std])),
            "excited": dict(zip(PSI_NAMES, self.excited.tolist())),
            "undetermined": [PSI_NAMES[i] for i in np.flatnonzero(self.undetermined)],
            "unexcited": list(self.unexcited),
        }


#: Eigenvalue ratio (to the largest, of the scaled information) below which a direction counts as free.
#: An exactly free combination computes to 1e-16-1e-15 (rounding of the normal equations); 1e-10 is five
#: orders above that and means a standard error 1e5 times the best one's, far past "undetermined" (10x the
#: expected mounting error) for any real excitation. One threshold for the rank and for the choice of the
#: parameter to drop, so rounding cannot send the two down different branches.
NULL_RTOL = 1e-10


def marginal_information(info: np.ndarray, prior_covariance: np.ndarray) -> np.ndarray:
    """Information of ``psi`` (the first ``m - 3`` parameters) with the artefact's 3 marginalised (prior added)."""
    A = info[:-3, :-3]
    B = info[:-3, -3:]
    C = info[-3:, -3:] + np.linalg.inv(prior_covariance)
    return A - B @ np.linalg.solve(C, B.T)


def hand_eye_identifiability(
    J: np.ndarray,
    prior_covariance: np.ndarray,
    expected: tuple[float, float] = EXPECTED_MOUNT_ERROR,
    fixed: np.ndarray | None = None,
) -> HandEyeIdentifiability:
    """Identifiability of ``psi`` from the whitened range Jacobian ``(n, 9)`` and the artefact's prior ``(3, 3)``.

    ``fixed``: ``(6,)`` True for parameters that are not estimated (their ``std`` is reported as ``inf`` and
    they count as undetermined).
    """
    return identifiability_from_information(J.T @ J, prior_covariance, expected, fixed)


def identifiability_from_information(
    info: np.ndarray,
    prior_covariance: np.ndarray,
    expected: tuple[float, float] = EXPECTED_MOUNT_ERROR,
    fixed: np.ndarray | None = None,
) -> HandEyeIdentifiability:
    """:func:`hand_eye_identifiability` from the information ``J^T J`` ``(9, 9)`` of the whitened range rows."""
    fixed = np.zeros(6, dtype=bool) if fixed is None else np.asarray(fixed, dtype=bool)
    scale = np.array([expected[0]] * 3 + [expected[1]] * 3)
    keep = np.concatenate([~fixed, np.ones(3, dtype=bool)])
    free = np.flatnonzero(~fixed)
    N = marginal_information(info[np.ix_(keep, keep)], prior_covariance) * np.outer(scale[free], scale[free])
    ev, V = np.linalg.eigh(N)  # ascending
    s = np.sqrt(np.maximum(ev[::-1], 0.0))
    Vt = V[:, ::-1].T
    rank = int(np.sum(ev[::-1] > NULL_RTOL * ev[-1])) if ev.size and ev[-1] > 0 else 0
    std = np.full(6, np.inf)
    if rank == len(free):
        std[free] = np.sqrt(np.diag(np.linalg.inv(N))) * scale[free]
    excited = std < 0.1 * scale
    undetermined = std > 10.0 * scale
    names = [PSI_NAMES[i] for i in np.flatnonzero(~excited)] if rank == len(free) else []
    for v in Vt[rank:]:  # the combinations the data leave free
        terms = sorted(
            ((abs(c), c, PSI_NAMES[free[i]]) for i, c in enumerate(v) if abs(c) > 0.1),
            reverse=True,
        )
        names.append("combination " + " ".join(f"{c:+.2f} {nm}" for _, c, nm in terms))
    return HandEyeIdentifiability(s, rank + int(fixed.sum()), std, excited, undetermined, tuple(names))


def determined(
    J: np.ndarray,
    prior_covariance: np.ndarray,
    expected: tuple[float, float] = EXPECTED_MOUNT_ERROR,
) -> tuple[np.ndarray, HandEyeIdentifiability]:
    """``(fixed (6,), identifiability)``: parameters the data do not determine, dropped worst first.

    A parameter whose standard error exceeds ten times the expected mounting error (or the largest member of
    an exactly free combination) is not estimated; the others are judged again without it, so one free
    combination costs one parameter, not every one in it.

    Raises:
        DegenerateInput: no parameter is determined.
    """
    return determined_from_information(J.T @ J, prior_covariance, expected)


def determined_from_information(
    info: np.ndarray,
    prior_covariance: np.ndarray,
    expected: tuple[float, float] = EXPECTED_MOUNT_ERROR,
) -> tuple[np.ndarray, HandEyeIdentifiability]:
    """:func:`determined` from the information ``J^T J`` ``(9, 9)`` of the whitened range rows.

    Raises:
        DegenerateInput: no parameter is determined.
    """
    scale = np.array([expected[0]] * 3 + [expected[1]] * 3)
    fixed = np.zeros(6, dtype=bool)
    while True:
        ident = identifiability_from_information(info, prior_covariance, expected, fixed)
        free = np.flatnonzero(~fixed)
        if ident.rank == 6 and not ident.undetermined[free].any():
            return fixed, ident
        if len(free) <= 1:
            raise DegenerateInput(f"the artefact scans determine none of the scanner's placement ({ident.summary()})")
        keep = np.concatenate([~fixed, np.ones(3, dtype=bool)])
        N = marginal_information(info[np.ix_(keep, keep)], prior_covariance) * np.outer(scale[free], scale[free])
        ev, V = np.linalg.eigh(N)
        weakest = V[:, 0] if ev[0] <= NULL_RTOL * ev[-1] else np.sqrt(np.diag(np.linalg.pinv(N)))
        fixed[free[argbest(np.abs(weakest))]] = True
