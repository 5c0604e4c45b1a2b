"""The "true robot" and simulated measurement campaigns.

A true robot is the nominal chain with every error parameter drawn from a
zero-mean Gaussian with the given spreads (reproducible from a seed). It is
stored in the *pose* layout (tool frame, 6 parameters); the position and
distance layouts read the tool point off that frame.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np
import pinocchio as pin

from bushing_pin.calibration.identification.campaign import Campaign
from bushing_pin.calibration.identification.chain import Chain
from bushing_pin.calibration.identification.params import ParameterLayout, check_measurement
from bushing_pin.calibration.identification.residuals import Noise, matrix_to_quat
from bushing_pin.errors import InvalidParameter

#: Largest fraction of gross errors simulated: what ``calibrate fit``'s gross-error screen tells from good
#: measurements (it refuses more than a third, :data:`bushing_pin.calibration.identification.gross.MAX_GROSS_FRACTION`).
MAX_OUTLIER_FRACTION = 0.3


@dataclass(frozen=True)
class Spreads:
    """Standard deviations of the true robot's errors (m, rad).

    Attributes:
        placement_m, placement_rad: joint placement translation / rotation.
        offset_m, offset_rad: prismatic / revolute zero offsets.
        base_m, base_rad: measurement-system (base) frame.
        tool_m, tool_rad: measured frame on the tool.
    """

    placement_m: float = 1e-3
    placement_rad: float = 2e-3
    offset_m: float = 1e-3
    offset_rad: float = 2e-3
    base_m: float = 5e-3
    base_rad: float = 5e-3
    tool_m: float = 5e-3
    tool_rad: float = 5e-3

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not (np.isfinite(value) and value >= 0):
                raise InvalidParameter(f"spread {name} must be >= 0, got {value!r}")

    def vector(self, layout: ParameterLayout) -> np.ndarray:
        """Spread of every parameter of ``layout``, shape ``(size,)``."""
        return _spread_vector(self, layout).copy()

    def to_dict(self) -> dict[str, float]:
        """JSON-ready (SI)."""
        return asdict(self)


@functools.lru_cache(maxsize=64)
def _spread_vector(spreads: Spreads, layout: ParameterLayout) -> np.ndarray:
    """:meth:`Spreads.vector`, built once per spreads and layout (a Monte Carlo draws thousands of robots)."""
    return np.array([getattr(spreads, f"{g}_{u}") for g, u in zip(layout.groups, layout.units)])


@dataclass(frozen=True)
class TrueRobot:
    """A perturbed copy of the nominal chain.

    Attributes:
        layout: the pose layout of the chain.
        x: ``(layout.size,)`` true error parameters (SI).
        seed: the seed it was drawn from.
        spreads: the spreads it was drawn with.
    """

    layout: ParameterLayout
    x: np.ndarray
    seed: int
    spreads: Spreads

    def parameters(self, measurement: str, chain: Chain | None = None) -> np.ndarray:
        """The true parameter vector in the layout of ``measurement`` (marker points for position/distance).

        Args:
            measurement: ``position``, ``pose`` or ``distance``.
            chain: the chain the robot was drawn for (needed to turn a rotated marker frame's increment
                into its point offset; default: markers whose nominal frames are not rotated).
        """
        check_measurement(measurement)
        if measurement == "pose":
            return self.x.copy()
        lay = self.layout.with_measurement(measurement)
        out = np.zeros(lay.size)
        out[: lay.tool_slice.start] = self.x[: self.layout.tool_slice.start]
        for m in range(lay.n_markers):
            d6 = self.x[self.layout.marker_slice(m)]
            if chain is not None:
                out[lay.marker_slice(m)] = chain.point_from_frame(m, d6)
            else:
                out[lay.marker_slice(m)] = np.array(pin.exp6(pin.Motion(d6)).translation)
        return out

    def to_dict(self) -> dict:
        """JSON-ready: seed, spreads and the named parameters."""
        return {"seed": self.seed, "spreads": self.spreads.to_dict(), "parameters": self.layout.to_dict(self.x)}


def perturbed_model(chain: Chain, layout: ParameterLayout, x: np.ndarray) -> tuple[pin.Model, pin.SE3]:
    """A perturbed copy of the chain's Pinocchio model and the base placement (root in W).

    ``model.jointPlacements[j] = jointPlacements[j] * exp6(d_j) * exp(S_j o_j)`` (the offset folded
    into the placement, so the model takes the encoder readings), and every marker placed as identified:
    a marker that is a frame of the model moves that frame, another one is added as a frame of that name
    on its parent joint. FK of a marker's frame, premultiplied by the returned base, is its
    measurement of :meth:`Chain.predict`.
    """
    from bushing_pin.calibration.identification.chain import se3_exp

    x = layout.check(x)
    model = chain.model.copy()
    for k, j in enumerate(chain.joint_ids):
        offset = se3_exp(chain.axes[k] * x[layout.offset_slice][k])
        model.jointPlacements[j] = model.jointPlacements[j] * pin.SE3(se3_exp(x[layout.placement_slice(k)]) @ offset)
    for m, marker in enumerate(chain.markers):
        placement = pin.SE3(chain.marker_placement(m, x[layout.marker_slice(m)]))
        if model.existFrame(marker.name):
            fid = model.getFrameId(marker.name)
            frame = model.frames[fid]
            if int(frame.parentJoint) != int(model.frames[model.getFrameId(marker.frame)].parentJoint):
                raise InvalidParameter(f"marker {marker.name!r} is named like a frame on another joint")
            frame.placement = placement
            model.frames[fid] = frame
        else:
            parent_frame = model.getFrameId(marker.frame)
            frame = model.frames[parent_frame]
            model.addFrame(pin.Frame(marker.name, frame.parentJoint, parent_frame, placement, pin.FrameType.OP_FRAME))
    return model, pin.SE3(chain.base_nominal @ se3_exp(x[layout.base_slice]))


def true_robot(chain: Chain, spreads: Spreads | None = None, seed: int = 0) -> TrueRobot:
    """Draw a true robot: every error parameter ~ N(0, spread^2), from ``seed``."""
    spreads = spreads or Spreads()
    layout = chain.layout("pose")
    rng = np.random.default_rng(seed)
    x = rng.normal(size=layout.size) * spreads.vector(layout)
    return TrueRobot(layout=layout, x=x, seed=int(seed), spreads=spreads)


def cycle_pairs(n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` distance pairs ``(perm[k], perm[k + 1 mod n])``: every configuration is used twice, shape ``(n, 2)``."""
    if n < 3:
        raise InvalidParameter(f"distance campaigns need at least 3 configurations, got {n}")
    perm = rng.permutation(n)
    return np.stack([perm, np.roll(perm, -1)], axis=1)


