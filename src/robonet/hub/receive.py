"""Getting uploaded bytes from an HTTP request into the hub: token, size limit, streaming.

The token is checked before a byte of the body is read and the declared length before
any is stored, so a refused upload leaves nothing behind; a body that runs past the
limit while streaming is dropped with its incoming file.
"""

from __future__ import annotations

import asyncio
import hashlib
from collections.abc import AsyncIterator
from contextlib import ExitStack
from pathlib import Path
from typing import BinaryIO

from python_multipart import MultipartParser
from python_multipart.exceptions import MultipartParseError
from python_multipart.multipart import parse_options_header
from starlette.concurrency import run_in_threadpool
from starlette.requests import Request

from robonet.hub import db, timeouts
from robonet.hub.exceptions import BadForm, RequestTimeout, TooLarge, Unauthorized
from robonet.hub.service import Hub, IngestResult

MAX_FILES = 1000  # file parts in one multipart upload
MAX_FIELD = 4096  # bytes of a form field that is not a file (the token)


TOKEN_COOKIE = "robonet_token"  # set by the web form, so a contributor's browser sees their quarantined files


def viewer(hub: Hub, request: Request) -> db.User | None:
    """Who is asking, if anyone: a bearer token, or the web form's cookie."""
    token = request.headers.get("authorization") or request.cookies.get(TOKEN_COOKIE)
    try:
        return authenticate(hub, token)
    except Unauthorized:
        return None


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


async def _body(request: Request, limit: int) -> AsyncIterator[bytes]:
    """The request body as it arrives, cut off past ``limit`` bytes whatever the encoding
    (a chunked body declares no length), or when nothing arrives for ``BODY_IDLE_TIMEOUT_S``."""
    received = 0
    chunks = request.stream().__aiter__()
    while True:
        try:
            chunk = await asyncio.wait_for(anext(chunks), timeouts.BODY_IDLE_TIMEOUT_S)
        except StopAsyncIteration:
            return
        except TimeoutError:
            raise RequestTimeout(f"the upload sent nothing for {timeouts.BODY_IDLE_TIMEOUT_S:g} s") from None
        received += len(chunk)
        if received > limit:
            raise TooLarge(f"upload is over the limit of {limit} bytes")
        yield chunk


async def receive_body(hub: Hub, request: Request, name: str, user: db.User) -> IngestResult:
    """The request body is one trajectory file: stream it in, then ingest it."""
    with hub.receiving() as (path, digest):
        with open(path, "wb") as f:
            async for chunk in _body(request, hub.config.max_upload_bytes):
                digest.update(chunk)
                f.write(chunk)
        return await run_in_threadpool(hub.ingest, path, digest.hexdigest(), name, user.id)


async def receive_form(hub: Hub, request: Request, user: db.User | None) -> tuple[list[IngestResult], str | None]:
    """Each file part of a multipart body is one trajectory file, streamed to disk as it
    arrives under the upload limit. Without ``user`` (the web form) a ``token`` field must
    come before the first file, so that no byte of a file is stored for a stranger.
    Returns the results and the form's token (None when ``user`` was given)."""
    with _FormStream(hub, user) as form:
        async for chunk in _body(request, hub.config.max_upload_bytes):
            await form.feed(request, chunk)
        form.finish()
    return form.results, form.token


class _FormStream:
    """python-multipart's push parser, driven one network chunk at a time. Its callbacks
    only record events; they are acted on between chunks, where ingesting may await."""

    def __init__(self, hub: Hub, user: db.User | None):
        self.hub, self.user, self.results = hub, user, []
        self.token: str | None = None
        self._events: list[tuple[str, bytes]] = []
        self._stack = ExitStack()  # the part being received: its incoming file, removed at the end
        self._parser: MultipartParser | None = None
        self._headers: dict[str, bytes] = {}
        self._field = b""
        self._value = bytearray()
        self._part: tuple[str, str | None] | None = None  # (field name, file name or None)
        self._file: tuple[Path, hashlib._Hash, BinaryIO] | None = None
        self._files = 0

    def __enter__(self) -> _FormStream:
        return self

    def __exit__(self, *exc: object) -> None:
        self._stack.close()

    def _parser_for(self, request: Request) -> MultipartParser:
        _, options = parse_options_header(request.headers.get("content-type", ""))
        boundary = options.get(b"boundary")
        if not boundary:
            raise BadForm("a multipart upload needs a boundary in its Content-Type")
        record = self._events.append
        return MultipartParser(boundary, {
            "on_part_begin": lambda: record(("begin", b"")),
            "on_header_field": lambda d, a, b: record(("field", d[a:b])),
            "on_header_value": lambda d, a, b: record(("value", d[a:b])),
            "on_header_end": lambda: record(("header", b"")),
            "on_headers_finished": lambda: record(("headers", b"")),
            "on_part_data": lambda d, a, b: record(("data", bytes(d[a:b]))),
            "on_part_end": lambda: record(("end", b"")),
        })

    async def feed(self, request: Request, chunk: bytes) -> None:
        if self._parser is None:
            self._parser = self._parser_for(request)
        try:
            self._parser.write(chunk)
        except MultipartParseError as exc:
            raise BadForm(f"malformed multipart upload: {exc}") from None
        events, self._events[:] = list(self._events), []
        for kind, data in events:
            await self._on(kind, data)

    async def _on(self, kind: str, data: bytes) -> None:
        if kind == "begin":
            self._headers, self._field, self._value = {}, b"", bytearray()
        elif kind == "field":
            self._field += data
        elif kind == "value":
            self._value += data
        elif kind == "header":
            self._headers[self._field.decode("latin-1").lower()] = bytes(self._value)
            self._field, self._value = b"", bytearray()
        elif kind == "headers":
            self._start_part()
        elif kind == "data":
            self._part_data(data)
        elif kind == "end":
            await self._end_part()

    def _start_part(self) -> None:
        _, options = parse_options_header(self._headers.get("content-disposition", b""))
        name = options.get(b"name", b"").decode("utf-8", "replace")
        filename = options.get(b"filename")
        self._part = (name, None if filename is None else filename.decode("utf-8", "replace"))
        if filename is None:
            return
        if self.user is None:
            raise Unauthorized("a valid contributor token is required before the files "
                               "(robonet hub add-user NAME issues one)")
        self._files += 1
        if self._files > MAX_FILES:
            raise BadForm(f"at most {MAX_FILES} files per upload")
        path, digest = self._stack.enter_context(self.hub.receiving())
        self._file = (path, digest, self._stack.enter_context(open(path, "wb")))  # noqa: SIM115 - closed by the stack

    def _part_data(self, data: bytes) -> None:
        if self._file is not None:
            _, digest, f = self._file
            digest.update(data)
            f.write(data)
        elif len(self._value) + len(data) > MAX_FIELD:
            raise BadForm(f"form field {self._part[0]!r} is over {MAX_FIELD} bytes")
        else:
            self._value += data

    async def _end_part(self) -> None:
        name, filename = self._part
        if self._file is None:
            if name == "token" and self.user is None:
                self.token = self._value.decode("utf-8", "replace").strip()
                self.user = authenticate(self.hub, self.token)
            return
        path, digest, f = self._file
        f.close()
        self._file = None
        self.results.append(await run_in_threadpool(self.hub.ingest, path, digest.hexdigest(),
                                                    filename or "", self.user.id))
        self._stack.close()  # the incoming copy is stored now

    def finish(self) -> None:
        if self._parser is None or self._file is not None:
            raise BadForm("the multipart upload ended before its last part did")
        self._parser.finalize()
