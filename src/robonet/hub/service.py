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
import logging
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
from sqlalchemy import func, or_, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, joinedload, sessionmaker

from robonet.catalog.catalog import CATALOG_TABLE, Catalog
from robonet.catalog.store import store_path
from robonet.hub import db
from robonet.hub.checks import FAIL, CheckConfig, CheckResult, Report, check_bytes
from robonet.hub.exceptions import HubError
from robonet.hub.storage import COLLECTION, QUARANTINE, Storage

DUPLICATE = "duplicate"
log = logging.getLogger(__name__)
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


@dataclass
class HubConfig:
    """Where the hub keeps its state; ``db`` and ``storage`` default to inside ``data``."""

    data: Path
    db: str | None = None
    storage: str | None = None
    max_upload_bytes: int = 256 * 2**20
    checks: CheckConfig = field(default_factory=CheckConfig)

    def __post_init__(self) -> None:
        if Path(self.data).exists() and not Path(self.data).is_dir():
            raise HubError(f"{self.data}: a file, not the hub's data folder")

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


def _sees_all(viewer: db.User | None) -> bool:
    return viewer is not None and viewer.admin


def _other_area(key: str) -> str:
    area, rest = key.split("/", 1)
    return f"{QUARANTINE if area == COLLECTION else COLLECTION}/{rest}"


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
            try:
                self.refresh_catalog()
            except Exception as exc:  # noqa: BLE001 - whatever the catalog chokes on, the hub stays up
                # The checks let through something the catalog cannot hold: this file leaves the
                # collection, so the catalog (and every later upload) works as before.
                reason = f"the catalog could not hold it: {type(exc).__name__}: {str(exc)[:300]}"
                log.warning("%s (%s): %s", name, sha256, reason)
                self.quarantine(sha256, "catalog", reason)
                report.checks.append(CheckResult("catalog", FAIL, detail=reason))
                status = db.QUARANTINED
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
                # which the next incremental build cannot read: keep an empty catalog in memory,
                # and no table on disk that other workers would load (the last file was deleted).
                fs, path = fsspec.core.url_to_fs(store_path(self.catalog_root, CATALOG_TABLE))
                if fs.exists(path):
                    fs.rm(path)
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
        """Make index and files agree after a crash; returns what it did. A file that cannot
        be taken in is logged and skipped, never a reason not to start."""
        for leftover in self.incoming.glob("*.part"):
            leftover.unlink()
        self.storage.remove_leftovers()
        with self.sessions() as session:
            rows = {r.key: r for r in session.scalars(select(db.Upload))}
        stored = set(self.storage.keys(COLLECTION)) | set(self.storage.keys(QUARANTINE))
        moved, missing = 0, []
        for key, row in rows.items():
            if key in stored:
                continue
            other = _other_area(key)
            if other in stored:  # a quarantine interrupted between its row and its file
                self.storage.move(other, key)
                stored = (stored - {other}) | {key}
                moved += 1
            else:
                missing.append(row)
        if missing:
            with self.sessions.begin() as session:
                for row in missing:
                    session.delete(session.get(db.Upload, row.id))
        adopted = skipped = 0
        for key in sorted(stored - set(rows)):
            try:
                adopted += self._adopt(key)
            except Exception as exc:  # noqa: BLE001 - one unreadable stored file must not stop the hub
                log.error("recovery skipped %s: %s: %s", key, type(exc).__name__, exc)
                skipped += 1
        try:
            self.refresh_catalog()
        except Exception as exc:  # noqa: BLE001
            log.error("the catalog could not be built (%s); re-checking the accepted files", exc)
            skipped += self._recheck_accepted()
            self.refresh_catalog()
        return {"rows_dropped": len(missing), "files_adopted": adopted, "moves_completed": moved,
                "files_skipped": skipped}

    def _adopt(self, key: str) -> bool:
        """Index a stored file that has no row (its checks re-run); True when it was new."""
        with self.receiving() as (path, _):
            path.write_bytes(self.storage.read(key))
            sha = hashlib.sha256(path.read_bytes()).hexdigest()
            result = self.ingest(path, sha, os.path.basename(key), None)
        row = self.upload(sha)
        # Deleted only once the index holds the file elsewhere, so a crash here loses nothing.
        if row is not None and row.key != key:
            self.storage.delete(key)
        return result.status != DUPLICATE

    def _recheck_accepted(self) -> int:
        """Quarantine the accepted files today's checks refuse (accepted by an older hub)."""
        with self.sessions() as session:
            rows = list(session.scalars(select(db.Upload).where(db.Upload.status == db.ACCEPTED)))
        refused = 0
        for row in rows:
            report = check_bytes(self.storage.read(row.key), row.name, self.config.checks)
            if not report.passed:
                self.quarantine(row.sha256, "recheck", f"failed today's checks: {', '.join(report.failed)}",
                                refresh=False)
                refused += 1
        return refused

    # -- administration ----------------------------------------------------------------------
    def quarantine(self, sha256: str, check: str, reason: str, refresh: bool = True) -> None:
        """Take an accepted file out of the collection; its report gains a failed ``check``."""
        row = self.upload(sha256)
        if row is None:
            raise HubError(f"no upload {sha256!r}")
        if row.status == db.QUARANTINED:
            return
        target = Storage.key(QUARANTINE, sha256)
        report = dict(row.report)
        report["checks"] = [*report.get("checks", []), asdict(CheckResult(check, FAIL, detail=reason))]
        report["failed"], report["passed"] = [*report.get("failed", []), check], False
        # The row is the truth and changes first; recover() completes a move it finds half done.
        with self.sessions.begin() as session:
            session.execute(update(db.Upload).where(db.Upload.id == row.id)
                            .values(status=db.QUARANTINED, key=target, report=report))
        self.storage.move(row.key, target)
        if refresh:
            self.refresh_catalog()

    def delete(self, sha256: str) -> None:
        """Remove a file and its row for good."""
        row = self.upload(sha256)
        if row is None:
            raise HubError(f"no upload {sha256!r}")
        # The file goes first: a crash between leaves a row without a file, which recover() drops.
        self.storage.delete(row.key)
        with self.sessions.begin() as session:
            session.delete(session.get(db.Upload, row.id))
        if row.status == db.ACCEPTED:
            self.refresh_catalog()

    # -- reading ---------------------------------------------------------------------------
    def upload(self, sha256: str) -> db.Upload | None:
        with self.sessions() as session:
            query = select(db.Upload).options(joinedload(db.Upload.user)).where(db.Upload.sha256 == sha256)
            return session.scalar(query)

    def visible_upload(self, sha256: str, viewer: db.User | None) -> db.Upload | None:
        """The upload if ``viewer`` may see it: accepted files are public, a quarantined one
        is its contributor's and the admins' (to anyone else it does not exist)."""
        row = self.upload(sha256)
        if row is None or row.status == db.ACCEPTED or _sees_all(viewer):
            return row
        return row if viewer is not None and row.user_id == viewer.id else None

    def recent_uploads(self, viewer: db.User | None, limit: int = 50) -> list[db.Upload]:
        """The newest uploads ``viewer`` may see."""
        query = select(db.Upload).options(joinedload(db.Upload.user)).order_by(db.Upload.id.desc()).limit(limit)
        if not _sees_all(viewer):
            mine = db.Upload.user_id == viewer.id if viewer is not None else False
            query = query.where(or_(db.Upload.status == db.ACCEPTED, mine))
        with self.sessions() as session:
            return list(session.scalars(query))

    def counts(self) -> dict[str, int]:
        """Uploads per status."""
        with self.sessions() as session:
            query = select(db.Upload.status, func.count()).group_by(db.Upload.status)
            return {status: int(n) for status, n in session.execute(query)}

