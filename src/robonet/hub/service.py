"""The hub's core, without HTTP: receive a file, check it, accept or quarantine it, index it.

Order of an ingest, chosen so that a crash at any point leaves the hub consistent: the
bytes arrive in a private ``incoming/`` file; the checks run; the file is renamed into
its content-addressed place; only then is its index row committed. A crash before the
commit leaves at most a stored file without a row, which :meth:`Hub.recover` adopts at
the next start (its checks are re-run), so nothing received is lost and no row ever
points at a missing file.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import re
import threading
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path

import fsspec
import pandas as pd
from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, joinedload, sessionmaker

from robonet.catalog.catalog import CATALOG_TABLE, Catalog
from robonet.catalog.store import store_path
from robonet.hub import db
from robonet.hub.checks import CheckConfig, Report, check_bytes
from robonet.hub.storage import COLLECTION, QUARANTINE, Storage

DUPLICATE = "duplicate"
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


@dataclass
class HubConfig:
    """Where the hub keeps its state; ``db`` and ``storage`` default to inside ``data``."""

    data: Path
    db: str | None = None
    storage: str | None = None
    max_upload_bytes: int = 256 * 2**20
    checks: CheckConfig = field(default_factory=CheckConfig)

    def to_json(self) -> str:
        return json.dumps({**asdict(self), "data": str(self.data)})

    @classmethod
    def from_json(cls, text: str) -> HubConfig:
        raw = json.loads(text)
        checks = raw.pop("checks")
        for name in ("allowed_sizes", "min_size", "aspect_ratios"):
            value = checks[name]
            checks[name] = tuple(tuple(v) if isinstance(v, list) else v for v in value)
        return cls(**{**raw, "data": Path(raw["data"])}, checks=CheckConfig(**checks))

    @property
    def db_url(self) -> str:
        return self.db or f"sqlite:///{Path(self.data).resolve() / 'hub.db'}"

    @property
    def storage_url(self) -> str:
        return self.storage or str(Path(self.data).resolve() / "files")


@dataclass
class IngestResult:
    sha256: str
    name: str
    status: str  # accepted, quarantined, or duplicate (then ``existing`` is the first copy's status)
    report: Report | None = None
    existing: str | None = None

    def to_dict(self) -> dict:
        return {"sha256": self.sha256, "name": self.name, "status": self.status, "existing": self.existing,
                "report": self.report.to_dict() if self.report else None, "url": f"/trajectories/{self.sha256}"}


def safe_name(name: str) -> str:
    """A display name from a client's file name: the last path component, tame characters only."""
    base = re.split(r"[/\\]", name or "")[-1]
    cleaned = _UNSAFE.sub("_", base).strip("._")[:150]
    return cleaned or "unnamed.hdf5"


