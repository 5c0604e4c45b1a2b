"""A simulated commissioning, world and belief apart: what the budget propagates and the Monte Carlo repeats.

:class:`CommissioningSettings` is what is fixed before the robot is measured (the campaign's poses, the
artefact's stations, the instruments' noise, the payload and the FEA's uncertainty);
:func:`prepare` compiles it once on the nominal robot. :func:`commission` then draws one world and
runs what the software does:

1. **world**: a true robot (geometric errors of :class:`~bushing_pin.calibration.identification.simulate.Spreads`,
   every marker frame off by 5 mm / 5 mrad, the scanner's mount included), the true sphere, the true
   bushing, the true stiffness (the FEA's four figures off by ``fea_uncertainty``);
2. **geometric calibration** from a *position* campaign of ``hook_tcp``, ``upper_hook`` and
   ``lower_scanner`` (a reflector on each; the scanner's orientation stays unknown);
3. **hand-eye**: the tracker measures the sphere's centre, the true robot scans it from the planned
   stations, :func:`~bushing_pin.calibration.hand_eye.joints.fit_scanner` places the scanner on the calibrated model,
   the calibration's estimate of the scanner's origin a prior of the fit (as the demo pipeline's
   ``step_scanner``: :func:`~bushing_pin.calibration.hand_eye.origin.from_calibration`);
4. **bushing**: the tracker's measurement of the bushing (its hoisting holes) is the belief's scene; the true
   robot scans the true bushing at the model's commands, the fit aims both hooks
   (:func:`~bushing_pin.scan.localise`).

Assumptions stated once: the profiles are taken at the joint values the encoders read (the joints'
repeatability acts at the execution, not in the scans); the tracker's noise is the same per axis for
the campaign, the sphere's centre and the bushing's holes.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from bushing_pin import fastpath
from bushing_pin.budget.fea_newton_jit import fea_newton_kernel
from bushing_pin.budget.rooted import tracker_model
from bushing_pin.calibration.hand_eye import (
    DEFAULT_SPHERE,
    ArtefactPrior,
    ArtefactScan,
    HandEyeResult,
    OriginPrior,
    SphereArtefact,
    from_calibration,
    select_stations,
    simulate_hand_eye,
    station_candidates,
    stations_configurations,
)
from bushing_pin.calibration.identification import (
    COMMISSIONING_MARKERS,
    CalibrationResult,
    Campaign,
    Chain,
    Noise,
    Spreads,
    identify,
    measure,
    true_robot,
)
from bushing_pin.errors import InvalidParameter
from bushing_pin.load.fit import (
    MATCH_GROUPS,
    PAPER_FEA,
    FeaMatch,
    FeaProblem,
    fea_problem,
    match_to_fea,
    scaled_stiffness,
)
from bushing_pin.load.iso9283 import JointNoise, LoadSpread
from bushing_pin.load.stiffness import StiffnessModel
from bushing_pin.model import Manipulator
from bushing_pin.scan.localise import Localisation, localise
from bushing_pin.scan.profiler import ProfilerSettings
from bushing_pin.scene import Scene, load_scene
from bushing_pin.world import TRACKER_FRAME, World

SCANNER = "lower_scanner"


@dataclass(frozen=True)
class CommissioningSettings:
    """What is fixed before the robot is measured (SI).

    Attributes:
        n_poses: configurations of the position campaign.
        tracker_sigma: the laser tracker's noise per axis (m): campaign, sphere centre, hoisting holes.
        profiler_sigma: the profiler's range noise at normal incidence, 1 sigma (m).
        incidence_exponent: ``k`` of the range noise ``sigma / |cos i|^k`` (:mod:`bushing_pin.scan.noise`).
        n_stations: hand-eye stations (D-optimal among the candidates).
        n_profiles: profiles per hand-eye station.
        sphere: the artefact (its true centre; the tracker measures it with ``tracker_sigma``).
        spreads: the true robot's error spreads.
        fea_uncertainty: relative 1-sigma error of each of the FEA's four figures (the deflection model).
        joint_noise: the joints' repeatability at the execution (ISO 9283 sources).
        load_spread: the payload's mass and split as known to the compensation (relative, 1 sigma).
        line_positions: hole positions along the extraction line, loaded (from 0 to the insertion depth).
        pose_seed: seed of the campaign's configurations (fixed; the world is drawn per trial seed).
    """

    n_poses: int = 50
    tracker_sigma: float = 5e-5
    profiler_sigma: float = 5e-4
    incidence_exponent: float = 0.0
    n_stations: int = 8
    n_profiles: int = 7
    sphere: SphereArtefact = DEFAULT_SPHERE
    spreads: Spreads = field(default_factory=Spreads)
    fea_uncertainty: float = 0.01
    joint_noise: JointNoise = field(default_factory=JointNoise.default)
    load_spread: LoadSpread = field(default_factory=lambda: LoadSpread(mass_rel=0.05, share_std=0.05))
    line_positions: int = 3
    pose_seed: int = 12345

    def __post_init__(self) -> None:
        for name in ("tracker_sigma", "profiler_sigma"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise InvalidParameter(f"{name} = {v!r} m must be > 0")
        if not (np.isfinite(self.fea_uncertainty) and 0 <= self.fea_uncertainty < 0.5):
            raise InvalidParameter(f"fea_uncertainty = {self.fea_uncertainty!r} must be in [0, 0.5) (relative)")
        if self.n_poses < 10:
            raise InvalidParameter(f"n_poses = {self.n_poses!r}: a campaign needs at least 10 configurations")
        if self.line_positions < 2:
            raise InvalidParameter(f"line_positions = {self.line_positions!r} must be >= 2 (installed and extracted)")

    @property
    def profiler(self) -> ProfilerSettings:
        """The profiler (the paper's fan and window) with this noise."""
        return ProfilerSettings.paper(sigma=self.profiler_sigma, incidence_exponent=self.incidence_exponent)

    @property
    def noise(self) -> Noise:
        """The tracker's noise model for the campaign."""
        return Noise(sigma=self.tracker_sigma, sigma_rot=2.0 * self.tracker_sigma)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready (SI)."""
        return {
            "n_poses": self.n_poses,
            "tracker_sigma_m": self.tracker_sigma,
            "profiler_sigma_m": self.profiler_sigma,
            "incidence_exponent": self.incidence_exponent,
            "hand_eye_stations": self.n_stations,
            "profiles_per_station": self.n_profiles,
            "sphere": self.sphere.to_dict(),
            "spreads": self.spreads.to_dict(),
            "fea_uncertainty_rel": self.fea_uncertainty,
            "joint_noise": self.joint_noise.to_dict(),
            "load_spread": {
                "mass_rel": self.load_spread.mass_rel,
                "share_std": self.load_spread.share_std,
            },
            "line_positions": self.line_positions,
        }


@dataclass(frozen=True)
class Prepared:
    """The settings compiled on the nominal robot: the chain, the campaign's poses and the hand-eye's stations.

    Attributes:
        settings: the commissioning settings.
        nominal: the nominal robot (its own root, ``base_link`` = the nominal tracker frame).
        scene: the scene, read in the tracker frame.
        chain: the chain of the commissioning markers.
        Q_train: ``(n_poses, 7)`` the campaign's configurations.
        Q_artefact: ``(P, 7)`` the hand-eye's profiles; ``station`` their stations.
        fea: the stiffness matched to the FEA as printed, on the nominal geometry: the belief's deflection
            model (compliances belong to the structure; the calibration's millimetres change them by 1e-3).
    """

    settings: CommissioningSettings
    nominal: Manipulator
    scene: Scene
    chain: Chain
    Q_train: np.ndarray
    Q_artefact: np.ndarray
    station: np.ndarray
    fea: FeaMatch

    @property
    def fea_start(self) -> np.ndarray:
        """``(4,)`` the log-multipliers of :data:`~bushing_pin.load.fit.MATCH_GROUPS` matched (refits start there)."""
        return np.log([self.fea.scales[g] for g in MATCH_GROUPS])

    @property
    def stiffness(self) -> StiffnessModel:
        """The belief's deflection model (:attr:`fea`)."""
        return self.fea.model

    @functools.cached_property
    def fea_equations(self) -> FeaProblem:
        """The FEA match's equations on the nominal geometry, built once: a world only changes their goal."""
        return fea_problem(self.nominal, self.fea.nominal, fea_targets(np.zeros(4)), self.fea.q)


def prepare(
    nominal: Manipulator,
    settings: CommissioningSettings | None = None,
    scene: Scene | None = None,
) -> Prepared:
    """Compile ``settings`` on ``nominal``: the chain, the campaign's poses, the D-optimal hand-eye stations."""
    settings = settings or CommissioningSettings()
    scene = dataclasses.replace(scene or load_scene(), frame=TRACKER_FRAME)
    chain = Chain.from_manipulator(nominal, list(COMMISSIONING_MARKERS))
    Q_train = chain.random_configurations(np.random.default_rng(settings.pose_seed), settings.n_poses)
    prior = ArtefactPrior.tracker(settings.sphere, settings.tracker_sigma)
    cands = station_candidates(nominal, settings.sphere, SCANNER)
    sel = select_stations(nominal, cands, settings.n_stations, prior, settings.profiler, SCANNER)
    Q_art, station = stations_configurations(sel.stations)
    return Prepared(settings, nominal, scene, chain, Q_train, Q_art, station, match_to_fea(nominal))


@dataclass(frozen=True)
class Truth:
    """The world of one commissioning.

    Attributes:
        robot: the true robot (world = the tracker frame).
        scene: the true scene (the bushing where it is).
        stiffness: the true stiffness (fitted to the FEA's figures off by their uncertainty).
        fea_error: ``(4,)`` the relative errors of the FEA's figures (1:1 total, 1:1 x, 2:1 total, 2:1 x).
        seed: the seed it was drawn from.
    """

    robot: Manipulator
    scene: Scene
    stiffness: StiffnessModel
    fea_error: np.ndarray
    seed: int


@dataclass(frozen=True, kw_only=True)
class Commissioning:
    """What the software knows after commissioning (the belief).

    Attributes:
        prepared: the compiled settings.
        campaign: the position campaign.
        calibration: the geometric calibration (position layout).
        prior: the sphere as the tracker measured it.
        artefact_scan: the hand-eye's profiles.
        hand_eye: the scanner's placement.
        model: the calibrated model with the calibrated scanner (world = W).
        scene: the scene as the tracker measured it (the hoisting holes).
        localisation: the bushing scan, its fit and both hooks' aim (judged in the world, without joint noise).
        stiffness: the deflection model the compensation uses (:attr:`Prepared.stiffness`).
    """

    prepared: Prepared
    campaign: Campaign
    calibration: CalibrationResult
    prior: ArtefactPrior
    artefact_scan: ArtefactScan
    hand_eye: HandEyeResult
    model: Manipulator
    scene: Scene
    localisation: Localisation
    stiffness: StiffnessModel


def fea_targets(error: np.ndarray) -> dict[str, tuple[float, float]]:
    """The FEA's figures (:data:`~bushing_pin.load.fit.PAPER_FEA`) times ``1 + error`` ``(4,)``."""
    out, k = {}, 0
    for ratio, (total, x) in PAPER_FEA.items():
        out[ratio] = (total * (1.0 + error[k]), x * (1.0 + error[k + 1]))
        k += 2
    return out


def true_stiffness(prepared: Prepared, error: np.ndarray) -> StiffnessModel:
    """The world's stiffness: the model fitted to the FEA's figures times ``1 + error`` ``(4,)``.

    Four multipliers for four figures: exact when the figures are reachable; the fit is ill-conditioned
    (:func:`~bushing_pin.load.sensitivity.fea_sensitivity`) and about 1 in 100 draws of 1 % errors is not
    (the x components and the totals disagree), then the nearest model in the fit's least squares (its
    figures within 0.1 % of the drawn ones): the world has *a* stiffness, whatever the FEA says.
    """
    fea = prepared.fea
    targets = fea_targets(error)  # the equations are the nominal geometry's (built once); only the goal moves
    problem = dataclasses.replace(prepared.fea_equations, goal=np.array([v for r in targets for v in targets[r]]))
    log_scales = fea_newton(problem, prepared.fea_start) if fastpath.fast() else None
    if log_scales is None:  # the reference arithmetic, or a start the damped Newton iteration cannot leave

        def residual(s: np.ndarray) -> np.ndarray:
            return problem.figures(s) / problem.goal - 1.0

        log_scales = least_squares(residual, prepared.fea_start, method="trf", xtol=1e-14, ftol=1e-14).x
    return scaled_stiffness(fea.nominal, np.exp(log_scales))


def fea_newton(problem: FeaProblem, start: np.ndarray, max_iter: int = 12) -> np.ndarray | None:
    """``(4,)`` log-multipliers that reproduce ``problem``'s figures exactly, by Newton's method from ``start``.

    Four figures, four multipliers: the root of ``figures / goal - 1`` on the analytic Jacobian
    (:meth:`~bushing_pin.load.fit.FeaProblem.relative_jacobian`), converging quadratically from the nominal
    match's multipliers (a world's figures are 1 % off); done when the relative figure errors are at rounding
    (cost ``<= 1e-28``, i.e. ~1e-14 each). The root :func:`scipy.optimize.least_squares` (``trf``,
    ``xtol = ftol = 1e-14``) reaches from the same start, to rounding, without its finite differences.
    ``None`` when no root is reached in ``max_iter`` steps (unreachable figures: the caller's least squares
    finds the nearest model) or the problem is not square.
    """
    if problem.goal.size != 4:
        return None
    P = np.ascontiguousarray(np.stack([problem.parts[r] for r in problem.ratios]), dtype=float)  # (2, 4, 3)
    rest = np.ascontiguousarray(np.stack([problem.rest[r] for r in problem.ratios]), dtype=float)  # (2, 3)
    goal = np.ascontiguousarray(problem.goal, dtype=float).reshape(2, 2)
    s, ok = fea_newton_kernel(P, rest, goal, np.array(start, dtype=float), int(max_iter))
    return s if ok else None


def _origin_prior(
    chain: Chain, result: CalibrationResult, calibrated: Manipulator
) -> Callable[[np.ndarray], OriginPrior] | None:
    """The calibration's estimate of the scanner's origin as the hand-eye's prior, as the demo pipeline fuses it.

    ``None`` when the campaign did not measure a reflector on the scanner (then there is no origin to fuse).
    """
    if SCANNER not in chain.marker_names:
        return None
    return lambda Q: from_calibration(chain, result, calibrated, Q, SCANNER)


def simulate_commissioning(prepared: Prepared, seed: int) -> tuple[Commissioning, Truth]:
    """Draw the world of ``seed`` and run the commissioning on it (module docstring).

    Raises:
        BushingPinError: a step that fails for this world (an unreachable scan, a degenerate fit, ...).
    """
    settings, chain = prepared.settings, prepared.chain
    rng = np.random.default_rng([seed, 1])
    robot = true_robot(chain, settings.spreads, int(seed))
    truth = tracker_model(chain, robot.layout, robot.x, f"true robot {seed}")
    # the world's stiffness: the FEA's figures are what they are only to their uncertainty
    fea_error = rng.normal(size=4) * settings.fea_uncertainty
    true_stiff = true_stiffness(prepared, fea_error)
    world_scene = prepared.scene
    # 1. position campaign of the three markers, identification
    campaign = measure(chain, robot, prepared.Q_train, "position", settings.noise, rng)
    result = identify(chain, campaign, settings.noise)
    calibrated = tracker_model(chain, result.layout, result.x, f"calibrated {seed}")
    # 2. hand-eye: the tracker measures the sphere, the true robot scans it, the fit places the scanner
    he = simulate_hand_eye(
        calibrated,
        truth,
        rng,
        sphere=settings.sphere,
        tracker_sigma=settings.tracker_sigma,
        settings=settings.profiler,
        scanner=SCANNER,
        stations=(prepared.Q_artefact, prepared.station),
        origin=_origin_prior(chain, result, calibrated),
    )
    model = he.model
    # 3. the holes as the tracker measured them; the true robot scans the true bushing
    b = world_scene.bushing
    belief = world_scene.with_bushing(b.with_changes(point=b.point + rng.normal(size=3) * settings.tracker_sigma))
    world = World(truth, world_scene, truth.source)
    loc = localise(model, belief, world=world, settings=settings.profiler, rng=rng)
    belief_state = Commissioning(
        prepared=prepared,
        campaign=campaign,
        calibration=result,
        prior=he.prior,
        artefact_scan=he.scan,
        hand_eye=he.result,
        model=model,
        scene=belief,
        localisation=loc,
        stiffness=prepared.stiffness,
    )
    return belief_state, Truth(truth, world_scene, true_stiff, fea_error, int(seed))
