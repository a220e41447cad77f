"""Administering a hub: who sees quarantined files, revoking tokens, removing users,
quarantining or deleting an accepted file, and a catalog failure that must not take the hub
down (with recovery that completes what a crash interrupted)."""

from __future__ import annotations

from pathlib import Path

import httpx
import pytest

from robonet.catalog import catalog as catalog_module
from robonet.cli import main
from robonet.hub import db
from robonet.hub.defects import file_bytes, planted
from robonet.hub.plots import MAX_POINTS, svg_lines
from robonet.hub.server import running
from robonet.hub.service import Hub, HubConfig
from robonet.hub.storage import COLLECTION, QUARANTINE, Storage
from robonet.synthetic import make_trajectory


def _clean(seed: int) -> bytes:
    return file_bytes(make_trajectory(seed=seed))


def _ingest(hub: Hub, data: bytes, name: str, user: db.User | None) -> str:
    with hub.receiving() as (path, digest):
        path.write_bytes(data)
        digest.update(data)
        result = hub.ingest(path, digest.hexdigest(), name, user.id if user else None)
    return result.sha256


def test_quarantined_files_are_for_their_contributor_and_admins(tmp_path: Path) -> None:
    config = HubConfig(tmp_path / "hub")
    sessions = db.connect(config.db_url)
    tokens = {name: db.add_user(sessions, name, admin=name == "root") for name in ("ann", "bob", "root")}
    with running(config) as url:
        def get(path: str, who: str | None = None) -> httpx.Response:
            headers = {"Authorization": f"Bearer {tokens[who]}"} if who else {}
            return httpx.get(url + path, headers=headers, timeout=30)

        body = httpx.post(f"{url}/api/trajectories", content=planted("frozen_video", 3), timeout=60,
                          headers={"Authorization": f"Bearer {tokens['ann']}", "X-Filename": "f.hdf5"}).json()
        assert body["status"] == "quarantined"
        sha = body["sha256"]
        for path in (f"/api/trajectories/{sha}", f"/api/trajectories/{sha}/file", f"/trajectories/{sha}"):
            assert get(path).status_code == get(path, "bob").status_code == 404, path
            assert get(path, "ann").status_code == get(path, "root").status_code == 200, path
        assert "f.hdf5" not in get("/upload", "bob").text and "f.hdf5" in get("/upload", "root").text
        download = get(f"/api/trajectories/{sha}/file", "ann")
        assert download.content == planted("frozen_video", 3)
        assert int(download.headers["content-length"]) == len(download.content)


