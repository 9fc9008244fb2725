"""``tarek animate``: the file is small and self-contained, and in headless Chromium (software
WebGL) it draws the arm, moves it, shows the payload while it is carried, logs no error, makes no
network request, and shows the CSV's joint positions at the sampled frames."""

import shutil
from pathlib import Path

import numpy as np
import pytest

from tarek.apps.animation import DISPLAY_FPS, write_animation
from tarek.apps.cli import main
from tarek.outputs.timeseries import read_timeseries

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def two_link(tmp_path_factory):
    out = tmp_path_factory.mktemp("ch7_smfc_payload")
    assert main(["run", "ch7_smfc_payload", "--out", str(out), "--no-plots", "--quiet", "--animate"]) == 0
    return out


@pytest.fixture(scope="module")
def panda(tmp_path_factory):
    out = tmp_path_factory.mktemp("panda_tarek")
    assert main(["run", "panda_tarek", "--set", "duration=1.0", "--out", str(out), "--no-plots", "--quiet"]) == 0
    assert main(["animate", str(out)]) == 0
    return out


def test_the_files_are_small_and_make_no_reference_outside(two_link, panda):
    for folder, limit in ((two_link, 5e6), (panda, 25e6)):
        page = (folder / "animation.html").read_text()
        assert len(page.encode()) <= limit
        for scheme in ("http://", "https://", "src=", "href="):
            assert scheme not in page.split("<script>", 1)[0]  # the page's own markup loads nothing
    assert (panda / "animation.html").stat().st_size > 5e6  # the Panda's visual meshes (10.6 MB of DAE) are in it


def test_animate_errors(tmp_path, capsys):
    assert main(["animate", str(tmp_path)]) == 2
    assert "no config.yaml" in capsys.readouterr().err


def _browser():
    from playwright.sync_api import sync_playwright

    if CHROMIUM is None:
        pytest.fail("the browser tests need Debian's chromium: apt-get install chromium (.ci/run does)")
    manager = sync_playwright().start()
    browser = manager.chromium.launch(
        executable_path=CHROMIUM,
        args=["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist", "--no-sandbox"],
    )
    return manager, browser


def _open(browser, page_file: Path):
    """The page with the network blocked: every request but the file itself is refused and recorded."""
    page = browser.new_page(viewport={"width": 800, "height": 600})
    errors, requests = [], []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))

    def route(r):
        if r.request.url.startswith("file:"):
            r.continue_()
        else:
            requests.append(r.request.url)
            r.abort()

    page.route("**/*", route)
    page.goto(page_file.as_uri())
    page.wait_for_function("window.tarek && window.tarek.ready", timeout=120_000)
    return page, errors, requests


def _pixels(page) -> np.ndarray:
    from io import BytesIO

    from PIL import Image

    return np.asarray(Image.open(BytesIO(page.screenshot())).convert("RGB"), dtype=float)


@pytest.mark.slow
@pytest.mark.parametrize("which, times", [("two_link", (1.0, 3.0)), ("panda", (0.1, 0.9))])
def test_the_page_draws_and_moves_the_arm_offline_without_errors(which, times, request):
    folder = request.getfixturevalue(which)
    manager, browser = _browser()
    try:
        page, errors, requests = _open(browser, folder / "animation.html")
        shots = []
        for t in times:
            page.evaluate(f"window.tarek.seek({t})")
            page.wait_for_timeout(300)
            shots.append(_pixels(page))
        page.evaluate("window.tarek.setRobotVisible(false)")
        page.wait_for_timeout(300)
        hidden = _pixels(page)
        moved = np.abs(shots[0] - shots[1]).max(axis=2) > 30
        drawn = np.abs(shots[1] - hidden).max(axis=2) > 30
        assert moved.mean() > 0.002, "the two times look the same"
        assert drawn.mean() > 0.005, "the arm is not visible (hiding it changes nothing)"
        assert errors == [] and requests == []
        text = page.inner_text("#tarek-panel")
        assert f"t = {times[1]:.3f} s" in text and "max |q - q_ref|" in text
    finally:
        browser.close()
        manager.stop()


@pytest.mark.slow
def test_the_page_shows_the_csv_positions_and_the_payload_while_carried(two_link):
    series = read_timeseries(two_link / "timeseries.csv")
    manager, browser = _browser()
    try:
        page, errors, _ = _open(browser, two_link / "animation.html")
        frames = page.evaluate("window.tarek.data.t")
        assert len(frames) == pytest.approx(series["time"][-1] * DISPLAY_FPS + 1, abs=2)  # decimated to 30/s
        for k in (0, len(frames) // 3, len(frames) - 1):
            page.evaluate(f"window.tarek.seek({frames[k]})")
            shown = page.evaluate("window.tarek.jointPositions()")
            row = int(np.argmin(np.abs(series["time"] - frames[k])))
            assert shown == [series[f"q[{i}]"][row] for i in (1, 2)]
        for t, carried in ((1.0, False), (3.0, True), (5.5, False)):  # payload from 2 s to 5 s
            page.evaluate(f"window.tarek.seek({t})")
            assert page.evaluate("window.tarek.payloadVisible()") == [carried]
        assert errors == []
    finally:
        browser.close()
        manager.stop()


def test_write_animation_defaults_beside_the_run(two_link, tmp_path):
    assert (two_link / "animation.html").is_file()
    other = write_animation(two_link, tmp_path / "elsewhere.html")
    assert other == tmp_path / "elsewhere.html" and other.stat().st_size > 100_000


def test_visual_meshes_that_cannot_be_drawn_are_named_in_a_warning(tmp_path, capsys):
    """A URDF whose visual mesh file is missing was drawn as a skeleton without a word; now one
    warning line names the mesh, and the page is still written."""
    urdf = (Path(__file__).parent.parent / "urdf" / "two_link_arm.urdf").read_text()
    visual = '<visual><geometry><mesh filename="meshes/forearm.stl"/></geometry></visual>\n    <inertial>'
    (tmp_path / "arm.urdf").write_text(
        urdf.replace('<link name="link2">\n    <inertial>', f'<link name="link2">\n    {visual}', 1)
    )
    config = tmp_path / "arm.yaml"
    config.write_text(f"extends: ch7_pid_test1\nrobot: {tmp_path / 'arm.urdf'}\nduration: 0.05\n")
    assert main(["run", str(config), "--out", str(tmp_path / "run"), "--quiet", "--no-plots"]) == 0
    capsys.readouterr()
    page = write_animation(tmp_path / "run")
    warnings = [line for line in capsys.readouterr().err.splitlines() if line.startswith("tarek: warning:")]
    assert len(warnings) == 1 and "forearm.stl" in warnings[0] and "skeleton" in warnings[0]
    assert page.is_file()
