"""A real browser on the hub: Playwright driving the system's Chromium, headless.

Needs the ``playwright`` package and a Chromium binary (Debian: apt-get install chromium;
or the path in ROBONET_TEST_CHROMIUM); skipped, saying which is missing, otherwise.
Playwright's own browser download is not used: it needs the network.
"""

from __future__ import annotations

import os
import shutil
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from robonet.hub import db
from robonet.hub.defects import file_bytes
from robonet.hub.server import running
from robonet.hub.service import HubConfig
from robonet.synthetic import make_trajectory

CHROMIUM_ENV = "ROBONET_TEST_CHROMIUM"

sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed (pip install playwright)")
CHROMIUM = os.environ.get(CHROMIUM_ENV) or shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def browser() -> Iterator[object]:
    if not CHROMIUM:
        pytest.skip(f"no Chromium binary (Debian: apt-get install chromium, or set {CHROMIUM_ENV})")
    with sync_api.sync_playwright() as pw:
        chromium = pw.chromium.launch(executable_path=CHROMIUM, headless=True,
                                      args=["--no-sandbox", "--autoplay-policy=no-user-gesture-required"])
        yield chromium
        chromium.close()


@pytest.mark.slow
def test_browse_filter_play_video_and_upload(browser: object, tmp_path: Path, samples: list[Path]) -> None:
    config = HubConfig(tmp_path / "hub")
    with running(config) as url:
        token = db.add_user(db.connect(config.db_url), "lab")
        for path in samples[:3]:
            httpx.post(f"{url}/api/trajectories", content=path.read_bytes(),
                       headers={"Authorization": f"Bearer {token}"}, timeout=60)
        page = browser.new_page()  # type: ignore[attr-defined]
        page.goto(f"{url}/")
        assert "3 trajectories in the collection" in page.inner_text("#counts")
        page.select_option("select[name=robot]", "widowx")
        page.click("form.filters button[type=submit]")
        page.wait_for_url("**robot=widowx**")
        assert page.locator("td.robot").all_inner_texts() == ["widowx"]

        page.click("a.traj")
        page.wait_for_selector("video#cam0")
        assert page.locator("video").count() == 3
        # Playing, not just present: the stored H.264 stream decodes and time advances.
        # Polled from here, not with wait_for_function, whose in-page eval the hub's CSP forbids.
        deadline = time.monotonic() + 20
        while page.evaluate("document.querySelector('video#cam0').currentTime") <= 0.2:
            assert time.monotonic() < deadline, "the video does not play"
            page.wait_for_timeout(100)
        assert page.evaluate("document.querySelector('video#cam0').error") is None

        upload = tmp_path / "mine.hdf5"
        upload.write_bytes(file_bytes(make_trajectory(5, robot="franka")))
        page.goto(f"{url}/upload")
        page.fill("input[name=token]", token)
        page.set_input_files("input[type=file]", str(upload))
        page.click("form#upload button[type=submit]")
        page.wait_for_selector(".result")
        assert page.inner_text(".result .status") == "accepted"
        assert page.locator('.result tr[data-check="robot_visible"] td.pass').count() == 1
        page.goto(f"{url}/?robot=franka")
        assert page.locator("td.robot").all_inner_texts() == ["franka"]