def measure(
    chain: Chain,
    robot: TrueRobot,
    Q: np.ndarray,
    measurement: str,
    noise: Noise,
    rng: np.random.Generator | int = 0,
    outlier_fraction: float = 0.0,
    outlier_size: float = 2e-3,
    pairs: np.ndarray | None = None,
) -> Campaign:
    """Simulate a campaign on the true robot: every marker of ``chain`` at every configuration.

    Args:
        chain: the nominal chain (its markers are measured).
        robot: the true robot.
        Q: ``(N, nq)`` configurations (m, rad).
        measurement: ``"position"``, ``"pose"`` or ``"distance"``.
        noise: Gaussian noise: ``sigma`` per axis (m) / per distance (m), ``sigma_rot`` per axis (rad).
        rng: generator or seed for noise, outliers and pairs.
        outlier_fraction: fraction in [0, :data:`MAX_OUTLIER_FRACTION`] of measurements replaced by gross
            errors: exactly ``round(outlier_fraction * K)`` of them, drawn at random (per :data:`CHUNK`
            of :func:`simulate_campaign`).
        outlier_size: size of a gross error (m; for rotations ``outlier_size * sigma_rot / sigma`` rad),
            in a random direction.
        pairs: ``(K, 2)`` distance pairs (default :func:`cycle_pairs`), used for every marker.

    Returns:
        The :class:`Campaign` (measurement frame W); observations ordered configuration by
        configuration, every marker at each (distances: pair by pair, every marker at each).
    """
    check_measurement(measurement)
    if not 0.0 <= outlier_fraction <= MAX_OUTLIER_FRACTION:
        raise InvalidParameter(f"outlier_fraction must be in [0, {MAX_OUTLIER_FRACTION}], got {outlier_fraction}")
    gen = np.random.default_rng(rng)
    Q = chain.check_q(Q)
    layout = robot.layout
    pred = chain.predict(robot.x, Q, layout, jacobian=False)
    names = tuple(chain.model.names[1:])
    N, M = Q.shape[0], len(chain.markers)
    markers = chain.marker_names
    if measurement == "distance":
        pairs = cycle_pairs(N, gen) if pairs is None else np.asarray(pairs, dtype=int)
        pairs_k = np.repeat(pairs, M, axis=0)
        mk = np.tile(np.arange(M), pairs.shape[0])
        d = np.linalg.norm(pred.p[pairs_k[:, 1], mk] - pred.p[pairs_k[:, 0], mk], axis=1)
        d = d + gen.normal(0.0, noise.sigma, d.shape)
        bad = _gross(gen, d.shape[0], outlier_fraction)
        d[bad] += outlier_size * gen.choice([-1.0, 1.0], bad.sum())
        return Campaign("distance", names, Q, pairs=pairs_k, distances=d, markers=markers, marker=mk)
    K = N * M
    config, mk = np.repeat(np.arange(N), M), np.tile(np.arange(M), N)
    points = pred.p.reshape(K, 3) + gen.normal(0.0, noise.sigma, (K, 3))
    bad = _gross(gen, K, outlier_fraction)
    points[bad] += outlier_size * _unit(gen, bad.sum())
    if measurement == "position":
        return Campaign("position", names, Q, points=points, markers=markers, config=config, marker=mk)
    w = gen.normal(0.0, noise.sigma_rot, (K, 3))
    w[bad] += outlier_size * noise.sigma_rot / noise.sigma * _unit(gen, bad.sum())
    R = np.array([pin.exp3(wk) @ Rk for wk, Rk in zip(w, pred.R.reshape(K, 3, 3))])
    return Campaign("pose", names, Q, points=points, quats=matrix_to_quat(R), markers=markers, config=config, marker=mk)


