"""Identifiability: base (identifiable) parameters of a stacked regressor.

The regressor is the weighted residual Jacobian (:mod:`~bushing_pin.calibration.identification.residuals`)
at the campaign's configurations. Its columns are scaled to unit norm, then

* columns whose norm is below ``ZERO_TOL`` times the largest are *no-effect*
  parameters (they do not change these measurements at all);
* the rank is the number of singular values above ``RANK_TOL`` times the largest
  (``RANK_TOL = 1e-10``; for this robot the gap is about 1e-3 -> 1e-15, so any
  tolerance between 1e-12 and 1e-4 gives the same count);
* the base set comes from column-pivoted QR (:func:`bushing_pin.linalg.column_basis`) run group
  by group in the order ``PRIORITY`` (joint offsets, base frame, tool, then joint
  placements): each group's columns, with the span of the columns already kept
  projected out, are pivoted and kept while their pivot is above the tolerance.
  So the physically named quantities (an offset, the base frame) are kept and a
  placement increment that duplicates them is reported as absorbed by them. The
  other parameters are expressed as combinations of the base set (least squares
  on the unit-scaled columns), which says what absorbs them.

Theory (complete, minimal product-of-exponentials models; Okamura & Park 1996,
Zhuang-Roth-Hamano 1992) with unknown base and tool frames: a revolute axis
line has 4 identifiable parameters, a prismatic direction 2 (every joint that
moves at least one marker counts once, whatever the number of markers it
moves), and every measured marker its zero-configuration placement in W: 6 for
a frame (pose), 3 for a point (position, distance). Distances are invariant to
a rigid motion of the measurement frame, which removes 6 more. With M markers:

    pose 4R + 2P + 6M,   position 4R + 2P + 3M,   distance 4R + 2P + 3M - 6.

(For M = 1: 4R + 2P + 6, 4R + 2P + 3, 4R + 2P - 3.) The count assumes general
marker placements and exciting poses; a marker on a joint axis, too few poses
or a joint that does not move make the computed rank smaller, and the
dependencies say which parameters are lost.
"""

from __future__ import annotations

import functools
import weakref
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bushing_pin.blas import single_threaded
from bushing_pin.calibration.identification.params import ParameterLayout
from bushing_pin.linalg import column_basis, r_factor

PRIORITY = ("offset", "base", "tool", "placement")  #: order in which groups enter the base set
RANK_TOL = 1e-10  #: singular values below RANK_TOL * s_max of the unit-column regressor are zero
ZERO_TOL = 1e-10  #: columns with norm below ZERO_TOL * max norm have no effect


def theoretical_base_count(layout: ParameterLayout) -> int:
    """Number of identifiable parameters of a complete minimal POE model (formula above)."""
    R = sum(layout.revolute)
    P = layout.n_joints - R
    M = layout.n_markers
    return 4 * R + 2 * P + {"pose": 6 * M, "position": 3 * M, "distance": 3 * M - 6}[layout.measurement]


@dataclass(frozen=True)
class Dependency:
    """Why one parameter is not identifiable.

    Attributes:
        name: parameter name.
        reason: ``"no effect"``, ``"absorbed by ..."`` or ``"not excited by these poses"``.
        combination: ``{base parameter: coefficient}`` (unit-scaled columns, |coef| > 1e-6, largest first).
    """

    name: str
    reason: str
    combination: dict[str, float]

    def to_dict(self) -> dict:
        """JSON-ready."""
        return {"name": self.name, "reason": self.reason, "combination": self.combination}


