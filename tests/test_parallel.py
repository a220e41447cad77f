"""Worker pools: a killed job takes its workers with it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

JOB = '''
import os, sys, time
from pathlib import Path

def work(folder: str) -> None:
    Path(folder, str(os.getpid())).touch()
    time.sleep(120)  # a long task: a planner episode, say
'''

DRIVER = '''
import sys
from robonet.parallel import map_progress
from slowjob import work
list(map_progress(work, [sys.argv[1]] * 4, workers=2, min_items=2, progress=False))
'''


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state != "Z"  # a zombie has ended; only its parent's wait is missing


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="workers follow their parent on Linux only")
def test_a_killed_job_leaves_no_workers_running(tmp_path):
    (tmp_path / "slowjob.py").write_text(JOB)
    (tmp_path / "driver.py").write_text(DRIVER)
    pids = tmp_path / "pids"
    pids.mkdir()
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), *sys.path])}
    job = subprocess.Popen([sys.executable, str(tmp_path / "driver.py"), str(pids)], env=env)
    try:
        deadline = time.monotonic() + 60
        while len(list(pids.iterdir())) < 2:
            assert time.monotonic() < deadline and job.poll() is None, "the workers never started"
            time.sleep(0.1)
        workers = [int(p.name) for p in pids.iterdir()]
        assert all(map(_alive, workers))
        job.send_signal(signal.SIGKILL)  # no cleanup runs in the job itself
        job.wait()
        deadline = time.monotonic() + 15
        while any(map(_alive, workers)) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(map(_alive, workers)), f"workers {workers} outlived their job"
    finally:
        job.kill()
        for p in pids.iterdir():
            if _alive(int(p.name)):
                os.kill(int(p.name), signal.SIGKILL)
