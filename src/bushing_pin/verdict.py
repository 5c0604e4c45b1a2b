"""Self-checks of an estimator: every estimate is checked before it is answered.

An estimator builds a few :class:`Check` objects (its convergence, its variance factor against the
chi-square band, each standard error against the size of what it estimates, the structure of its
residuals per profile or pose) and hands them to :func:`judge`. A failed check is a refusal:
:class:`~bushing_pin.errors.Untrustworthy` (exit status 3), one line naming the check and its figure,
nothing written. With ``accept_suspect=True`` (the CLI's ``--accept-suspect``) the failure is a loud
warning instead and the :class:`Verdict` goes into the report.

Builders for the common checks: :func:`convergence`, :func:`variance_factor`, :func:`relative_se`,
:func:`group_structure`. :data:`TABLE` documents every check of every estimator (check, threshold,
why); the README's ``checks`` block is generated from it.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from bushing_pin.errors import InvalidParameter, Untrustworthy

#: Two-sided false-alarm probability of the chi-square checks on data that satisfy the model.
FALSE_ALARM = 1e-6


@dataclass(frozen=True)
class Check:
    """One self-check of an estimate.

    Attributes:
        name: short name, e.g. ``"radius standard error"``.
        figure: the measured figure (its unit in ``unit``).
        threshold: the limit it is compared with (same unit), or ``(low, high)`` for a band.
        passed: the figure is within the threshold.
        why: one sentence: what a failure means.
        unit: unit of ``figure`` and ``threshold`` (``""``: dimensionless).
    """

    name: str
    figure: float
    threshold: float | tuple[float, float]
    passed: bool
    why: str
    unit: str = ""

    def describe(self) -> str:
        """``name figure (allowed ...)`` in one line."""
        unit = f" {self.unit}" if self.unit else ""
        if isinstance(self.threshold, tuple):
            lo, hi = self.threshold
            allowed = f"allowed [{lo:.3g}, {hi:.3g}]{unit}"
        else:
            allowed = f"allowed <= {self.threshold:.3g}{unit}"
        return f"{self.name} {self.figure:.3g}{unit} ({allowed}): {self.why}"

    def to_dict(self) -> dict[str, object]:
        """JSON-ready dict."""
        thr = list(self.threshold) if isinstance(self.threshold, tuple) else self.threshold
        return {
            "check": self.name,
            "figure": _json_float(self.figure),
            "threshold": thr,
            "unit": self.unit,
            "passed": self.passed,
            "why": self.why,
        }


def _json_float(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


@dataclass(frozen=True)
class Verdict:
    """Every check of one estimate.

    Attributes:
        estimator: what was estimated, e.g. ``"cylinder fit"``.
        checks: the checks, in the order they were made.
        accepted_suspect: a failed check was overridden (``--accept-suspect``).
    """

    estimator: str
    checks: tuple[Check, ...]
    accepted_suspect: bool = False

    @property
    def trusted(self) -> bool:
        """Every check passed."""
        return all(c.passed for c in self.checks)

    @property
    def failed(self) -> tuple[Check, ...]:
        """The checks that failed."""
        return tuple(c for c in self.checks if not c.passed)

    def summary(self) -> str:
        """One line: ``trusted`` or the failed checks with their figures."""
        if self.trusted:
            return f"{self.estimator}: all {len(self.checks)} self-checks passed"
        return f"{self.estimator} is untrustworthy: " + "; ".join(c.describe() for c in self.failed)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready dict: ``trusted``, ``accepted_suspect`` and every check."""
        return {
            "estimator": self.estimator,
            "trusted": self.trusted,
            "accepted_suspect": self.accepted_suspect,
            "checks": [c.to_dict() for c in self.checks],
        }


def warn(message: str) -> None:
    """Print a loud one-line warning on stderr."""
    print(f"WARNING: {message}", file=sys.stderr)


