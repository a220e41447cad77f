"""The hub's index: contributors and every trajectory file received, in SQLite or PostgreSQL.

The schema is the Alembic history in ``migrations/``; a change to these classes needs a
new revision there, e.g. ``robonet.hub.db.revision(url, "add a column")`` against a
database at head (tests/test_hub_api.py checks the history builds exactly these classes).

Only what the files do not say lives here (who sent a file, under what name, the verdict
and its report); the trajectories' metadata is the collection's :class:`Catalog`.
"""

from __future__ import annotations

import hashlib
import secrets
from datetime import UTC, datetime
from pathlib import Path

from alembic import command
from alembic.config import Config
from sqlalchemy import JSON, Boolean, DateTime, ForeignKey, Integer, String, create_engine, event, select, update
from sqlalchemy.engine import Connection, Engine
from sqlalchemy.orm import DeclarativeBase, Mapped, Session, mapped_column, relationship, sessionmaker

from robonet.hub.exceptions import HubError

ACCEPTED, QUARANTINED = "accepted", "quarantined"
TOKEN_PREFIX = "rn_"


class Base(DeclarativeBase):
    pass


MAX_NAME = 100  # the users.name column


class User(Base):
    __tablename__ = "users"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(MAX_NAME), unique=True)
    # Tokens are 256 random bits, so one SHA-256 is as strong as a slow password hash.
    token_hash: Mapped[str] = mapped_column(String(64), unique=True, index=True)
    created: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=lambda: datetime.now(UTC))
    # Admins see every quarantined file; a contributor sees only their own.
    admin: Mapped[bool] = mapped_column(Boolean, default=False, server_default="0")


class Upload(Base):
    """One distinct file (by content) the hub has received, accepted or quarantined."""

    __tablename__ = "uploads"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    sha256: Mapped[str] = mapped_column(String(64), unique=True, index=True)
    name: Mapped[str] = mapped_column(String(200))
    key: Mapped[str] = mapped_column(String(300))
    status: Mapped[str] = mapped_column(String(20), index=True)
    size: Mapped[int] = mapped_column(Integer)
    report: Mapped[dict] = mapped_column(JSON)
    user_id: Mapped[int | None] = mapped_column(ForeignKey("users.id"), nullable=True)
    created: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=lambda: datetime.now(UTC), index=True)

    user: Mapped[User | None] = relationship()


def hash_token(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


def connect(url: str) -> sessionmaker[Session]:
    """A session factory on ``url`` (``sqlite:///path`` or ``postgresql://...``), schema created."""
    if url.startswith("postgresql://"):
        url = "postgresql+psycopg://" + url[len("postgresql://"):]
    kwargs: dict = {"pool_pre_ping": True}
    if url.startswith("sqlite:///"):
        Path(url[len("sqlite:///"):]).parent.mkdir(parents=True, exist_ok=True)
    if url.startswith("sqlite"):
        # Several upload threads (and worker processes) write at once: wait for the lock.
        kwargs["connect_args"] = {"timeout": 30, "check_same_thread": False}
    engine = create_engine(url, **kwargs)
    if url.startswith("sqlite"):
        event.listen(engine, "connect", _sqlite_pragmas)
    migrate(engine)
    return sessionmaker(engine, expire_on_commit=False)


def _alembic(connection: Connection) -> Config:
    config = Config()
    config.set_main_option("script_location", str(Path(__file__).parent / "migrations"))
    config.attributes["connection"] = connection
    return config


def migrate(engine: Engine) -> None:
    """Bring the schema to the newest Alembic revision (creating it on an empty database)."""
    with engine.begin() as connection:
        command.upgrade(_alembic(connection), "head")


def revision(url: str, message: str) -> None:
    """Write a new migration in ``migrations/versions/`` from the difference between the
    database at ``url`` (at head) and these classes."""
    with create_engine(url).begin() as connection:
        command.revision(_alembic(connection), message=message, autogenerate=True)


def _sqlite_pragmas(connection: object, _record: object) -> None:
    cursor = connection.cursor()  # type: ignore[attr-defined]
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.close()


def _new_token() -> str:
    return TOKEN_PREFIX + secrets.token_urlsafe(32)


def add_user(sessions: sessionmaker[Session], name: str, admin: bool = False) -> str:
    """Register contributor ``name`` and return their token; only its hash is stored.
    :class:`HubError` when the name is empty, too long or taken."""
    if not name.strip() or len(name) > MAX_NAME or not name.isprintable():
        raise HubError(f"user name must be 1-{MAX_NAME} printable characters, got {len(name)}")
    token = _new_token()
    with sessions.begin() as session:
        if session.scalar(select(User).where(User.name == name)) is not None:
            raise HubError(f"user {name!r} exists already")
        session.add(User(name=name, token_hash=hash_token(token), admin=admin))
    return token


def _user(session: Session, name: str) -> User:
    user = session.scalar(select(User).where(User.name == name))
    if user is None:
        raise HubError(f"no user {name!r}")
    return user


def new_token(sessions: sessionmaker[Session], name: str) -> str:
    """Issue ``name`` a fresh token; the old one stops working at once."""
    token = _new_token()
    with sessions.begin() as session:
        _user(session, name).token_hash = hash_token(token)
    return token


def remove_user(sessions: sessionmaker[Session], name: str) -> int:
    """Remove contributor ``name`` (their token with them). Their uploads stay, anonymous;
    returns how many."""
    with sessions.begin() as session:
        user = _user(session, name)
        kept = session.execute(update(Upload).where(Upload.user_id == user.id).values(user_id=None)).rowcount
        session.delete(user)
    return int(kept)


def user_for_token(sessions: sessionmaker[Session], token: str) -> User | None:
    with sessions() as session:
        return session.scalar(select(User).where(User.token_hash == hash_token(token)))