@dataclass(frozen=True, kw_only=True)
class Identifiability:
    """Base parameters of a regressor.

    Attributes:
        measurement: measurement type.
        n_rows: regressor rows.
        rank: number of identifiable parameter combinations (computed).
        base_indices: ``(rank,)`` indices of the base parameters in the full vector.
        base_names: their names.
        dependencies: one :class:`Dependency` per non-base parameter.
        singular_values: of the unit-column regressor (largest first).
        rank_tol: relative tolerance used.
        theoretical: the POE formula's count (:func:`theoretical_base_count`).
    """

    measurement: str
    n_rows: int
    rank: int
    base_indices: tuple[int, ...]
    base_names: tuple[str, ...]
    dependencies: tuple[Dependency, ...]
    singular_values: tuple[float, ...]
    rank_tol: float
    theoretical: int

    @property
    def condition_number(self) -> float:
        """Condition number of the unit-column base regressor."""
        s = self.singular_values[: self.rank]
        return float(s[0] / s[-1]) if s else float("inf")

    def to_dict(self) -> dict:
        """JSON-ready."""
        return {
            "measurement": self.measurement,
            "n_rows": self.n_rows,
            "rank": self.rank,
            "theoretical_count": self.theoretical,
            "rank_tol": self.rank_tol,
            "condition_number": self.condition_number,
            "base_parameters": list(self.base_names),
            "unidentifiable": [d.to_dict() for d in self.dependencies],
            "singular_values": list(self.singular_values),
        }

    def summary(self) -> str:
        """Human-readable summary: counts and reasons grouped."""
        counts: dict[str, int] = {}
        for d in self.dependencies:
            counts[d.reason] = counts.get(d.reason, 0) + 1
        lines = [
            f"{self.rank} identifiable parameters from {self.n_rows} rows "
            f"(theory for complete minimal POE models: {self.theoretical}); condition number "
            f"{self.condition_number:.3g}"
        ]
        lines += [f"  {n:3d} unidentifiable: {reason}" for reason, n in sorted(counts.items(), key=lambda t: -t[1])]
        return "\n".join(lines)


def _reason(layout: ParameterLayout, combo: dict[str, float]) -> str:
    """Name what absorbs a dependent parameter: the group of its largest coefficient(s)."""
    return _reason_in(layout, combo, _name_index(layout), layout.groups, layout.owners)


def _reason_in(
    layout: ParameterLayout,
    combo: dict[str, float],
    index: dict[str, int],
    groups: tuple[str, ...],
    owners: tuple[str, ...],
) -> str:
    """:func:`_reason` with the layout's name index, groups and owners already at hand."""
    if not combo:
        return "no effect"
    top = max(abs(v) for v in combo.values())
    major = [n for n, v in combo.items() if abs(v) >= 0.5 * top]
    g = groups[index[major[0]]]
    same = list(dict.fromkeys(owners[index[n]] for n in major if groups[index[n]] == g))
    if g == "offset":
        return "absorbed by the offset of " + ", ".join(sorted(same))
    if g == "base":
        return "absorbed by the base frame"
    if g == "tool":
        kind = "frame" if layout.tool_size == 6 else "point"
        return f"absorbed by the tool {kind}" + (" of " + ", ".join(same) if layout.n_markers > 1 else "")
    return "absorbed by the placement of " + ", ".join(sorted(same))


@functools.lru_cache(maxsize=64)
def _name_index(layout: ParameterLayout) -> dict[str, int]:
    """``{parameter name: its index}`` of a layout (built once per layout; read-only)."""
    return {n: i for i, n in enumerate(layout.names)}


#: ``{id(J): (weak reference to J, {key: value})}``: what was derived from a read-only structural regressor.
_DERIVED: dict[int, tuple[weakref.ref, dict[bytes, np.ndarray]]] = {}


def _derived(J: np.ndarray, key: bytes, compute: Callable[[], np.ndarray]) -> np.ndarray:
    """``compute()``, remembered under ``key`` for a read-only ``J`` (a cached ``J_rich``) and forgotten with it.

    A writable ``J`` could change under the cache: its values are computed afresh. At most 64 keys per array.
    """
    jid = id(J)
    hit = _DERIVED.get(jid)
    if hit is not None and hit[0]() is not J:
        hit = None
    if hit is not None and key in hit[1]:
        return hit[1][key]
    value = compute()
    if not J.flags.writeable:
        if hit is None:
            hit = _DERIVED[jid] = (weakref.ref(J, lambda _ref: _DERIVED.pop(jid, None)), {})
        if len(hit[1]) >= 64:
            hit[1].pop(next(iter(hit[1])))
        hit[1][key] = value
    return value


def _structural_r(J: np.ndarray) -> np.ndarray:
    """The R factor of ``J`` with unit-scaled columns, computed once per read-only array (a cached ``J_rich``)."""

    def compute() -> np.ndarray:
        ns = np.linalg.norm(J, axis=0)
        return r_factor(J / np.where(ns > 0, ns, 1.0))

    return _derived(J, b"R", compute)


