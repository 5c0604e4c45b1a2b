"""Identifiability of a linear model: which columns of a regressor form a base and what the others are.

One routine for every regressor of the package (the geometric calibration's and the elastic
calibration's): the columns are scaled to unit norm, columns below ``zero_tol`` times the largest
have no effect, the rank counts the singular values above ``rank_tol`` times the largest, the base
set is chosen by column-pivoted QR (optionally group by group, so that named quantities enter first),
and every other column is expressed as a least-squares combination of the base, which says what
absorbs it. One thin QR of the tall regressor first: everything else works on its small triangular
factor (same singular values, same dependencies).

That factor is computed once per distinct regressor: :func:`r_factor` remembers the last few (keyed by the
array's bytes, so a repeated call gets the same ``R``, bit for bit: the calibration's diagnosis ranks the same
regressors the fit already ranked), and every factorisation runs on one BLAS thread (a few hundred rows: the
threads cost more than they bring, and on a loaded machine they cost 10-100 x). The group-by-group pivoting
runs compiled (:mod:`bushing_pin.linalg_jit`, the same columns in the same order); inside
:func:`bushing_pin.fastpath.reference` the NumPy loops below.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np

from bushing_pin import fastpath
from bushing_pin.blas import single_blas_thread
from bushing_pin.decisions import TIE_RTOL, argbest


@dataclass(frozen=True)
class ColumnBasis:
    """A base of the columns of a regressor ``A`` (M, n) and the dependencies of the others.

    Attributes:
        rank: numerical rank of the unit-scaled columns.
        base: ``(rank,)`` sorted column indices of an independent set.
        live: ``(n,)`` bool, columns with an effect (norm above the zero tolerance).
        singular_values: singular values of the unit-scaled live columns, descending.
        combinations: ``(rank, n)`` coefficients: unit-scaled column ``i`` ~ ``sum_k c[k, i] * base column k``
            (identity columns for the base itself; meaningful for live columns).
    """

    rank: int
    base: np.ndarray
    live: np.ndarray
    singular_values: np.ndarray
    combinations: np.ndarray


#: How many distinct factorisations :func:`r_factor` remembers.
R_CACHE_SIZE = 8
_R_CACHE: OrderedDict[tuple, np.ndarray] = OrderedDict()


def r_factor(A: np.ndarray) -> np.ndarray:
    """The upper-triangular factor ``R`` of ``A = Q R`` (``(min(m, n), n)``), without forming ``Q``.

    NumPy's ``qr(mode="r")`` on one BLAS thread; its type stubs declare every mode's result a ``QRResult``, this
    one is the array. The last :data:`R_CACHE_SIZE` distinct inputs (same shape, dtype and bytes) are
    remembered: a repeated call returns a copy of the same ``R``, bit for bit.
    """
    a = np.ascontiguousarray(A)
    key = (a.shape, a.dtype.str, hashlib.blake2b(a.tobytes(), digest_size=20).digest())
    hit = _R_CACHE.get(key)
    if hit is None:
        with single_blas_thread():
            hit = cast(np.ndarray, np.linalg.qr(a, mode="r"))
        _R_CACHE[key] = hit
        while len(_R_CACHE) > R_CACHE_SIZE:
            _R_CACHE.popitem(last=False)
    else:
        _R_CACHE.move_to_end(key)
    return hit.copy()


def column_basis(
    A: np.ndarray,
    *,
    rank_tol: float,
    zero_tol: float,
    candidates: np.ndarray | None = None,
    groups: Sequence[str] | None = None,
    priority: Sequence[str] = (),
) -> ColumnBasis:
    """Base columns of ``A`` and the combinations of the others.

    Args:
        A: ``(M, n)`` regressor.
        rank_tol: relative tolerance on the singular values of the unit-scaled live columns.
        zero_tol: columns with a norm below ``zero_tol`` times the largest have no effect.
        candidates: column indices allowed into the base (default all); the others are never chosen.
        groups: ``(n,)`` group name of each column; with ``priority``, the base is filled group by group in
            that order (each group's columns pivoted after projecting out the columns already kept).
        priority: the group order.
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[1]
    cand = np.arange(n) if candidates is None else np.asarray(candidates, dtype=int)
    norms = np.linalg.norm(A, axis=0)
    scale = norms.max() if norms.size and norms.max() > 0 else 1.0
    live_mask = np.zeros(n, dtype=bool)
    live_mask[cand[norms[cand] > zero_tol * scale]] = True
    live = np.flatnonzero(live_mask)
    R = A / np.where(norms > 0, norms, 1.0)
    if R.shape[0] > R.shape[1]:
        R = r_factor(R)
    Rn = R[:, live]
    with single_blas_thread():
        s = np.linalg.svd(Rn, compute_uv=False) if live.size else np.zeros(0)
        rank = int(np.sum(s > rank_tol * s[0])) if s.size else 0
        kept = _pivots(Rn, rank, None if groups is None else np.asarray(groups)[live], priority)
        base = np.sort(live[kept]) if rank else np.zeros(0, dtype=int)
        coef = np.linalg.lstsq(R[:, base], R, rcond=None)[0] if base.size else np.zeros((0, n))
    return ColumnBasis(rank=rank, base=base, live=live_mask, singular_values=s, combinations=coef)


def pivoted_columns(M: np.ndarray, limit: int, floor: float = 0.0) -> list[int]:
    """Greedy column pivoting (the pivot order of QR with column pivoting), with ties broken by index.

    At each step the column with the largest norm after projecting out the columns already chosen is
    taken; norms within :data:`~bushing_pin.decisions.TIE_RTOL` of the largest count as equal and the
    lowest index wins, so the choice does not depend on the BLAS kernel's rounding (LAPACK's ``geqp3``
    takes the first of equal norms *as rounded*: unit-scaled columns all tie at the first pivot).
    Projection by classical Gram-Schmidt applied twice (orthogonal to working precision).

    Args:
        M: ``(k, n)`` columns to choose from.
        limit: at most this many columns.
        floor: stop when the best remaining norm is at or below this (same unit as the columns).

    Returns:
        Column indices in the order chosen.
    """
    W = np.array(M, dtype=float, copy=True)
    rows = W.shape[0]
    steps = min(limit, W.shape[1], rows)
    chosen: list[int] = []
    basis = np.zeros((rows, max(steps, 0)))  # the chosen directions, C order as np.column_stack builds them
    for j in range(steps):
        Q = basis[:, :j]
        norms = np.sqrt(np.einsum("ij,ij->j", W, W))
        norms[chosen] = -np.inf
        k = _first_best(norms)
        if not norms[k] > floor:
            break
        w = W[:, k]
        q = w - Q @ (Q.T @ w)
        q = q - Q @ (Q.T @ q)
        q /= np.sqrt(q.dot(q))  # np.linalg.norm's arithmetic, without its dispatch
        basis[:, j] = q
        W -= q[:, None] * (q @ W)[None, :]  # np.outer's products, in place
        chosen.append(k)
    return chosen


def _first_best(norms: np.ndarray) -> int:
    """:func:`~bushing_pin.decisions.argbest` of ``norms`` (maximising), inlined for the usual all-finite case.

    With a finite largest value (no NaN, no infinity; the ``-inf`` of columns already chosen aside) the lowest
    index within the tie band of the largest, as ``argbest``; otherwise ``argbest`` itself.
    """
    best = float(norms.max())
    if not np.isfinite(best):
        return argbest(norms)
    return int(np.argmax(norms >= best - TIE_RTOL * max(abs(best), 1.0)))


def _pivots(Rn: np.ndarray, rank: int, groups: np.ndarray | None, priority: Sequence[str]) -> np.ndarray:
    """Indices (into ``Rn``'s columns) of ``rank`` independent columns, group by group when given."""
    if rank == 0:
        return np.zeros(0, dtype=int)
    if fastpath.fast():  # group by group in one compiled pass (bushing_pin.linalg_jit)
        from bushing_pin.linalg_jit import pivot_pass

        order = {} if groups is None else {g: i for i, g in enumerate(dict.fromkeys(priority))}
        names: list[str] = [""] * Rn.shape[1] if groups is None else groups.tolist()
        rank_of = np.array([order.get(g, -1) for g in names], dtype=np.int64)
        return pivot_pass(np.ascontiguousarray(Rn, dtype=float), rank_of, len(order), rank, 0.0)
    kept: list[int] = []
    if groups is not None:
        Qk = np.zeros((Rn.shape[0], 0))
        for group in priority:
            cols = np.flatnonzero(groups == group)
            if cols.size == 0 or len(kept) >= rank:
                continue
            resid = Rn[:, cols] - Qk @ (Qk.T @ Rn[:, cols])
            kept += [int(cols[c]) for c in pivoted_columns(resid, rank - len(kept), floor=1e-7)]
            Qk, _ = np.linalg.qr(Rn[:, kept])
    if len(kept) != rank:  # no groups, or a numerical corner case: one pivoted pass over all columns
        kept = pivoted_columns(Rn, rank)
    return np.array(kept, dtype=int)
