"""The steps of the demo run, each a function of a :class:`~bushing_pin.pipeline.state.Run`.

Each returns a :class:`~bushing_pin.pipeline.state.StepResult` (JSON data, a one-line headline,
files); :data:`STEPS` lists them in order (see :mod:`bushing_pin.pipeline` for what each does).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import numpy as np

from bushing_pin.errors import BushingPinError
from bushing_pin.model import Manipulator
from bushing_pin.pipeline.state import Run, StepFailed, StepResult, trim_arrays
from bushing_pin.scene import load_scene
from bushing_pin.world import TRACKER_FRAME, World, in_scene_frame


def _landing_text(errors: dict[str, float]) -> str:
    return ", ".join(f"{k} {v * 1e3:.4f} mm" for k, v in errors.items())


# ------------------------------------------------------------------ steps
def step_urdf(run: Run) -> StepResult:
    """Render the URDF from the xacro in memory (or load the given one) and the scene.

    The model the run starts from goes into the report as ``nominal.urdf`` either way.
    """
    from bushing_pin.description import URDF_NAME, render_urdf

    opts = run.options
    run.scene = dataclasses.replace(load_scene(opts.scene), frame=TRACKER_FRAME)
    if opts.urdf is not None:
        run.nominal = Manipulator.from_urdf(opts.urdf)
        given = run.nominal.urdf_xml or Path(opts.urdf).read_text(encoding="utf-8")
        return StepResult(
            {"urdf": str(opts.urdf), "regenerated": False, "scene_frame": run.scene.frame},
            files={"nominal.urdf": given},
        )
    text = render_urdf()  # in memory: a run never writes into the package or the checkout
    run.nominal = Manipulator.from_xml(text, f"{URDF_NAME} (rendered from the xacro)")
    return StepResult(
        {"urdf": URDF_NAME, "regenerated": True, "scene_frame": run.scene.frame},
        files={"nominal.urdf": text},
    )


def step_calibration(run: Run) -> StepResult:
    """True robot, position campaign of a reflector on both hooks and the scanner, identification, validation."""
    from bushing_pin.calibration import Noise, hook_landing
    from bushing_pin.calibration.commissioning import simulate_calibration
    from bushing_pin.calibration.plots import error_plot_png

    run.need("nominal", "scene")
    assert run.nominal is not None and run.scene is not None
    opts = run.options
    noise = Noise(sigma=opts.tracker_noise, sigma_rot=2.0 * opts.tracker_noise)
    sc = simulate_calibration(
        run.nominal,
        seed=opts.seed,
        n_poses=opts.n_poses,
        n_held_out=opts.n_held_out,
        noise=noise,
        measurement="position",
    )
    run.calibration = sc
    true = Manipulator.from_xml(sc.true_urdf, "true.urdf")
    run.world = World(in_scene_frame(true, run.scene), run.scene, "true.urdf")
    run.model = in_scene_frame(Manipulator.from_xml(sc.calibrated_urdf, "calibrated.urdf"), run.scene)
    val = sc.validation.to_dict()
    png = error_plot_png(
        sc.validation.per_measurement_nominal,
        sc.validation.per_measurement_calibrated,
        sc.validation.cramer_rao_rms,
        title="held-out position errors of the markers",
        quantity="position error",
    )
    landing = hook_landing(
        sc.chain, sc.robot, sc.result, sc.campaign, run.scene.bushing, positions=3 if opts.quick else 5
    )
    summaries = {name: landing.summary(name).to_dict() for name in landing.models}
    headline = (
        f"held-out RMS {val['rms_nominal_m'] * 1e3:.3f} mm (nominal, frames fitted) -> "
        f"{val['rms_calibrated_m'] * 1e3:.4f} mm calibrated (floor {val['cramer_rao_rms_m'] * 1e3:.4f} mm); "
        f"markers {', '.join(sc.chain.marker_names)}"
    )
    return StepResult(
        {**sc.to_dict(), "hook_landing": {"summary": summaries}, "files": ["true.urdf", "calibrated.urdf"]},
        headline,
        {"true.urdf": sc.true_urdf, "calibrated.urdf": sc.calibrated_urdf, "calibration_errors.png": png},
    )


def step_scanner(run: Run) -> StepResult:
    """The scanner's hand-eye: the tracker measures a sphere, the true robot scans it, the scanner is placed."""
    from bushing_pin.calibration.scanner_origin import from_calibration
    from bushing_pin.calibration.scanner_stations import scanner_urdf, simulate_hand_eye
    from bushing_pin.scan import ProfilerSettings

    run.need("model", "world", "calibration")
    assert run.model is not None and run.world is not None and run.calibration is not None
    opts, sc = run.options, run.calibration
    before = run.model
    scanner = "lower_scanner"
    measured = scanner in sc.chain.marker_names  # the campaign measured its reflector: fuse its origin
    he = simulate_hand_eye(
        before,
        run.world.robot,
        np.random.default_rng([opts.seed, 15]),
        tracker_sigma=opts.tracker_noise,
        settings=ProfilerSettings.paper(sigma=opts.profiler_noise),
        n_stations=6 if opts.quick else 8,
        scanner=scanner,
        origin=(lambda Q: from_calibration(sc.chain, sc.result, before, Q, scanner)) if measured else None,
    )
    run.hand_eye = he
    run.model = he.model
    r = he.result
    text = scanner_urdf(
        run.calibration.calibrated_urdf,
        before,
        r.scanner,
        r.placement,
        comment=f"{r.scanner} placed by the hand-eye ({he.scan.n_stations} stations, {r.n_returns} returns)",
    )
    headline = (
        f"{he.scan.n_stations} stations, {he.scan.n_profiles} profiles of the sphere; {r.scanner} turned by "
        f"{np.linalg.norm(r.psi[3:]) * 1e3:.3f} mrad, moved {np.linalg.norm(r.psi[:3]) * 1e3:.3f} mm (standard "
        f"errors {r.rotation_se * 1e3:.3f} mrad, {r.translation_se * 1e3:.3f} mm); {r.identifiability.summary()}"
    )
    return StepResult(he.to_dict(), headline, {"calibrated.urdf": text})


