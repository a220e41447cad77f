"""Running a hub in this process (a uvicorn thread on a free loopback port), for tests,
benchmarks and notebooks: ``with running(config) as url: ...``."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

import httpx
import uvicorn

from robonet.hub.app import create_app
from robonet.hub.service import HubConfig
from robonet.hub.timeouts import TimedH11Protocol


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_ready(url: str, timeout_s: float = 30.0) -> None:
    """Block until the hub at ``url`` answers its health check."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            if httpx.get(f"{url}/api/health", timeout=2).status_code == 200:
                return
        except httpx.TransportError:
            pass
        if time.monotonic() > deadline:
            raise TimeoutError(f"no hub answered at {url} within {timeout_s} s")
        time.sleep(0.05)


@contextmanager
def running(config: HubConfig, port: int | None = None) -> Iterator[str]:
    """Serve ``config`` on 127.0.0.1 (on ``port``, or a free one) until the block ends; yields
    the hub's base URL."""
    port = port or free_port()
    server = uvicorn.Server(uvicorn.Config(create_app(config), host="127.0.0.1", port=port, log_level="warning",
                                           timeout_graceful_shutdown=1, http=TimedH11Protocol))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    url = f"http://127.0.0.1:{port}"
    try:
        wait_ready(url)
        yield url
    finally:
        server.should_exit = True
        thread.join(timeout=10)
