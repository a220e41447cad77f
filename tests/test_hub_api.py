"""The hub's API against a real uvicorn server on loopback, with a real SQLite database and
the same suite on a real PostgreSQL server (a throwaway cluster started here when the
PostgreSQL binaries are installed, or the server named by ROBONET_TEST_POSTGRES_URL)."""

from __future__ import annotations

import glob
import json
import os
import shutil
import subprocess
import tempfile
import time
import uuid
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import fsspec
import httpx
import pytest
import sqlalchemy

from robonet.hub import db
from robonet.hub.defects import file_bytes, planted
from robonet.hub.server import free_port, running
from robonet.hub.service import HubConfig
from robonet.synthetic import make_trajectory

POSTGRES_URL_ENV = "ROBONET_TEST_POSTGRES_URL"


def _postgres_bindir() -> str | None:
    found = shutil.which("initdb") or next(iter(sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"))), None)
    return os.path.dirname(found) if found else None


@pytest.fixture(scope="session")
def postgres_server() -> Iterator[str]:
    """A PostgreSQL server URL (without database): the CI's, or a throwaway local cluster."""
    if os.environ.get(POSTGRES_URL_ENV):
        yield os.environ[POSTGRES_URL_ENV].rstrip("/")
        return
    bindir = _postgres_bindir()
    if bindir is None:
        pytest.skip(f"PostgreSQL is not installed (Debian: apt-get install postgresql) and {POSTGRES_URL_ENV} "
                    "is not set")
    # PostgreSQL refuses to run as root: as root, the cluster belongs to the postgres user.
    as_user = ["runuser", "-u", "postgres", "--"] if os.geteuid() == 0 else []
    data = tempfile.mkdtemp(prefix="robonet-pg-")
    if as_user:
        shutil.chown(data, "postgres")
    port = free_port()
    subprocess.run([*as_user, f"{bindir}/initdb", "-D", data, "-U", "postgres", "--auth=trust", "-E", "UTF8"],
                   check=True, capture_output=True)
    options = f"-p {port} -k {data} -c listen_addresses=127.0.0.1 -c fsync=off"
    subprocess.run([*as_user, f"{bindir}/pg_ctl", "-D", data, "-o", options, "-w", "-l", f"{data}/log", "start"],
                   check=True, capture_output=True)
    try:
        yield f"postgresql://postgres@127.0.0.1:{port}"
    finally:
        subprocess.run([*as_user, f"{bindir}/pg_ctl", "-D", data, "-m", "immediate", "stop"], capture_output=True)
        shutil.rmtree(data, ignore_errors=True)


@pytest.fixture(params=["sqlite", "postgresql"])
def db_url(request: pytest.FixtureRequest, tmp_path: Path) -> str | None:
    """None: the hub's default SQLite file; else a fresh PostgreSQL database."""
    if request.param == "sqlite":
        return None
    server = request.getfixturevalue("postgres_server")
    name = f"hub_{uuid.uuid4().hex[:12]}"
    admin = sqlalchemy.create_engine(f"{server.replace('postgresql://', 'postgresql+psycopg://')}/postgres",
                                     isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(sqlalchemy.text(f'CREATE DATABASE "{name}"'))
    admin.dispose()
    return f"{server}/{name}"


@dataclass
class LiveHub:
    url: str
    config: HubConfig
    token: str

    @property
    def root(self) -> Path:
        return Path(self.config.data)

    def post(self, data: bytes, name: str = "traj.hdf5", token: str | None = None, **kw: object) -> httpx.Response:
        headers = {"X-Filename": name, "Authorization": f"Bearer {token or self.token}"}
        return httpx.post(f"{self.url}/api/trajectories", content=data, headers=headers, timeout=60, **kw)

    def rows(self) -> list[db.Upload]:
        with db.connect(self.config.db_url)() as session:
            return list(session.scalars(sqlalchemy.select(db.Upload)))

    def stored(self) -> list[str]:
        """Every file under the hub's storage, relative, catalog tables excluded."""
        files = self.root / "files"
        return sorted(p.relative_to(files).as_posix() for p in files.rglob("*")
                      if p.is_file() and ".robonet" not in p.parts)


@pytest.fixture
def hub(tmp_path: Path, db_url: str | None) -> Iterator[LiveHub]:
    config = HubConfig(tmp_path / "hub", db=db_url, max_upload_bytes=2_000_000)
    with running(config) as url:
        token = db.add_user(db.connect(config.db_url), "alice")
        yield LiveHub(url, config, token)


def clean(seed: int) -> bytes:
    return file_bytes(make_trajectory(seed))


def test_clean_upload_is_accepted_and_catalogued(hub: LiveHub, samples: list[Path]) -> None:
    response = hub.post(samples[0].read_bytes(), name=samples[0].name)
    assert response.status_code == 201
    body = response.json()
    assert body["status"] == "accepted" and body["report"]["passed"]
    sha = body["sha256"]
    assert hub.stored() == [f"collection/{sha[:2]}/{sha}.hdf5"]
    [row] = hub.rows()
    assert (row.sha256, row.status, row.name) == (sha, "accepted", samples[0].name)
    listing = httpx.get(f"{hub.url}/api/trajectories").json()
    assert listing["matched"] == 1 and listing["trajectories"][0]["robot"] == "sawyer"
    detail = httpx.get(f"{hub.url}/api/trajectories/{sha}").json()
    assert detail["contributor"] == "alice" and detail["report"]["sha256"] == sha
    assert httpx.get(f"{hub.url}/api/trajectories/{sha}/file").content == samples[0].read_bytes()


def test_same_file_twice_is_recognised_not_stored_twice(hub: LiveHub) -> None:
    data = clean(1)
    assert hub.post(data, "a.hdf5").json()["status"] == "accepted"
    again = hub.post(data, "b.hdf5")
    assert again.status_code == 200 and again.json() | {"report": None} == again.json()
    assert again.json()["status"] == "duplicate" and again.json()["existing"] == "accepted"
    assert len(hub.rows()) == 1 and len(hub.stored()) == 1


def test_without_valid_token_401_and_nothing_stored(hub: LiveHub) -> None:
    data = clean(2)
    no_token = httpx.post(f"{hub.url}/api/trajectories", content=data)
    wrong = hub.post(data, token="rn_not-a-token")
    assert no_token.status_code == wrong.status_code == 401
    assert hub.rows() == [] and hub.stored() == []
    assert list((hub.root / "incoming").iterdir()) == []


def test_path_in_file_name_is_never_used_as_path(hub: LiveHub) -> None:
    body = hub.post(clean(3), name="../../x.hdf5").json()
    assert body["name"] == "x.hdf5"
    assert not (hub.root.parent / "x.hdf5").exists() and not (hub.root / "x.hdf5").exists()
    assert hub.stored() == [f"collection/{body['sha256'][:2]}/{body['sha256']}.hdf5"]
    body = hub.post(clean(4), name="..\\..\\evil/..\\").json()
    assert "/" not in body["name"] and "\\" not in body["name"] and ".." not in body["name"]


def test_a_hash_inside_the_file_never_becomes_a_key(hub: LiveHub, tmp_path: Path) -> None:
    """The attack that worked: misc/sha256 holding a path outside the hub, then /download."""
    import io
    import zipfile

    import h5py

    secret = hub.root.parent / "secret.hdf5"
    secret.write_bytes(b"not for download")
    forged = tmp_path / "forged.hdf5"
    forged.write_bytes(clean(9))
    with h5py.File(forged, "r+") as h5:
        h5.require_group("misc").create_dataset("sha256", data="../../secret")
    body = hub.post(forged.read_bytes(), "forged.hdf5").json()
    assert body["status"] == "quarantined" and "'sha256' clashes" in json.dumps(body["report"])
    assert hub.post(clean(10), "good.hdf5").json()["status"] == "accepted"
    archive = zipfile.ZipFile(io.BytesIO(httpx.get(f"{hub.url}/download", timeout=60).content))
    names = [n for n in archive.namelist() if n != "catalog.parquet"]
    assert len(names) == 1 and all(len(n) == 64 + 5 and "/" not in n and ".." not in n for n in names)
    assert all(archive.read(n) != secret.read_bytes() for n in names)


def test_security_headers_and_bounded_listing(hub: LiveHub) -> None:
    for path in ("/", "/api/trajectories", "/upload"):
        headers = httpx.get(f"{hub.url}{path}").headers
        assert headers["x-content-type-options"] == "nosniff" and headers["x-frame-options"] == "DENY", path
        assert "frame-ancestors 'none'" in headers["content-security-policy"], path
    for params in ({"start": -1}, {"limit": -1}, {"limit": 0}, {"limit": 5000}):
        assert httpx.get(f"{hub.url}/api/trajectories", params=params).status_code == 422, params
    assert httpx.get(f"{hub.url}/api/trajectories", params={"start": 0, "limit": 1000}).status_code == 200


def test_over_size_limit_413_and_nothing_stored(hub: LiveHub) -> None:
    big = os.urandom(hub.config.max_upload_bytes + 1)
    assert hub.post(big).status_code == 413

    assert hub.post(_in_pieces(big)).status_code == 413  # type: ignore[arg-type]
    assert hub.rows() == [] and hub.stored() == []
    assert list((hub.root / "incoming").iterdir()) == []


def _multipart(parts: list[tuple[str, str | None, bytes]], boundary: str = "rnboundary") -> bytes:
    """A multipart/form-data body: (field name, file name or None, content) in this order."""
    out = b""
    for name, filename, content in parts:
        disposition = f'form-data; name="{name}"' + (f'; filename="{filename}"' if filename else "")
        out += f"--{boundary}\r\nContent-Disposition: {disposition}\r\n\r\n".encode() + content + b"\r\n"
    return out + f"--{boundary}--\r\n".encode()


def _in_pieces(data: bytes) -> Iterator[bytes]:  # a generator body goes out chunked, no Content-Length
    for i in range(0, len(data), 65536):
        yield data[i:i + 65536]


def test_multipart_over_limit_413_while_streaming(hub: LiveHub) -> None:
    """Chunked multipart used to be spooled whole and accepted past the limit."""
    body = _multipart([("file", "big.hdf5", os.urandom(hub.config.max_upload_bytes + 1))])
    response = httpx.post(f"{hub.url}/api/trajectories", content=_in_pieces(body), timeout=60,
                          headers={"Authorization": f"Bearer {hub.token}",
                                   "Content-Type": "multipart/form-data; boundary=rnboundary"})
    assert response.status_code == 413
    assert hub.rows() == [] and hub.stored() == [] and list((hub.root / "incoming").iterdir()) == []


def test_web_form_refuses_files_before_a_token(hub: LiveHub) -> None:
    """The form's token is checked before any file byte is stored: a file part that comes
    before a valid token is refused, and so are a wrong token and a malformed body."""
    headers = {"Content-Type": "multipart/form-data; boundary=rnboundary"}
    cases = {
        "file first": [("file", "a.hdf5", clean(6)), ("token", None, hub.token.encode())],
        "wrong token": [("token", None, b"rn_wrong"), ("file", "a.hdf5", clean(6))],
        "no token": [("file", "a.hdf5", clean(6))],
    }
    for case, parts in cases.items():
        response = httpx.post(f"{hub.url}/upload", content=_multipart(parts), headers=headers, timeout=60)
        assert response.status_code == 401, case
    truncated = _multipart([("token", None, hub.token.encode()), ("file", "a.hdf5", clean(6))])[:-40]
    assert httpx.post(f"{hub.url}/upload", content=truncated, headers=headers, timeout=60).status_code == 400
    assert hub.rows() == [] and hub.stored() == [] and list((hub.root / "incoming").iterdir()) == []
    good = _multipart([("token", None, f" {hub.token} ".encode()), ("file", "a.hdf5", clean(6))])
    page = httpx.post(f"{hub.url}/upload", content=good, headers=headers, timeout=60)
    assert page.status_code == 200 and 'class="status accepted"' in page.text


def test_a_stranger_is_refused_before_sending_the_file(hub: LiveHub) -> None:
    """The 401 comes as soon as a file part starts without a token: the server does not wait
    for (or store) the rest of a body that would be far over the limit."""
    import socket
    from urllib.parse import urlsplit

    where = urlsplit(hub.url)
    head = _multipart([("file", "huge.hdf5", b"")]).split(b"\r\n\r\n")[0] + b"\r\n\r\n"
    with socket.create_connection((where.hostname, where.port), timeout=30) as sock:
        sock.sendall(b"POST /upload HTTP/1.1\r\nHost: hub\r\nTransfer-Encoding: chunked\r\n"
                     b"Content-Type: multipart/form-data; boundary=rnboundary\r\n\r\n")
        sock.sendall(b"%x\r\n%s\r\n" % (len(head), head))
        sock.sendall(b"%x\r\n%s\r\n" % (65536, b"x" * 65536))  # then the client stalls
        answer = sock.recv(4096)
    assert answer.startswith(b"HTTP/1.1 401"), answer[:100]
    assert hub.stored() == [] and list((hub.root / "incoming").iterdir()) == []


def test_slow_clients_are_cut_off(hub: LiveHub, monkeypatch: pytest.MonkeyPatch) -> None:
    """Headers that never finish close the connection; a body that stops gets a 408."""
    import socket
    from urllib.parse import urlsplit

    from robonet.hub import timeouts

    monkeypatch.setattr(timeouts.TimedH11Protocol, "header_timeout_s", 0.5)
    monkeypatch.setattr(timeouts, "BODY_IDLE_TIMEOUT_S", 0.5)
    where = urlsplit(hub.url)
    with socket.create_connection((where.hostname, where.port), timeout=10) as sock:
        sock.sendall(b"POST /api/trajectories HTTP/1.1\r\nHost: hub\r\n")  # and nothing more
        started = time.monotonic()
        assert sock.recv(1024) == b""  # closed by the hub
        assert time.monotonic() - started < 5
    with socket.create_connection((where.hostname, where.port), timeout=10) as sock:
        sock.sendall(f"POST /api/trajectories HTTP/1.1\r\nHost: hub\r\nAuthorization: Bearer {hub.token}\r\n"
                     "Content-Length: 100000\r\n\r\n".encode() + b"x" * 10)
        assert sock.recv(4096).startswith(b"HTTP/1.1 408")
    assert hub.rows() == [] and list((hub.root / "incoming").iterdir()) == []


DEFECTIVE = [
    ("random_bytes", "readable"), ("truncated", "readable"), ("wrong_frame_size", "frame_size"),
    ("actions_out_of_bounds", "action_magnitude"), ("frozen_video", "frozen"),
    ("robot_not_visible", "robot_visible"), ("wrong_action_dimension", "action_space"),
]


def test_defective_uploads_are_quarantined_with_their_reports(hub: LiveHub) -> None:
    keys = []
    for defect, check in DEFECTIVE:
        body = hub.post(planted(defect, seed=11), name=f"{defect}.hdf5").json()
        assert body["status"] == "quarantined", defect
        assert check in body["report"]["failed"], (defect, body["report"]["failed"])
        keys.append(f"quarantine/{body['sha256'][:2]}/{body['sha256']}.hdf5")
        row = next(r for r in hub.rows() if r.sha256 == body["sha256"])
        assert row.status == "quarantined" and check in row.report["failed"]
    assert hub.stored() == sorted(keys)
    assert httpx.get(f"{hub.url}/api/trajectories").json()["matched"] == 0


def test_batch_upload_as_multipart(hub: LiveHub) -> None:
    files = [("file", ("a.hdf5", clean(5))), ("file", ("b.hdf5", planted("frozen_video", 5))),
             ("file", ("c.hdf5", clean(5)))]
    response = httpx.post(f"{hub.url}/api/trajectories", files=files,
                          headers={"Authorization": f"Bearer {hub.token}"}, timeout=60)
    assert response.status_code == 201
    assert [r["status"] for r in response.json()["results"]] == ["accepted", "quarantined", "duplicate"]


def test_sql_injection_looking_filters_are_harmless(hub: LiveHub) -> None:
    hub.post(clean(6))
    for value in ["x' OR '1'='1", "sawyer'; DROP TABLE users; --", "robot == robot", "@__import__('os')"]:
        for path in ("/api/trajectories", "/"):
            response = httpx.get(f"{hub.url}{path}", params={"robot": value, "object_class": value})
            assert response.status_code == 200
        assert httpx.get(f"{hub.url}/api/trajectories", params={"robot": value}).json()["matched"] == 0
    assert hub.post(clean(7)).json()["status"] == "accepted"  # users table and token intact
    assert len(hub.rows()) == 2


@pytest.mark.slow
def test_twenty_concurrent_uploads_all_accounted_for(hub: LiveHub) -> None:
    # 12 distinct clean files, 4 sent twice, 4 defective: 16 new rows, 4 duplicates.
    payloads = [clean(100 + i) for i in range(12)] + [clean(100 + i) for i in range(4)]
    payloads += [planted(d, 3) for d in ("frozen_video", "random_bytes", "wrong_frame_size", "robot_not_visible")]
    with ThreadPoolExecutor(20) as pool:
        responses = list(pool.map(lambda d: hub.post(d), payloads))
    statuses = [r.json()["status"] for r in responses]
    assert sorted(set(statuses)) == ["accepted", "duplicate", "quarantined"]
    assert statuses.count("accepted") + statuses.count("duplicate") == 16
    assert statuses.count("duplicate") == 4 and statuses.count("quarantined") == 4
    rows = hub.rows()
    assert len(rows) == 16 and sorted(r.key for r in rows) == hub.stored()
    listing = httpx.get(f"{hub.url}/api/trajectories", params={"limit": 100}).json()
    assert sorted(t["sha256"] for t in listing["trajectories"]) == sorted(r.sha256 for r in rows
                                                                         if r.status == "accepted")


def test_migrations_build_exactly_the_models_schema(tmp_path: Path, db_url: str | None) -> None:
    from alembic.autogenerate import compare_metadata
    from alembic.migration import MigrationContext

    url = HubConfig(tmp_path, db=db_url).db_url
    sessions = db.connect(url)
    db.connect(url)  # a second start finds the schema at head and changes nothing
    with sessions.kw["bind"].connect() as conn:
        assert compare_metadata(MigrationContext.configure(conn), db.Base.metadata) == []
        assert conn.execute(sqlalchemy.text("SELECT version_num FROM alembic_version")).scalar() == "0002"


def test_a_hub_of_the_first_schema_is_upgraded_in_place(tmp_path: Path) -> None:
    """A hub started before admins existed keeps its contributors and their tokens."""
    from alembic import command

    url = HubConfig(tmp_path).db_url
    engine = sqlalchemy.create_engine(url)
    with engine.begin() as conn:
        command.upgrade(db._alembic(conn), "0001")
        conn.execute(sqlalchemy.text("INSERT INTO users (name, token_hash, created) VALUES "
                                     "('old', :h, CURRENT_TIMESTAMP)"), {"h": db.hash_token("rn_old")})
    sessions = db.connect(url)
    user = db.user_for_token(sessions, "rn_old")
    assert user is not None and user.name == "old" and user.admin is False


def test_any_fsspec_storage(tmp_path: Path) -> None:
    url = f"memory://hub-{uuid.uuid4().hex}"
    config = HubConfig(tmp_path / "hub", storage=url)
    with running(config) as hub_url:
        token = db.add_user(db.connect(config.db_url), "frank")
        live = LiveHub(hub_url, config, token)
        accepted = live.post(clean(8)).json()
        quarantined = live.post(planted("black_video", 8)).json()
        assert (accepted["status"], quarantined["status"]) == ("accepted", "quarantined")
        assert httpx.get(f"{hub_url}/api/trajectories").json()["matched"] == 1
        page = httpx.get(f"{hub_url}/trajectories/{accepted['sha256']}")
        assert httpx.get(f"{hub_url}/trajectories/{accepted['sha256']}/cam0.mp4").content[4:8] == b"ftyp"
        assert page.status_code == 200
    assert live.stored() == []  # nothing went to the local folder
    assert fsspec.filesystem("memory").exists(f"{url}/collection/{accepted['sha256'][:2]}/{accepted['sha256']}.hdf5")
