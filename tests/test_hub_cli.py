"""The hub's commands (`robonet hub add-user`, `robonet hub upload`) and its crash safety: a
server killed mid-upload leaves no half-written file visible and no row without a file."""

from __future__ import annotations

import hashlib
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import pytest
import sqlalchemy

from robonet.cli import main
from robonet.hub import db
from robonet.hub.client import UploadConfig, upload_dir
from robonet.hub.defects import file_bytes, planted
from robonet.hub.server import free_port, running, wait_ready
from robonet.hub.service import HubConfig
from robonet.hub.storage import COLLECTION, Storage
from robonet.synthetic import make_trajectory, write_dataset


def test_add_user_prints_a_token_stored_only_hashed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["hub", "add-user", "carol", "--hub-dir", str(tmp_path)]) == 0
    token = capsys.readouterr().out.strip()
    assert token.startswith(db.TOKEN_PREFIX) and len(token) > 40
    sessions = db.connect(HubConfig(tmp_path).db_url)
    with sessions() as session:
        [user] = session.scalars(sqlalchemy.select(db.User))
    assert user.name == "carol" and user.token_hash == hashlib.sha256(token.encode()).hexdigest()
    assert token.encode() not in (tmp_path / "hub.db").read_bytes()
    assert db.user_for_token(sessions, token).name == "carol"


def test_add_user_refuses_a_taken_or_oversized_name_in_one_line(tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["hub", "add-user", "dave", "--hub-dir", str(tmp_path)]) == 0
    capsys.readouterr()
    assert main(["hub", "add-user", "dave", "--hub-dir", str(tmp_path)]) == 2
    assert capsys.readouterr().err.strip() == "robonet hub: error: user 'dave' exists already"
    assert main(["hub", "add-user", "x" * 300, "--hub-dir", str(tmp_path)]) == 2
    assert "1-100 printable characters, got 300" in capsys.readouterr().err


def test_upload_command_sends_a_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = tmp_path / "mine"
    write_dataset(data, 4, progress=False)
    (data / "bad.hdf5").write_bytes(planted("wrong_frame_size"))
    config = HubConfig(tmp_path / "hub")
    with running(config) as url:
        token = db.add_user(db.connect(config.db_url), "dave")
        assert main(["hub", "upload", str(data), "--hub", url, "--token", token, "--quiet"]) == 0
        out = capsys.readouterr().out
        assert "4 accepted, 1 quarantined" in out and "failed frame_size" in out
        assert main(["hub", "upload", str(data), "--hub", url, "--token", token, "--quiet"]) == 0
        assert "5 duplicate" in capsys.readouterr().out


