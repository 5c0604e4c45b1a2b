"""A simulated world writes the measured files a commissioning reads (the world writes, the software reads).

:func:`write_world_files` draws a true robot (the geometric errors of
:class:`~bushing_pin.calibration.simulate.Spreads`, every marker frame off: both rope mouths and the scanner's
mount), and writes what the instruments would have recorded, in the formats of ``calibrate fit``,
``calibrate scanner fit`` and ``fit``:

* ``campaign.csv``: the tracker's positions of the reflectors (``markers``) at random configurations, with its
  noise; joint columns, then ``NAME.x, NAME.y, NAME.z`` per marker (m, tracker frame);
* ``sphere.json``, ``sphere_profiles.csv``, ``sphere_joints.csv``: the tracker's measurement of the sphere and
  the true robot's profiles of it from D-optimal stations (when ``hand_eye``);
* ``bushing_profiles.csv``, ``bushing_joints.csv``: the true robot's profiles of the true bushing (scanner
  frame, ``x,y,z,profile``) at the joints of the paper's sweep planned on the model calibrated from the files above.

The returned :class:`WorldFiles` keeps the world (the true robot and scene) to judge the commissioning with.
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bushing_pin.model import Manipulator
from bushing_pin.world import World

PathLike = str | os.PathLike[str]


@dataclass(frozen=True)
class WorldFiles:
    """The files written and the world they measured.

    Attributes:
        campaign: the tracker campaign CSV.
        markers: its markers, in column order.
        artefact, artefact_profiles, artefact_joints: the hand-eye's files (``None`` without a hand-eye).
        bushing_profiles, bushing_joints: the bushing scan.
        world: the true robot (rooted at the tracker frame) and the true scene.
    """

    campaign: Path
    markers: tuple[str, ...]
    artefact: Path | None
    artefact_profiles: Path | None
    artefact_joints: Path | None
    bushing_profiles: Path
    bushing_joints: Path
    world: World


def _csv(rows: np.ndarray, header: list[str]) -> str:
    return ",".join(header) + "\n" + "".join(",".join(f"{v:.10g}" for v in r) + "\n" for r in rows)


def write_world_files(
    folder: PathLike,
    seed: int,
    *,
    markers: tuple[str, ...] = ("hook_tcp", "upper_hook", "lower_scanner"),
    hand_eye: bool = True,
    n_poses: int = 50,
    tracker_sigma: float = 5e-5,
    profiler_sigma: float = 5e-4,
) -> WorldFiles:
    """Draw the world of ``seed`` and write its measured files into ``folder`` (module docstring)."""
    from bushing_pin.budget.commissioning import SCANNER, tracker_model
    from bushing_pin.calibration.artefact import ArtefactPrior, Sphere
    from bushing_pin.calibration.chain import Chain
    from bushing_pin.calibration.commissioning import COMMISSIONING_MARKERS
    from bushing_pin.calibration.scanner_model import simulate_artefact_scan
    from bushing_pin.calibration.scanner_stations import (
        DEFAULT_SPHERE,
        select_stations,
        station_candidates,
        stations_configurations,
    )
    from bushing_pin.calibration.simulate import Spreads, true_robot
    from bushing_pin.scan.profiler import ProfilerSettings
    from bushing_pin.scan.sweep import SweepSettings, scan_bushing
    from bushing_pin.scene import load_scene
    from bushing_pin.world import TRACKER_FRAME

    folder = Path(folder)
    rng = np.random.default_rng([seed, 19])
    nominal = Manipulator.from_urdf()
    scene = dataclasses.replace(load_scene(), frame=TRACKER_FRAME)
    chain = Chain.from_manipulator(nominal, list(COMMISSIONING_MARKERS))
    robot = true_robot(chain, Spreads(), int(seed))
    truth = tracker_model(chain, robot.layout, robot.x, f"true robot {seed}")
    world = World(truth, scene, truth.source)
    names = list(nominal.joint_names)
    profiler = ProfilerSettings.paper(sigma=profiler_sigma)
    # the tracker campaign
    Q = chain.random_configurations(rng, n_poses)
    cols, rows = list(names), []
    for m in markers:
        cols += [f"{m}.x", f"{m}.y", f"{m}.z"]
    for q in Q:
        p = [truth.frame_placement(q, m).translation + rng.normal(size=3) * tracker_sigma for m in markers]
        rows.append(np.concatenate([q, *p]))
    campaign = folder / "campaign.csv"
    campaign.write_text(_csv(np.array(rows), cols), encoding="utf-8")
    # the hand-eye: the tracker measures the sphere, the true robot scans it
    artefact = a_prof = a_joints = None
    if hand_eye:
        sphere = DEFAULT_SPHERE
        measured = Sphere(sphere.centre + rng.normal(size=3) * tracker_sigma, sphere.radius)
        prior = ArtefactPrior.tracker(measured, tracker_sigma)
        cands = station_candidates(nominal, measured, SCANNER)
        sel = select_stations(nominal, cands, 8, prior, profiler, SCANNER)
        Qa, station = stations_configurations(sel.stations)
        ascan = simulate_artefact_scan(truth, sphere, SCANNER, Qa, station, profiler, rng)
        artefact, a_prof, a_joints = (
            folder / "sphere.json",
            folder / "sphere_profiles.csv",
            folder / "sphere_joints.csv",
        )
        artefact.write_text(json.dumps({**measured.to_dict(), "sigma_m": tracker_sigma}), encoding="utf-8")
        pts = ascan.rays * ascan.ranges[:, None]
        a_prof.write_text(_csv(np.column_stack([pts, ascan.profile]), ["x", "y", "z", "profile"]), encoding="utf-8")
        a_joints.write_text(_csv(Qa, names), encoding="utf-8")
    # the bushing: the paper's sweep planned on the model the engineer has by then (the campaign's calibration
    # and the hand-eye, as `scan stations --urdf calibrated.urdf` plans it), measured by the true robot
    planner = _planning_model(campaign, markers, artefact, a_prof, a_joints, profiler_sigma, scene)
    scan = scan_bushing(planner, scene.bushing, profiler, SweepSettings(), rng, world=world)
    R, o = scan.poses[scan.profile, :3, :3], scan.poses[scan.profile, :3, 3]
    local = np.einsum("kji,kj->ki", R, scan.points - o)  # through the planning model's placement: the ranges
    b_prof, b_joints = folder / "bushing_profiles.csv", folder / "bushing_joints.csv"
    b_prof.write_text(_csv(np.column_stack([local, scan.profile]), ["x", "y", "z", "profile"]), encoding="utf-8")
    b_joints.write_text(_csv(scan.q, names), encoding="utf-8")
    return WorldFiles(campaign, tuple(markers), artefact, a_prof, a_joints, b_prof, b_joints, world)


def _planning_model(campaign, markers, artefact, a_prof, a_joints, sigma, scene) -> Manipulator:
    """The model calibrated from the campaign (and the hand-eye), rooted at the scene's frame."""
    from bushing_pin.calibration.scanner import HandEyeOptions, fit_scanner
    from bushing_pin.calibration.scanner_stations import scanner_urdf
    from bushing_pin.commission.calibration import CampaignOptions, fit_campaign
    from bushing_pin.commission.files import read_artefact, read_profiles
    from bushing_pin.description import default_urdf_path
    from bushing_pin.world import in_scene_frame

    text = fit_campaign(campaign, default_urdf_path(), CampaignOptions(markers=markers)).urdf()
    model = Manipulator.from_xml(text, "calibrated.urdf")
    if artefact is not None:
        scan = read_profiles(a_prof, a_joints, model, "lower_scanner")
        he = fit_scanner(model, scan, read_artefact(artefact, 5e-5), HandEyeOptions(sigma=sigma))
        model = Manipulator.from_xml(scanner_urdf(text, model, "lower_scanner", he.placement), "calibrated.urdf")
    return in_scene_frame(model, scene)