def judge(
    estimator: str,
    checks: Iterable[Check],
    *,
    accept_suspect: bool = False,
    on_suspect: Callable[[str], None] = warn,
) -> Verdict:
    """The verdict on an estimate; raises when a check failed, unless ``accept_suspect``.

    Args:
        estimator: what was estimated (first words of the message).
        checks: its checks.
        accept_suspect: a failed check is a warning (through ``on_suspect``), not a refusal.
        on_suspect: where the warning goes (default: one line on stderr).

    Returns:
        The :class:`Verdict` (``accepted_suspect`` set when a failure was overridden).

    Raises:
        Untrustworthy: a check failed and ``accept_suspect`` is False; the message names the failed
            checks and their figures, and ends with how to override.
    """
    verdict = Verdict(estimator, tuple(checks))
    if verdict.trusted:
        return verdict
    if not accept_suspect:
        raise Untrustworthy(f"{verdict.summary()} (refused; --accept-suspect to use it anyway)", verdict)
    verdict = Verdict(estimator, verdict.checks, accepted_suspect=True)
    on_suspect(f"{verdict.summary()} (accepted with --accept-suspect)")
    return verdict


# ------------------------------------------------------------------ builders


def relative_gradient(J: np.ndarray, f: np.ndarray) -> float:
    """``max_k |J_k . f| / (|J_k| |f|)`` of residuals ``f (n,)`` and their Jacobian ``J (n, p)`` (0 at a minimum).

    The figure :func:`convergence` judges; 0 for a Jacobian without columns. Whitened residuals and a
    whitened Jacobian give the same figure as raw ones scaled alike (it is scale-free).
    """
    grad = np.abs(J.T @ f)
    norms = np.maximum(np.linalg.norm(J, axis=0), 1e-300)
    return float(np.max(grad / (norms * max(float(np.linalg.norm(f)), 1e-300)))) if grad.size else 0.0


def convergence(converged: bool, relative_gradient: float, tolerance: float, name: str = "convergence") -> Check:
    """The solver met its stopping rule: relative gradient ``max |J_k . r| / (|J_k| |r|)`` at most ``tolerance``."""
    figure = float(relative_gradient)
    return Check(
        name,
        figure,
        float(tolerance),
        bool(converged) and math.isfinite(figure) and figure <= tolerance,
        "the solver stopped away from a minimum",
    )


def chi2_band(dof: int, false_alarm: float = FALSE_ALARM) -> tuple[float, float]:
    """Two-sided band of ``chi2(dof) / dof`` holding with probability ``1 - false_alarm``."""
    from scipy.special import chdtri  # inverse of the upper tail (scipy.stats costs a second to import)

    if dof < 1:
        raise InvalidParameter(f"degrees of freedom = {dof!r} must be >= 1")
    return float(chdtri(dof, 1.0 - 0.5 * false_alarm) / dof), float(chdtri(dof, 0.5 * false_alarm) / dof)


def variance_factor(
    factor: float,
    dof: int,
    *,
    slack: tuple[float, float] = (1.0, 1.0),
    name: str = "variance factor",
    why: str = "the residuals do not match the stated noise (wrong unit, noise figure or model)",
) -> Check:
    """The a-posteriori variance factor ``r^T W r / dof`` against its chi-square band.

    Args:
        factor: the variance factor (1 when the stated noise is right).
        dof: its degrees of freedom.
        slack: ``(low, high)`` multipliers widening the band for a model known to be approximate
            (e.g. ``(0.25, 4)``: the stated noise may be off by a factor 2 either way).
        name: name of the check.
        why: what a failure means.
    """
    lo, hi = chi2_band(max(int(dof), 1))
    band = (lo * slack[0], hi * slack[1])
    f = float(factor)
    return Check(name, f, band, math.isfinite(f) and band[0] <= f <= band[1], why)


def relative_se(name: str, se: float, size: float, limit: float, what: str) -> Check:
    """A standard error against the size of what it estimates: ``se / |size|`` at most ``limit``.

    A radius known to +- 550 m is no answer, whatever the solver says.
    """
    ratio = float(se) / max(abs(float(size)), 1e-300)
    ok = math.isfinite(ratio) and ratio <= limit
    return Check(name, ratio, float(limit), ok, f"{what} is not determined by the data")