#: The standard deviation that stands for "noise-free" (m, rad): the held-out truth of a simulation.
EXACT = Noise(sigma=1e-300, sigma_rot=1e-300)
#: Configurations measured per chunk (bounded memory for large campaigns).
CHUNK = 2000


def simulate_campaign(
    chain: Chain,
    robot: TrueRobot,
    Q: np.ndarray,
    measurement: str,
    noise: Noise,
    rng: np.random.Generator | int = 0,
    outlier_fraction: float = 0.0,
    outlier_size: float = 2e-3,
    *,
    progress: Callable[[int], object] | None = None,
) -> Campaign:
    """:func:`measure` over ``Q`` in chunks of :data:`CHUNK` configurations, with progress.

    The same draws as one :func:`measure` call per chunk; ``progress(k)`` is called with the number of
    configurations done in each chunk (the CLI passes a progress bar's ``update``; default silent).
    """
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    campaign = None
    for start in range(0, len(Q), CHUNK):
        part = measure(chain, robot, Q[start : start + CHUNK], measurement, noise, gen, outlier_fraction, outlier_size)
        campaign = part if campaign is None else campaign.concatenate(part)
        if progress is not None:
            progress(len(Q[start : start + CHUNK]))
    if campaign is None:
        raise InvalidParameter("a campaign needs at least one configuration")
    return campaign


def held_out_campaign(
    chain: Chain, robot: TrueRobot, n: int, measurement: str, rng: np.random.Generator | int = 0
) -> Campaign:
    """Noise-free measurements (:data:`EXACT`) of ``n`` random configurations: the truth to validate against.

    For distances the pairs are a cycle through the configurations (every configuration used twice).
    """
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    Q = chain.random_configurations(gen, n)
    pairs = cycle_pairs(len(Q), gen) if measurement == "distance" else None
    return measure(chain, robot, Q, measurement, EXACT, gen, pairs=pairs)


def _gross(gen: np.random.Generator, K: int, fraction: float) -> np.ndarray:
    """``(K,)`` mask of exactly ``round(fraction * K)`` random measurements (K uniform draws, as before)."""
    order = np.argsort(gen.random(K), kind="stable")
    bad = np.zeros(K, dtype=bool)
    bad[order[: int(np.floor(fraction * K + 0.5))]] = True
    return bad


def _unit(gen: np.random.Generator, n: int) -> np.ndarray:
    v = gen.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)