class Hub:
    def __init__(self, config: HubConfig):
        self.config = config
        self.data = Path(config.data)
        self.incoming = self.data / "incoming"
        self.incoming.mkdir(parents=True, exist_ok=True)
        self.sessions: sessionmaker[Session] = db.connect(config.db_url)
        self.storage = Storage(config.storage_url)
        self.catalog_root = self.storage.area_url(COLLECTION)
        self._build_lock = threading.Lock()
        self._catalog_dirty = False
        self._catalog: Catalog | None = None
        self._catalog_stamp: float | None = None

    # -- receiving -------------------------------------------------------------------------
    @contextmanager
    def receiving(self) -> Iterator[tuple[Path, hashlib._Hash]]:
        """A private incoming file and a running hash of what is written to it; always removed."""
        path = self.incoming / f"{uuid.uuid4().hex}.part"
        try:
            yield path, hashlib.sha256()
        finally:
            path.unlink(missing_ok=True)

    def ingest(self, path: Path, sha256: str, name: str, user_id: int | None) -> IngestResult:
        """Check the received file at ``path`` and accept or quarantine it (or recognise it)."""
        name = safe_name(name)
        existing = self._status(sha256)
        if existing is not None:
            return IngestResult(sha256, name, DUPLICATE, existing=existing)
        report = check_bytes(path.read_bytes(), name, self.config.checks)
        status = db.ACCEPTED if report.passed else db.QUARANTINED
        key = Storage.key(COLLECTION if report.passed else QUARANTINE, sha256)
        self.storage.put(key, str(path))
        row = db.Upload(sha256=sha256, name=name, key=key, status=status, size=report.size,
                        report=report.to_dict(), user_id=user_id)
        try:
            with self.sessions.begin() as session:
                session.add(row)
        except IntegrityError:
            # The same bytes arrived concurrently and won the row; they were stored at the
            # same key with the same content, so the file stays.
            return IngestResult(sha256, name, DUPLICATE, existing=self._status(sha256))
        if report.passed:
            self.refresh_catalog()
        return IngestResult(sha256, name, status, report)

    def _status(self, sha256: str) -> str | None:
        with self.sessions() as session:
            return session.scalar(select(db.Upload.status).where(db.Upload.sha256 == sha256))

    # -- catalog ---------------------------------------------------------------------------
    def refresh_catalog(self) -> None:
        """Update the collection's catalog; concurrent requests share one build."""
        self._catalog_dirty = True
        with self._build_lock, self._file_lock():
            if not self._catalog_dirty:
                return  # a build that started after our file was stored has run
            self._catalog_dirty = False
            if not self.storage.keys(COLLECTION):
                # Catalog.build persists an empty collection as a table without its columns,
                # which the next incremental build cannot read: keep an empty catalog in memory.
                self._catalog, self._catalog_stamp = Catalog(pd.DataFrame(), self.catalog_root), None
                return
            self._catalog = Catalog.build(self.catalog_root, workers=1, progress=False)
            self._catalog_stamp = self._stamp()

    @contextmanager
    def _file_lock(self) -> Iterator[None]:
        # Worker processes of one hub share the catalog files: one build at a time.
        with open(self.data / "catalog.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(lock, fcntl.LOCK_UN)

    def _stamp(self) -> float | None:
        fs, path = fsspec.core.url_to_fs(store_path(self.catalog_root, CATALOG_TABLE))
        return fs.modified(path).timestamp() if fs.exists(path) else None

    @property
    def catalog(self) -> Catalog:
        """The collection's catalog as last built by any worker of this hub."""
        stamp = self._stamp()
        if self._catalog is None or stamp != self._catalog_stamp:
            if stamp is None:
                self.refresh_catalog()
            else:
                self._catalog, self._catalog_stamp = Catalog.load(self.catalog_root), stamp
        assert self._catalog is not None
        return self._catalog

    # -- recovery --------------------------------------------------------------------------
    def recover(self) -> dict[str, int]:
        """Make index and files agree after a crash; returns what it did."""
        for leftover in self.incoming.glob("*.part"):
            leftover.unlink()
        self.storage.remove_leftovers()
        with self.sessions() as session:
            rows = {r.key: r for r in session.scalars(select(db.Upload))}
        stored = set(self.storage.keys(COLLECTION)) | set(self.storage.keys(QUARANTINE))
        missing = [row for key, row in rows.items() if key not in stored]
        if missing:
            with self.sessions.begin() as session:
                for row in missing:
                    session.delete(session.get(db.Upload, row.id))
        adopted = 0
        for key in sorted(stored - set(rows)):
            with self.receiving() as (path, _):
                path.write_bytes(self.storage.read(key))
                sha = hashlib.sha256(path.read_bytes()).hexdigest()
                result = self.ingest(path, sha, os.path.basename(key), None)
            adopted += result.status != DUPLICATE
            row = self.upload(sha)
            # Deleted only once the index holds the file elsewhere, so a crash here loses nothing.
            if row is not None and row.key != key:
                self.storage.delete(key)
        self.refresh_catalog()
        return {"rows_dropped": len(missing), "files_adopted": adopted}

    # -- reading ---------------------------------------------------------------------------
    def upload(self, sha256: str) -> db.Upload | None:
        with self.sessions() as session:
            query = select(db.Upload).options(joinedload(db.Upload.user)).where(db.Upload.sha256 == sha256)
            return session.scalar(query)

    def recent_uploads(self, limit: int = 50) -> list[db.Upload]:
        with self.sessions() as session:
            query = (select(db.Upload).options(joinedload(db.Upload.user))
                     .order_by(db.Upload.id.desc()).limit(limit))
            return list(session.scalars(query))

    def counts(self) -> dict[str, int]:
        """Uploads per status."""
        with self.sessions() as session:
            query = select(db.Upload.status, func.count()).group_by(db.Upload.status)
            return {status: int(n) for status, n in session.execute(query)}