def test_a_new_token_revokes_the_old_and_a_removed_user_is_gone(tmp_path: Path,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    config = HubConfig(tmp_path / "hub")
    old = db.add_user(db.connect(config.db_url), "eve")
    with running(config) as url:
        def post(token: str, seed: int) -> int:
            return httpx.post(f"{url}/api/trajectories", content=_clean(seed), timeout=60,
                              headers={"Authorization": f"Bearer {token}"}).status_code

        assert post(old, 1) == 201
        assert main(["hub", "new-token", "eve", "--hub-dir", str(config.data)]) == 0
        new = capsys.readouterr().out.strip()
        assert post(old, 2) == 401 and post(new, 2) == 201
        assert main(["hub", "remove-user", "eve", "--hub-dir", str(config.data)]) == 0
        assert "their 2 uploads stay" in capsys.readouterr().out
        assert post(new, 3) == 401
        assert httpx.get(f"{url}/api/trajectories", timeout=30).json()["matched"] == 2
    assert main(["hub", "remove-user", "eve", "--hub-dir", str(config.data)]) == 2
    assert capsys.readouterr().err.strip() == "robonet hub: error: no user 'eve'"


def test_admin_quarantines_and_deletes_accepted_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = HubConfig(tmp_path / "hub")
    hub = Hub(config)
    keep, bad = _ingest(hub, _clean(4), "keep.hdf5", None), _ingest(hub, _clean(5), "bad.hdf5", None)
    assert len(hub.catalog) == 2
    args = ["--hub-dir", str(config.data)]
    assert main(["hub", "quarantine", bad, "--reason", "mislabelled robot", *args]) == 0
    assert main(["hub", "delete", keep, *args]) == 0
    capsys.readouterr()
    hub = Hub(config)
    row = hub.upload(bad)
    assert row.status == db.QUARANTINED and row.key == Storage.key(QUARANTINE, bad)
    assert "admin" in row.report["failed"] and "mislabelled robot" in str(row.report["checks"])
    assert hub.upload(keep) is None and hub.storage.keys(COLLECTION) == [] and len(hub.catalog) == 0
    assert main(["hub", "delete", keep, *args]) == 2
    assert "no upload" in capsys.readouterr().err


def test_recovery_completes_an_interrupted_quarantine(tmp_path: Path) -> None:
    """The row changes first; a crash before the file moved leaves the file in the
    collection, which recovery moves instead of adopting it as a new accepted file."""
    hub = Hub(HubConfig(tmp_path / "hub"))
    sha = _ingest(hub, _clean(6), "a.hdf5", None)
    hub.quarantine(sha, "admin", "test")
    hub.storage.move(Storage.key(QUARANTINE, sha), Storage.key(COLLECTION, sha))  # the crash's state
    done = Hub(hub.config).recover()
    assert done["moves_completed"] == 1 and done["files_adopted"] == 0
    assert hub.storage.keys(COLLECTION) == [] and hub.upload(sha).status == db.QUARANTINED


def test_a_catalog_failure_quarantines_the_file_not_the_hub(tmp_path: Path,
                                                             monkeypatch: pytest.MonkeyPatch) -> None:
    """Whatever the checks let through that the catalog cannot hold costs that file only:
    it is quarantined with the reason, and the hub takes the next upload as before."""
    hub = Hub(HubConfig(tmp_path / "hub"))
    first = _ingest(hub, _clean(7), "first.hdf5", None)
    real_build = catalog_module.Catalog.build
    poison = hub.storage.area_url(COLLECTION)

    def failing_build(root, *args, **kwargs):  # noqa: ANN001, ANN202 - fault injected for one build
        monkeypatch.setattr(catalog_module.Catalog, "build", real_build)
        assert str(root) == poison
        raise ValueError("cannot convert complex128 to a Parquet type")

    monkeypatch.setattr(catalog_module.Catalog, "build", staticmethod(failing_build))
    with hub.receiving() as (path, digest):
        path.write_bytes(_clean(8))
        digest.update(path.read_bytes())
        result = hub.ingest(path, digest.hexdigest(), "second.hdf5", None)
    assert result.status == db.QUARANTINED and "catalog" in result.report.failed
    assert hub.upload(result.sha256).status == db.QUARANTINED
    assert "complex128" in str(hub.upload(result.sha256).report["checks"])
    assert list(hub.catalog.frame.sha256) == [first]
    third = _ingest(hub, _clean(9), "third.hdf5", None)
    assert sorted(hub.catalog.frame.sha256) == sorted([first, third])


def test_plots_stay_small_for_long_trajectories() -> None:
    import numpy as np

    svg = svg_lines(np.random.default_rng(0).normal(size=(300_000, 12)), [], "actions")
    assert len(svg) < 200_000 and "over 300000 steps" in svg
    assert svg.count("<polyline") == 7 and svg.split("<polyline")[1].count(",") == MAX_POINTS


def test_a_file_with_thousands_of_attributes_gets_a_small_page(tmp_path: Path) -> None:
    import h5py

    from robonet.hub.pages import MAX_ROWS

    path = tmp_path / "many.hdf5"
    path.write_bytes(_clean(11))
    with h5py.File(path, "r+") as h5:
        for i in range(5000):
            h5["metadata"].attrs[f"note{i:04d}"] = "x" * 2000
    config = HubConfig(tmp_path / "hub")
    token = db.add_user(db.connect(config.db_url), "ivy")
    with running(config) as url:
        auth = {"Authorization": f"Bearer {token}"}
        body = httpx.post(f"{url}/api/trajectories", content=path.read_bytes(), timeout=120, headers=auth).json()
        page = httpx.get(f"{url}/trajectories/{body['sha256']}", headers=auth, timeout=60)
    assert page.status_code == 200 and len(page.text) < 300_000
    assert f"{5000 + len(make_trajectory(11).metadata) - MAX_ROWS} more attributes not shown" in page.text
