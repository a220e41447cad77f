"""Uploading a folder of trajectory files to a hub: concurrent, with a progress bar and retries.

A file is retried (with exponential back-off) when the connection fails or the hub answers
5xx; a refusal (401, 413, other 4xx) is final. Re-sending a file the hub already has is
harmless: the hub recognises it by its sha256 and answers ``duplicate``.
"""

from __future__ import annotations

import os
import time
from collections import Counter
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import httpx

from robonet.format.hdf5 import iter_files
from robonet.hub.exceptions import HubError, UploadFailed
from robonet.progress import progress_bar


@dataclass
class UploadConfig:
    hub: str
    token: str
    retries: int = 3
    backoff_s: float = 0.5
    workers: int = 2
    timeout_s: float = 300.0

    def __post_init__(self) -> None:
        url = httpx.URL(self.hub) if "://" in self.hub else None
        if url is None or url.scheme not in ("http", "https") or not url.host:
            raise HubError(f"{self.hub!r} is not a hub URL (e.g. http://127.0.0.1:8000)")
        self.token = self.token.strip()  # a token pasted with its newline or a space
        if not self.token:
            raise HubError("the token is empty (robonet hub add-user NAME issues one)")


def _send(config: UploadConfig, request: Callable[[], httpx.Response]) -> tuple[httpx.Response | None, str]:
    """``request()`` until the hub answers below 500, with exponential back-off between tries:
    that answer, or None and what went wrong the last time."""
    problem = ""
    for attempt in range(config.retries + 1):
        if attempt:
            time.sleep(config.backoff_s * 2 ** (attempt - 1))
        try:
            response = request()
        except httpx.TransportError as exc:
            problem = f"{type(exc).__name__}: {exc}"
            continue
        if response.status_code < 500:
            return response, ""
        problem = f"hub answered {response.status_code}"
    return None, problem


def preflight(client: httpx.Client, config: UploadConfig) -> str:
    """The contributor the hub knows the token as, asked before any file is sent (retried
    like an upload, so a hub that is still starting is waited for); :class:`HubError` when
    the hub cannot be reached or refuses the token."""
    url = config.hub.rstrip("/") + "/api/whoami"
    response, problem = _send(config, lambda: client.get(url, headers={"Authorization": f"Bearer {config.token}"}))
    if response is None:
        raise HubError(f"cannot reach the hub at {config.hub} after {config.retries + 1} tries ({problem})")
    if response.status_code == 401:
        raise HubError(f"the hub at {config.hub} refused the token (robonet hub new-token NAME issues a new one)")
    if response.status_code != 200:
        raise HubError(f"{config.hub} answered {response.status_code}: is it a RoboNet hub?")
    return str(response.json()["name"])


def upload_file(client: httpx.Client, path: str, name: str, config: UploadConfig) -> dict[str, Any]:
    """Send one file; the hub's answer (verdict and report). Raises UploadFailed when refused
    or when every retry failed."""
    with open(path, "rb") as f:
        data = f.read()
    url = config.hub.rstrip("/") + "/api/trajectories"
    headers = {"Authorization": f"Bearer {config.token}", "X-Filename": name,
               "Content-Type": "application/x-hdf5"}
    response, problem = _send(config, lambda: client.post(url, content=data, headers=headers))
    if response is None:
        raise UploadFailed(f"{name}: gave up after {config.retries + 1} tries ({problem})")
    if response.status_code >= 400:
        raise UploadFailed(f"{name}: hub refused it ({response.status_code}: {_error(response)})")
    return response.json()


def _error(response: httpx.Response) -> str:
    try:
        return str(response.json().get("error"))
    except ValueError:
        return response.text[:200]


def upload_dir(root: str | os.PathLike, config: UploadConfig, progress: bool = True) -> list[dict[str, Any]]:
    """Upload every ``.hdf5``/``.h5`` file below ``root``; one result per file, in file order.

    A file that could not be delivered has ``status`` ``failed`` and an ``error``. A hub that
    cannot be reached or refuses the token stops it before any file is sent (:class:`HubError`).
    """
    root = os.fspath(root)
    paths = list(iter_files(root))
    results: list[dict[str, Any]] = [{} for _ in paths]
    counts: Counter[str] = Counter()
    bar = progress_bar(total=len(paths), desc="upload", unit="file", disable=not progress)

    def one(i: int) -> None:
        name = os.path.relpath(paths[i], root)
        try:
            results[i] = upload_file(client, paths[i], name, config)
        except UploadFailed as exc:
            results[i] = {"name": name, "status": "failed", "error": str(exc)}
        counts[results[i]["status"]] += 1
        bar.set_postfix(counts, refresh=False)
        bar.update()

    with httpx.Client(timeout=config.timeout_s) as client, ThreadPoolExecutor(config.workers) as pool:
        preflight(client, config)
        list(pool.map(one, range(len(paths))))
    bar.close()
    return results
