"""The static page is built without any server process, from the same scene tree meshcat's server keeps."""

from __future__ import annotations

import base64
import re
import subprocess

import meshcat
import meshcat.geometry as g
import numpy as np
import pytest
import umsgpack

from bushing_pin.errors import InvalidParameter
from bushing_pin.model import Manipulator
from bushing_pin.viz import MeshcatServer, static_page
from bushing_pin.viz.player import MAX_FRAMES, connect, frame_count
from bushing_pin.viz.static import RecordingWindow

# the same objects (meshcat gives each a random uuid) drawn into both windows
OBJECTS = (g.Box([1, 2, 3]), g.MeshLambertMaterial(color=0xFF0000), g.Sphere(0.5), g.Sphere(0.7), g.Sphere(0.1))


def _normal(packed: bytes) -> str:
    """A command with its uuids numbered by appearance (meshcat draws a fresh uuid per set_object)."""
    text = repr(umsgpack.unpackb(packed))
    for k, uuid in enumerate(dict.fromkeys(re.findall(r"'uuid': '([0-9a-f-]+)'", text))):
        text = text.replace(uuid, f"uuid{k}")
    return text


def _draw(vis: meshcat.Visualizer) -> None:
    box, red, s1, s2, s3 = OBJECTS
    vis.delete()
    vis["a"]["box"].set_object(box, red)
    vis["a"]["box"].set_transform(np.diag([1.0, 1.0, 1.0, 1.0]))
    vis["a"].set_property("visible", False)
    vis["b"].set_object(s1)
    vis["b"].set_object(s2)  # replaces the first one
    vis["c"].set_object(s3)
    vis["c"].delete()


def test_recording_equals_meshcat_server():
    """Independent reference: meshcat's own server builds the static page from the same commands."""
    window = RecordingWindow()
    _draw(meshcat.Visualizer(window=window))
    ours = [_normal(c) for c in window.commands()]
    with MeshcatServer() as server:
        vis = connect(server)
        _draw(vis)
        html = vis.static_html()
        vis.window.zmq_socket.close(linger=0)
    theirs = [_normal(base64.b64decode(c)) for c in re.findall(r"octet-binary;base64,([A-Za-z0-9+/=]+)", html)]
    assert ours == theirs and len(ours) == 4


def test_static_page_starts_no_process(viz_arm, viz_scene, viz_run, monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("static_page started a process")

    monkeypatch.setattr(subprocess, "Popen", refuse)
    html = static_page(viz_arm, viz_scene, viz_run, frame_dt=20.0)
    assert "<title>bushing-pin: bushing replacement workflow</title>" in html
    assert 'id="bp-state"' in html and "bushing (porcelain)" in html
    assert "data:application/octet-binary" not in html  # commands decoded in order, not fetched


def test_frame_limit(viz_run):
    assert frame_count(viz_run, 1.0) == int(viz_run.plan.duration) + 1
    with pytest.raises(InvalidParameter, match=f"at most {MAX_FRAMES:,}"):
        frame_count(viz_run, viz_run.plan.duration / (MAX_FRAMES + 10))
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(InvalidParameter, match="finite time > 0"):
            frame_count(viz_run, bad)


def _visibility_tracks(window: RecordingWindow) -> dict[str, list[tuple[int, bool]]]:
    """``{path: [(frame, visible), ...]}`` of the recorded animation's ``visible`` tracks."""
    out = {}
    for packed in window.commands():
        cmd = umsgpack.unpackb(packed)
        if cmd["type"] != "set_animation":
            continue
        for anim in cmd["animations"]:
            for track in anim["clip"]["tracks"]:
                if track["name"] == ".visible":
                    assert track["type"] == "boolean"
                    out[anim["path"]] = [(k["time"], k["value"]) for k in track["keys"]]
    return out


@pytest.mark.parametrize("frame_dt", [1.0, 7.0])
def test_the_scan_appears_when_it_is_scanned(viz_arm, viz_scene, viz_run, frame_dt):
    """Issue 19 item 7: the cloud and the fitted cylinder were drawn from t = 0, before the scan. Each profile must
    appear at the first frame at which the sweep has reached its station, the fit once the sweep is complete."""
    from bushing_pin.viz import show_run

    window = RecordingWindow()
    show_run(meshcat.Visualizer(window=window), viz_arm, viz_scene, viz_run, frame_dt=frame_dt)
    tracks = _visibility_tracks(window)
    t = viz_run.plan.timeline(dt=frame_dt)[0]
    t_plan, q_plan, states_plan, _ = viz_run.plan.timeline()  # the plan's own samples
    scanning = np.flatnonzero(np.array(states_plan) == "scanning")
    j6 = viz_arm.joint_index("boom_translation")
    start = viz_run.plan.keyframes.scan_start[j6]
    spacing = viz_run.scan_summary["sweep"]["spacing_m"]
    stations = sorted(set(viz_run.profile.tolist()))
    assert len(stations) == viz_run.scan_summary["effective_profiles"] > 1
    for k in stations:
        keys = tracks[f"/meshcat/scan/points/{k}"]
        assert keys[0] == (0, False) and keys[-1][1] is True, keys
        shown = keys[-1][0]
        # when the sweep reaches the station's boom_translation (the stations are evenly spaced)
        taken = t_plan[scanning][q_plan[scanning, j6] >= start + k * spacing - 1e-9].min()
        assert t[shown] >= taken - 1e-9 > t[shown - 1], (k, shown, taken)
    last = max(keys[-1][0] for path, keys in tracks.items() if "/points/" in path)
    for part in ("fit", "axis"):
        assert tracks[f"/meshcat/scan/{part}"] == [(0, False), (last, True)]
    assert t[last] >= t_plan[scanning[-1]] - 1e-9  # the fit once the sweep is complete
    # nothing of the scan is visible in any frame before the sweep starts
    assert t[min(keys[-1][0] for keys in tracks.values())] > t_plan[scanning[0]]


def test_the_legend_has_the_robot_of_a_model_loaded_from_text(viz_arm, viz_scene):
    """Issue 19 item 7: the demo's and a calibrated model's page had no robot in the legend (the URDF's materials were
    read from the file named by ``source``, which a model built from text or re-rooted does not have)."""
    from bushing_pin.viz.player import legend

    nominal = legend(viz_arm, viz_scene)[0]
    for arm in (Manipulator.from_xml(viz_arm.urdf_xml, "calibrated.urdf"), viz_arm.rooted_at("ground")):
        robot = legend(arm, viz_scene)[0]
        assert robot == nominal and robot.label.startswith("robot (") and "boom orange" in robot.label
    # no URDF text at all (nothing to read the materials from): the entry is still there
    assert legend(Manipulator(viz_arm.model, "bare"), viz_scene)[0].label == "robot"
