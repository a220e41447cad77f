"""Server-rendered pages: browse with filters, one trajectory (videos, plots, metadata,
report), upload with QC reports, and the download of a filtered subset."""

from __future__ import annotations

import os
import tempfile
from typing import Any
from urllib.parse import urlencode

from fastapi import APIRouter, Request
from fastapi.responses import FileResponse, HTMLResponse, Response
from starlette.background import BackgroundTask

from robonet.format.hdf5 import TrajectoryFile
from robonet.hub import browse
from robonet.hub.exceptions import HubError
from robonet.hub.plots import svg_lines
from robonet.hub.receive import TOKEN_COOKIE, authenticate, check_declared_length, receive_form, viewer
from robonet.hub.service import Hub
from robonet.hub.templates import render

PAGE_ROWS = 100


def _filters(request: Request) -> dict[str, str]:
    return {k: v for k, v in request.query_params.items() if k in browse.FILTERS and v}


def error_page(hub: Hub, request: Request, exc: HubError, headers: dict[str, str] | None) -> Response:
    body = render("upload.html", error=str(exc), results=[], recent=hub.recent_uploads(viewer(hub, request)))
    return HTMLResponse(body, status_code=exc.status, headers=headers)


# A page stays small whatever the file holds (a quarantined file may hold anything).
MAX_ROWS, MAX_TEXT = 200, 500


def router(hub: Hub) -> APIRouter:
    r = APIRouter()

    @r.get("/", response_class=HTMLResponse)
    def browse_page(request: Request, start: int = 0) -> str:
        catalog = hub.catalog
        filters = _filters(request)
        selected = browse.select(catalog, filters)
        start = max(0, start)
        shown = browse.rows(selected, start, PAGE_ROWS)
        more = start + PAGE_ROWS < len(selected)
        return render("browse.html", total=len(catalog), counts=hub.counts(), matched=len(selected),
                      shown=len(shown), rows=shown, facets=browse.facets(catalog), filters=filters,
                      query=urlencode(filters), next_start=start + PAGE_ROWS if more else None)

    @r.get("/download")
    def download(request: Request) -> Response:
        selected = browse.select(hub.catalog, _filters(request))
        # In incoming/ with the .part suffix, so a crash mid-download leaves nothing recovery misses.
        fd, path = tempfile.mkstemp(suffix=".zip.part", dir=hub.incoming)
        try:
            with os.fdopen(fd, "wb") as out:
                browse.write_archive(selected, hub.storage, out)
        except BaseException:
            os.unlink(path)
            raise
        return FileResponse(path, media_type="application/zip", filename="robonet-subset.zip",
                            background=BackgroundTask(os.unlink, path))

    @r.get("/trajectories/{sha256}", response_class=HTMLResponse)
    def trajectory_page(sha256: str, request: Request) -> Response:
        upload = hub.visible_upload(sha256, viewer(hub, request))
        if upload is None:
            return HTMLResponse("<h1>No such trajectory</h1>", status_code=404)
        context: dict[str, Any] = {"cams": [], "metadata": {}, "metadata_hidden": 0, "actions_svg": "",
                                   "states_svg": "", "error": None}
        try:
            with hub.storage.open(upload.key) as f, TrajectoryFile(f) as traj:
                metadata = traj.metadata
                names = [n.strip() for n in str(metadata.get("action_space", "")).split(",")]
                context.update(
                    metadata={str(k)[:MAX_TEXT]: str(v)[:MAX_TEXT] for k, v in list(metadata.items())[:MAX_ROWS]},
                    metadata_hidden=max(0, len(metadata) - MAX_ROWS),
                    cams=list(range(traj.ncam)) if traj.cam_encoding == "mp4" else [],
                    actions_svg=svg_lines(traj.actions, names, "actions"),
                    states_svg=svg_lines(traj.states, ["x", "y", "z", "yaw", "gripper"], "states"),
                )
        except Exception as exc:  # noqa: BLE001 - a quarantined file may be unreadable; its page still shows
            context["error"] = f"the file cannot be displayed: {exc}"
        contributor = upload.user.name if upload.user else "(recovered after a restart)"
        return HTMLResponse(render("trajectory.html", upload=upload, contributor=contributor, **context))

    @r.get("/trajectories/{sha256}/cam{cam}.mp4")
    def video(sha256: str, cam: int, request: Request) -> Response:
        upload = hub.visible_upload(sha256, viewer(hub, request))
        if upload is None:
            return Response(status_code=404)
        with hub.storage.open(upload.key) as f, TrajectoryFile(f) as traj:
            if not 0 <= cam < traj.ncam:
                return Response(status_code=404)
            data = traj.video_bytes(cam)
        return _ranged(data, request.headers.get("range"), "video/mp4")

    @r.get("/upload", response_class=HTMLResponse)
    def upload_page(request: Request) -> str:
        return render("upload.html", error=None, results=[], recent=hub.recent_uploads(viewer(hub, request)))

    @r.post("/upload", response_class=HTMLResponse)
    async def upload_form(request: Request) -> Response:
        check_declared_length(request, hub.config.max_upload_bytes)
        results, token = await receive_form(hub, request, None)
        uploader = authenticate(hub, token)
        page = HTMLResponse(render("upload.html", error=None, results=[r.to_dict() for r in results],
                                   recent=hub.recent_uploads(uploader)))
        # The links to this contributor's quarantined files work in the same browser.
        page.set_cookie(TOKEN_COOKIE, token or "", httponly=True, samesite="strict",
                        secure=request.url.scheme == "https", max_age=30 * 24 * 3600)
        return page

    return r


def _ranged(data: bytes, header: str | None, media_type: str) -> Response:
    """Browsers fetch video by byte ranges (to seek and to learn the duration)."""
    size = len(data)
    base = {"Accept-Ranges": "bytes"}
    if not header or not header.startswith("bytes="):
        return Response(data, media_type=media_type, headers=base)
    first, _, last = header[6:].split(",")[0].partition("-")
    try:
        if first:
            start, end = int(first), min(int(last) if last else size - 1, size - 1)
        else:
            start, end = max(0, size - int(last)), size - 1
    except ValueError:
        return Response(status_code=416, headers={**base, "Content-Range": f"bytes */{size}"})
    if start > end or start >= size:
        return Response(status_code=416, headers={**base, "Content-Range": f"bytes */{size}"})
    return Response(data[start:end + 1], status_code=206, media_type=media_type,
                    headers={**base, "Content-Range": f"bytes {start}-{end}/{size}"})
