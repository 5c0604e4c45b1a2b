"""The uncertainty budget: each term's share, the total, the probability that each hook meets its hole, GO / NO-GO.

:func:`uncertainty_budget` adds the independent sources of :mod:`~bushing_pin.budget.sensitivity` up per
term (a-f) and station; the totals are their sum (first-order propagation of independent sources). The
distribution of the error is that of the linear model with every source drawn as it is (the joints'
quantisation and backlash are uniform and two-valued, not Gaussian), sampled (100,000 draws per station, seeded):

* ``p_hit[hook]``: the probability that the rope mouth lands within the hoisting hole's clearance of its
  target (the 3-D distance, ``landing_error_m``) at the hook-up; ``p_both`` for both at once;
* the **decision**: GO when ``p_both`` reaches the required confidence (default 99.7 %), else NO-GO; and the
  term to reduce first: the one whose removal raises ``p_both`` most (ties: the largest share of the
  variance), with what reduces it;
* the predicted 95 % region of each hook: the ellipsoid of its covariance whose size holds 95 % of the
  linear model's draws (for Gaussian sources the chi-square one, 2.80 standard deviations);
  :mod:`~bushing_pin.budget.montecarlo` checks it against end-to-end trials.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bushing_pin.blas import single_blas_thread
from bushing_pin.budget.execution import HOOKS, Stations
from bushing_pin.budget.sensitivity import TERMS, Source
from bushing_pin.errors import InvalidParameter
from bushing_pin.io import q_json
from bushing_pin.plotting import png_bytes

#: Draws of the linear model behind the probabilities and the 95 % regions.
DRAWS = 100_000


@dataclass(frozen=True, kw_only=True)
class StationBudget:
    """The budget at one station (SI).

    Attributes:
        name: ``"hook-up"`` or ``"line -0.600 m"``.
        shift: the holes' place along the axis (m).
        loaded: the bushing hangs on the hooks.
        covariance: ``(6, 6)`` of ``[hook_tcp; upper_hook]`` errors (m^2).
        terms: ``{term: (6, 6)}`` each term's covariance (m^2).
        region95: ``{hook: k}``: the hook's 95 % ellipsoid is ``e^T C^-1 e <= k^2``.
        rp: ``{hook: m}``: ISO 9283 pose repeatability ``RP = mean + 3 std`` of the distances to the barycentre
            of the repeatability term alone (the joints, and the payload on the loaded line).
        q: ``{joint: value}`` the commanded configuration (m, rad).
    """

    name: str
    shift: float
    loaded: bool
    covariance: np.ndarray
    terms: dict[str, np.ndarray]
    region95: dict[str, float]
    rp: dict[str, float]
    q: dict[str, float] = field(default_factory=dict)

    def rms(self, hook: str, term: str | None = None) -> float:
        """RMS 3-D error of ``hook`` (m): ``sqrt(trace)`` of its block, of one term or the total."""
        k = HOOKS.index(hook)
        C = self.covariance if term is None else self.terms[term]
        return float(np.sqrt(np.trace(C[3 * k : 3 * k + 3, 3 * k : 3 * k + 3])))

    def share(self, hook: str, term: str) -> float:
        """The term's share of the hook's variance (0..1; 0 when the hook has no error at all)."""
        total = self.rms(hook) ** 2
        return self.rms(hook, term) ** 2 / total if total > 0 else 0.0

    def to_dict(self) -> dict[str, object]:
        """JSON-ready (SI): per hook the total and each term's RMS (m) and share."""
        return {
            "name": self.name,
            "shift_m": self.shift,
            "loaded": self.loaded,
            "q": dict(self.q),
            "rms_m": {h: self.rms(h) for h in HOOKS},
            "terms_m": {t: {h: self.rms(h, t) for h in HOOKS} for t in self.terms},
            "shares": {t: {h: self.share(h, t) for h in HOOKS} for t in self.terms},
            "covariance_m2": self.covariance.tolist(),
            "region95_k": dict(self.region95),
            "iso9283_rp_m": dict(self.rp),
        }