def _group_index(g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(g, return_inverse=True, return_counts=True)[1:]``: each label's group index and the counts.

    Small non-negative integer labels (profile or pose numbers) are counted with ``bincount`` (no sort);
    the result is the same arrays.
    """
    if g.ndim == 1 and g.size and (g.dtype.kind == "i" or (g.dtype.kind == "u" and g.dtype.itemsize < 8)):
        lo, hi = int(g.min()), int(g.max())
        if lo >= 0 and hi <= 4 * g.size + 1024:
            per_label = np.bincount(g, minlength=hi + 1)
            present = per_label > 0
            return (np.cumsum(present) - 1)[g], per_label[present]
    _, inverse, counts = np.unique(g, return_inverse=True, return_counts=True)
    return inverse, counts


def group_structure(
    residuals: np.ndarray,
    groups: np.ndarray,
    sigma: float | None = None,
    *,
    name: str = "residual structure",
    what: str = "profile",
    min_size: int = 3,
    false_alarm: float = FALSE_ALARM,
    max_bias: float = 0.0,
) -> Check:
    """Residual structure per group (profile, pose, arc sector): the group means against their scatter.

    Under the model each group's mean residual is ``N(0, sigma^2 / n_g)``; the statistic is
    ``sum mean_g^2 / (sigma^2 / n_g + (max_bias sigma)^2) / G`` over the ``G`` groups of at least
    ``min_size`` residuals, compared with the upper end of the ``chi2(G) / G`` band. A wrong model (a
    wrong radius on an arc, a pose whose residual is a bias) gives group means far beyond their
    scatter. ``sigma`` is the noise (same unit as ``residuals``), by default the pooled scatter within
    the groups (a wrong model inflates a global scale, not the scatter within a small group);
    ``max_bias`` (in units of ``sigma``) is a systematic error tolerated in every group (a real part
    is not a perfect cylinder).

    Returns the check; with fewer than two groups it passes with figure 0 (nothing to compare).
    """
    r = np.asarray(residuals, dtype=float)
    g = np.asarray(groups)
    if r.shape != g.shape:
        raise InvalidParameter(f"residuals {r.shape} and groups {g.shape} must have the same shape")
    inverse, counts = _group_index(g)
    sums = np.bincount(inverse, weights=r, minlength=len(counts))
    keep = counts >= min_size
    G = int(keep.sum())
    if G < 2 or (sigma is not None and not sigma > 0):
        return Check(name, 0.0, 1.0, True, f"too few {what}s to compare")
    means = sums[keep] / counts[keep]
    if sigma is None:  # the pooled scatter of the residuals about their group means
        dev = r - (sums / counts)[inverse]
        sigma = float(np.sqrt(np.sum(dev[keep[inverse]] ** 2) / max(int(counts[keep].sum()) - G, 1)))
        if not sigma > 0:
            return Check(name, 0.0, 1.0, True, f"no scatter within the {what}s")
    var = sigma**2 / counts[keep] + (max_bias * sigma) ** 2
    stat = float(np.sum(means**2 / var) / G)
    _, hi = chi2_band(G, false_alarm)
    return Check(
        name,
        stat,
        hi,
        math.isfinite(stat) and stat <= hi,
        f"the residuals are systematic per {what} (mean residual per {what} beyond its scatter: wrong model)",
    )


# ------------------------------------------------------------------ documentation

#: Every self-check: ``(estimator, check, threshold, why)``; the README's ``checks`` block.
TABLE: list[tuple[str, str, str, str]] = []


def document(rows: Sequence[tuple[str, str, str, str]]) -> None:
    """Add an estimator's checks to :data:`TABLE` (each row once)."""
    for row in rows:
        if row not in TABLE:
            TABLE.append(row)


def markdown_table() -> str:
    """:data:`TABLE` as a Markdown table (imports the estimators that document their checks)."""
    import importlib

    for module in _DOCUMENTED:
        importlib.import_module(module)
    lines = ["| estimator | check | threshold | why |", "|---|---|---|---|"]
    cell = lambda text: text.replace("|", "\\|")  # noqa: E731 (a pipe inside a cell ends it)
    # estimators alphabetically (whatever imported them first), each one's checks in its own order (stable)
    rows = sorted(TABLE, key=lambda row: row[0])
    lines += [f"| {cell(e)} | {cell(c)} | {cell(t)} | {cell(w)} |" for e, c, t, w in rows]
    return "\n".join(lines)


#: Modules whose import documents their checks (add yours).
_DOCUMENTED = [
    "bushing_pin.scan.cylinder_checks",
    "bushing_pin.calibration.hand_eye.checks",
    "bushing_pin.calibration.identification.fit_checks",
    "bushing_pin.calibration.identification.session_checks",
    "bushing_pin.commission.held_out",
    "bushing_pin.load.fea_checks",
    "bushing_pin.load.elastic_checks",
    "bushing_pin.magnitude",
]
