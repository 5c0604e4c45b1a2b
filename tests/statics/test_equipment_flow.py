"""The URDF is the source of truth (issue 24): every ``--set`` of a support, pad, tyre, cylinder or rating reaches
the URDF's equipment block and moves every command that uses it (stability, efforts, cylinders, collision)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bushing_pin.cli import main
from bushing_pin.dimensions import ManipulatorSpec
from bushing_pin.equipment import Equipment
from bushing_pin.model import Manipulator


def _cyl(joint: str, key: str, sub: str | None = None):
    def get(r: dict) -> float:
        c = next(c for c in r["cylinders"] if c["joint"] == joint)
        return c[key] if sub is None else c[key][sub]

    get.__name__ = f"{joint}.{key}" + (f".{sub}" if sub else "")
    return get


def _effort(joint: str, key: str):
    def get(r: dict) -> float:
        return next(j for j in r["efforts"]["joints"] if j["joint"] == joint)[key]

    get.__name__ = f"efforts.{joint}.{key}"
    return get


def _path(dotted: str):
    def get(r: dict):
        for k in dotted.split("."):
            r = r[k]
        return r

    get.__name__ = dotted
    return get


def _flow(joint: str, way: str = "extending"):
    return _cyl(joint, "flow_at_velocity_limit_m3_s", way)


PRESSURE = _path("reactions.max_pressure_Pa")
AREA = _path("reactions.contact_area_m2")
BOUND = _path("reactions.max_pressure_bound_Pa")
MARGIN = _path("stability.margin_m")
TILTED = _path("stability.margin_tilted_m")
BETA = _path("stability.force_angle_beta_Nm")
COM = _path("mass.machine_com_m")

# --set, support state, what must move, and an exact ratio new/old of the first figure (None: just moves).
CASES = [
    ("pad_size=0.05", "deployed", [PRESSURE, AREA, _path("reactions.floor_ok")], (0.45 / 0.05) ** 2),
    ("pad_size=0.6", "deployed", [PRESSURE, AREA], (0.45 / 0.6) ** 2),
    ("tyre_contact_length=0.05", "retracted", [PRESSURE, AREA], 2.0),
    ("wheel_width=0.1", "retracted", [PRESSURE, AREA], 2.0),
    ("leg_track=2.2", "deployed", [MARGIN, TILTED, BETA, PRESSURE], None),
    ("leg_base=6.0", "deployed", [PRESSURE, BOUND], None),
    ("wheel_track=2.0", "retracted", [MARGIN, TILTED, PRESSURE], None),
    ("wheel_base=4.0", "retracted", [PRESSURE, BOUND], None),
    ("pad_thickness=0.08", "deployed", [COM, TILTED], None),
    ("wheel_radius=0.3", "retracted", [COM, TILTED], None),
    ("pressure_rating=2e7", "deployed", [_cyl("luffing", "rated_pressure_Pa")], 0.8),
    ("longitudinal_slide.bore=0.07", "deployed", [_flow("longitudinal_slide")], (0.07 / 0.063) ** 2),
    ("horizontal_slide.bore=0.07", "deployed", [_flow("horizontal_slide")], (0.07 / 0.063) ** 2),
    ("vertical_lift.bore=0.14", "deployed", [_cyl("vertical_lift", "pressure_Pa")], (0.125 / 0.14) ** 2),
    ("luffing.bore=0.22", "deployed", [_cyl("luffing", "pressure_Pa")], (0.2 / 0.22) ** 2),
    ("boom_translation.bore=0.11", "deployed", [_flow("boom_translation")], (0.11 / 0.1) ** 2),
    ("hook_telescope.bore=0.07", "deployed", [_flow("hook_telescope")], (0.07 / 0.063) ** 2),
    ("luffing.rod=0.1", "deployed", [_flow("luffing", "retracting")], (0.2**2 - 0.1**2) / (0.2**2 - 0.14**2)),
    ("hook_telescope.count=3", "deployed", [_flow("hook_telescope")], 1.5),
    ("luffing_base_y=0.25", "deployed", [_cyl("luffing", "moment_arm_m"), _cyl("luffing", "pressure_Pa")], None),
    ("luffing_rod_end_z=-0.25", "deployed", [_cyl("luffing", "moment_arm_m"), _cyl("luffing", "length_m")], None),
    ("luffing.effort=4e5", "deployed", [_effort("luffing", "limit"), _effort("luffing", "ratio")], 4e5 / 3e5),
    ("h5=1.65", "deployed", [COM, TILTED], None),
    ("d6=2.4", "deployed", [_effort("luffing", "effort"), COM, _cyl("luffing", "pressure_Pa")], None),
]  # fmt: skip


def _stability(urdf: Path, legs: str, capsys) -> dict:
    assert main(["stability", "--urdf", str(urdf), "--legs", legs, "--json"]) in (0, 1)  # 1: a check fails
    return json.loads(capsys.readouterr().out)


def _urdf(tmp: Path, name: str, assignments: list[str], capsys) -> Path:
    path = tmp / f"{name}.urdf"
    assert main(["urdf", "-o", str(path), *(a for s in assignments for a in ("--set", s))]) == 0
    capsys.readouterr()
    return path


@pytest.fixture(scope="module")
def baseline(tmp_path_factory) -> dict[str, Path]:
    """The default URDF, written by the CLI like the others."""
    tmp = tmp_path_factory.mktemp("baseline")
    path = tmp / "default.urdf"
    assert main(["urdf", "-o", str(path)]) == 0
    return {"path": path}


@pytest.mark.parametrize(("assignment", "legs", "figures", "ratio"), CASES, ids=[c[0] for c in CASES])
def test_every_equipment_dimension_moves_the_statics(assignment, legs, figures, ratio, baseline, tmp_path, capsys):
    capsys.readouterr()
    before = _stability(baseline["path"], legs, capsys)
    after = _stability(_urdf(tmp_path, "changed", [assignment], capsys), legs, capsys)
    for get in figures:
        assert get(after) != get(before), f"{assignment}: {get.__name__} did not move ({get(before)})"
    if ratio is not None:
        # pressures, areas and flows are a reaction / force / speed over an area: exact up to rounding
        assert figures[0](after) / figures[0](before) == pytest.approx(ratio, rel=1e-9)


def test_small_pads_exceed_the_floor_rating(baseline, tmp_path, capsys):
    """The measured bug: 0.05 m pads reported the 0.45 m pads' 0.254 MPa and floor_ok true."""
    r = _stability(_urdf(tmp_path, "small", ["pad_size=0.05"], capsys), "deployed", capsys)
    assert r["reactions"]["contact_area_m2"] == pytest.approx(0.05**2, rel=1e-12)
    assert r["reactions"]["max_pressure_Pa"] > 20 * r["reactions"]["floor_rating_Pa"]
    assert r["reactions"]["floor_ok"] is False