def _unexcited(J_structural: np.ndarray, base: np.ndarray, dep_idx: np.ndarray) -> np.ndarray:
    """``(len(dep_idx),)`` True where a column the base spans in ``J`` is off the base's span at the rich poses.

    Depends on the structural regressor and the base set only (``dep_idx`` is the complement of ``base``): for
    a read-only (cached) ``J_structural`` it is computed once per base set.
    """

    def compute() -> np.ndarray:
        # a column the base spans here but not at the rich poses: its residual off the base's span there
        Rs = _structural_r(J_structural)
        Ps, _ = np.linalg.qr(Rs[:, base])
        V = Rs[:, dep_idx]
        off = np.linalg.norm(V - Ps @ (Ps.T @ V), axis=0)
        return off > 1e-6 * np.maximum(np.linalg.norm(V, axis=0), 1e-300)

    key = b"unexcited|" + np.asarray(base).tobytes() + b"|" + np.asarray(dep_idx).tobytes()
    return _derived(J_structural, key, compute).copy()


def regressor_rank(J: np.ndarray) -> int:
    """Rank of ``J`` with the module's tolerances (unit-scaled columns, ``RANK_TOL``)."""
    return column_basis(J, rank_tol=RANK_TOL, zero_tol=ZERO_TOL).rank


@single_threaded
def identifiability(
    J: np.ndarray, layout: ParameterLayout, candidates: np.ndarray | None = None, J_structural: np.ndarray | None = None
) -> Identifiability:
    """Base parameters of the regressor ``J`` (M, size).

    Args:
        J: weighted residual Jacobian w.r.t. the full parameter vector.
        layout: its parameter layout.
        candidates: indices of the parameters allowed into the base set (default all); the others are
            held fixed and reported as ``"held fixed"``.
        J_structural: the regressor at a rich set of poses (same layout); a parameter that depends on
            the base set here but not there is reported as ``"not excited by these poses"``.
    """
    names = layout.names
    cand = np.arange(layout.size) if candidates is None else np.asarray(candidates, dtype=int)
    norms = np.linalg.norm(J, axis=0)
    scale = norms.max() if norms.size and norms.max() > 0 else 1.0
    cb = column_basis(J, rank_tol=RANK_TOL, zero_tol=ZERO_TOL, candidates=cand, groups=layout.groups, priority=PRIORITY)
    rank, base, s = cb.rank, cb.base, cb.singular_values
    in_base = np.zeros(layout.size, dtype=bool)
    in_base[base] = True
    dep_idx = np.flatnonzero(~in_base)
    betas = cb.combinations[:, dep_idx]
    allowed = np.zeros(layout.size, dtype=bool)
    allowed[cand] = True
    unexcited = np.zeros(dep_idx.size, dtype=bool)
    if J_structural is not None and dep_idx.size:
        unexcited = _unexcited(J_structural, base, dep_idx)
    deps = []
    index, groups, owners = _name_index(layout), layout.groups, layout.owners
    base_names = [names[b] for b in base]
    # every dependent column's coefficients, largest first (each column's argsort as on its own)
    orders = np.argsort(-np.abs(betas), axis=0)
    ranked = np.take_along_axis(betas, orders, axis=0)
    dead = (norms <= ZERO_TOL * scale).tolist()
    allowed_l, unexcited_l = allowed.tolist(), unexcited.tolist()
    for i, order, values, off in zip(dep_idx.tolist(), orders.T.tolist(), ranked.T.tolist(), unexcited_l):
        if not allowed_l[i]:
            deps.append(Dependency(names[i], "held fixed", {}))
            continue
        if dead[i]:
            deps.append(Dependency(names[i], f"no effect on {layout.measurement} measurements", {}))
            continue
        combo: dict[str, float] = {}
        for k, v in zip(order, values):
            if not abs(v) > 1e-6:
                break
            combo[base_names[k]] = v
        reason = "not excited by these poses" if off else _reason_in(layout, combo, index, groups, owners)
        deps.append(Dependency(names[i], reason, combo))
    return Identifiability(
        measurement=layout.measurement,
        n_rows=int(J.shape[0]),
        rank=rank,
        base_indices=tuple(int(b) for b in base),
        base_names=tuple(names[b] for b in base),
        dependencies=tuple(deps),
        singular_values=tuple(float(v) for v in s),
        rank_tol=RANK_TOL,
        theoretical=theoretical_base_count(layout),
    )
