"""The viewer in headless Chromium: static page and live server, no request leaves localhost, robot and bushing drawn.

Playwright drives Debian's chromium (``/usr/bin/chromium``); nothing is installed at run time. The tests
skip, with the reason, only when chromium cannot be launched.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.browser

ALLOWED = ("file://", "http://127.0.0.1", "ws://127.0.0.1", "http://localhost", "ws://localhost", "data:", "blob:")
VIEWPORT = {"width": 960, "height": 640}


def _png(page) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB")).astype(int)


def _set_visible(page, path: str, visible: bool) -> None:
    page.evaluate(
        "([p, v]) => viewer.handle_command({type: 'set_property', path: p, property: 'visible', value: v})",
        [f"/meshcat/{path}", visible],
    )
    page.wait_for_timeout(400)


def _inspect(browser, url: str, shots: Path, name: str) -> dict:
    """Open ``url``, check the network, compare the image with robot / bushing hidden."""
    page = browser.new_page(viewport=VIEWPORT)
    outside: list[str] = []

    def route(r):
        if r.request.url.startswith(ALLOWED):
            r.continue_()
        else:
            outside.append(r.request.url)
            r.abort()

    page.route("**/*", route)
    page.on("websocket", lambda ws: None if ws.url.startswith(ALLOWED) else outside.append(ws.url))
    page.goto(url)
    page.wait_for_function("typeof viewer !== 'undefined'", timeout=20000)
    page.wait_for_timeout(2500)
    # a fixed animation time (plan t = 30 s, stretching) where the boom does not hide the bushing
    page.evaluate("viewer.animator.pause(); viewer.animator.seek(1.0)")
    page.wait_for_timeout(300)
    full = _png(page)
    page.screenshot(path=str(shots / f"{name}_full.png"))
    _set_visible(page, "robot", False)
    no_robot = _png(page)
    page.screenshot(path=str(shots / f"{name}_no_robot.png"))
    _set_visible(page, "robot", True)
    _set_visible(page, "bushing", False)
    no_bushing = _png(page)
    page.screenshot(path=str(shots / f"{name}_no_bushing.png"))
    page.close()
    return {"outside": outside, "full": full, "no_robot": no_robot, "no_bushing": no_bushing}


def _check(res: dict) -> None:
    assert res["outside"] == [], f"requests left localhost: {res['outside']}"
    full = res["full"]
    robot = np.abs(full - res["no_robot"]).max(axis=2) > 30
    bushing = np.abs(full - res["no_bushing"]).max(axis=2) > 30
    assert robot.sum() > 5000, f"hiding the robot changed only {robot.sum()} pixels"
    assert bushing.sum() > 1000, f"hiding the bushing changed only {bushing.sum()} pixels"
    r, g, b = (full[..., k] for k in range(3))
    # robot pixels: the URDF's chassis yellow / boom orange / hook red dominate (red well above blue)
    warm = (r > 140) & (r > b + 80)
    assert warm[robot].mean() > 0.4, f"only {warm[robot].mean():.2f} of the robot pixels are yellow/orange/red"
    # bushing pixels: porcelain brown (red > green > blue, dim), unlike every robot colour
    brown = (r > b + 20) & (g > b) & (r < 200)
    assert brown[bushing].mean() > 0.4, f"only {brown[bushing].mean():.2f} of the bushing pixels are brown"


@pytest.fixture(scope="module")
def shots(tmp_path_factory):
    return tmp_path_factory.mktemp("screenshots")


def _bushing_pixels(page) -> tuple[int, float]:
    """Pixels that change when the bushing is hidden, and the fraction of them in porcelain brown."""
    full = _png(page)
    _set_visible(page, "bushing", False)
    hidden = _png(page)
    _set_visible(page, "bushing", True)
    changed = np.abs(full - hidden).max(axis=2) > 30
    r, g, b = (full[..., k] for k in range(3))
    brown = (r > b + 20) & (g > b) & (r < 200)
    return int(changed.sum()), float(brown[changed].mean()) if changed.any() else 0.0


def test_static_page(browser, viz_arm, viz_scene, viz_run, tmp_path, shots):
    from bushing_pin.viz import static_page

    html = static_page(viz_arm, viz_scene, viz_run)
    assert "http://" not in html.split("<script>")[0]  # nothing fetched by the page head
    path = tmp_path / "workflow.html"
    path.write_text(html, encoding="utf-8")
    _check(_inspect(browser, path.as_uri(), shots, "static"))


def test_static_page_title_state_clock_legend_and_bushing_in_every_state(
    browser, viz_arm, viz_scene, viz_run, tmp_path
):
    """The page names itself, shows the state and plan time of the frame on screen, and the bushing in every state."""
    from bushing_pin.viz import static_page

    path = tmp_path / "workflow.html"
    path.write_text(static_page(viz_arm, viz_scene, viz_run), encoding="utf-8")
    t, _, states, _ = viz_run.plan.timeline(dt=1.0)
    page = browser.new_page(viewport=VIEWPORT)
    page.goto(path.as_uri())
    page.wait_for_function("typeof viewer !== 'undefined' && window.bushingPin !== undefined", timeout=20000)
    page.wait_for_timeout(1500)
    assert page.title() == "bushing-pin: bushing replacement workflow"
    # looping playback, controls shown
    loop = page.evaluate("viewer.animator.actions.map(a => [a.loop, a.repetitions])")
    assert loop and all(mode == 2201 and reps > 1e6 for mode, reps in loop), loop  # THREE.LoopRepeat
    assert page.evaluate("viewer.gui.closed === false && viewer.animator.folder.closed === false")
    legend = page.inner_text("#bp-legend")
    assert "bushing (porcelain)" in legend and "fitted cylinder" in legend and "robot" in legend
    page.evaluate("viewer.animator.pause()")
    seen = {}
    for state in dict.fromkeys(states):
        frames = [k for k, s in enumerate(states) if s == state]
        for k in (frames[len(frames) // 4], frames[len(frames) // 2], frames[3 * len(frames) // 4]):
            page.evaluate(f"viewer.animator.seek({(k + 0.25) / 30})")
            page.wait_for_timeout(300)
            assert page.inner_text("#bp-state") == state
            clock = page.inner_text("#bp-clock")
            minutes, seconds = divmod(t[k], 60)
            assert clock.startswith(f"t = {int(minutes)}:{seconds:04.1f}"), (clock, t[k])
            count, brown = _bushing_pixels(page)
            assert count > 1000 and brown > 0.4, f"{state} frame {k}: {count} bushing pixels, {brown:.2f} brown"
            seen[state] = min(seen.get(state, count), count)
    assert set(seen) == {"stretching", "scanning", "disassembly", "reinstallation", "closing"}
    page.close()


def _scan_pixels(page) -> int:
    """Pixels that change when the scan (cloud, fitted cylinder, axis) is hidden."""
    full = _png(page)
    _set_visible(page, "scan", False)
    hidden = _png(page)
    _set_visible(page, "scan", True)
    return int((np.abs(full - hidden).max(axis=2) > 30).sum())


def test_static_page_shows_the_scan_when_scanned_and_one_clock(browser, viz_arm, viz_scene, viz_run, tmp_path):
    """Issue 19 item 7: the page drew the cloud and the fit from t = 0 (before the scan) and showed two clocks
    (meshcat's animation time next to the plan's)."""
    from bushing_pin.viz import static_page

    path = tmp_path / "workflow.html"
    path.write_text(static_page(viz_arm, viz_scene, viz_run), encoding="utf-8")
    _, _, states, _ = viz_run.plan.timeline(dt=1.0)
    page = browser.new_page(viewport=VIEWPORT)
    page.goto(path.as_uri())
    page.wait_for_function("typeof viewer !== 'undefined' && window.bushingPin !== undefined", timeout=20000)
    page.wait_for_timeout(1500)
    page.evaluate("viewer.animator.pause()")
    counts = {}
    stretching = [k for k, s in enumerate(states) if s == "stretching"]
    after = states.index("disassembly") + 2
    for name, k in (("before the scan", stretching[len(stretching) // 2]), ("after the scan", after)):
        page.evaluate(f"viewer.animator.seek({(k + 0.25) / 30})")
        page.wait_for_timeout(300)
        counts[name] = _scan_pixels(page)
    assert counts["before the scan"] == 0 and counts["after the scan"] > 500, counts
    # one clock: the plan's; meshcat's animation time is a seek slider without a number
    assert page.inner_text("#bp-clock").endswith("(plan time)")
    label, number_shown, slider_shown = page.evaluate(
        """() => { const li = viewer.animator.time_scrubber.__li;
            return [li.querySelector(".property-name").textContent,
                    li.querySelector("input[type=text]").offsetParent !== null,
                    li.querySelector(".slider").offsetParent !== null]; }"""
    )
    assert (label, number_shown, slider_shown) == ("seek", False, True)
    page.close()


def test_live_server(browser, viz_arm, viz_scene, viz_run, shots):
    from bushing_pin.viz import MeshcatServer, show_run
    from bushing_pin.viz.player import connect

    with MeshcatServer() as server:
        vis = connect(server)
        frames = show_run(vis, viz_arm, viz_scene, viz_run)
        assert frames > 100
        _check(_inspect(browser, server.web_url, shots, "live"))
        vis.window.zmq_socket.close(linger=0)