@pytest.mark.parametrize(
    "assignments",
    [[], ["pad_size=0.6", "tyre_contact_length=0.2", "leg_track=2.9"], ["luffing.bore=0.22", "hook_telescope.count=3"]],
)
def test_the_urdf_round_trips_the_equipment(assignments):
    spec = ManipulatorSpec().with_overrides(assignments)
    assert Manipulator.from_spec(spec).equipment == Equipment.from_spec(spec)


GEOMETRIC = ["pad_size=0.6", "pad_thickness=0.08", "leg_track=2.6", "leg_base=6.7", "wheel_track=2.3"]
GEOMETRIC += ["wheel_base=4.8", "wheel_radius=0.3", "wheel_width=0.25"]


@pytest.mark.parametrize("assignment", [*GEOMETRIC, "tyre_contact_length=0.2"])
def test_geometric_support_dimensions_move_the_collision_clearances(assignment):
    """Pads, legs and wheels are collision bodies of the URDF: their clearances to the hall move (a tyre's contact
    length is not geometry: nothing moves)."""
    from bushing_pin.scene import load_scene
    from bushing_pin.workflow.collision import CollisionChecker
    from bushing_pin.world import in_scene_frame

    scene = load_scene(None)

    def clearances(spec: ManipulatorSpec) -> dict[str, float]:
        return CollisionChecker(in_scene_frame(Manipulator.from_spec(spec), scene), scene).static_clearance

    before = clearances(ManipulatorSpec())
    after = clearances(ManipulatorSpec().with_overrides([assignment]))
    moved = [k for k in before if abs(after[k] - before[k]) > 1e-6]  # a micrometre: far above the rounding
    assert (len(moved) > 0) == (assignment in GEOMETRIC), moved[:3]
