"""Scene building without a browser: URDF colours, shapes, transforms, the animated bushing pose."""

from __future__ import annotations

import meshcat
import numpy as np
import pinocchio as pin
import pytest
from meshcat.commands import SetAnimation, SetObject, SetTransform

from bushing_pin.viz.scene import SceneBuilder, bushing_poses


class _Recorder:
    """A meshcat window that records the commands instead of sending them."""

    def __init__(self) -> None:
        self.commands: list = []

    def send(self, command) -> None:
        self.commands.append(command)


@pytest.fixture()
def built(arm, viz_scene):
    window = _Recorder()
    vis = meshcat.Visualizer(window=window)
    builder = SceneBuilder(vis, arm, viz_scene)
    builder.draw()
    return window, builder


def _objects(window) -> dict[str, dict]:
    return {c.path.lower(): c.object.lower() for c in window.commands if isinstance(c, SetObject)}


def test_urdf_colours_and_every_visual(built, arm):
    window, builder = built
    objs = _objects(window)
    urdf = pin.buildGeomFromUrdf(arm.model, arm.source, pin.VISUAL)
    for o in urdf.geometryObjects:
        path = f"/meshcat/robot/{builder.links[o.parentJoint]}/{o.name}"
        assert path in objs, path
        colour = objs[path]["materials"][0]["color"]
        expected = tuple(round(255 * float(c)) for c in o.meshColor[:3])
        assert ((colour >> 16) & 255, (colour >> 8) & 255, colour & 255) == expected
    bushing = [v for k, v in objs.items() if k.startswith("/meshcat/bushing/")]
    assert len(bushing) == 3
    robot_colours = {o["materials"][0]["color"] for k, o in objs.items() if k.startswith("/meshcat/robot/")}
    assert not {b["materials"][0]["color"] for b in bushing} & robot_colours  # a colour of its own
    assert "/meshcat/hall/wall_left" in objs and "/meshcat/hall/trolley_body" in objs


def test_cylinders_follow_their_axis(built, arm):
    """A URDF cylinder (along z) drawn as a three.js cylinder (along y): the y axis of the drawn pose is z."""
    window, _ = built
    tf = {c.path.lower(): np.asarray(c.matrix) for c in window.commands if isinstance(c, SetTransform)}
    urdf = pin.buildGeomFromUrdf(arm.model, arm.source, pin.VISUAL)
    obj = next(o for o in urdf.geometryObjects if o.name == "boom_translation_cylinder_0")
    T = tf[f"/meshcat/robot/boom_translation_cylinder/{obj.name}"]
    np.testing.assert_allclose(T[:3, 1], obj.placement.rotation[:, 2], atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], obj.placement.translation, atol=1e-12)


def test_link_transforms_are_pinocchio_fk(built, arm, rng):
    _, builder = built
    q = arm.random_configuration(rng)
    got = builder.link_transforms(q)
    oMf = arm.frame_placement(q, "hook_tcp")  # hook_tcp sits at the hook-telescope joint origin
    np.testing.assert_allclose(got["hook_telescope_rod"], oMf.homogeneous, atol=1e-12)


def test_carried_bushing_moves_with_the_hook(arm, rng):
    q_hook, q_rel, q = arm.random_configuration(rng, 3)
    poses = bushing_poses(arm, np.stack([q_hook, q, q]), ["carried", "carried", "installed"], q_hook, q_rel)
    np.testing.assert_allclose(poses[0], np.eye(4), atol=1e-12)  # at hook-up it is where it was installed
    # the hook sees the carried bushing fixed: oMhook^-1 * pose is the same at q_hook and q
    rel0 = np.linalg.inv(arm.frame_placement(q_hook).homogeneous) @ poses[0]
    rel1 = np.linalg.inv(arm.frame_placement(q).homogeneous) @ poses[1]
    np.testing.assert_allclose(rel0, rel1, atol=1e-9)
    np.testing.assert_allclose(poses[2], np.eye(4))


def test_animation_frames(built, arm):
    window, builder = built
    q = np.zeros((3, 7))
    q[:, 4] = [0.0, 0.1, 0.2]
    n = builder.animate(np.arange(3.0), q, np.repeat(np.eye(4)[None], 3, axis=0), fps=10)
    assert n == 3
    anim = [c for c in window.commands if isinstance(c, SetAnimation)][-1].animation
    tracks = {p.lower(): clip for p, clip in anim.clips.items()}
    assert "/meshcat/robot/luffing_boom" in tracks and "/meshcat/bushing" in tracks