def step_scan(run: Run) -> StepResult:
    """The true robot scans at the calibrated model's commands; fit; both hooks aimed; the nominal alike."""
    from bushing_pin.scan import ProfilerSettings, localise
    from bushing_pin.scan.plots import render_fit_png

    run.need("model", "world", "scene", "nominal")
    assert run.model is not None and run.world is not None and run.scene is not None and run.nominal is not None
    settings = ProfilerSettings.paper(sigma=run.options.profiler_noise)
    loc = localise(run.model, run.scene, world=run.world, settings=settings, rng=run.options.seed)
    run.localisation = loc
    data: dict[str, object] = {"calibrated": loc.to_dict()}
    try:
        nominal = localise(
            in_scene_frame(run.nominal, run.scene), run.scene, world=run.world, settings=settings, rng=run.options.seed
        )
        data["nominal"] = nominal.to_dict()
        nominal_text = _landing_text(nominal.target.landing_error)
    except BushingPinError as exc:  # the nominal model may not even find the bushing
        data["nominal"] = {"failed": str(exc)}
        nominal_text = f"failed: {str(exc)[:80]}"
    png = render_fit_png(loc.points, loc.fit, loc.scan.profile)
    err = loc.fit_errors
    headline = (
        f"{loc.scan.n_effective} effective of {loc.scan.n_profiles} profiles, {len(loc.points)} points; axis "
        f"{np.degrees(err['axis_angle_error_rad']):.4f} deg, {err['axis_position_error_m'] * 1e3:.3f} mm off; "
        f"hooks aimed from the fit: calibrated {_landing_text(loc.target.landing_error)}; nominal {nominal_text}"
    )
    return StepResult(data, headline, {"scan_fit.png": png})


def step_load(run: Run) -> StepResult:
    """Repeatability of the loaded extraction (1:1, 2:1) and the deflection the plan compensates."""
    from bushing_pin.load import LoadCase, default_stiffness, extraction_path, repeatability
    from bushing_pin.load.plots import repeatability_png

    run.need("model", "scene")
    assert run.model is not None and run.scene is not None
    arm, bushing = run.model, run.scene.bushing
    stiffness = default_stiffness(arm)
    path = extraction_path(arm, bushing, n=31 if run.options.quick else 61)
    ratios = ("1:1", "2:1")
    reports = [repeatability(arm, LoadCase.from_ratio(r, bushing.mass), stiffness, path) for r in ratios]
    # the compensation takes the real weight (no FEA safety factor) at the bushing's own split
    lower, upper = bushing.hook_shares
    wrenches = LoadCase.from_ratio(f"{lower}:{upper}", bushing.mass, safety_factor=1.0).wrenches()
    run.deflection = lambda q: stiffness.deflection(arm, q, wrenches)[0, :3]
    headline = "repeated-positioning error (Eq. 42-45, line distance of hook_tcp): " + ", ".join(
        f"{r} {rep.tracks[0].max_line_distance * 1e3:.3f} mm" for r, rep in zip(ratios, reports)
    )
    return StepResult(
        {"mass_kg": bushing.mass, "reports": [trim_arrays(r.to_dict()) for r in reports]},
        headline,
        {"repeatability.png": repeatability_png(reports)},
    )


