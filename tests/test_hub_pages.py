"""The hub's web pages over a real server: browse with filters, trajectory page (videos,
plots, metadata, report), the upload form, and the download of a filtered subset."""

from __future__ import annotations

import io
import re
import zipfile
from collections.abc import Iterator
from pathlib import Path

import httpx
import pandas as pd
import pytest

import robonet
from robonet.hub import db
from robonet.hub.defects import planted
from robonet.hub.server import running
from robonet.hub.service import HubConfig


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory, samples: list[Path]) -> Iterator[tuple[str, str, dict[str, str]]]:
    """A hub holding the real samples: (url, token, {robot: sha256})."""
    config = HubConfig(tmp_path_factory.mktemp("hub"))
    with running(config) as url:
        token = db.add_user(db.connect(config.db_url), "lab")
        shas = {}
        for path in samples:
            body = httpx.post(f"{url}/api/trajectories", content=path.read_bytes(),
                              headers={"Authorization": f"Bearer {token}", "X-Filename": path.name}, timeout=60).json()
            shas[path.name.split("_")[1]] = body["sha256"]
        yield url, token, shas


def test_browse_counts_and_filters(site: tuple[str, str, dict[str, str]]) -> None:
    url, _, shas = site
    page = httpx.get(f"{url}/").text
    assert "6 trajectories in the collection" in page
    assert re.search(r"sawyer \(1\)", page) and re.search(r"vestri_table_correlated \(1\)", page)
    filtered = httpx.get(f"{url}/", params={"robot": "kuka"}).text
    assert re.findall(r'<td class="robot">(\w+)</td>', filtered) == ["kuka"]
    assert shas["kuka"][:12] in filtered and shas["sawyer"][:12] not in filtered
    assert 'value="kuka" selected' in filtered
    by_camera = httpx.get(f"{url}/api/trajectories", params={"camera_configuration": "3_View"}).json()
    assert [t["robot"] for t in by_camera["trajectories"]] == ["baxter"]


def test_trajectory_page_plays_stored_video(site: tuple[str, str, dict[str, str]], samples: list[Path]) -> None:
    url, _, shas = site
    page = httpx.get(f"{url}/trajectories/{shas['sawyer']}").text
    sources = re.findall(r'<video id="cam\d" src="([^"]+)"', page)
    assert len(sources) == 5  # every camera
    assert page.count('<svg class="plot"') == 2 and "<polyline" in page
    assert "vestri_table_correlated" in page and 'data-check="robot_visible"' in page
    with robonet.open(samples[0]) as traj:
        stored = traj.video_bytes(2)
    whole = httpx.get(url + sources[2])
    assert whole.status_code == 200 and whole.headers["content-type"] == "video/mp4"
    assert whole.content == stored
    part = httpx.get(url + sources[2], headers={"Range": "bytes=100-199"})
    assert part.status_code == 206 and part.content == stored[100:200]
    assert part.headers["content-range"] == f"bytes 100-199/{len(stored)}"
    assert httpx.get(url + sources[2], headers={"Range": "bytes=99999999-"}).status_code == 416


def test_upload_page_shows_reports(site: tuple[str, str, dict[str, str]]) -> None:
    url, token, _ = site
    files = [("file", ("frozen.hdf5", planted("frozen_video", 21)))]
    with httpx.Client(base_url=url, timeout=60) as browser:  # keeps the form's cookie, as a browser does
        page = browser.post("/upload", data={"token": token}, files=files)
        assert page.status_code == 200
        assert 'class="status quarantined"' in page.text and 'data-check="frozen"' in page.text
        assert re.search(r'<td class="fail">fail</td>', page.text)
        sha = re.search(r'href="/trajectories/([0-9a-f]{64})"', page.text).group(1)
        recent = browser.get("/upload").text
        assert "frozen.hdf5" in recent and "frozen, robot_visible" in recent
        assert browser.get(f"/trajectories/{sha}").status_code == 200
    refused = httpx.post(f"{url}/upload", data={"token": "wrong"}, files=files, timeout=60)
    assert refused.status_code == 401 and "valid contributor token" in refused.text
    # A quarantined file is its contributor's business: to anyone else it does not exist.
    assert "frozen.hdf5" not in httpx.get(f"{url}/upload").text
    for path in (f"/trajectories/{sha}", f"/trajectories/{sha}/cam0.mp4", f"/api/trajectories/{sha}",
                 f"/api/trajectories/{sha}/file"):
        assert httpx.get(url + path).status_code == 404, path
    assert httpx.get(f"{url}/api/trajectories/{sha}/file",
                     headers={"Authorization": f"Bearer {token}"}).status_code == 200


def test_unknown_trajectory_is_404(site: tuple[str, str, dict[str, str]]) -> None:
    url, _, _ = site
    assert httpx.get(f"{url}/trajectories/{'0' * 64}").status_code == 404
    assert httpx.get(f"{url}/api/trajectories/nothing").status_code == 404


def test_download_filtered_subset(site: tuple[str, str, dict[str, str]], tmp_path: Path) -> None:
    url, _, shas = site
    response = httpx.get(f"{url}/download", params={"robot": "widowx"}, timeout=60)
    assert response.headers["content-type"] == "application/zip"
    with zipfile.ZipFile(io.BytesIO(response.content)) as zf:
        assert sorted(zf.namelist()) == sorted([f"{shas['widowx']}.hdf5", "catalog.parquet"])
        table = pd.read_parquet(io.BytesIO(zf.read("catalog.parquet")))
        zf.extract(f"{shas['widowx']}.hdf5", tmp_path)
    assert table["robot"].tolist() == ["widowx"] and "path" not in table.columns
    with robonet.open(tmp_path / f"{shas['widowx']}.hdf5") as traj:
        assert traj.metadata["robot"] == "widowx"
