"""The hub's HTTP service: JSON API for contributors and scripts, plus the web pages.

``POST /api/trajectories`` takes one file as the raw body (name in ``X-Filename`` or
``?name=``) or a batch as a multipart form of ``file`` parts, with ``Authorization:
Bearer <token>``. Answers: 201 with the verdict and QC report per file (``accepted``,
``quarantined``, or ``duplicate`` of a file already received), 401 without a valid token,
413 over the size limit.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from typing import IO

from fastapi import FastAPI, Query, Request
from fastapi.responses import JSONResponse, Response, StreamingResponse

from robonet.hub import browse, pages
from robonet.hub.exceptions import HubError
from robonet.hub.receive import authenticate, check_declared_length, receive_body, receive_form, viewer
from robonet.hub.service import Hub, HubConfig

# How ``robonet hub serve --workers N`` hands its config to the worker processes it starts.
ENV_CONFIG = "ROBONET_HUB_CONFIG"


# Every response: no MIME sniffing, no framing, scripts and styles only from the hub itself
# (the docs page loads Swagger UI from a CDN, hence its own sources), no referrer leaks.
SECURITY_HEADERS = {
    "X-Content-Type-Options": "nosniff",
    "X-Frame-Options": "DENY",
    "Referrer-Policy": "no-referrer",
    "Content-Security-Policy": "default-src 'self'; img-src 'self' data:; style-src 'self' 'unsafe-inline'; "
                               "script-src 'self' 'unsafe-inline' https://cdn.jsdelivr.net; "
                               "frame-ancestors 'none'",
}


def create_app(config: HubConfig, recover: bool = True) -> FastAPI:
    hub = Hub(config)
    if recover:
        hub.recover()
    app = FastAPI(title="RoboNet Hub", docs_url="/api/docs", openapi_url="/api/openapi.json")
    app.state.hub = hub

    @app.middleware("http")
    async def security_headers(request: Request, call_next) -> Response:
        response = await call_next(request)
        for name, value in SECURITY_HEADERS.items():
            response.headers.setdefault(name, value)
        return response

    @app.exception_handler(HubError)
    async def hub_error(request: Request, exc: HubError) -> Response:
        # Closing the connection: the client may still be sending a body we will not read.
        headers = {"Connection": "close"} if exc.status in (401, 408, 413) else None
        if request.url.path.startswith("/api/"):
            return JSONResponse({"error": str(exc)}, status_code=exc.status, headers=headers)
        return pages.error_page(hub, request, exc, headers)

    @app.post("/api/trajectories", status_code=201)
    async def post_trajectories(request: Request) -> Response:
        user = authenticate(hub, request.headers.get("authorization"))
        check_declared_length(request, hub.config.max_upload_bytes)
        if request.headers.get("content-type", "").startswith("multipart/form-data"):
            results, _ = await receive_form(hub, request, user)
            return JSONResponse({"results": [r.to_dict() for r in results]}, status_code=201)
        name = request.headers.get("x-filename") or request.query_params.get("name") or ""
        result = await receive_body(hub, request, name, user)
        return JSONResponse(result.to_dict(), status_code=200 if result.status == "duplicate" else 201)

    @app.get("/api/trajectories")
    def list_trajectories(request: Request, start: int = Query(0, ge=0),
                          limit: int = Query(100, ge=1, le=1000)) -> dict:
        selected = browse.select(hub.catalog, request.query_params)
        return {"matched": len(selected), "trajectories": browse.rows(selected, start, limit)}

    @app.get("/api/trajectories/{sha256}")
    def get_trajectory(sha256: str, request: Request) -> Response:
        upload = hub.visible_upload(sha256, viewer(hub, request))
        if upload is None:
            return JSONResponse({"error": "no such trajectory"}, status_code=404)
        return JSONResponse({"sha256": upload.sha256, "name": upload.name, "status": upload.status,
                             "size": upload.size, "report": upload.report,
                             "contributor": upload.user.name if upload.user else None})

    @app.get("/api/trajectories/{sha256}/file")
    def get_file(sha256: str, request: Request) -> Response:
        upload = hub.visible_upload(sha256, viewer(hub, request))
        if upload is None:
            return JSONResponse({"error": "no such trajectory"}, status_code=404)
        # Streamed a megabyte at a time: concurrent downloads of large files stay small.
        return StreamingResponse(_chunks(hub.storage.open(upload.key)), media_type="application/x-hdf5",
                                 headers={"Content-Disposition": f'attachment; filename="{upload.sha256}.hdf5"',
                                          "Content-Length": str(upload.size)})

    @app.get("/api/whoami")
    def whoami(request: Request) -> dict:
        user = authenticate(hub, request.headers.get("authorization"))
        return {"name": user.name, "admin": user.admin}

    @app.get("/api/health")
    def health() -> dict:
        return {"ok": True, "counts": hub.counts()}

    app.include_router(pages.router(hub))
    return app


def _chunks(f: IO[bytes], size: int = 1 << 20) -> Iterator[bytes]:
    with f:
        while chunk := f.read(size):
            yield chunk


def app_from_env() -> FastAPI:
    """The app of a worker process started by ``robonet hub serve --workers N`` (uvicorn factory)."""
    config = HubConfig.from_json(os.environ[ENV_CONFIG])
    # The parent ran recovery once before starting its workers.
    return create_app(config, recover=False)
