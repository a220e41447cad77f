"""Getting uploaded bytes from an HTTP request into the hub: token, size limit, streaming.

The token is checked before a byte of the body is read and the declared length before
any is stored, so a refused upload leaves nothing behind; a body that runs past the
limit while streaming is dropped with its incoming file.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from starlette.concurrency import run_in_threadpool
from starlette.datastructures import FormData, UploadFile
from starlette.requests import Request

from robonet.hub import db
from robonet.hub.exceptions import TooLarge, Unauthorized
from robonet.hub.service import Hub, IngestResult

_CHUNK = 1 << 20


def authenticate(hub: Hub, token: str | None) -> db.User:
    """The contributor owning ``token`` (a bare token or an ``Authorization`` header value)."""
    if token and token.lower().startswith("bearer "):
        token = token[7:]
    user = db.user_for_token(hub.sessions, token.strip()) if token else None
    if user is None:
        raise Unauthorized("a valid contributor token is required (robonet hub add-user NAME issues one)")
    return user


def check_declared_length(request: Request, limit: int) -> None:
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > limit:
        raise TooLarge(f"upload of {declared} bytes is over the limit of {limit}")


async def receive_body(hub: Hub, request: Request, name: str, user: db.User) -> IngestResult:
    """The request body is one trajectory file: stream it in, then ingest it."""
    limit = hub.config.max_upload_bytes
    with hub.receiving() as (path, digest):
        received = 0
        with open(path, "wb") as f:
            async for chunk in request.stream():
                received += len(chunk)
                if received > limit:
                    raise TooLarge(f"upload is over the limit of {limit} bytes")
                digest.update(chunk)
                f.write(chunk)
        return await run_in_threadpool(hub.ingest, path, digest.hexdigest(), name, user.id)


async def receive_files(hub: Hub, files: list[UploadFile], user: db.User) -> list[IngestResult]:
    """Each part of a multipart form is one trajectory file."""
    results = []
    for upload in files:
        with hub.receiving() as (path, digest):
            await run_in_threadpool(_copy_hashing, upload, path, digest)
            results.append(await run_in_threadpool(hub.ingest, path, digest.hexdigest(),
                                                   upload.filename or "", user.id))
    return results


def _copy_hashing(upload: UploadFile, path: Path, digest: hashlib._Hash) -> None:
    upload.file.seek(0)
    with open(path, "wb") as f:
        while chunk := upload.file.read(_CHUNK):
            digest.update(chunk)
            f.write(chunk)


def form_files(form: FormData) -> list[UploadFile]:
    return [v for _, v in form.multi_items() if isinstance(v, UploadFile)]