def test_upload_retries_then_reports_undelivered(tmp_path: Path) -> None:
    """A hub that knows the token but keeps failing uploads (503): each file is retried with
    back-off, then reported undelivered."""
    from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

    posts = []

    class Overloaded(BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # noqa: N802 - the http.server API
            body = b'{"name": "x", "admin": false}'
            self.send_response(200)
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def do_POST(self) -> None:  # noqa: N802
            self.rfile.read(int(self.headers["Content-Length"]))
            posts.append(time.monotonic())
            self.send_response(503)
            self.send_header("Content-Length", "0")
            self.end_headers()

        def log_message(self, *args: object) -> None:
            pass

    (tmp_path / "a.hdf5").write_bytes(file_bytes(make_trajectory(0)))
    server = ThreadingHTTPServer(("127.0.0.1", 0), Overloaded)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        config = UploadConfig(f"http://127.0.0.1:{server.server_port}", "rn_x", retries=2, backoff_s=0.01,
                              timeout_s=5)
        [result] = upload_dir(tmp_path, config, progress=False)
    finally:
        server.shutdown()
    assert result["status"] == "failed" and "gave up after 3 tries (hub answered 503)" in result["error"]
    assert len(posts) == 3 and posts[2] - posts[1] >= 0.02  # it waited longer before each retry


def test_upload_retries_until_the_hub_is_up(tmp_path: Path) -> None:
    files = tmp_path / "files"
    files.mkdir()
    (files / "a.hdf5").write_bytes(file_bytes(make_trajectory(1)))
    config, port = HubConfig(tmp_path / "hub"), free_port()
    token = db.add_user(db.connect(config.db_url), "gina")
    up = threading.Event()

    def serve_late() -> None:
        time.sleep(0.5)  # the first tries find nothing listening
        with running(config, port):
            up.wait(30)

    server = threading.Thread(target=serve_late)
    server.start()
    try:
        client = UploadConfig(f"http://127.0.0.1:{port}", token, retries=8, backoff_s=0.1)
        [result] = upload_dir(files, client, progress=False)
    finally:
        up.set()
        server.join(30)
    assert result["status"] == "accepted"


def _serve(data: Path, port: int, *options: str) -> subprocess.Popen[bytes]:
    return subprocess.Popen([sys.executable, "-m", "robonet.cli", "hub", "serve", "--hub-dir", str(data),
                             "--port", str(port), "--log-level", "warning", *options],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


@pytest.mark.slow
def test_two_worker_processes_share_index_catalog_and_check_config(tmp_path: Path, samples: list[Path]) -> None:
    data, port = tmp_path / "hub", free_port()
    token = db.add_user(db.connect(HubConfig(data).db_url), "hal")
    server = _serve(data, port, "--workers", "2", "--allowed-size", "96x128")
    url = f"http://127.0.0.1:{port}"
    try:
        wait_ready(url, timeout_s=60)
        payloads = [file_bytes(make_trajectory(40 + i)) for i in range(6)] + [samples[0].read_bytes()]

        def post(data: bytes) -> dict:
            return httpx.post(f"{url}/api/trajectories", content=data, timeout=60,
                              headers={"Authorization": f"Bearer {token}"}).json()

        with ThreadPoolExecutor(7) as pool:
            results = list(pool.map(post, payloads))
        assert [r["status"] for r in results] == ["accepted"] * 6 + ["quarantined"]
        assert results[-1]["report"]["failed"] == ["frame_size"]  # the workers got --allowed-size
        # Fresh connections land on either worker: each sees every accepted file.
        for _ in range(6):
            with httpx.Client() as client:
                assert client.get(f"{url}/api/trajectories").json()["matched"] == 6
    finally:
        server.send_signal(signal.SIGTERM)
        server.wait(20)


@pytest.mark.slow
def test_killed_mid_upload_leaves_hub_consistent(tmp_path: Path) -> None:
    data, port = tmp_path / "hub", free_port()
    config = HubConfig(data)
    token = db.add_user(db.connect(config.db_url), "erin")
    url = f"http://127.0.0.1:{port}"
    server = _serve(data, port)
    try:
        wait_ready(url)
        payload = file_bytes(make_trajectory(9))
        assert httpx.post(f"{url}/api/trajectories", content=payload,
                          headers={"Authorization": f"Bearer {token}"}).json()["status"] == "accepted"
        half = file_bytes(make_trajectory(10))
        with socket.create_connection(("127.0.0.1", port)) as sock:
            sock.sendall(f"POST /api/trajectories HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {token}\r\n"
                         f"Content-Length: {len(half)}\r\n\r\n".encode() + half[: len(half) // 2])
            deadline = time.monotonic() + 20
            while not list((data / "incoming").glob("*.part")) and time.monotonic() < deadline:
                time.sleep(0.05)
            assert len(list((data / "incoming").glob("*.part"))) == 1  # the partial body is private
            server.send_signal(signal.SIGKILL)
            server.wait(10)
    finally:
        if server.poll() is None:
            server.kill()
    storage = Storage(config.storage_url)
    sha = hashlib.sha256(payload).hexdigest()
    assert storage.keys(COLLECTION) == [Storage.key(COLLECTION, sha)]  # only the complete file is visible
    with db.connect(config.db_url)() as session:
        assert [r.sha256 for r in session.scalars(sqlalchemy.select(db.Upload))] == [sha]

    # A crash between storing a file and committing its row leaves a file without a row;
    # a row can only lose its file by hand. The restart repairs both.
    orphan = file_bytes(make_trajectory(11))
    orphan_sha = hashlib.sha256(orphan).hexdigest()
    orphan_path = data / "files" / Storage.key(COLLECTION, orphan_sha)
    orphan_path.parent.mkdir(parents=True, exist_ok=True)
    orphan_path.write_bytes(orphan)
    with db.connect(config.db_url).begin() as session:
        session.add(db.Upload(sha256="f" * 64, name="gone.hdf5", key=Storage.key(COLLECTION, "f" * 64),
                              status=db.ACCEPTED, size=1, report={}))
    server = _serve(data, port)
    try:
        wait_ready(url)
        assert list((data / "incoming").iterdir()) == []
        listed = httpx.get(f"{url}/api/trajectories").json()
        assert sorted(t["sha256"] for t in listed["trajectories"]) == sorted([sha, orphan_sha])
        assert httpx.get(f"{url}/api/trajectories/{'f' * 64}").status_code == 404
        assert httpx.get(f"{url}/api/trajectories/{orphan_sha}").json()["status"] == "accepted"
    finally:
        server.send_signal(signal.SIGTERM)
        server.wait(10)
    assert os.path.exists(orphan_path)


def test_upload_and_serve_user_errors_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A URL without scheme, a hub that is not there, a wrong token and `serve --hub-dir FILE`
    each stop at once with one line; a token pasted with a trailing space or newline works."""
    data = tmp_path / "mine"
    write_dataset(data, 1, progress=False)
    config = HubConfig(tmp_path / "hub")
    token = db.add_user(db.connect(config.db_url), "fay")
    with running(config) as url:
        cases = {
            url.removeprefix("http://"): "is not a hub URL (e.g. http://127.0.0.1:8000)",
            f"http://127.0.0.1:{free_port()}": "cannot reach the hub at",
        }
        for hub, message in cases.items():
            assert main(["hub", "upload", str(data), "--hub", hub, "--token", token, "--quiet"]) == 2
            err = capsys.readouterr().err.strip()
            assert message in err and len(err.splitlines()) == 1, err
        assert main(["hub", "upload", str(data), "--hub", url, "--token", "rn_wrong", "--quiet"]) == 2
        assert "refused the token" in capsys.readouterr().err
        assert main(["hub", "upload", str(data), "--hub", url, "--token", f" {token}\n", "--quiet"]) == 0
        assert "1 accepted" in capsys.readouterr().out
    afile = tmp_path / "afile"
    afile.write_text("x")
    for args in (["hub", "serve", "--hub-dir", str(afile)], ["hub", "add-user", "x", "--hub-dir", str(afile)]):
        assert main(args) == 2
        assert capsys.readouterr().err.strip().endswith("a file, not the hub's data folder")