@dataclass(frozen=True, kw_only=True)
class Budget:
    """The uncertainty budget and the go / no-go at the hoisting holes (SI).

    Attributes:
        stations: the hook-up, then the loaded extraction line.
        clearance: the hoisting hole's clearance: how far the rope mouth may land from its target (m).
        confidence: the required probability that both hooks meet their holes.
        p_hit: ``{hook: p}`` at the hook-up.
        p_both: both at once.
        decision: ``"GO"`` or ``"NO-GO"``.
        reduce_first: the term to reduce first (a key of :data:`~bushing_pin.budget.sensitivity.TERMS`).
        p_both_without: ``{term: p}``: ``p_both`` if that term were zero.
        sources: the sources (for the Monte Carlo and the plots).
        draws: draws of the linear model behind the probabilities: when every draw lands inside, the miss
            probability is below ``3 / draws`` (95 %, the rule of three).
    """

    stations: tuple[StationBudget, ...]
    clearance: float
    confidence: float
    p_hit: dict[str, float]
    p_both: float
    decision: str
    reduce_first: str
    p_both_without: dict[str, float]
    sources: tuple[Source, ...] = field(repr=False, default=())
    draws: int = DRAWS

    @property
    def hookup(self) -> StationBudget:
        """The hook-up station."""
        return self.stations[0]

    @property
    def advice(self) -> str:
        """What to do about :attr:`reduce_first`."""
        return TERMS[self.reduce_first][1]

    def line(self) -> str:
        """The GO / NO-GO line for people."""
        p = ", ".join(f"{h} {_percent(v, self.draws)}" for h, v in self.p_hit.items())
        verdict = (
            f"{self.decision}: both hooks meet their holes (clearance {self.clearance * 1e3:.2f} mm) with "
            f"probability {_percent(self.p_both, self.draws)} ({p}); required {100 * self.confidence:.1f} %"
        )
        reduce = f"; reduce first: {TERMS[self.reduce_first][0]} - {self.advice}"
        return verdict + reduce

    def table(self) -> str:
        """The budget as a table: per station and hook, each term's RMS 3-D error (mm) and share."""
        names = list(TERMS)
        short = {
            "calibration": "calibration",
            "hand_eye": "hand-eye",
            "cylinder_fit": "cyl. fit",
            "deflection": "deflection",
            "repeatability": "repeatab.",
            "tracker": "tracker",
        }
        head = f"{'station':14s} {'hook':10s} " + " ".join(f"{short[n]:>14s}" for n in names) + f" {'total':>8s}"
        head += f" {'ISO RP':>7s}"
        lines = [head, "-" * len(head)]
        for st in self.stations:
            for h in HOOKS:
                cells = " ".join(f"{st.rms(h, n) * 1e3:.4f} ({100 * st.share(h, n):2.0f}%)".rjust(14) for n in names)
                lines.append(f"{st.name:14s} {h:10s} {cells} {st.rms(h) * 1e3:8.4f} {st.rp[h] * 1e3:7.4f}")
        lines.append(
            "(RMS 3-D error in mm, share of the variance in brackets; the terms add in quadrature to the total; "
            "ISO RP: the repeatability term's mean + 3 std distance to its barycentre, mm)"
        )
        return "\n".join(lines)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready: ``budget`` (terms, m), ``p_hit`` per hook, ``decision`` and the rest (SI)."""
        hu = self.hookup
        return {
            "budget": {
                "terms_m": {t: {h: hu.rms(h, t) for h in HOOKS} for t in TERMS},
                "total_m": {h: hu.rms(h) for h in HOOKS},
                "labels": {t: TERMS[t][0] for t in TERMS},
                "stations": [s.to_dict() for s in self.stations],
            },
            "p_hit": dict(self.p_hit),
            "p_both": self.p_both,
            "decision": self.decision,
            "reduce_first": {
                "term": self.reduce_first,
                "label": TERMS[self.reduce_first][0],
                "action": self.advice,
            },
            "p_both_without": dict(self.p_both_without),
            "clearance_m": self.clearance,
            "confidence": self.confidence,
            "p_draws": self.draws,
        }

    def png(self) -> bytes:
        """Bar chart: each term's RMS 3-D error per hook at the hook-up and the extracted end (PNG bytes)."""
        import matplotlib.pyplot as plt

        fig = self.figure()
        try:
            return png_bytes(fig)
        finally:
            plt.close(fig)

    def figure(self):
        """The figure of :meth:`png` (matplotlib, Agg): the bars and the hole clearance as a dashed line (mm)."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        names = list(TERMS)
        ends = [self.stations[0], self.stations[-1]]
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
        x = np.arange(len(names) + 1)
        for ax, st in zip(axes, ends):
            for j, h in enumerate(HOOKS):
                vals = [st.rms(h, n) * 1e3 for n in names] + [st.rms(h) * 1e3]
                ax.bar(x + (j - 0.5) * 0.38, vals, 0.38, label=h)
            ax.set_xticks(
                x,
                [TERMS[n][0].rsplit(" (", 1)[0] for n in names] + ["total"],
                rotation=30,
                ha="right",
            )
            ax.axhline(
                self.clearance * 1e3, color="k", ls="--", lw=1, label=f"hole clearance {self.clearance * 1e3:.2f} mm"
            )
            ax.set_title(f"{st.name}{' (loaded)' if st.loaded else ''}")
            ax.grid(axis="y", alpha=0.3)
        axes[0].set_ylabel("RMS 3-D error (mm)")
        axes[0].legend()
        fig.suptitle(
            f"{self.decision}: P(both hooks within {self.clearance * 1e3:.2f} mm of their holes) "
            f"{_percent(self.p_both, self.draws, '= ')} (required {100 * self.confidence:.1f} %); reduce first: "
            f"{TERMS[self.reduce_first][0]}",
            fontsize=9,
        )
        # fixed margins for this fixed size (tight_layout measured every label: most of the figure's time)
        fig.subplots_adjust(left=0.1, right=0.985, bottom=0.28, top=0.845, wspace=0.26)
        return fig


def _percent(p: float, draws: int, equals: str = "") -> str:
    """A probability in percent; when every draw lands inside, the 95 % bound of the rule of three (``3 / draws``)."""
    return f"> {100 * (1 - 3 / draws):.3f} %" if p >= 1.0 else f"{equals}{100 * p:.3f} %"


def _rp(e: np.ndarray) -> float:
    """ISO 9283 RP of ``(n, 3)`` positions: mean + 3 std of the distances to their barycentre (m)."""
    ell = np.linalg.norm(e - e.mean(axis=0), axis=1)
    return float(ell.mean() + 3.0 * ell.std(ddof=1))


def mahalanobis2(e: np.ndarray, C: np.ndarray) -> np.ndarray:
    """``(n,)`` squared Mahalanobis distances ``e^T C^+ e`` of errors ``(n, 3)`` (m) for a covariance ``C`` (m^2).

    The pseudo-inverse: a source that acts along fewer than three axes (one joint's backlash) leaves ``C``
    singular, and an error along an axis it does not excite is then not counted.
    """
    return np.einsum("ni,ij,nj->n", e, np.linalg.pinv(C, rcond=1e-10, hermitian=True), e)


def _draws(sources: list[Source], rng: np.random.Generator, n: int, station: int) -> dict[str, np.ndarray]:
    """``{term: (n, 6)}`` draws of each term's error at one station."""
    out: dict[str, np.ndarray] = {}
    for s in sources:
        d = s.sample(rng, n, station)
        out[s.term] = out[s.term] + d if s.term in out else d
    return out


def _p(e: np.ndarray, clearance: float) -> tuple[np.ndarray, float]:
    """``((2,) p per hook, p both)`` of draws ``(n, 6)``."""
    inside = np.linalg.norm(e.reshape(-1, 2, 3), axis=2) <= clearance
    return inside.mean(axis=0), float(inside.all(axis=1).mean())


def uncertainty_budget(
    sources: list[Source],
    stations: Stations,
    clearance: float,
    confidence: float = 0.997,
    seed: int = 0,
    draws: int = DRAWS,
) -> Budget:
    """Add the sources up per term and station, and decide (module docstring).

    Args:
        sources: the independent sources (:func:`~bushing_pin.budget.sensitivity.error_sources`).
        stations: the stations they act at.
        clearance: the hoisting hole's clearance (m).
        confidence: the required probability that both hooks meet their holes.
        seed: seed of the draws of the linear model.
        draws: draws of the linear model per station.

    Raises:
        InvalidParameter: a clearance <= 0 or a confidence outside (0, 1).
    """
    return pooled_budget([(sources, stations)], clearance, confidence, seed, draws)


def pooled_budget(
    sets: list[tuple[list[Source], Stations]],
    clearance: float,
    confidence: float = 0.997,
    seed: int = 0,
    draws: int = DRAWS,
) -> Budget:
    """The budget of a mixture of commissionings: what to expect before the robot is measured.

    Each set is one commissioning's sources (its world's scan geometry, its calibration); the error is drawn
    from each with equal odds, so the covariances are the sets' mean and the probabilities and the 95 %
    regions those of the mixture. One set is :func:`uncertainty_budget`. The stations' names, places and
    configurations are the first set's.

    Raises:
        InvalidParameter: no set, a clearance <= 0 or a confidence outside (0, 1).
    """
    if not sets:
        raise InvalidParameter("a pooled budget needs at least one commissioning's sources")
    if not (np.isfinite(clearance) and clearance > 0):
        raise InvalidParameter(f"the hoisting hole's clearance = {clearance!r} m must be > 0")
    if not 0.0 < confidence < 1.0:
        raise InvalidParameter(f"confidence = {confidence!r} must be in (0, 1), e.g. 0.997")
    stations = sets[0][1]
    per_term = {t: np.zeros((len(stations.q), 6, 6)) for t in TERMS}
    for sources, _ in sets:
        for s in sources:
            per_term[s.term] = per_term[s.term] + s.station_covariance() / len(sets)
    total = np.sum(list(per_term.values()), axis=0)
    with single_blas_thread():
        return _budget([src for src, _ in sets], stations, clearance, confidence, seed, draws, total, per_term)


def _mixture_draws(sets: list[list[Source]], rng: np.random.Generator, n: int, station: int) -> dict[str, np.ndarray]:
    """``{term: (n, 6)}``: ``n / len(sets)`` draws from each set (the first takes the remainder)."""
    counts = [n // len(sets)] * len(sets)
    counts[0] += n - sum(counts)
    parts = [_draws(src, rng, c, station) for src, c in zip(sets, counts)]
    return {t: np.concatenate([p.get(t, np.zeros((c, 6))) for p, c in zip(parts, counts)]) for t in parts[0]}


def _budget(
    sets: list[list[Source]],
    stations: Stations,
    clearance: float,
    confidence: float,
    seed: int,
    draws: int,
    total: np.ndarray,
    per_term: dict[str, np.ndarray],
) -> Budget:
    rng = np.random.default_rng(seed)
    region, rp = [], []
    for k in range(len(stations.q)):
        drawn = _mixture_draws(sets, rng, draws, k)
        e = np.sum(list(drawn.values()), axis=0)
        if k == 0:
            terms0, e0 = drawn, e
        r = {}
        for j, h in enumerate(HOOKS):
            C = total[k, 3 * j : 3 * j + 3, 3 * j : 3 * j + 3]
            ek = e[:, 3 * j : 3 * j + 3]
            m2 = mahalanobis2(ek, C)
            r[h] = float(np.sqrt(np.quantile(m2, 0.95)))
        region.append(r)
        rep = drawn.get("repeatability", np.zeros((draws, 6)))
        rp.append({h: _rp(rep[:, 3 * j : 3 * j + 3]) for j, h in enumerate(HOOKS)})
    st = tuple(
        StationBudget(
            name=stations.names[k],
            shift=float(stations.shift[k]),
            loaded=bool(stations.loaded[k]),
            covariance=total[k],
            terms={t: per_term[t][k] for t in TERMS},
            region95=region[k],
            rp=rp[k],
            q=q_json(stations.joint_names, stations.q[k]),
        )
        for k in range(len(stations.q))
    )
    p_hook, p_both = _p(e0, clearance)
    without = {t: _p(e0 - terms0[t], clearance)[1] if t in terms0 else p_both for t in TERMS}
    gain = {t: without[t] - p_both for t in TERMS}
    shares = {t: max(st[0].share(h, t) for h in HOOKS) for t in TERMS}
    first = max(TERMS, key=lambda t: (round(gain[t], 6), shares[t]))
    return Budget(
        stations=st,
        clearance=float(clearance),
        confidence=float(confidence),
        p_hit=dict(zip(HOOKS, p_hook.tolist())),
        p_both=p_both,
        decision="GO" if p_both >= confidence else "NO-GO",
        reduce_first=first,
        p_both_without=without,
        sources=tuple(sets[0]),
        draws=int(draws),
    )