def step_plan(run: Run) -> StepResult:
    """The five states with the calibrated model, collision-checked; both true hooks judged at hook-up."""
    from bushing_pin.workflow.pipeline import run_replacement
    from bushing_pin.workflow.plots import clearance_png, joints_png

    run.need("model", "world", "scene", "nominal")
    assert run.model is not None and run.world is not None and run.scene is not None and run.nominal is not None
    rep = run_replacement(
        run.model,
        run.scene,
        world=run.world,
        noise=run.options.profiler_noise,
        seed=run.options.seed,
        deflection=run.deflection,
        refuse=False,
    )
    run.replacement = rep
    data = rep.to_dict()
    plan = data["plan"]
    plan["segments"] = [
        {k: s[k] for k in ("state", "label", "kind", "duration_s", "bushing")} for s in plan["segments"]
    ]
    data["load_compensation"] = run.deflection is not None
    try:  # the nominal model's hook-up (no collision check: it is only judged)
        nominal = run_replacement(
            in_scene_frame(run.nominal, run.scene),
            run.scene,
            world=run.world,
            noise=run.options.profiler_noise,
            seed=run.options.seed,
            check=False,
        )
        data["nominal_landing_error_m"] = nominal.landing_error
        nominal_text = _landing_text(nominal.landing_error)
    except BushingPinError as exc:
        data["nominal_landing_error_m"] = None
        nominal_text = f"failed: {str(exc)[:80]}"
    clearances = [(st.min_clearance, st.state) for st in rep.plan.states if st.min_clearance is not None]
    worst_clearance, worst_state = min(clearances, key=lambda c: c[0])
    stability = ""
    if rep.statics is not None:
        low = min(rep.statics.states, key=lambda s: s.min_margin[0])
        use = max(s.max_utilisation[0] for s in rep.statics.states)
        stability = (
            f"; tip-over margin >= {low.min_margin[0] * 1e3:.0f} mm ({low.state}), "
            f"bushing {use * 100:.0f} % of the rated load"
        )
    headline = (
        f"{rep.plan.duration:.0f} s of motion; min clearance {worst_clearance * 1e3:.1f} mm ({worst_state})"
        f"{stability}; true hooks at hook-up: calibrated {_landing_text(rep.landing_error)}; nominal {nominal_text}"
    )
    files: dict[str, str | bytes] = {
        "joints.png": joints_png(rep.plan, run.model.joint_names, tuple(j.kind for j in run.model.joints)),
        "clearance.png": clearance_png(rep.plan),
    }
    if rep.refused:
        raise StepFailed(rep.refused, StepResult(data, headline, files))
    return StepResult(data, headline, files)


def step_budget(run: Run) -> StepResult:
    """The uncertainty budget of both hooks at the hook-up and along the line; GO / NO-GO at the holes."""
    from bushing_pin.budget import budget_of
    from bushing_pin.budget.commissioning import Commissioning, CommissioningSettings, Prepared
    from bushing_pin.load.fit import match_to_fea

    run.need("calibration", "hand_eye", "localisation", "model", "scene", "nominal")
    opts, sc, he = run.options, run.calibration, run.hand_eye
    assert sc is not None and he is not None and run.nominal is not None and run.scene is not None
    assert run.model is not None and run.localisation is not None
    settings = CommissioningSettings(
        n_poses=opts.n_poses, tracker_sigma=opts.tracker_noise, profiler_sigma=opts.profiler_noise
    )
    fea = match_to_fea(run.nominal)
    prepared = Prepared(settings, run.nominal, run.scene, sc.chain, sc.campaign.Q, he.scan.Q, he.scan.station, fea)
    state = Commissioning(
        prepared,
        sc.campaign,
        sc.result,
        he.prior,
        he.scan,
        he.result,
        run.model,
        run.scene,
        run.localisation,
        fea.model,
    )
    budget = budget_of(state)
    run.budget = budget
    hu = budget.hookup
    rms = ", ".join(f"{h} {hu.rms(h) * 1e3:.3f} mm" for h in ("hook_tcp", "upper_hook"))
    headline = f"RMS 3-D error at the hook-up: {rms}; {budget.line()}"
    return StepResult(budget.to_dict(), headline, {"budget.png": budget.png()})


def step_html(run: Run) -> StepResult:
    """The self-contained meshcat page of the plan."""
    from bushing_pin.viz import static_page

    run.need("replacement", "model", "scene")
    assert run.replacement is not None and run.model is not None and run.scene is not None
    frame_dt = 4.0 if run.options.quick else 1.0
    html = static_page(run.model, run.scene, run.replacement, frame_dt=frame_dt)
    return StepResult(
        {"file": "workflow.html", "bytes": len(html.encode("utf-8")), "frame_dt_s": frame_dt, "fps": 30},
        "self-contained (meshcat's static_html embeds its JavaScript); no network needed",
        {"workflow.html": html},
    )


#: ``(name, what it does, function)`` in order.
STEPS: tuple[tuple[str, str, Callable[[Run], StepResult]], ...] = (
    ("urdf", "render the URDF from the xacro and load it", step_urdf),
    ("calibration", "true robot, position campaign (both hooks, scanner), identification", step_calibration),
    ("scanner", "the scanner's hand-eye on a tracker-measured sphere", step_scanner),
    ("scan", "the true robot scans, the calibrated model fits and aims both hooks", step_scan),
    ("load", "load repeatability and hook deflection", step_load),
    ("plan", "five states on the calibrated model, collision check, true hooks judged", step_plan),
    ("budget", "uncertainty budget of both hooks, GO / NO-GO at the hoisting holes", step_budget),
    ("html", "static HTML animation", step_html),
)
